//! The perception node: fuses range scans into an elevation map with the `footfall-perception`
//! library and publishes the map (with the walkable profile made from it) and the terrain-cost
//! point cloud.
//!
//! Scans arrive with the robot's *odometry* pose. With SLAM on (`use_slam`, off by default) each scan first
//! goes through [`footfall_perception::slam::Slam`], and the map is built from the corrected
//! pose, in the SLAM frame (the odometry's at the first scan); the map message carries that pose,
//! its covariance and the scan's odometry pose, so that the planner and the robot can move
//! their odometry positions into the map's frame. Cells already fused are not moved when a
//! later correction moves the pose. Without SLAM (the default) the map is built on the odometry
//! alone, in its frame, and the map's pose is the scan's.
//!
//! The node has the shape every footfall node has:
//! - [`PerceptionConfig`]: its public serde configuration, `Default` the one source of defaults;
//! - [`Perception::on_scan`]: the pure step from a `sensor/scan` message to the `terrain/map` and
//!   `terrain/cost` messages, tested without a network;
//! - [`run`]: the zenoh loop around it, until `stop` is set.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use footfall_model::terrain::Terrain;
use footfall_model::terrain_cost::DeriveParams;
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{NetError, Node};
use footfall_msgs::node::NodeConfig;
use footfall_msgs::{Clock, Scan, TerrainCost, TerrainMap, Topic};
use footfall_perception::slam::{Slam, SlamConfig};
use footfall_perception::{Camera, ElevationMap, MapConfig, SensorPose};
use serde::{Deserialize, Serialize};

/// The perception node's configuration (a JSON5 file; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Recorded in the node's announced config. Both clocks publish after every scan: the
    /// planner plans a touchdown on the map of exactly the scans before it (lockstep waits for
    /// it; real time waits a bounded moment), so that the same walk gets the same map either way.
    pub clock: Clock,
    pub map: MapConfig,
    /// Place scans with EKF SLAM's pose (`false`, the default: with the odometry pose they
    /// carry). Off because in generated-course campaigns it has crossed no more courses than the
    /// odometry pose, with or without the simulated odometry error (BENCHMARKS.md, stop 33);
    /// its pitch must stay within a few tenths of a milliradian of the IMU's, or scans placed
    /// a centimetre apart at 2.5 m carve false gaps into the map.
    pub use_slam: bool,
    pub slam: SlamConfig,
    /// The ground assumed where nothing has been seen: flat at 0, or this slope (rad).
    pub prior_slope: f64,
    pub net: NetConfig,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        PerceptionConfig {
            clock: Clock::Lockstep,
            map: MapConfig::default(),
            use_slam: false,
            slam: SlamConfig::default(),
            prior_slope: 0.0,
            net: NetConfig::default(),
        }
    }
}

impl NodeConfig for PerceptionConfig {
    fn net_mut(&mut self) -> &mut NetConfig {
        &mut self.net
    }
    fn set_clock(&mut self, clock: Clock) {
        self.clock = clock;
    }
}

/// The map and cost one scan produced.
#[derive(Debug, Clone)]
pub struct Update {
    pub map: TerrainMap,
    pub cost: TerrainCost,
}

/// Perception's state: the elevation map fused so far, and the SLAM filter.
pub struct Perception {
    prior: Terrain,
    map: ElevationMap,
    slam: Option<Slam>,
    derive: DeriveParams,
    /// Scans SLAM rejected (not placed in the map).
    pub slam_rejected: u64,
}

impl Perception {
    pub fn new(cfg: &PerceptionConfig) -> Perception {
        let prior = if cfg.prior_slope == 0.0 {
            Terrain::flat()
        } else {
            Terrain::sloped(cfg.prior_slope)
        };
        Perception {
            prior,
            map: ElevationMap::new(cfg.map),
            slam: cfg.use_slam.then(|| Slam::new(cfg.slam)),
            derive: DeriveParams::default(),
            slam_rejected: 0,
        }
    }

    /// The SLAM filter, when it is on.
    pub fn slam(&self) -> Option<&Slam> {
        self.slam.as_ref()
    }

    /// The elevation map so far.
    pub fn map(&self) -> &ElevationMap {
        &self.map
    }

    /// Fuse one scan (placed with the pose it carries); the messages to publish.
    pub fn on_scan(&mut self, scan: &Scan) -> Update {
        let (cam, odom, s) = scan_parts(scan);
        let mut pose_cov = Vec::new();
        let pose = match &mut self.slam {
            Some(slam) => {
                let out = slam.update(&s, &odom, &cam);
                match &out.rejected {
                    None => {
                        self.map.integrate(&s, &slam.pose(), &cam);
                    }
                    Some(reason) => {
                        self.slam_rejected += 1;
                        if self.slam_rejected == 1 || self.slam_rejected.is_multiple_of(100) {
                            tracing::warn!(
                                seq = scan.header.seq,
                                rejected = self.slam_rejected,
                                "scan not mapped: {reason}"
                            );
                        }
                    }
                }
                tracing::debug!(
                    seq = scan.header.seq,
                    odom_x = odom.x,
                    odom_z = odom.z,
                    odom_pitch = odom.pitch_rad,
                    x = slam.pose().x,
                    z = slam.pose().z,
                    pitch = slam.pose().pitch_rad,
                    features = out.features,
                    matched = ?out.matched,
                    started = out.started.len(),
                    ambiguous = out.ambiguous,
                    landmarks = slam.landmarks().len(),
                    "slam"
                );
                if out.reanchored {
                    tracing::warn!(
                        seq = scan.header.seq,
                        "the odometry jumped and stayed: SLAM goes on from it"
                    );
                }
                if slam.started() {
                    pose_cov = slam.pose_covariance().to_vec();
                    slam.pose()
                } else {
                    odom
                }
            }
            None => {
                self.map.integrate(&s, &odom, &cam);
                odom
            }
        };
        // the odometry pose the filter's pose refers to: of the last scan it took
        let odom_ref = self.slam.as_ref().and_then(Slam::odometry).unwrap_or(odom);
        let (x0, dx, heights, variances) = self.map.cells();
        let flags = self.map.flags().to_vec();
        let (e0, e1) = self.map.extent().unwrap_or((0.0, 0.0));
        let terrain = self.map.to_terrain(&self.prior);
        let map = TerrainMap {
            x0,
            dx,
            // unknown cells: height 0 and a negative variance
            heights: heights
                .iter()
                .map(|h| if h.is_finite() { *h } else { 0.0 })
                .collect(),
            variances: variances
                .iter()
                .map(|v| if v.is_finite() { *v } else { -1.0 })
                .collect(),
            flags,
            extent_min: e0,
            extent_max: e1,
            last_scan_seq: scan.header.seq,
            profile_x: terrain.profile.iter().map(|p| p[0]).collect(),
            profile_z: terrain.profile.iter().map(|p| p[1]).collect(),
            gaps: terrain.gaps.iter().flat_map(|g| [g[0], g[1]]).collect(),
            pose_x: pose.x,
            pose_z: pose.z,
            pose_pitch: pose.pitch_rad,
            pose_cov,
            odom_x: odom_ref.x,
            odom_z: odom_ref.z,
            ..Default::default()
        };
        let cloud = self.map.cost_cloud(&self.derive);
        let cost = TerrainCost {
            x: cloud.points.iter().map(|p| p[0]).collect(),
            cost: cloud.points.iter().map(|p| p[1]).collect(),
            last_scan_seq: scan.header.seq,
            ..Default::default()
        };
        Update { map, cost }
    }
}

/// A `sensor/scan` message as the perception library takes it: the camera it was taken with,
/// the (odometry) pose it carries, its rays.
pub fn scan_parts(scan: &Scan) -> (Camera, SensorPose, footfall_perception::Scan) {
    let cam = Camera {
        range_max_m: scan.range_max,
        fov_rad: scan.fov,
        rays: scan.angles.len(),
        pitch_rad: scan.mount_pitch,
        noise_std_m: scan.noise_std,
        rate_hz: 0.0,
    };
    let pose = SensorPose {
        x: scan.sensor_x,
        z: scan.sensor_z,
        pitch_rad: scan.sensor_pitch,
    };
    let rays = footfall_perception::Scan {
        angles: scan.angles.clone(),
        ranges: scan.ranges.clone(),
    };
    (cam, pose, rays)
}

/// Run the perception node until `stop` is set.
pub fn run(cfg: &PerceptionConfig, stop: &AtomicBool) -> Result<(), NetError> {
    let mut perception = Perception::new(cfg);
    let mut node = Node::open("perception", &cfg.net)?;
    let sub_scan = node.subscriber::<Scan>(Topic::Scan)?;
    let mut pub_map = node.publisher::<TerrainMap>(Topic::Map)?;
    let mut pub_cost = node.publisher::<TerrainCost>(Topic::Cost)?;
    node.announce_config(cfg)?;
    node.declare_ready()?;
    let mut published = 0u64;
    tracing::info!(clock = %cfg.clock, "perception up");
    while !stop.load(Ordering::Relaxed) {
        let Some(scan) = sub_scan.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        let Update { mut map, mut cost } = perception.on_scan(&scan);
        pub_map.publish(&mut map, scan.header.stamp_ns)?;
        pub_cost.publish(&mut cost, scan.header.stamp_ns)?;
        published += 1;
    }
    tracing::info!(
        scans = sub_scan.received(),
        invalid_scans = sub_scan.invalid(),
        slam_rejected = perception.slam_rejected,
        published,
        "perception stopping"
    );
    node.close()?;
    Ok(())
}
