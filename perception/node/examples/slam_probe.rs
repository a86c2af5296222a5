//! Replay a recorded session's `sensor/scan` messages through EKF SLAM and say how far its
//! pose wandered from the scans' own (odometry) pose: with the sim's default odometry (right to
//! about a millimetre) that is SLAM's own error.
//!
//! ```sh
//! footfall sim --terrain deploy/terrains/course.toml --record /tmp/walk.mcap
//! cargo run --release -p footfall-perception-node --example slam_probe -- /tmp/walk.mcap
//! COV=9 BETA=0.01 VERBOSE=1 cargo run ...   # feature_cov_scale, scale_prior_std; scans 150-160
//! ```
use footfall_msgs::{decode, Scan};
use footfall_perception::slam::{Slam, SlamConfig};
fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: slam_probe RECORDING.mcap");
        std::process::exit(2);
    };
    let rec = match footfall_recorder::read_recording(std::path::Path::new(&path)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }
    };
    let mut cfg = SlamConfig::default();
    if let Ok(v) = std::env::var("COV") {
        cfg.feature_cov_scale = v.parse().expect("COV: a number");
    }
    if let Ok(v) = std::env::var("BETA") {
        cfg.scale_prior_std = v.parse().expect("BETA: a number");
    }
    let mut slam = Slam::new(cfg);
    let mut worst: f64 = 0.0;
    let mut worst_z: f64 = 0.0;
    let mut worst_pitch: f64 = 0.0;
    let mut worst_dz: f64 = 0.0;
    let mut prev_dz = 0.0;
    for m in &rec.messages {
        if !m.topic.ends_with("sensor/scan") {
            continue;
        }
        let Ok(scan) = decode::<Scan>(&m.data) else {
            continue;
        };
        let (cam, odom, s) = footfall_perception_node::scan_parts(&scan);
        let before = slam.pose();
        let pb = slam.pose_covariance();
        let out = slam.update(&s, &odom, &cam);
        let p = slam.pose();
        worst = worst.max((p.x - odom.x).abs());
        worst_z = worst_z.max((p.z - odom.z).abs());
        worst_pitch = worst_pitch.max((p.pitch_rad - odom.pitch_rad).abs());
        let dz = p.z - odom.z;
        worst_dz = worst_dz.max((dz - prev_dz).abs());
        prev_dz = dz;
        if std::env::var("VERBOSE").is_ok() && scan.header.seq >= 150 && scan.header.seq <= 160 {
            println!("seq {} odom {:.4} slam {:.4} (before {:.4}, σx {:.4} → {:.4}) β {:?} matched {:?} started {:?} lm {:?}",
                scan.header.seq, odom.x, p.x, before.x, pb[0].sqrt(), slam.pose_covariance()[0].sqrt(), slam.scale_error(), out.matched, out.started,
                slam.landmarks().iter().map(|l| (l.id, (l.x*1000.0).round()/1000.0, (l.cov[0].sqrt()*1000.0).round()/1000.0)).collect::<Vec<_>>());
        }
    }
    println!(
        "max |slam - odom| x {worst:.4} m, z {worst_z:.4} m, pitch {worst_pitch:.4} rad, largest z correction in a scan {worst_dz:.4} m, landmarks {}",
        slam.landmarks().len()
    );
}
