//! Perception (no I/O): the elevation map and the terrain cost from it.
//!
//! * [`camera`]: the planar range camera ([`Camera`]) and its exact ray cast ([`cast`]), which
//!   live in [`footfall_model::camera`] so the simulated robot can cast scans without linking
//!   perception; re-exported here.
//! * [`map`]: the [`ElevationMap`] fused from scans placed with the state estimate (thesis §1.1,
//!   §7.3.1, first version without SLAM), the walkable [`Terrain`](footfall_model::terrain::Terrain)
//!   made from it and its terrain-cost point cloud (§4.2, §7.3.2).
//!
//! * [`slam`]: EKF SLAM over the sensor pose and terrain landmarks (corners and occluding
//!   edges), from the odometry pose each scan is reported with (§1.1, §7.3.1, Fig 7.7).
//!
//! Everything is a deterministic function of its inputs (and, for [`cast`], of the RNG).
//!
//! ```
//! use footfall_model::terrain::Terrain;
//! use footfall_perception::{cast, Camera, ElevationMap, MapConfig, SensorPose};
//! use footfall_model::terrain_cost::DeriveParams;
//! use rand::SeedableRng;
//!
//! let terrain = Terrain::from_toml_str(
//!     "profile = [[-2.0, 0.0], [1.6, 0.0], [1.6, 0.02], [1.9, 0.02], [1.9, 0.0], [12.0, 0.0]]",
//! )
//! .unwrap();
//! let cam = Camera::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut map = ElevationMap::new(MapConfig::default());
//! let pose = SensorPose { x: 0.5, z: 1.0, pitch_rad: 0.0 };
//! let scan = cast(&terrain, &pose, &cam, &mut rng);
//! assert!(map.integrate(&scan, &pose, &cam)); // new ground: publish
//! let seen = map.to_terrain(&Terrain::flat()); // walkable, box faces kept
//! assert!((seen.height(1.75) - 0.02).abs() < 0.005);
//! let cost = map.cost_cloud(&DeriveParams::default());
//! assert!(cost.at(1.6) > cost.at(1.2));
//! ```

/// The range camera, from [`footfall_model::camera`].
pub mod camera {
    pub use footfall_model::camera::*;
}
pub mod map;
pub mod slam;

pub use camera::{cast, intersect, ray_direction, Camera, Scan, SensorPose};
pub use map::{
    Ahead, ElevationMap, MapConfig, PoseStd, FLAG_GAP, FLAG_GROUND, FLAG_UNKNOWN, MAX_CELLS,
};

/// Why perception input was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    /// The cell size is not positive and finite.
    #[error("elevation map: cell size dx must be positive and finite, got {0}")]
    CellSize(f64),
    /// x0 is not finite, or so large that the grid is unusable (|x0| > 1e9 m).
    #[error("elevation map: x0 must be finite and within ±1e9 m, got {0}")]
    Origin(f64),
    /// A per-cell array has a different length from `heights`.
    #[error("elevation map: `{field}` has {got} entries but `heights` has {expected}")]
    Length {
        field: &'static str,
        got: usize,
        expected: usize,
    },
    /// More cells than the configured (or absolute) limit.
    #[error("elevation map: {got} cells exceeds the limit of {max}")]
    TooManyCells { got: usize, max: usize },
    /// Cell `index` has a bad height, variance or flag.
    #[error("elevation map: cell {index}: {reason}")]
    BadCell { index: usize, reason: String },
    /// The perceived extent is not finite, reversed, or off the grid.
    #[error("elevation map: extent {reason}")]
    BadExtent { reason: String },
}
