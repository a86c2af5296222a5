//! `footfall bench record`: how many messages per second the recorder writes with zero loss on
//! loopback. A publisher sends the sim's topic mix (per millisecond of sim time one feedback, per
//! 10 ms a state and a truth, per 33 ms a scan, per 700 ms a plan, status, impact, map and cost)
//! as fast as it can with blocking congestion control, so the network never drops; the recorder
//! must then account for every message: received counts and sequence numbers are checked.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::*;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::{RecordOptions, Recorder, RecorderError};

#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// How long to publish, s.
    pub seconds: f64,
    /// Where the recording goes (deleted afterwards unless `keep`).
    pub dir: PathBuf,
    pub keep: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            seconds: 3.0,
            dir: std::env::temp_dir(),
            keep: false,
        }
    }
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct BenchResult {
    pub published: u64,
    pub recorded: u64,
    /// Published but not recorded (received count short, or sequence gaps).
    pub lost: u64,
    /// From the first publish until the recorder had received the last message, s.
    pub seconds: f64,
    pub messages_per_s: f64,
    /// Payload received, MB/s (10^6 bytes).
    pub payload_mb_per_s: f64,
    /// Bytes written to disk, MB/s (compressed).
    pub file_mb_per_s: f64,
    pub payload_bytes: u64,
    pub file_bytes: u64,
    /// The writer queue's largest backlog, messages.
    pub max_queue: u64,
    pub file: Option<PathBuf>,
}

fn h() -> Header {
    Header::default()
}

/// One encoded message per topic of the mix, and how often it goes out (per 1 ms tick).
fn mix() -> Vec<(Topic, Vec<u8>, u64)> {
    let n = 5;
    let fb = Feedback {
        header: h(),
        position: vec![0.1; n],
        velocity: vec![0.2; n],
        effort: vec![0.3; n],
        imu_angle: 0.01,
        imu_rate: 0.02,
        contact: [true, false],
    };
    let st = RobotState {
        header: h(),
        step: 3,
        phi: vec![0.1; n],
        dphi: vec![0.2; n],
        energy_j: 140.0,
        ..Default::default()
    };
    let tr = SimTruth {
        header: h(),
        phi: vec![0.1; n],
        dphi: vec![0.2; n],
        energy_j: 140.0,
        ..Default::default()
    };
    let sc = Scan {
        header: h(),
        angles: (0..160).map(|i| i as f64 * 0.006 - 0.5).collect(),
        ranges: (0..160).map(|i| 1.0 + i as f64 * 0.01).collect(),
        range_max: 3.0,
        fov: 1.0,
        ..Default::default()
    };
    let cells = 300;
    let map = TerrainMap {
        header: h(),
        x0: -1.0,
        dx: 0.02,
        heights: vec![0.0; cells],
        variances: vec![1e-4; cells],
        flags: vec![1; cells],
        profile_x: (0..cells).map(|i| i as f64 * 0.02).collect(),
        profile_z: vec![0.0; cells],
        ..Default::default()
    };
    let cost = TerrainCost {
        header: h(),
        x: (0..cells).map(|i| i as f64 * 0.02).collect(),
        cost: vec![0.1; cells],
        last_scan_seq: 0,
    };
    let (steps, nx, nu) = (10, 9, 6);
    let plan = PlanMsg {
        header: h(),
        nx: nx as u32,
        nu: nu as u32,
        x: vec![0.1; steps * nx],
        u: vec![0.2; steps * nu],
        k: vec![0.3; steps * nx * nu],
        u_min: vec![-1.0; nu],
        u_max: vec![1.0; nu],
        footholds: vec![0.5; steps],
        energy: vec![140.0; steps],
        step_period_s: 0.7,
        status: "converged".into(),
        ..Default::default()
    };
    let status = PlannerStatus {
        header: h(),
        status: "converged".into(),
        solve_time_s: 0.03,
        deadline_s: 0.35,
        ..Default::default()
    };
    let imp = Impact {
        header: h(),
        model: "five-link".into(),
        x: vec![0.1; nx],
        u: vec![0.2; nu],
        ..Default::default()
    };
    vec![
        (Topic::Feedback, encode(&fb), 1),
        (Topic::State, encode(&st), 10),
        (Topic::Truth, encode(&tr), 10),
        (Topic::Scan, encode(&sc), 33),
        (Topic::Map, encode(&map), 700),
        (Topic::Cost, encode(&cost), 700),
        (Topic::Plan, encode(&plan), 700),
        (Topic::PlannerStatus, encode(&status), 700),
        (Topic::Impact, encode(&imp), 700),
    ]
}

/// Publish the sim's topic mix as fast as loopback takes it for `seconds` and record it.
pub fn bench_record(opts: &BenchOptions) -> Result<BenchResult, RecorderError> {
    let robot = format!("bench{}", std::process::id());
    let port = |_| free_port().map_err(|e| RecorderError::Invalid(format!("no free port: {e}")));
    let (pr, pp) = (port(())?, port(())?);
    let file = opts
        .dir
        .join(format!("footfall-bench-record-{}.mcap", std::process::id()));
    let rec = Recorder::start(&RecordOptions::new(
        NetConfig::loopback(&robot, pr, &[]),
        &file,
    ))?;
    let node = Node::open("bench-publisher", &NetConfig::loopback(&robot, pp, &[pr]))?;
    let mut ready = node.watch("recorder/ready")?;
    if !ready.wait_alive(Duration::from_secs(10)) {
        return Err(RecorderError::NotReady("the recorder never became ready"));
    }
    let mut pubs = Vec::new();
    for (t, bytes, every) in mix() {
        let p = node
            .session()
            .declare_publisher(t.key(&robot))
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(RecorderError::Zenoh)?;
        pubs.push((p, bytes, every, 0u64));
    }
    // let the subscriber declaration settle on every key
    let settle = Instant::now() + Duration::from_secs(5);
    while Instant::now() < settle
        && !pubs.iter().all(|(p, ..)| {
            p.matching_status()
                .wait()
                .map(|s| s.matching())
                .unwrap_or(false)
        })
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    let t0 = Instant::now();
    let until = Duration::from_secs_f64(opts.seconds.max(0.1));
    let mut tick = 0u64;
    let mut published = 0u64;
    let mut payload = 0u64;
    while t0.elapsed() < until {
        for (p, bytes, every, seq) in pubs.iter_mut() {
            if !tick.is_multiple_of(*every) {
                continue;
            }
            bytes[4..12].copy_from_slice(&(tick * 1_000_000).to_le_bytes());
            bytes[12..20].copy_from_slice(&seq.to_le_bytes());
            *seq += 1;
            p.put(bytes.clone()).wait().map_err(RecorderError::Zenoh)?;
            published += 1;
            payload += bytes.len() as u64;
        }
        tick += 1;
    }
    let drain = Instant::now() + Duration::from_secs(30);
    while rec.report().received < published && Instant::now() < drain {
        std::thread::sleep(Duration::from_millis(1));
    }
    let seconds = t0.elapsed().as_secs_f64();
    drop(pubs);
    let _ = node.close();
    let report = rec.stop()?;
    let lost = published.saturating_sub(report.received) + report.missing();
    let r = BenchResult {
        published,
        recorded: report.written,
        lost,
        seconds,
        messages_per_s: report.received as f64 / seconds,
        payload_mb_per_s: payload as f64 / seconds / 1e6,
        file_mb_per_s: report.file_bytes as f64 / seconds / 1e6,
        payload_bytes: payload,
        file_bytes: report.file_bytes,
        max_queue: report.max_queue,
        file: opts.keep.then(|| file.clone()),
    };
    if !opts.keep {
        let _ = std::fs::remove_file(&file);
    }
    Ok(r)
}
