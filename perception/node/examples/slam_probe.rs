// throwaway probe: replay a recording's scans through Slam
use footfall_msgs::{decode, Scan};
use footfall_perception::slam::{Slam, SlamConfig};
use footfall_perception::{Camera, SensorPose};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let rec = footfall_recorder::read_recording(std::path::Path::new(&path)).unwrap();
    let mut cfg = SlamConfig::default();
    if let Ok(v) = std::env::var("COV") {
        cfg.feature_cov_scale = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("BETA") {
        cfg.scale_prior_std = v.parse().unwrap();
    }
    let mut slam = Slam::new(cfg);
    let mut worst: f64 = 0.0;
    for m in &rec.messages {
        if !m.topic.ends_with("sensor/scan") {
            continue;
        }
        let scan: Scan = decode(&m.data).unwrap();
        let cam = Camera {
            range_max_m: scan.range_max,
            fov_rad: scan.fov,
            rays: scan.angles.len(),
            pitch_rad: scan.mount_pitch,
            noise_std_m: scan.noise_std,
            rate_hz: 0.0,
        };
        let odom = SensorPose {
            x: scan.sensor_x,
            z: scan.sensor_z,
            pitch_rad: scan.sensor_pitch,
        };
        let s = footfall_perception::Scan {
            angles: scan.angles.clone(),
            ranges: scan.ranges.clone(),
        };
        let before = slam.pose();
        let pb = slam.pose_covariance();
        let out = slam.update(&s, &odom, &cam);
        let p = slam.pose();
        worst = worst.max((p.x - odom.x).abs());
        if std::env::var("VERBOSE").is_ok() && scan.header.seq >= 150 && scan.header.seq <= 160 {
            println!("seq {} odom {:.4} slam {:.4} (before {:.4}, σx {:.4} → {:.4}) β {:?} matched {:?} started {:?} lm {:?}",
                scan.header.seq, odom.x, p.x, before.x, pb[0].sqrt(), slam.pose_covariance()[0].sqrt(), slam.scale_error(), out.matched, out.started,
                slam.landmarks().iter().map(|l| (l.id, (l.x*1000.0).round()/1000.0, (l.cov[0].sqrt()*1000.0).round()/1000.0)).collect::<Vec<_>>());
        }
    }
    println!(
        "max |slam - odom| x {worst:.4} m, landmarks {}",
        slam.landmarks().len()
    );
}
