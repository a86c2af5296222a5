//! The perception node's step, without a network: a scan in, a map and a cost out.

use footfall_model::camera::{cast, Camera, SensorPose};
use footfall_model::terrain::Terrain;
use footfall_msgs::{Clock, Header, Scan};
use footfall_perception_node::{Perception, PerceptionConfig};
use rand::SeedableRng;

fn scan_of_a_box(seq: u64) -> Scan {
    let terrain = Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [1.6, 0.0], [1.6, 0.04], [1.9, 0.04], [1.9, 0.0], [12.0, 0.0]]",
    )
    .unwrap();
    let cam = Camera {
        noise_std_m: 0.0,
        ..Camera::default()
    };
    let pose = SensorPose {
        x: 0.5,
        z: 1.0,
        pitch_rad: 0.0,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let s = cast(&terrain, &pose, &cam, &mut rng);
    Scan {
        header: Header {
            seq,
            ..Default::default()
        },
        sensor_x: pose.x,
        sensor_z: pose.z,
        sensor_pitch: pose.pitch_rad,
        pose_variance: 0.0,
        range_max: cam.range_max_m,
        fov: cam.fov_rad,
        mount_pitch: cam.pitch_rad,
        noise_std: cam.noise_std_m,
        angles: s.angles,
        ranges: s.ranges,
    }
}

#[test]
fn a_scan_of_a_box_maps_the_box_and_costs_its_edges() {
    let mut p = Perception::new(&PerceptionConfig::default());
    let u = p.on_scan(&scan_of_a_box(7));
    assert_eq!(u.map.last_scan_seq, 7);
    assert_eq!(u.cost.last_scan_seq, 7);
    // the walkable profile has the box top at 4 cm between its faces
    let z_at = |x: f64| {
        let i = u.map.profile_x.iter().rposition(|px| *px <= x).unwrap();
        u.map.profile_z[i]
    };
    assert!((z_at(1.75) - 0.04).abs() < 0.005, "box top {}", z_at(1.75));
    assert!(
        z_at(1.2).abs() < 0.005,
        "ground before the box {}",
        z_at(1.2)
    );
    // a foothold at the box's front face costs more than one on the flat before it
    let cost_at = |x: f64| {
        let i = u.cost.x.iter().position(|cx| *cx >= x).unwrap();
        u.cost.cost[i]
    };
    assert!(
        cost_at(1.6) > cost_at(1.2) + 0.5,
        "{} vs {}",
        cost_at(1.6),
        cost_at(1.2)
    );
    assert_eq!(u.map.heights.len(), u.map.variances.len());
    assert!(u.map.heights.iter().all(|h| h.is_finite()));
}

#[test]
fn both_clocks_publish_after_every_scan() {
    // a real-time planner plans a touchdown on the map of exactly the scans before it, as a
    // lockstep one does: a scan that changes nothing still gets its map
    for clock in [Clock::Lockstep, Clock::Realtime] {
        let mut p = Perception::new(&PerceptionConfig {
            clock,
            ..PerceptionConfig::default()
        });
        assert_eq!(p.on_scan(&scan_of_a_box(0)).map.last_scan_seq, 0);
        // the same exact scan again adds nothing new
        let again = p.on_scan(&scan_of_a_box(1));
        assert_eq!(again.map.last_scan_seq, 1, "{clock}");
        assert_eq!(again.cost.last_scan_seq, 1);
    }
}

#[test]
fn the_example_config_holds_the_defaults() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../deploy/config/perception.json5"
    );
    let mut example: PerceptionConfig = footfall_msgs::config::load(std::path::Path::new(path))
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    example.net = Default::default();
    assert_eq!(example, PerceptionConfig::default());
}

/// The map says which pose its last scan was placed with: the scan's own without SLAM; with
/// SLAM the filter's (with its covariance) and the odometry pose it corrected, so that pose −
/// odom moves an odometry position into the map's frame. A scan from an odometry pose 10 m
/// from the last is not mapped, and the map keeps the pose it had.
#[test]
fn the_map_carries_the_pose_its_last_scan_was_placed_with() {
    let mut plain = Perception::new(&PerceptionConfig::default());
    let m = plain.on_scan(&scan_of_a_box(0)).map;
    assert_eq!((m.pose_x, m.pose_z, m.odom_x), (0.5, 1.0, 0.5));
    assert!(m.pose_cov.is_empty());
    assert_eq!(m.odom_to_map_x(), 0.0);

    let cfg = PerceptionConfig {
        use_slam: true,
        ..PerceptionConfig::default()
    };
    let mut p = Perception::new(&cfg);
    let first = p.on_scan(&scan_of_a_box(0)).map;
    assert_eq!(first.pose_cov.len(), 9);
    assert!((first.pose_x - 0.5).abs() < 1e-9 && first.odom_to_map_x().abs() < 1e-9);
    assert!(
        p.slam().is_some_and(|s| !s.landmarks().is_empty()),
        "the box's corners"
    );
    let mut jump = scan_of_a_box(1);
    jump.sensor_x += 10.0;
    let after = p.on_scan(&jump).map;
    assert_eq!(p.slam_rejected, 1);
    assert_eq!(after.pose_x, first.pose_x);
    assert_eq!(after.odom_x, first.odom_x);
    assert_eq!(
        after.heights, first.heights,
        "the jumped scan is not mapped"
    );
}
