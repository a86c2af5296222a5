//! The perception node: fuses range scans into an elevation map and publishes the map (with the
//! walkable profile made from it) and the terrain-cost point cloud when they change.
//!
//! ```text
//! footfall-perception --config perception.json5
//! ```

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use footfall_model::terrain::Terrain;
use footfall_msgs::config::{self, NetConfig};
use footfall_msgs::net::Node;
use footfall_msgs::{Scan, TerrainCost, TerrainMap, Topic};
use footfall_perception::{Camera, ElevationMap, MapConfig, SensorPose};
use footfall_planner::terrain_cost::DeriveParams;
use serde::{Deserialize, Serialize};

/// The perception node of footfall: an elevation map from range scans, and the terrain cost.
///
/// Subscribes to sensor/scan and publishes terrain/map and terrain/cost under
/// footfall/<robot>/. Settings come from a JSON5 file (all optional); flags override it.
#[derive(Parser, Debug)]
#[command(name = "footfall-perception", version)]
struct Args {
    /// JSON5 configuration file (see deploy/config/perception.json5).
    #[arg(long)]
    config: Option<PathBuf>,
    /// lockstep (publish after every scan, so a lockstep planner can wait for it) or realtime
    /// (publish on change).
    #[arg(long)]
    clock: Option<String>,
    /// Zenoh endpoint to listen on.
    #[arg(long)]
    listen: Vec<String>,
    /// Zenoh endpoints to connect to.
    #[arg(long)]
    connect: Vec<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct PerceptionConfig {
    clock: String,
    map: MapConfig,
    /// The ground assumed where nothing has been seen: flat at 0, or this slope (rad).
    prior_slope: f64,
    net: NetConfig,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        PerceptionConfig {
            clock: "lockstep".into(),
            map: MapConfig::default(),
            prior_slope: 0.0,
            net: NetConfig::default(),
        }
    }
}

fn main() -> anyhow::Result<()> {
    footfall_msgs::process::init_logging();
    let a = Args::parse();
    let mut cfg: PerceptionConfig = match &a.config {
        Some(p) => config::load(p)?,
        None => PerceptionConfig::default(),
    };
    if let Some(c) = a.clock {
        cfg.clock = c;
    }
    cfg.net.override_endpoints(a.listen, a.connect);
    let every_scan = match cfg.clock.as_str() {
        "lockstep" => true,
        "realtime" => false,
        other => bail!("clock `{other}`: expected lockstep or realtime"),
    };
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    let prior = if cfg.prior_slope == 0.0 {
        Terrain::flat()
    } else {
        Terrain::sloped(cfg.prior_slope)
    };
    let mut map = ElevationMap::new(cfg.map);
    let mut node = Node::open("perception", &cfg.net)?;
    let sub_scan = node.subscriber::<Scan>(Topic::Scan)?;
    let mut pub_map = node.publisher::<TerrainMap>(Topic::Map)?;
    let mut pub_cost = node.publisher::<TerrainCost>(Topic::Cost)?;
    node.declare_ready()?;
    let derive = DeriveParams::default();
    let mut published = 0u64;
    tracing::info!(every_scan, "perception up");
    while !stop.load(Ordering::Relaxed) {
        let Some(scan) = sub_scan.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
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
        let s = footfall_perception::Scan {
            angles: scan.angles.clone(),
            ranges: scan.ranges.clone(),
        };
        let changed = map.integrate(&s, &pose, &cam);
        if !(changed || every_scan) {
            continue;
        }
        let (x0, dx, heights, variances) = map.cells();
        let flags = map.flags().to_vec();
        let (e0, e1) = map.extent().unwrap_or((0.0, 0.0));
        let terrain = map.to_terrain(&prior);
        let mut m = TerrainMap {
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
            ..Default::default()
        };
        let cloud = map.cost_cloud(&derive);
        let mut c = TerrainCost {
            x: cloud.points.iter().map(|p| p[0]).collect(),
            cost: cloud.points.iter().map(|p| p[1]).collect(),
            last_scan_seq: scan.header.seq,
            ..Default::default()
        };
        pub_map.publish(&mut m, scan.header.stamp_ns)?;
        pub_cost.publish(&mut c, scan.header.stamp_ns)?;
        published += 1;
    }
    tracing::info!(
        scans = sub_scan.received(),
        invalid_scans = sub_scan.invalid(),
        published,
        "perception stopping"
    );
    node.close()?;
    Ok(())
}
