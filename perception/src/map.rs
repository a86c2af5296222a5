//! The elevation map: a 1-D grid along x of fused ground heights with their variance, gap
//! evidence, and the walkable [`Terrain`] and terrain-cost cloud made from it (thesis §1.1,
//! §4.2, §7.3.2; the per-cell fusion follows Fankhauser et al.'s robot-centric elevation mapping).
//!
//! Each scan ray contributes two kinds of evidence:
//!
//! * **Hits.** The end point of a returning ray measures the height of the cell it falls in. The
//!   cell's height is a scalar Kalman filter: a measurement close to the estimate (Mahalanobis
//!   distance below [`MapConfig::mahalanobis_threshold`]) is fused; a much higher one replaces
//!   it (the map keeps the top surface: a box top wins over hits on its front face); a much
//!   lower one is dropped but inflates the variance ([`MapConfig::multi_height_noise_m2`]), so a
//!   consistently lower surface takes over eventually. The measurement variance comes from the
//!   range noise along the ray and, optionally, the sensor pose uncertainty ([`PoseStd`]),
//!   linearized with the local slope of the map.
//! * **Free space.** A ray passes through the cells before its end point without touching
//!   anything, so the ground there is below the ray: each cell keeps the lowest such ray height
//!   (its *ceiling*), along the ray up to [`FREE_PATH_TRIM_SIGMAS`] standard deviations of the
//!   hit's position short of its end (range noise would otherwise carve below the ground
//!   there). Where rays pass below the ground seen on both sides without a return (more than
//!   [`MapConfig::free_gap_depth_m`], 1 cm), there is no ground: a gap. Slanted rays reach
//!   only a centimetre or two into a narrow gap before they meet its far wall, so the depth is
//!   small; a cell with a measured height (spill-over from the far wall, or the top of a face
//!   it holds) is compared with the lowest ground within three cells. A cell whose measured
//!   height lies more than [`MapConfig::gap_depth_m`] below its neighbours (a ray that fell
//!   into a gap and hit its far wall), or whose rays passed that far below one side's ground,
//!   is a gap too, and unseen cells that join a gap to its lips belong to it. From further away
//!   the rays that fall into a narrow gap hit its far wall only millimetres below the lips: a
//!   cell whose height lies [`MapConfig::dip_gap_depth_m`] (3 mm) and [`DIP_SIGMAS`] standard
//!   deviations below the ground on both sides (each side's median) is a gap as well.
//!
//! The map grid is anchored once (cell k spans `[anchor + k dx, anchor + (k + 1) dx)`) and grows
//! in either direction as the sensor sees new ground, up to [`MapConfig::max_cells`] (the cells
//! farthest from the newest scan are dropped beyond that).

use footfall_model::terrain::Terrain;
use footfall_model::terrain_cost::{CostCloud, DeriveParams};

use crate::camera::{ray_direction, Camera, Scan, SensorPose};
use crate::PerceptionError;

mod classify;
mod profile;

/// Cell flag: nothing known.
pub const FLAG_UNKNOWN: u8 = 0;
/// Cell flag: ground with a height estimate.
pub const FLAG_GROUND: u8 = 1;
/// Cell flag: a gap (no ground).
pub const FLAG_GAP: u8 = 2;

/// A returning ray's free path (the part that lowers the cells' ceilings) ends this many range
/// standard deviations short of its hit.
pub const FREE_PATH_TRIM_SIGMAS: f64 = 4.0;

fn default_free_gap_depth_m() -> f64 {
    MapConfig::default().free_gap_depth_m
}

fn default_dip_gap_depth_m() -> f64 {
    MapConfig::default().dip_gap_depth_m
}

/// A cell's dip below its neighbours' ground ([`MapConfig::dip_gap_depth_m`]) must also be this
/// many standard deviations of the difference of the two height estimates.
pub const DIP_SIGMAS: f64 = 3.0;

/// Most cells [`ElevationMap::from_cells`] accepts whatever the configuration says.
pub const MAX_CELLS: usize = 10_000_000;

/// Standard deviations of the sensor pose a scan is placed with.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PoseStd {
    pub x_m: f64,
    pub z_m: f64,
    pub pitch_rad: f64,
}

/// What [`ElevationMap::to_terrain`] assumes ahead of (beyond the far end of) the perceived
/// extent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Ahead {
    /// Flat ground continuing at the last mapped height.
    #[default]
    Flat,
    /// The `known` terrain passed to [`ElevationMap::to_terrain`].
    Known,
}

/// Elevation-map settings. Non-finite or out-of-range values are replaced by the defaults in
/// [`ElevationMap::new`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapConfig {
    /// Cell size, m (default 0.02).
    pub cell_m: f64,
    /// Most cells the grid holds (default 50 000: 1 km at 2 cm).
    pub max_cells: usize,
    /// Standard deviation added to every height measurement, m (default 0.001), so exact
    /// (noise-free) scans still give a positive variance.
    pub min_height_std_m: f64,
    /// Sensor pose uncertainty used by [`ElevationMap::integrate`] (default 0: exact pose).
    pub pose_std: PoseStd,
    /// Smallest cell variance, m² (default 1e-10).
    pub variance_floor_m2: f64,
    /// Mahalanobis distance (in standard deviations) within which a measurement is fused with
    /// the cell's estimate (default 4).
    pub mahalanobis_threshold: f64,
    /// Variance added to a cell when a measurement far below its estimate is dropped, m²
    /// (default 1e-6).
    pub multi_height_noise_m2: f64,
    /// How far below the neighbouring ground a measured height must be for a gap, m (default
    /// 0.05).
    pub gap_depth_m: f64,
    /// How far below the neighbouring ground a free ray must pass for a gap, m (default 0.01).
    /// A ray's free path ends [`FREE_PATH_TRIM_SIGMAS`] range standard deviations short of its
    /// hit, so range noise does not carve below the ground; a narrow gap, into which slanted
    /// rays reach only a few centimetres before they meet its far wall, is still seen.
    #[serde(default = "default_free_gap_depth_m")]
    pub free_gap_depth_m: f64,
    /// How far a cell's measured height must lie below the ground on both sides (the median
    /// height of each side's [`MapConfig::neighbour_window_m`]) for a gap, m (default 0.003),
    /// and by at least
    /// [`DIP_SIGMAS`] standard deviations of the difference. Rays that fall into a narrow gap
    /// from afar hit its far wall a few millimetres below the lips: a cell lower than the
    /// ground on both sides, which solid ground (flat, ramps, steps, boxes) never is. It maps a
    /// 3 cm gap from about 1.3 m away, where the free rays need 0.8 m.
    #[serde(default = "default_dip_gap_depth_m")]
    pub dip_gap_depth_m: f64,
    /// Half-width of the neighbourhood whose highest ground is a cell's neighbouring level on
    /// each side, m (default 0.2).
    pub neighbour_window_m: f64,
    /// Height jump between neighbouring mapped cells that becomes a vertical face, m (default
    /// 0.01).
    pub step_threshold_m: f64,
    /// Vertical tolerance of the profile simplification, m (default 0.003): mapped points
    /// within it of a straight line are merged, so flat ground has no spurious corners.
    pub simplify_tol_m: f64,
    /// A published cell height changing by more than this makes
    /// [`ElevationMap::integrate`] report a change, m (default 0.005).
    pub change_threshold_m: f64,
    /// Extra terrain cost on unseen cells inside the perceived extent (default 0.5).
    pub unknown_cost: f64,
    /// What to assume beyond the far end of the perceived extent (default [`Ahead::Flat`]).
    pub ahead: Ahead,
}

impl Default for MapConfig {
    fn default() -> Self {
        MapConfig {
            cell_m: 0.02,
            max_cells: 50_000,
            min_height_std_m: 0.001,
            pose_std: PoseStd::default(),
            variance_floor_m2: 1e-10,
            mahalanobis_threshold: 4.0,
            multi_height_noise_m2: 1e-6,
            gap_depth_m: 0.05,
            free_gap_depth_m: 0.01,
            dip_gap_depth_m: 0.003,
            neighbour_window_m: 0.2,
            step_threshold_m: 0.01,
            simplify_tol_m: 0.003,
            change_threshold_m: 0.005,
            unknown_cost: 0.5,
            ahead: Ahead::Flat,
        }
    }
}

impl MapConfig {
    /// Replace unusable values by the defaults.
    fn sanitized(mut self) -> MapConfig {
        let d = MapConfig::default();
        let fix = |v: &mut f64, dv: f64, positive: bool| {
            if !(v.is_finite() && (*v > 0.0 || (!positive && *v >= 0.0))) {
                *v = dv;
            }
        };
        fix(&mut self.cell_m, d.cell_m, true);
        fix(&mut self.min_height_std_m, d.min_height_std_m, false);
        fix(&mut self.variance_floor_m2, d.variance_floor_m2, false);
        fix(
            &mut self.mahalanobis_threshold,
            d.mahalanobis_threshold,
            true,
        );
        fix(
            &mut self.multi_height_noise_m2,
            d.multi_height_noise_m2,
            false,
        );
        fix(&mut self.gap_depth_m, d.gap_depth_m, true);
        fix(&mut self.free_gap_depth_m, d.free_gap_depth_m, true);
        fix(&mut self.dip_gap_depth_m, d.dip_gap_depth_m, true);
        fix(&mut self.neighbour_window_m, d.neighbour_window_m, true);
        fix(&mut self.step_threshold_m, d.step_threshold_m, true);
        fix(&mut self.simplify_tol_m, d.simplify_tol_m, false);
        fix(&mut self.change_threshold_m, d.change_threshold_m, false);
        fix(&mut self.unknown_cost, d.unknown_cost, false);
        fix(&mut self.pose_std.x_m, 0.0, false);
        fix(&mut self.pose_std.z_m, 0.0, false);
        fix(&mut self.pose_std.pitch_rad, 0.0, false);
        self.max_cells = self.max_cells.clamp(1, MAX_CELLS);
        self
    }
}

/// The elevation map. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct ElevationMap {
    cfg: MapConfig,
    /// Cell k spans `[anchor + k dx, anchor + (k + 1) dx)`; `cells[i]` is cell `k0 + i`.
    anchor: f64,
    k0: i64,
    /// Kalman height estimate and variance (NaN: no hit yet).
    mean: Vec<f64>,
    var: Vec<f64>,
    hits: Vec<u32>,
    /// Lowest height of a ray that passed through the cell without a return there
    /// (+inf: none; -inf: a gap given by [`ElevationMap::from_cells`]).
    ceiling: Vec<f64>,
    /// Classification and published heights / variances (recomputed after each change).
    flags: Vec<u8>,
    out_h: Vec<f64>,
    out_var: Vec<f64>,
    extent: Option<(f64, f64)>,
    /// Cells (by k) that were gaps: they stay gaps until their height is seen back within half
    /// the dip depth ([`MapConfig::dip_gap_depth_m`]) of the ground on both sides, with
    /// [`DIP_SIGMAS`] of its own deviation within half of it too (a hysteresis: a narrow gap's
    /// dip hovers about the threshold as the scans come in, a hit on its far wall's top edge
    /// replaces a cell's height, and at the far end of what is seen one side's ground and the
    /// free rays come and go).
    held_gaps: std::collections::BTreeSet<i64>,
}

/// One usable ray of a scan, in the world frame.
struct Ray {
    dir: (f64, f64),
    /// Range to the end point: the hit, or the camera's range for no return.
    r: f64,
    hit: bool,
    /// World angle of the ray from +x, counter-clockwise (for the variance model).
    theta: f64,
}

impl ElevationMap {
    /// An empty map (unusable settings replaced by the defaults).
    pub fn new(cfg: MapConfig) -> Self {
        ElevationMap {
            cfg: cfg.sanitized(),
            anchor: 0.0,
            k0: 0,
            mean: Vec::new(),
            var: Vec::new(),
            hits: Vec::new(),
            ceiling: Vec::new(),
            flags: Vec::new(),
            out_h: Vec::new(),
            out_var: Vec::new(),
            extent: None,
            held_gaps: Default::default(),
        }
    }

    /// The map a `terrain/map` message describes: `x0` is the centre of cell 0, `dx` the cell
    /// size, and per cell a height, a variance and a flag ([`FLAG_UNKNOWN`], [`FLAG_GROUND`],
    /// [`FLAG_GAP`]); heights and variances of non-ground cells are ignored (any value).
    /// `extent` is the perceived extent. `cfg.cell_m` is replaced by `dx`.
    ///
    /// Errors: a `dx` that is not positive and finite, a non-finite or huge (|x0| > 1e9) `x0`,
    /// lengths that differ, more than `cfg.max_cells` (or [`MAX_CELLS`]) cells, a ground cell
    /// whose height is not finite or whose variance is not finite and >= 0, an unknown flag, or
    /// an extent that is not finite, reversed, or outside the grid by more than a cell.
    pub fn from_cells(
        cfg: MapConfig,
        x0: f64,
        dx: f64,
        heights: &[f64],
        variances: &[f64],
        flags: &[u8],
        extent: Option<(f64, f64)>,
    ) -> Result<Self, PerceptionError> {
        if !(dx.is_finite() && dx > 0.0) {
            return Err(PerceptionError::CellSize(dx));
        }
        if !(x0.is_finite() && x0.abs() <= 1e9) {
            return Err(PerceptionError::Origin(x0));
        }
        let n = heights.len();
        for (field, got) in [("variances", variances.len()), ("flags", flags.len())] {
            if got != n {
                return Err(PerceptionError::Length {
                    field,
                    got,
                    expected: n,
                });
            }
        }
        let mut cfg = cfg.sanitized();
        if n > cfg.max_cells {
            return Err(PerceptionError::TooManyCells {
                got: n,
                max: cfg.max_cells,
            });
        }
        let lo = x0 - 0.5 * dx;
        let hi = lo + n as f64 * dx;
        if !hi.is_finite() {
            return Err(PerceptionError::Origin(x0));
        }
        for (index, ((&h, &v), &f)) in heights.iter().zip(variances).zip(flags).enumerate() {
            let reason = match f {
                FLAG_GROUND if !h.is_finite() => format!("ground height must be finite, got {h}"),
                FLAG_GROUND if !(v.is_finite() && v >= 0.0) => {
                    format!("ground variance must be finite and >= 0, got {v}")
                }
                FLAG_UNKNOWN | FLAG_GROUND | FLAG_GAP => continue,
                _ => format!("unknown flag {f} (0 unknown, 1 ground, 2 gap)"),
            };
            return Err(PerceptionError::BadCell { index, reason });
        }
        if let Some((e0, e1)) = extent {
            let reason = if !(e0.is_finite() && e1.is_finite()) {
                Some(format!("must be finite, got [{e0}, {e1}]"))
            } else if e0 > e1 {
                Some(format!("is reversed: [{e0}, {e1}]"))
            } else if e0 < lo - dx || e1 > hi + dx {
                Some(format!(
                    "[{e0}, {e1}] lies outside the grid [{lo}, {hi}] by more than a cell"
                ))
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(PerceptionError::BadExtent { reason });
            }
        }
        cfg.cell_m = dx;
        let mut map = ElevationMap::new(cfg);
        map.cfg.cell_m = dx;
        map.anchor = lo;
        map.k0 = 0;
        map.mean = vec![f64::NAN; n];
        map.var = vec![f64::NAN; n];
        map.hits = vec![0; n];
        map.ceiling = vec![f64::INFINITY; n];
        for i in 0..n {
            match flags[i] {
                FLAG_GROUND => {
                    map.mean[i] = heights[i];
                    map.var[i] = variances[i].max(map.cfg.variance_floor_m2);
                    map.hits[i] = 1;
                }
                FLAG_GAP => map.ceiling[i] = f64::NEG_INFINITY,
                _ => {}
            }
        }
        map.classify();
        map.extent = match (extent, map.flagged_extent()) {
            (Some((a, b)), Some((c, d))) => Some((a.min(c), b.max(d))),
            (e, f) => e.or(f),
        };
        Ok(map)
    }

    /// The settings in use (after sanitizing).
    pub fn config(&self) -> &MapConfig {
        &self.cfg
    }

    /// Fuse one scan taken from `pose` with `cam`, the pose uncertainty taken from
    /// [`MapConfig::pose_std`]. Returns true when the published map changed noticeably: a cell
    /// changed its flag, or a ground cell's height moved by more than
    /// [`MapConfig::change_threshold_m`].
    ///
    /// Rays with a non-finite angle, a NaN or negative range, or a finite range beyond
    /// `cam.range_max_m` (plus five noise standard deviations) are skipped; a non-finite pose
    /// skips the scan.
    pub fn integrate(&mut self, scan: &Scan, pose: &SensorPose, cam: &Camera) -> bool {
        let std = self.cfg.pose_std;
        self.integrate_with_pose_std(scan, pose, &std, cam)
    }

    /// [`ElevationMap::integrate`] with an explicit pose uncertainty for this scan (e.g. from the
    /// state estimate's covariance).
    pub fn integrate_with_pose_std(
        &mut self,
        scan: &Scan,
        pose: &SensorPose,
        pose_std: &PoseStd,
        cam: &Camera,
    ) -> bool {
        if !(pose.x.is_finite() && pose.z.is_finite() && pose.pitch_rad.is_finite()) {
            return false;
        }
        if !(pose.x.abs() < 1e9 && pose.z.abs() < 1e9) {
            return false;
        }
        let noise = if cam.noise_std_m.is_finite() && cam.noise_std_m > 0.0 {
            cam.noise_std_m
        } else {
            0.0
        };
        let range_max = if cam.range_max_m.is_finite() && cam.range_max_m > 0.0 {
            cam.range_max_m.min(1e4)
        } else {
            0.0
        };
        let r_limit = range_max + 5.0 * noise + 1e-9;
        let rays: Vec<Ray> = scan
            .angles
            .iter()
            .zip(&scan.ranges)
            .filter_map(|(&a, &r)| {
                if !a.is_finite() || r.is_nan() || r < 0.0 {
                    return None;
                }
                let dir = ray_direction(pose, cam, a);
                let theta = dir.1.atan2(dir.0);
                if r.is_finite() {
                    (r <= r_limit).then_some(Ray {
                        dir,
                        r,
                        hit: true,
                        theta,
                    })
                } else {
                    (range_max > 0.0).then_some(Ray {
                        dir,
                        r: range_max,
                        hit: false,
                        theta,
                    })
                }
            })
            .collect();
        if rays.is_empty() {
            return false;
        }

        // Grow the grid to hold every ray's footprint.
        if self.mean.is_empty() {
            self.anchor = 0.0;
            self.k0 = self.cell_of(pose.x);
        }
        let (mut xlo, mut xhi) = (pose.x, pose.x);
        for ray in &rays {
            let xe = pose.x + ray.r * ray.dir.0;
            xlo = xlo.min(xe);
            xhi = xhi.max(xe);
        }
        self.ensure(self.cell_of(xlo), self.cell_of(xhi), self.cell_of(pose.x));

        let old_k0 = self.k0;
        let old_flags = self.flags.clone();
        let old_h = self.out_h.clone();

        // Hits: measurement variance from the pose before the scan, then the fusion.
        let slopes: Vec<Option<f64>> = rays
            .iter()
            .map(|ray| {
                ray.hit
                    .then(|| self.local_slope(pose.x + ray.r * ray.dir.0))
                    .flatten()
            })
            .collect();
        let sr2 = noise * noise;
        for (ray, slope) in rays.iter().zip(&slopes) {
            if !ray.hit {
                continue;
            }
            let (xh, zh) = (pose.x + ray.r * ray.dir.0, pose.z + ray.r * ray.dir.1);
            let Some(i) = self.index_of(xh) else { continue };
            let s = slope.unwrap_or(0.0).clamp(-1.0, 1.0);
            let (st, ct) = ray.theta.sin_cos();
            let r = ray.r;
            // Linearized height error e = z_hit - h(x_hit): range along the ray, sensor x and z,
            // and pitch turning the ray (module docs).
            let meas_var = sr2 * (st - s * ct).powi(2)
                + (pose_std.x_m * s).powi(2)
                + pose_std.z_m.powi(2)
                + (pose_std.pitch_rad * r * (ct + s * st)).powi(2)
                + self.cfg.min_height_std_m.powi(2);
            self.fuse(i, zh, meas_var.max(self.cfg.variance_floor_m2));
        }

        // Free space: the ray's lowest height over each cell it crossed before its end cell,
        // its free path ending a few standard deviations of the hit's position short of it.
        for ray in &rays {
            let trim = if ray.hit {
                FREE_PATH_TRIM_SIGMAS
                    * (sr2
                        + pose_std.x_m.powi(2)
                        + pose_std.z_m.powi(2)
                        + (pose_std.pitch_rad * ray.r).powi(2))
                    .sqrt()
            } else {
                0.0
            };
            self.carve(pose, ray, trim);
        }

        self.classify();
        let flagged = self.flagged_extent();
        self.extent = match (self.extent, flagged) {
            (Some((a, b)), Some((c, d))) => Some((a.min(c), b.max(d))),
            (e, f) => e.or(f),
        };
        self.clip_extent();

        // Compare the published map with what it was before this scan.
        let shift = (old_k0 - self.k0) as isize;
        let mut changed = false;
        for (i, (&f, &h)) in self.flags.iter().zip(&self.out_h).enumerate() {
            let j = i as isize - shift;
            let (of, oh) = if j >= 0 && (j as usize) < old_flags.len() {
                (old_flags[j as usize], old_h[j as usize])
            } else {
                (FLAG_UNKNOWN, f64::NAN)
            };
            if f != of || (f == FLAG_GROUND && (h - oh).abs() > self.cfg.change_threshold_m) {
                changed = true;
                break;
            }
        }
        changed
    }

    /// The perceived extent `(x_min, x_max)`: the x-range of the cells that hold ground or a
    /// gap, over all scans so far. `None` before anything was seen.
    pub fn extent(&self) -> Option<(f64, f64)> {
        self.extent
    }

    /// `(x0, dx, heights, variances)`: the centre of cell 0, the cell size and per cell the
    /// height estimate and its variance; NaN where the cell holds no ground (unknown or a gap,
    /// see [`ElevationMap::flags`]).
    pub fn cells(&self) -> (f64, f64, &[f64], &[f64]) {
        let dx = self.cfg.cell_m;
        let x0 = self.anchor + (self.k0 as f64 + 0.5) * dx;
        (x0, dx, &self.out_h, &self.out_var)
    }

    /// Per cell: [`FLAG_UNKNOWN`], [`FLAG_GROUND`] or [`FLAG_GAP`].
    pub fn flags(&self) -> &[u8] {
        &self.flags
    }

    /// The detected gaps `[x0, x1]` (cell boundaries), sorted.
    pub fn gaps(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        let mut i = 0;
        let n = self.flags.len();
        while i < n {
            if self.flags[i] == FLAG_GAP {
                let a = i;
                while i < n && self.flags[i] == FLAG_GAP {
                    i += 1;
                }
                out.push([self.left_of(a), self.left_of(i)]);
            } else {
                i += 1;
            }
        }
        out
    }

    /// A terrain the planner's models can walk on: the mapped profile (points at cell centres,
    /// vertical faces where neighbouring cells jump by more than
    /// [`MapConfig::step_threshold_m`], simplified within [`MapConfig::simplify_tol_m`]) and the
    /// detected gaps inside the perceived extent; `known`'s profile and gaps before the extent
    /// (a vertical face joins them where the heights differ by more than the step threshold);
    /// beyond it flat ground at the last mapped height, or `known` again with [`Ahead::Known`].
    ///
    /// The result has slope 0 (heights are world heights; `known`'s slope is folded into its
    /// points, exact between them) and no explicit cost. Its profile may span `known`'s whole
    /// range: derive a cost over a window ([`CostCloud::from_terrain_in`]) or use
    /// [`ElevationMap::cost_cloud`]. Without an extent this is `known` itself.
    pub fn to_terrain(&self, known: &Terrain) -> Terrain {
        let right = match self.cfg.ahead {
            Ahead::Flat => None,
            Ahead::Known => Some(known),
        };
        self.build_terrain(Some(known), right)
            .unwrap_or_else(|| known.clone())
    }

    /// The terrain-cost point cloud over the perceived extent, derived from the mapped profile
    /// (flat continuation outside it) by [`CostCloud::from_terrain_in`] with `params`, plus
    /// [`MapConfig::unknown_cost`] on cells never seen. Empty without an extent.
    pub fn cost_cloud(&self, params: &DeriveParams) -> CostCloud {
        let (Some((e0, e1)), Some(terrain)) = (self.extent, self.build_terrain(None, None)) else {
            return CostCloud { points: Vec::new() };
        };
        let mut cloud = CostCloud::from_terrain_in(&terrain, e0, e1, params);
        if self.cfg.unknown_cost > 0.0 {
            for p in &mut cloud.points {
                if let Some(i) = self.index_of(p[0]) {
                    if self.flags[i] == FLAG_UNKNOWN {
                        p[1] += self.cfg.unknown_cost;
                    }
                }
            }
        }
        cloud
    }

    // ---- grid bookkeeping ------------------------------------------------------------------

    fn cell_of(&self, x: f64) -> i64 {
        let k = ((x - self.anchor) / self.cfg.cell_m).floor();
        k.clamp(-9e15, 9e15) as i64
    }

    fn index_of(&self, x: f64) -> Option<usize> {
        if !x.is_finite() {
            return None;
        }
        let i = self.cell_of(x) - self.k0;
        (i >= 0 && (i as usize) < self.mean.len()).then_some(i as usize)
    }

    /// Left boundary of cell index i.
    fn left_of(&self, i: usize) -> f64 {
        self.anchor + (self.k0 + i as i64) as f64 * self.cfg.cell_m
    }

    fn centre_of(&self, i: usize) -> f64 {
        self.anchor + ((self.k0 + i as i64) as f64 + 0.5) * self.cfg.cell_m
    }

    /// Make the grid cover cells klo..=khi, keeping at most `max_cells` cells: the scan's own
    /// range is clipped around the sensor's cell `ks`, then the old cells farthest from it go.
    fn ensure(&mut self, klo: i64, khi: i64, ks: i64) {
        let max = self.cfg.max_cells as i64;
        let (mut klo, mut khi) = (klo.min(ks), khi.max(ks));
        if khi - klo + 1 > max {
            let half = max / 2;
            klo = klo.max(ks - half);
            khi = (klo + max - 1).min(khi);
        }
        if self.mean.is_empty() {
            self.k0 = klo;
        }
        let cur_lo = self.k0;
        let cur_hi = self.k0 + self.mean.len() as i64 - 1;
        let new_lo = cur_lo.min(klo);
        let new_hi = cur_hi.max(khi);
        if new_lo < cur_lo {
            let m = (cur_lo - new_lo) as usize;
            self.prepend(m);
            self.k0 = new_lo;
        }
        if new_hi > cur_hi {
            let m = (new_hi - cur_hi) as usize;
            self.append(m);
        }
        let len = self.mean.len() as i64;
        if len > max {
            let excess = (len - max) as usize;
            // Drop from the side farther from the scan.
            let mid = (klo + khi) / 2;
            if mid - self.k0 > self.k0 + len - 1 - mid {
                self.drop_front(excess);
                self.k0 += excess as i64;
            } else {
                self.drop_back(excess);
            }
        }
    }

    fn prepend(&mut self, m: usize) {
        fn pre<T: Copy>(v: &mut Vec<T>, m: usize, x: T) {
            v.splice(0..0, std::iter::repeat_n(x, m));
        }
        pre(&mut self.mean, m, f64::NAN);
        pre(&mut self.var, m, f64::NAN);
        pre(&mut self.hits, m, 0);
        pre(&mut self.ceiling, m, f64::INFINITY);
        pre(&mut self.flags, m, FLAG_UNKNOWN);
        pre(&mut self.out_h, m, f64::NAN);
        pre(&mut self.out_var, m, f64::NAN);
    }

    fn append(&mut self, m: usize) {
        let n = self.mean.len() + m;
        self.mean.resize(n, f64::NAN);
        self.var.resize(n, f64::NAN);
        self.hits.resize(n, 0);
        self.ceiling.resize(n, f64::INFINITY);
        self.flags.resize(n, FLAG_UNKNOWN);
        self.out_h.resize(n, f64::NAN);
        self.out_var.resize(n, f64::NAN);
    }

    fn drop_front(&mut self, m: usize) {
        self.mean.drain(..m);
        self.var.drain(..m);
        self.hits.drain(..m);
        self.ceiling.drain(..m);
        self.flags.drain(..m);
        self.out_h.drain(..m);
        self.out_var.drain(..m);
    }

    fn drop_back(&mut self, m: usize) {
        let n = self.mean.len() - m;
        self.mean.truncate(n);
        self.var.truncate(n);
        self.hits.truncate(n);
        self.ceiling.truncate(n);
        self.flags.truncate(n);
        self.out_h.truncate(n);
        self.out_var.truncate(n);
    }

    fn clip_extent(&mut self) {
        if let Some((a, b)) = self.extent {
            if self.mean.is_empty() {
                self.extent = None;
                return;
            }
            let lo = self.left_of(0);
            let hi = self.left_of(self.mean.len());
            let (a, b) = (a.max(lo), b.min(hi));
            self.extent = (a <= b).then_some((a, b));
        }
    }

    // ---- evidence ----------------------------------------------------------------------------

    /// Slope of the mapped ground around x from the two neighbouring cells, if both are known.
    fn local_slope(&self, x: f64) -> Option<f64> {
        let i = self.index_of(x)?;
        if i == 0 || i + 1 >= self.mean.len() {
            return None;
        }
        let (a, b) = (self.mean[i - 1], self.mean[i + 1]);
        (a.is_finite() && b.is_finite()).then(|| (b - a) / (2.0 * self.cfg.cell_m))
    }

    /// The per-cell Kalman update with the top-surface rule (module docs).
    fn fuse(&mut self, i: usize, z: f64, r: f64) {
        let floor = self.cfg.variance_floor_m2;
        let (h, p) = (self.mean[i], self.var[i]);
        if !(h.is_finite() && p.is_finite()) {
            self.mean[i] = z;
            self.var[i] = r;
        } else {
            let d = z - h;
            let s = p + r;
            let thr = self.cfg.mahalanobis_threshold;
            if d * d <= thr * thr * s {
                let k = p / s;
                self.mean[i] = h + k * d;
                self.var[i] = ((1.0 - k) * p).max(floor);
            } else if d > 0.0 {
                self.mean[i] = z;
                self.var[i] = r;
            } else {
                self.var[i] = p + self.cfg.multi_height_noise_m2;
            }
        }
        self.hits[i] = self.hits[i].saturating_add(1);
    }

    /// Lower the ceilings of the cells the ray crossed before its end cell (the end cell too when
    /// the ray returned nothing), along its path up to `trim` short of its end.
    fn carve(&mut self, pose: &SensorPose, ray: &Ray, trim: f64) {
        let (cx, cz) = ray.dir;
        let xe = pose.x + ray.r * cx;
        let free = (ray.r - trim).max(0.0);
        let (xf, zf) = (pose.x + free * cx, pose.z + free * cz);
        let n = self.mean.len();
        let Some(is) = self.index_of(pose.x) else {
            return;
        };
        let (ie, end_in_grid) = match self.index_of(xe) {
            Some(i) => (i, true),
            None if cx >= 0.0 => (n - 1, false),
            None => (0, false),
        };
        let skip_end = ray.hit && end_in_grid;
        let vertical = cx.abs() < 1e-12;
        let z_at = |x: f64| pose.z + (x - pose.x) / cx * cz;
        let (xa, xb) = if pose.x <= xf {
            (pose.x, xf)
        } else {
            (xf, pose.x)
        };
        let (from, to) = if is <= ie { (is, ie) } else { (ie, is) };
        for i in from..=to {
            if skip_end && i == ie {
                continue;
            }
            let zmin = if vertical {
                pose.z.min(zf)
            } else {
                let l = self.left_of(i).max(xa);
                let r = self.left_of(i + 1).min(xb);
                if l > r {
                    continue;
                }
                z_at(l).min(z_at(r))
            };
            if zmin < self.ceiling[i] {
                self.ceiling[i] = zmin;
            }
        }
    }
}
