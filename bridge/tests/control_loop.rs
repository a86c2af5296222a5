//! The control loop over HEBI's imitation group (the real libhebi, fetched by
//! `tools/libhebi.sh`), with faults injected between the loop and the group: lost feedback, a
//! non-finite reading, Ctrl-C. Every ending commands zero effort last.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use footfall_bridge::config::THESIS_ROBOT;
use footfall_bridge::control_loop::{run, run_with, Ending, Hooks, LoopOptions, Stop};
use footfall_bridge::hardware::{Event, Hardware, HardwareError, HebiHardware};
use footfall_bridge::{
    initial_pose, leg_efforts, leg_targets, thesis_controller, BridgeConfig, KneeControl, Leg,
};
use footfall_controller::{Controller, Measurement, Touchdown};
use footfall_model::{FullState, PositionLoops};

mod common;
use common::hebi;

fn config() -> BridgeConfig {
    BridgeConfig::parse(THESIS_ROBOT, "thesis-robot.json5").unwrap()
}

/// The real imitation hardware with a fault after `after` good readings.
struct Faulty {
    inner: HebiHardware,
    after: u64,
    reads: u64,
    fault: Fault,
    last_sent: Option<Vec<f64>>,
}

#[derive(Clone, Copy)]
enum Fault {
    None,
    Silence,
    NanImu,
    /// The estimate's swing knee 3 rad off (as a diverged filter's).
    WildEstimate,
}

impl Hardware for Faulty {
    fn read(
        &mut self,
        timeout: Duration,
        m: &mut Measurement,
    ) -> Result<Option<Event>, HardwareError> {
        let e = self.inner.read(timeout, m)?;
        self.reads += 1;
        if self.reads <= self.after {
            return Ok(e);
        }
        Ok(match self.fault {
            Fault::None | Fault::WildEstimate => e,
            Fault::Silence => None,
            Fault::NanImu => {
                m.imu_angle = f64::NAN;
                e
            }
        })
    }
    fn touchdown(&mut self, td: &Touchdown) -> Result<(), HardwareError> {
        self.inner.touchdown(td)
    }
    fn send(&mut self, force: &[f64], loops: &PositionLoops) -> Result<bool, HardwareError> {
        self.last_sent = Some(force.to_vec());
        self.inner.send(force, loops)
    }
    fn stop(&mut self) -> Result<(), HardwareError> {
        self.last_sent = Some(Vec::new());
        self.inner.stop()
    }
    fn check_estimate(&self, q: &FullState<f64>) -> Option<String> {
        match self.fault {
            // the range check (on for this fault) of the estimate's angles with the swing knee
            // 3 rad off, not of its run-off rates
            Fault::WildEstimate if self.reads > self.after => {
                let mut q = *q;
                q.phi[4] += 3.0;
                q.dphi = [0.0; footfall_model::MAX_LINKS];
                self.inner.check_estimate(&q)
            }
            Fault::WildEstimate => None,
            _ => self.inner.check_estimate(q),
        }
    }
}

fn faulty(fault: Fault, after: u64) -> Faulty {
    let (_, q0) = thesis_controller().unwrap();
    let config = config();
    let inner = HebiHardware::imitation(&hebi(), &config, initial_pose(&q0, config.initial_stance))
        .unwrap()
        .check_estimates(matches!(fault, Fault::WildEstimate));
    Faulty {
        inner,
        after,
        reads: 0,
        fault,
        last_sent: None,
    }
}

fn options(seconds: f64) -> LoopOptions {
    LoopOptions {
        duration: Some(Duration::from_secs_f64(seconds)),
        ..LoopOptions::default()
    }
}

#[test]
fn the_starting_pose_lies_inside_the_bundled_joint_limits_for_either_stance() {
    let (_, q0) = thesis_controller().unwrap();
    let c = config();
    for stance in [Leg::Left, Leg::Right] {
        let pose = initial_pose(&q0, stance);
        for ((name, joint), angle) in c.joints.in_order().into_iter().zip(pose) {
            let [lo, hi] = joint.position_limits_rad;
            assert!(
                (lo..=hi).contains(&angle),
                "{stance:?} {name}: {angle} outside [{lo}, {hi}]"
            );
        }
    }
}

#[test]
fn the_loop_runs_its_duration_over_the_imitation_group_and_ends_with_zero_effort() {
    let mut hw = faulty(Fault::None, 0);
    assert_eq!(
        hw.inner.group().command_lifetime_ms(),
        50,
        "the lifetime is always set"
    );
    assert_eq!(hw.inner.group().feedback_frequency_hz(), 1000.0);
    let (mut ctl, _) = thesis_controller().unwrap();
    let s = run(&mut hw, &mut ctl, &options(0.3), &AtomicBool::new(false));
    assert_eq!(s.ending, Ending::Duration, "{s:?}");
    assert!(s.ticks >= 100 && s.feedback_received == s.ticks, "{s:?}");
    assert_eq!(
        s.commands_sent,
        s.feedback_received + 1,
        "a command per reading, then the stop: {s:?}"
    );
    assert!(s.loop_hz_p50 > 100.0, "{s:?}");
    // What the group holds last is the zero-effort command.
    let r = hw
        .inner
        .read_body(Duration::from_millis(10))
        .unwrap()
        .unwrap();
    for (leg, j) in [("left", r.left), ("right", r.right)] {
        assert_eq!((j.hip.effort, j.knee.effort), (0.0, 0.0), "{leg}: {r:?}");
    }
}

#[test]
fn lost_feedback_stops_the_loop_after_the_configured_periods() {
    let mut hw = faulty(Fault::Silence, 20);
    let (mut ctl, _) = thesis_controller().unwrap();
    let s = run(&mut hw, &mut ctl, &options(5.0), &AtomicBool::new(false));
    assert_eq!(s.ending, Ending::LostFeedback, "{s:?}");
    assert_eq!(s.feedback_received, 20, "{s:?}");
    assert_eq!(s.ticks, 23, "3 silent periods end it: {s:?}");
    assert!(s.reason.contains("3 periods"), "{}", s.reason);
    assert_eq!(hw.last_sent, Some(Vec::new()));
}

#[test]
fn a_non_finite_measurement_stops_the_loop_naming_it() {
    let mut hw = faulty(Fault::NanImu, 10);
    let (mut ctl, _) = thesis_controller().unwrap();
    let s = run(&mut hw, &mut ctl, &options(5.0), &AtomicBool::new(false));
    assert_eq!(s.ending, Ending::BadReading, "{s:?}");
    assert!(s.reason.contains("IMU"), "{}", s.reason);
    assert_eq!(s.commands_sent, 11, "10 good ticks, then the stop: {s:?}");
    assert_eq!(hw.last_sent, Some(Vec::new()));
}

#[test]
fn an_estimate_out_of_the_robots_range_stops_the_loop_naming_the_joint() {
    let mut hw = faulty(Fault::None, 0);
    hw.inner = hw.inner.check_estimates(true);
    let (ctl, _) = thesis_controller().unwrap();
    let q0 = *ctl.estimate();
    assert_eq!(hw.inner.check_estimate(&q0), None, "the start is in range");
    // the left leg stands: the swing knee is the right one
    let mut q = q0;
    q.phi[4] += 3.0;
    let why = hw
        .inner
        .check_estimate(&q)
        .expect("a knee bent 3 rad further");
    assert!(why.contains("right_knee estimated at"), "{why}");
    let mut q = q0;
    q.dphi[2] += 60.0;
    let why = hw
        .inner
        .check_estimate(&q)
        .expect("a torso turning at 60 rad/s");
    assert!(why.contains("left_hip estimated turning at"), "{why}");

    // the imitation group's frozen robot makes the estimate's rates run off (checks are off
    // over it by default); the fault bends the estimate's swing knee after 10 readings
    let mut hw = faulty(Fault::WildEstimate, 10);
    let (mut ctl, _) = thesis_controller().unwrap();
    let s = run(&mut hw, &mut ctl, &options(5.0), &AtomicBool::new(false));
    assert_eq!(s.ending, Ending::BadEstimate, "{s:?}");
    assert!(s.reason.contains("right_knee"), "{}", s.reason);
    assert_eq!(s.commands_sent, 11, "10 good ticks, then the stop: {s:?}");
    assert_eq!(hw.last_sent, Some(Vec::new()));
}

#[test]
fn ctrl_c_stops_the_loop_with_zero_effort() {
    let mut hw = faulty(Fault::None, 0);
    let (mut ctl, _) = thesis_controller().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let t = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(150));
        flag.store(true, Ordering::Relaxed);
    });
    let s = run(&mut hw, &mut ctl, &options(10.0), &stop);
    t.join().unwrap();
    assert_eq!(s.ending, Ending::Interrupted, "{s:?}");
    assert!(s.seconds < 5.0, "{s:?}");
    assert_eq!(hw.last_sent, Some(Vec::new()));
}

/// After every command, reads the imitation group's mirror of it and checks each joint got what
/// its control mode says: the knees (under position control) the controller's position-loop
/// references and no effort, the hips their efforts.
struct CheckCommands {
    knees: KneeControl,
    checked: u64,
    knee_moving: u64,
    force: Vec<f64>,
}

impl Hooks<HebiHardware> for CheckCommands {
    fn after_control(
        &mut self,
        _hw: &mut HebiHardware,
        _ctl: &Controller,
        _m: &Measurement,
        force: &[f64],
    ) -> Result<(), Stop> {
        self.force = force.to_vec();
        Ok(())
    }

    fn after_send(&mut self, hw: &mut HebiHardware, ctl: &Controller) -> Result<(), Stop> {
        let config = config();
        let stance = hw.stance();
        let force: [f64; 5] = self.force.clone().try_into().unwrap();
        let (le, re) = leg_efforts(stance, &force);
        let (lt, rt) = leg_targets(stance, &ctl.position_loops());
        let body = hw.read_body(Duration::from_millis(10)).unwrap().unwrap();
        let joints = [
            ("left_hip", le.hip, None, body.left.hip),
            ("left_knee", le.knee, lt.knee, body.left.knee),
            ("right_hip", re.hip, None, body.right.hip),
            ("right_knee", re.knee, rt.knee, body.right.knee),
        ];
        for (i, ((name, joint), (_, effort, target, read))) in
            config.joints.in_order().into_iter().zip(joints).enumerate()
        {
            let raw = hw.feedback().module(i).unwrap();
            let knee = name.ends_with("knee");
            assert_eq!(knee, target.is_some(), "{name}: a loop on the knees only");
            if knee && self.knees == KneeControl::Position {
                let t = target.unwrap();
                assert_eq!(raw.effort, None, "{name}: no effort under position control");
                let [lo, hi] = joint.position_limits_rad;
                let angle = t.angle.clamp(lo, hi);
                assert!(
                    (read.position - angle).abs() < 1e-6,
                    "{name}: position {} read back for the reference {angle}",
                    read.position
                );
                let act = joint.sign * joint.gear * angle + joint.zero_offset_rad;
                assert!(
                    (raw.position.unwrap() - act).abs() < 1e-6,
                    "{name}: {raw:?}"
                );
                assert!(
                    (read.velocity - t.rate).abs() < 1e-5 * (1.0 + t.rate.abs()),
                    "{name}: rate {} read back for {}",
                    read.velocity,
                    t.rate
                );
                self.knee_moving += u64::from(t.rate.abs() > 0.5);
            } else {
                let e = effort.clamp(-joint.effort_limit(), joint.effort_limit());
                assert!(
                    (read.effort - e).abs() < 1e-4 * (1.0 + e.abs()),
                    "{name}: effort {} read back for {e}",
                    read.effort
                );
                assert_eq!(raw.velocity, None, "{name}: an effort command, no velocity");
            }
        }
        self.checked += 1;
        Ok(())
    }
}

fn check_commands(knees: KneeControl) -> (CheckCommands, u64) {
    let mut config = config();
    config.knee_control = knees;
    let (mut ctl, q0) = thesis_controller().unwrap();
    let mut hw =
        HebiHardware::imitation(&hebi(), &config, initial_pose(&q0, config.initial_stance))
            .unwrap();
    let mut hooks = CheckCommands {
        knees,
        checked: 0,
        knee_moving: 0,
        force: Vec::new(),
    };
    let s = run_with(
        &mut hw,
        &mut ctl,
        &options(0.25),
        &AtomicBool::new(false),
        &mut hooks,
    );
    assert_eq!(s.ending, Ending::Duration, "{s:?}");
    (hooks, s.commands_sent)
}

#[test]
fn the_knees_track_the_controllers_references_on_the_modules_position_loops() {
    let (hooks, sent) = check_commands(KneeControl::Position);
    assert!(
        hooks.checked >= 50 && hooks.checked + 1 == sent,
        "{} of {sent}",
        hooks.checked
    );
    assert!(
        hooks.knee_moving >= 20,
        "the swing knee's reference moves through its bend: {} ticks",
        hooks.knee_moving
    );
}

#[test]
fn knee_control_effort_sends_the_knees_efforts_like_the_hips() {
    let (hooks, sent) = check_commands(KneeControl::Effort);
    assert!(
        hooks.checked >= 50 && hooks.checked + 1 == sent,
        "{} of {sent}",
        hooks.checked
    );
    assert_eq!(hooks.knee_moving, 0);
}
