//! `footfall-bridge` on real zenoh sessions (127.0.0.1, multicast scouting off, free ports, a
//! robot name per test): it publishes robot/feedback and robot/state at its loop's rates, takes
//! plans, and honours the planner's liveliness (the safe stop when it goes). The imitation test
//! runs against the real libhebi (fetched by tools/libhebi.sh).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{ModelKind, Walker};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::{Feedback, Impact, PlanMsg, RobotState, Topic};
use serde_json::Value;

#[allow(dead_code)] // the shared helpers this file does not use
mod common;

/// The bridge on `port`, connecting to the test's sessions on `peers`.
fn bridge(robot: &str, port: u16, peers: &[u16], args: &[&str]) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_footfall-bridge"));
    c.args(["--json", "--robot", robot, "--listen"])
        .arg(format!("tcp/127.0.0.1:{port}"));
    for p in peers {
        c.arg("--connect").arg(format!("tcp/127.0.0.1:{p}"));
    }
    c.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start footfall-bridge")
}

fn report(child: Child) -> Value {
    report_and_log(child).0
}

/// The `--json` summary and what the bridge logged on stderr.
fn report_and_log(child: Child) -> (Value, String) {
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "footfall-bridge failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}):\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (v, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A one-step plan for touchdown `first_step` of the 5-link's gait (no feedback gains).
fn gait_plan(first_step: u64) -> PlanMsg {
    gait_plan_of(first_step, 1)
}

/// A plan of `steps` steps of the 5-link's gait from touchdown `first_step` (no feedback gains).
fn gait_plan_of(first_step: u64, steps: usize) -> PlanMsg {
    let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let (nx, nu) = (walker.nx(), walker.nu());
    PlanMsg {
        first_step,
        based_on_impact: first_step.saturating_sub(1),
        nx: nx as u32,
        nu: nu as u32,
        x: gait.x.repeat(steps),
        u: gait.u.repeat(steps),
        k: vec![0.0; steps * nx * nu],
        u_min: gait.u.iter().map(|u| u - 10.0).collect(),
        u_max: gait.u.iter().map(|u| u + 10.0).collect(),
        footholds: (1..=steps).map(|i| 0.4 * i as f64).collect(),
        energy: vec![0.0; steps],
        ..Default::default()
    }
}

#[test]
fn over_the_imitation_group_it_publishes_feedback_and_state_takes_plans_and_sees_the_planner_go() {
    let lib = common::libhebi_path();
    let robot = "bridge-imitation";
    let (own, planner_port) = (free_port().unwrap(), free_port().unwrap());
    // the planner's session: its liveliness token is the one the bridge watches
    let planner = Node::open("planner", &NetConfig::loopback(robot, planner_port, &[])).unwrap();
    let feedback = planner.subscriber::<Feedback>(Topic::Feedback).unwrap();
    let state = planner.subscriber::<RobotState>(Topic::State).unwrap();
    let mut plans = planner.publisher::<PlanMsg>(Topic::Plan).unwrap();
    let child = bridge(
        robot,
        own,
        &[planner_port],
        &[
            "--hardware",
            "imitation",
            "--seconds",
            "3",
            "--libhebi",
            lib.to_str().unwrap(),
        ],
    );
    let mut fb: Vec<Feedback> = Vec::new();
    let mut st: Vec<RobotState> = Vec::new();
    let end = Instant::now() + Duration::from_secs(20);
    let mut sent = false;
    let mut gone = None;
    let mut planner = Some(planner);
    while Instant::now() < end {
        while let Some(m) = feedback.try_recv() {
            fb.push(m);
        }
        while let Some(m) = state.try_recv() {
            st.push(m);
        }
        if !sent && fb.len() > 200 {
            // a plan for touchdown 1 is taken; one that ends before it is refused
            plans.publish(&mut gait_plan(1), 0).unwrap();
            plans.publish(&mut gait_plan(0), 0).unwrap();
            sent = true;
        }
        if sent && gone.is_none() && fb.len() > 1200 {
            // the planner goes away while the bridge runs
            planner.take().unwrap().close().unwrap();
            gone = Some(fb.len());
        }
        if gone.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(
        gone.is_some(),
        "only {} feedback messages arrived",
        fb.len()
    );
    let r = report(child);
    assert_eq!(r["ending"], "duration", "{r:#}");
    assert_eq!(r["plans_received"], 1, "{r:#}");
    assert_eq!(r["plans_rejected"], 1, "{r:#}");
    assert_eq!(r["planner_up"], 1, "{r:#}");
    assert_eq!(r["planner_lost"], 1, "{r:#}");
    // every tick's command is published: the feedback we saw is a run of the publisher's
    // sequence numbers with at most a few lost, and robot/state runs at a tenth of it (100 Hz
    // of the 1 kHz loop)
    let (first, last) = (fb[0].header.seq, fb.last().unwrap().header.seq);
    let span = last - first + 1;
    assert!(
        fb.len() as f64 >= 0.95 * span as f64,
        "{} of {span} feedback messages",
        fb.len()
    );
    let ticks = r["commands_sent"].as_u64().unwrap();
    assert!(
        span <= ticks,
        "{span} feedback messages from {ticks} commands"
    );
    let state_span = st.last().unwrap().header.seq - st[0].header.seq + 1;
    let ratio = span as f64 / state_span as f64;
    assert!((8.0..12.5).contains(&ratio), "feedback/state = {ratio}");
    for m in &fb {
        // the 5-link's five links: θ_0 (the IMU's) and four joints
        assert_eq!(m.position.len(), 5, "{m:?}");
        assert_eq!(m.effort.len(), 5, "{m:?}");
        assert_eq!(m.velocity.len(), 5, "{m:?}");
        assert!(
            m.position.iter().chain(&m.effort).all(|v| v.is_finite()),
            "{m:?}"
        );
        assert_eq!(m.header.source, "bridge");
    }
    for s in &st {
        assert_eq!(s.mode, 0, "walking: {s:?}");
        assert!(s.phi.iter().all(|v| v.is_finite()), "{s:?}");
    }
}

#[test]
fn over_the_simulated_robot_it_stops_safely_when_the_planner_goes() {
    let robot = "bridge-sim";
    let (own, planner_port, monitor_port) = (
        free_port().unwrap(),
        free_port().unwrap(),
        free_port().unwrap(),
    );
    let planner = Node::open(
        "planner",
        &NetConfig::loopback(robot, planner_port, &[monitor_port]),
    )
    .unwrap();
    let monitor = Node::open("monitor", &NetConfig::loopback(robot, monitor_port, &[])).unwrap();
    let impacts = monitor.subscriber::<Impact>(Topic::Impact).unwrap();
    let state = monitor.subscriber::<RobotState>(Topic::State).unwrap();
    let child = bridge(
        robot,
        own,
        &[planner_port, monitor_port],
        &["--hardware", "sim", "--seconds", "8"],
    );
    let mut seen: Vec<Impact> = Vec::new();
    let mut modes: Vec<u8> = Vec::new();
    let mut planner = Some(planner);
    let mut lost_after = None;
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end {
        while let Some(i) = impacts.try_recv() {
            seen.push(i);
        }
        while let Some(s) = state.try_recv() {
            modes.push(s.mode);
        }
        // two nominal steps with the planner up, then it goes
        if planner.is_some() && seen.iter().any(|i| i.step == 2) {
            planner.take().unwrap().close().unwrap();
            lost_after = Some(2);
        }
        if seen.iter().any(|i| i.source == 3) && modes.last().is_some_and(|m| *m != 0) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let r = report(child);
    assert_eq!(lost_after, Some(2), "{seen:?}\n{r:#}");
    let sources: Vec<(u64, u8)> = seen.iter().map(|i| (i.step, i.source)).collect();
    // steps 1 and 2 nominal (no plans), the next the capture step
    assert!(
        sources
            .iter()
            .filter(|(s, _)| (1..=2).contains(s))
            .all(|(_, src)| *src == 2),
        "{sources:?}"
    );
    let capture = sources
        .iter()
        .find(|(_, src)| *src == 3)
        .unwrap_or_else(|| panic!("no capture step: {sources:?}\n{r:#}"));
    assert!(capture.0 >= 3, "{sources:?}");
    assert!(modes.iter().any(|m| *m == 1 || *m == 2), "{modes:?}");
    assert_eq!(r["stop_reason"], "the planner is gone", "{r:#}");
    assert_eq!(r["planner_lost"], 1, "{r:#}");
    assert_eq!(r["plans_received"], 0, "{r:#}");
}

#[test]
fn over_the_simulated_robot_the_planners_stop_ends_the_held_plan_at_its_touchdown() {
    let robot = "bridge-stop";
    let (own, planner_port) = (free_port().unwrap(), free_port().unwrap());
    let planner = Node::open("planner", &NetConfig::loopback(robot, planner_port, &[])).unwrap();
    let impacts = planner.subscriber::<Impact>(Topic::Impact).unwrap();
    let mut plans = planner.publisher::<PlanMsg>(Topic::Plan).unwrap();
    let child = bridge(
        robot,
        own,
        &[planner_port],
        &["--hardware", "sim", "--seconds", "8"],
    );
    let mut seen: Vec<Impact> = Vec::new();
    let (mut sent_plan, mut sent_stop) = (false, false);
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end {
        while let Some(i) = impacts.try_recv() {
            seen.push(i);
        }
        if !sent_plan && plans.has_subscribers() {
            // ten steps from touchdown 1: enough to walk past touchdown 4 without a stop
            plans.publish(&mut gait_plan_of(1, 10), 0).unwrap();
            sent_plan = true;
        }
        if sent_plan && !sent_stop && seen.iter().any(|i| i.step == 2) {
            // the planner, from touchdown 3 (predicted while the robot swings to it), finds
            // nothing that walks: its stop, a plan without steps for touchdown 4
            let mut stop = gait_plan_of(4, 0);
            stop.continued_reason = "no feasible plan (a test's stop): stop".into();
            plans.publish(&mut stop, 0).unwrap();
            sent_stop = true;
        }
        if seen.iter().any(|i| i.source == 3) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let r = report(child);
    // touchdowns from 1 on (impact 0, the start, is published too)
    let sources: Vec<(u64, u8)> = seen
        .iter()
        .filter(|i| i.step > 0)
        .map(|i| (i.step, i.source))
        .collect();
    assert!(
        sent_stop,
        "the walk never reached touchdown 2: {sources:?}\n{r:#}"
    );
    // 1 from the plan (or nominal, had the plan come late), 2 and 3 continuing it, 4 the
    // capture step though the plan had a step for it
    assert!(
        matches!(sources.first(), Some((1, 0 | 2))),
        "{sources:?}\n{r:#}"
    );
    let want = [(2, 1), (3, 1), (4, 3)];
    assert_eq!(sources.get(1..4), Some(&want[..]), "{sources:?}\n{r:#}");
    let why = r["stop_reason"].as_str().unwrap_or_default();
    assert!(why.contains("a test's stop"), "{r:#}");
    assert_eq!(r["plans_received"], 2, "{r:#}");
}

/// The planner goes away and comes back: the bridge counts and times the outage.
#[test]
fn a_planner_outage_is_logged_with_its_length() {
    let lib = common::libhebi_path();
    let robot = "bridge-outage";
    let own = free_port().unwrap();
    let child = bridge(
        robot,
        own,
        &[],
        &[
            "--hardware",
            "imitation",
            "--seconds",
            "4",
            "--no-planner",
            "--libhebi",
            lib.to_str().unwrap(),
        ],
    );
    // the planner's sessions connect to the bridge
    let planner = || {
        Node::open(
            "planner",
            &NetConfig::loopback(robot, free_port().unwrap(), &[own]),
        )
        .unwrap()
    };
    let first = planner();
    let feedback = first.subscriber::<Feedback>(Topic::Feedback).unwrap();
    assert!(
        feedback.recv_timeout(Duration::from_secs(10)).is_some(),
        "the bridge never published"
    );
    std::thread::sleep(Duration::from_millis(300));
    first.close().unwrap();
    std::thread::sleep(Duration::from_millis(800));
    let again = planner();
    std::thread::sleep(Duration::from_millis(500));
    let (r, log) = report_and_log(child);
    drop(again);
    assert_eq!(
        (r["planner_up"].as_u64(), r["planner_lost"].as_u64()),
        (Some(2), Some(1)),
        "{r:#}"
    );
    // and logged on the robot's side as it happens (the bridge's stderr had no log at all
    // before stop 32)
    for said in ["the planner is gone", "the planner is back after"] {
        assert!(log.contains(said), "{said:?} not logged:\n{log}");
    }
    let outages = r["planner_outages_s"].as_array().expect("the outages");
    assert_eq!(outages.len(), 1, "{r:#}");
    let s = outages[0].as_f64().unwrap();
    assert!(
        (0.5..3.0).contains(&s),
        "an outage of about 0.8 s lasted {s} s"
    );
}
