//! Shared fixtures: a recorder and a publisher on loopback, and a session's worth of traffic
//! published at the sim's rates.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::*;
use footfall_recorder::{RecordOptions, Recorder};

/// A robot name no other test uses.
pub fn robot(test: &str) -> String {
    format!("{test}{}", std::process::id())
}

pub fn temp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("footfall-recorder-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A recorder listening on a free port, and that port.
pub fn start_recorder(robot: &str, out: &std::path::Path) -> (Recorder, u16) {
    let port = free_port().unwrap();
    let r = Recorder::start(&RecordOptions::new(
        NetConfig::loopback(robot, port, &[]),
        out,
    ))
    .unwrap();
    (r, port)
}

/// A node connected to `peer`, once the recorder there has declared its subscribers.
pub fn publisher_node(robot: &str, peer: u16, recorder_name: &str) -> Node {
    let node = Node::open(
        "test-pub",
        &NetConfig::loopback(robot, free_port().unwrap(), &[peer]),
    )
    .unwrap();
    let mut w = node.watch(&format!("{recorder_name}/ready")).unwrap();
    assert!(
        w.wait_alive(Duration::from_secs(10)),
        "the recorder never got ready"
    );
    node
}

/// Everything a test published: per key the bytes in order, and per message its JSON.
#[derive(Default)]
pub struct Traffic {
    pub bytes: BTreeMap<String, Vec<Vec<u8>>>,
    /// (key, type name, header stamp, fields)
    pub json: Vec<(String, &'static str, u64, serde_json::Value)>,
}

impl Traffic {
    pub fn total(&self) -> usize {
        self.bytes.values().map(Vec::len).sum()
    }
}

/// Like `footfall_msgs::net::Publisher` (stamps the header: time of validity, the next sequence
/// number, this node as the source; control-path topics at real-time priority, express), but with
/// blocking congestion control on every topic. The typed publisher drops control-path messages
/// instead of queueing them when zenoh's transmit queue is full, which on a 2-core machine shared
/// with builds happens now and then at 1 kHz: a drop the recorder would rightly report as a
/// sequence gap, but one these tests of the recorder's own losslessness must not depend on.
pub struct Publisher<M> {
    inner: zenoh::pubsub::Publisher<'static>,
    key: String,
    seq: u64,
    _m: std::marker::PhantomData<M>,
}

impl<M: Message> Publisher<M> {
    pub fn new(node: &Node, topic: Topic) -> Publisher<M> {
        use zenoh::qos::{CongestionControl, Priority};
        use zenoh::Wait;
        let key = topic.key(node.robot());
        let mut b = node
            .session()
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block);
        if topic.is_control_path() {
            b = b.priority(Priority::RealTime).express(true);
        }
        Publisher {
            inner: b.wait().unwrap(),
            key,
            seq: 0,
            _m: std::marker::PhantomData,
        }
    }

    pub fn publish(&mut self, m: &mut M, stamp_ns: u64) {
        use zenoh::Wait;
        *m.header_mut() = Header {
            stamp_ns,
            seq: self.seq,
            source: "test-pub".into(),
        };
        self.seq += 1;
        self.inner.put(encode(m)).wait().unwrap();
    }

    pub fn key(&self) -> &str {
        &self.key
    }
}

struct Pubs {
    fb: Publisher<Feedback>,
    st: Publisher<RobotState>,
    tr: Publisher<SimTruth>,
    sc: Publisher<Scan>,
    map: Publisher<TerrainMap>,
    cost: Publisher<TerrainCost>,
    plan: Publisher<PlanMsg>,
    status: Publisher<PlannerStatus>,
    imp: Publisher<Impact>,
}

fn send<M: Message>(t: &mut Traffic, p: &mut Publisher<M>, mut m: M, stamp: u64) {
    p.publish(&mut m, stamp);
    let b = encode(&m);
    t.bytes.entry(p.key().to_owned()).or_default().push(b);
    t.json.push((
        p.key().to_owned(),
        M::TYPE_NAME,
        stamp,
        serde_json::to_value(&m).unwrap(),
    ));
}

/// The step length of the synthetic walk, and its planned/executed difference per step.
pub const STEP: f64 = 0.4;
pub fn foothold_error(step: u64) -> f64 {
    0.01 * ((step % 3) as f64 - 1.0)
}

/// Publish `seconds` of a walk at the sim's rates: robot/feedback 1 kHz, robot/state and
/// sim/truth 100 Hz, sensor/scan 30 Hz, and once per 0.7 s step a terrain/map, terrain/cost,
/// plan, planner/status and robot/impact. `every` > 1 publishes only every n-th tick's
/// feedback (a lighter session for the Python check).
pub fn publish_walk(node: &Node, seconds: f64, every: u64) -> Traffic {
    let mut p = Pubs {
        fb: Publisher::new(node, Topic::Feedback),
        st: Publisher::new(node, Topic::State),
        tr: Publisher::new(node, Topic::Truth),
        sc: Publisher::new(node, Topic::Scan),
        map: Publisher::new(node, Topic::Map),
        cost: Publisher::new(node, Topic::Cost),
        plan: Publisher::new(node, Topic::Plan),
        status: Publisher::new(node, Topic::PlannerStatus),
        imp: Publisher::new(node, Topic::Impact),
    };
    let mut t = Traffic::default();
    let ticks = (seconds * 1000.0) as u64;
    let t0 = Instant::now();
    for tick in 0..ticks {
        let due = Duration::from_millis(tick);
        let now = t0.elapsed();
        if due > now {
            std::thread::sleep(due - now);
        }
        let stamp = 1_000_000_000 + tick * 1_000_000;
        let step = tick / 700;
        let s = tick as f64 * 1e-3;
        if tick % every == 0 {
            send(
                &mut t,
                &mut p.fb,
                Feedback {
                    position: vec![s.sin(), 0.1 * s, -0.2],
                    velocity: vec![s.cos(), 0.1, 0.0],
                    effort: vec![1.5, -2.0, s],
                    imu_angle: 0.01 * s,
                    imu_rate: 0.01,
                    contact: [true, tick % 700 < 350],
                    ..Default::default()
                },
                stamp,
            );
        }
        if tick % 10 == 0 {
            send(
                &mut t,
                &mut p.st,
                RobotState {
                    step,
                    time_in_step_s: (tick % 700) as f64 * 1e-3,
                    mode: 0,
                    stance_x: step as f64 * STEP,
                    hip_x: step as f64 * STEP + 0.1,
                    hip_z: 0.95,
                    phi: vec![0.1, -0.2, s],
                    dphi: vec![1.0, -1.0, 0.5],
                    energy_j: 140.0 + 0.1 * step as f64,
                    ..Default::default()
                },
                stamp,
            );
            send(
                &mut t,
                &mut p.tr,
                SimTruth {
                    step,
                    stance_x: step as f64 * STEP,
                    hip_x: step as f64 * STEP + 0.1,
                    hip_z: 0.96,
                    phi: vec![0.1, -0.2, s],
                    dphi: vec![1.0, -1.0, 0.5],
                    energy_j: 140.5 + 0.1 * step as f64,
                    fallen: false,
                    ..Default::default()
                },
                stamp,
            );
        }
        if tick % 33 == 0 {
            send(
                &mut t,
                &mut p.sc,
                Scan {
                    sensor_x: s,
                    sensor_z: 1.0,
                    range_max: 3.0,
                    fov: 1.0,
                    mount_pitch: 0.6,
                    noise_std: 0.002,
                    angles: (0..40).map(|i| -0.5 + i as f64 * 0.025).collect(),
                    ranges: (0..40)
                        .map(|i| {
                            if i == 7 {
                                f64::INFINITY
                            } else {
                                1.0 + i as f64 * 0.01
                            }
                        })
                        .collect(),
                    ..Default::default()
                },
                stamp,
            );
        }
        if tick % 700 == 350 {
            // touchdown `step + 1`: the walk's impact, then a new plan from it
            let n = step + 1;
            let planned = n as f64 * STEP;
            let executed = planned + foothold_error(n);
            send(
                &mut t,
                &mut p.imp,
                Impact {
                    step: n,
                    model: "cgw".into(),
                    x: vec![executed - 0.3, 0.3, -1.1, 0.3],
                    u: vec![0.0, 6.9, 1.0, 2.0, 0.1, 0.2],
                    source: 0,
                    last_scan_seq: 0,
                    ..Default::default()
                },
                stamp,
            );
            let cells = 50;
            send(
                &mut t,
                &mut p.map,
                TerrainMap {
                    x0: 0.0,
                    dx: 0.05,
                    heights: (0..cells)
                        .map(|i| if i >= 30 { 0.06 } else { 0.001 })
                        .collect(),
                    variances: vec![1e-4; cells],
                    flags: vec![1; cells],
                    extent_min: 0.0,
                    extent_max: 2.45,
                    profile_x: vec![0.0, 1.5, 1.5, 2.45],
                    profile_z: vec![0.0, 0.0, 0.06, 0.06],
                    ..Default::default()
                },
                stamp,
            );
            send(
                &mut t,
                &mut p.cost,
                TerrainCost {
                    x: vec![0.0, 1.0, 2.0],
                    cost: vec![0.1, 0.5, 0.2],
                    last_scan_seq: 3,
                    ..Default::default()
                },
                stamp,
            );
            let steps = 4;
            send(
                &mut t,
                &mut p.plan,
                PlanMsg {
                    first_step: n + 1,
                    based_on_impact: n,
                    nx: 4,
                    nu: 1,
                    x: vec![0.1; steps * 4],
                    u: vec![5.0; steps],
                    k: vec![-1.0; steps * 4],
                    u_min: vec![0.0],
                    u_max: vec![10.0],
                    footholds: (0..steps)
                        .map(|i| (n + 1 + i as u64) as f64 * STEP)
                        .collect(),
                    energy: (0..steps)
                        .map(|i| 140.0 + 0.1 * (n + 1 + i as u64) as f64)
                        .collect(),
                    step_period_s: 0.7,
                    iterations: 4,
                    cost: 1.25,
                    solve_time_s: 0.03 + 0.01 * n as f64,
                    status: "converged".into(),
                    // the energy method placed the even touchdowns, the gait the odd ones
                    placement: (0..steps)
                        .map(|i| match (n + 1 + i as u64) % 2 {
                            0 => PlanMsg::PLACED_ACCUMULATE,
                            _ => PlanMsg::PLACED_GAIT,
                        })
                        .collect(),
                    capture_energy: (0..steps)
                        .map(|i| 139.5 + 0.1 * (n + 1 + i as u64) as f64)
                        .collect(),
                    ..Default::default()
                },
                stamp,
            );
            send(
                &mut t,
                &mut p.status,
                PlannerStatus {
                    step: n + 1,
                    iterations: 4,
                    cost: 1.25,
                    solve_time_s: 0.03 + 0.01 * n as f64,
                    deadline_s: 0.045,
                    deadline_missed: 0.03 + 0.01 * n as f64 > 0.045,
                    status: "converged".into(),
                    warnings: vec!["map stale".into()],
                    ..Default::default()
                },
                stamp,
            );
        }
    }
    t
}

/// Wait until `count()` reaches `n` (at most 10 s).
pub fn wait_for(n: u64, count: impl Fn() -> u64) {
    let end = Instant::now() + Duration::from_secs(10);
    while count() < n && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Per key, the payloads of a recording in order.
pub fn by_key(rec: &footfall_recorder::Recording) -> BTreeMap<String, Vec<Vec<u8>>> {
    let mut m: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for msg in &rec.messages {
        m.entry(msg.topic.to_string())
            .or_default()
            .push(msg.data.clone());
    }
    m
}

pub fn python() -> PathBuf {
    footfall_msgs::testing::python()
}
