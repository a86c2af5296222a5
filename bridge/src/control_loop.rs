//! The robot-side control loop: read the hardware, run the controller (estimation, the step
//! state machine, plan execution, the safe stop), command the actuators, at a fixed rate that
//! the loop keeps itself (a reading that never blocks, as the imitation group's, must not make
//! it spin). The loop works in the model's coordinates; the [`Hardware`] maps them to its
//! sensors and actuators and says when the swing foot touched down.
//!
//! It ends, commanding zero effort last, on: the duration, a stop request (Ctrl-C), lost
//! feedback (no reading for `lost_feedback_periods` periods), a bad reading, a non-finite
//! estimate or one out of the robot's range ([`Hardware::check_estimate`]), a hardware error,
//! or a [`Hooks`] method saying so; the summary says which and why.
//!
//! [`Hooks`] are where a process adds what its robot needs around the loop without a loop of its
//! own: the zenoh topics (plans in before the controller, feedback and state out after it, the
//! impact after a touchdown), and for the simulated robot its scans, its truth, the lockstep wait
//! for a plan before a touchdown and its real-time pacing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use footfall_controller::{Controller, Measurement, Touchdown};
use footfall_model::Walker;
use serde::Serialize;

use crate::hardware::{Event, Hardware, HardwareError};

/// How the loop runs.
#[derive(Clone, Debug)]
pub struct LoopOptions {
    /// The control period (1 ms at the default 1 kHz).
    pub period: Duration,
    /// No reading for this many periods ends the loop.
    pub lost_feedback_periods: u32,
    /// Stop after this long (`None`: until stopped).
    pub duration: Option<Duration>,
    /// Stop once the controller has reached this touchdown (`None`: no limit).
    pub until_step: Option<u64>,
    /// Keep the period in real time (hardware); off, the loop runs as fast as the hardware
    /// answers (the simulated robot in lockstep).
    pub paced: bool,
}

impl Default for LoopOptions {
    fn default() -> Self {
        LoopOptions {
            period: Duration::from_millis(1),
            lost_feedback_periods: 3,
            duration: None,
            until_step: None,
            paced: true,
        }
    }
}

/// Why the loop ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    Duration,
    Interrupted,
    Steps,
    /// The hardware says the robot can go on no longer (the simulated walker fell or stands).
    RobotEnded,
    LostFeedback,
    BadReading,
    BadEstimate,
    HardwareError,
    /// A hook says the walk is over (the end of the terrain, the steps asked for).
    Finished,
    /// A hook could not talk to the network.
    Network,
}

/// A hook's request to end the loop, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    pub ending: Ending,
    pub reason: String,
}

/// What a process runs around the loop. Every method may end the loop with a [`Stop`]; the
/// defaults do nothing. In one tick the order is: reading, [`Hooks::before_tick`], the
/// controller, [`Hooks::after_control`], the command, [`Hooks::after_send`]; at a touchdown
/// reading: [`Hooks::before_touchdown`], the controller's choice of the step, the hardware's
/// touchdown, [`Hooks::after_touchdown`].
pub trait Hooks<H: ?Sized> {
    /// After an ordinary reading, before the controller runs on it (plans, liveliness).
    fn before_tick(&mut self, _hw: &mut H, _ctl: &mut Controller) -> Result<(), Stop> {
        Ok(())
    }
    /// After the controller, before its `force` is sent (what was read and commanded).
    fn after_control(
        &mut self,
        _hw: &mut H,
        _ctl: &Controller,
        _m: &Measurement,
        _force: &[f64],
    ) -> Result<(), Stop> {
        Ok(())
    }
    /// After the command (pacing of its own).
    fn after_send(&mut self, _hw: &mut H, _ctl: &Controller) -> Result<(), Stop> {
        Ok(())
    }
    /// At a touchdown reading `m`, before the controller chooses the step (the last plans).
    fn before_touchdown(
        &mut self,
        _hw: &mut H,
        _ctl: &mut Controller,
        _m: &Measurement,
    ) -> Result<(), Stop> {
        Ok(())
    }
    /// After the hardware took the step `td` chosen at the touchdown reading `m`.
    fn after_touchdown(
        &mut self,
        _hw: &mut H,
        _ctl: &Controller,
        _m: &Measurement,
        _td: &Touchdown,
    ) -> Result<(), Stop> {
        Ok(())
    }
}

/// The loop alone.
pub struct NoHooks;

impl<H: ?Sized> Hooks<H> for NoHooks {}

/// What the loop did, printed by `footfall-bridge --json`.
#[derive(Clone, Debug, Serialize)]
pub struct LoopSummary {
    pub ending: Ending,
    pub reason: String,
    pub seconds: f64,
    pub ticks: u64,
    /// The loop's rate from the median tick-to-tick interval, Hz.
    pub loop_hz_p50: f64,
    /// Ticks that started more than one period after their due time (the loop then re-bases
    /// its schedule instead of bursting to catch up).
    pub overruns: u64,
    pub commands_sent: u64,
    pub feedback_received: u64,
    /// Commands with an effort clamped to its limit (or a non-finite one replaced by zero).
    pub clamped_commands: u64,
    pub touchdowns: u64,
    pub final_step: u64,
}

/// Runs `controller` over `hardware` until one of the endings.
pub fn run<H: Hardware + ?Sized>(
    hardware: &mut H,
    controller: &mut Controller,
    options: &LoopOptions,
    stop: &AtomicBool,
) -> LoopSummary {
    run_with(hardware, controller, options, stop, &mut NoHooks)
}

/// [`run`] with `hooks` around the loop.
pub fn run_with<H: Hardware + ?Sized>(
    hardware: &mut H,
    controller: &mut Controller,
    options: &LoopOptions,
    stop: &AtomicBool,
    hooks: &mut dyn Hooks<H>,
) -> LoopSummary {
    let k = controller.walker().chain().dynamic_dof();
    let start = Instant::now();
    let mut m = Measurement {
        t: 0.0,
        encoders: Vec::with_capacity(k),
        imu_angle: 0.0,
        imu_rate: 0.0,
        contact: [true, false],
    };
    let mut force = vec![0.0; k];
    let mut intervals = Vec::with_capacity(1 << 16);
    let mut last_tick: Option<Instant> = None;
    let mut s = LoopSummary {
        ending: Ending::Duration,
        reason: String::new(),
        seconds: 0.0,
        ticks: 0,
        loop_hz_p50: 0.0,
        overruns: 0,
        commands_sent: 0,
        feedback_received: 0,
        clamped_commands: 0,
        touchdowns: 0,
        final_step: 0,
    };
    let mut missed = 0u32;
    let mut due = start;
    let (ending, reason) = loop {
        let now = Instant::now();
        if stop.load(Ordering::Relaxed) {
            break (
                Ending::Interrupted,
                "stopped by the user (Ctrl-C)".to_string(),
            );
        }
        if let Some(d) = options.duration {
            if now - start >= d {
                break (
                    Ending::Duration,
                    format!("ran the {:.1} s asked for", d.as_secs_f64()),
                );
            }
        }
        if let Some(n) = options.until_step {
            if controller.step_index() >= n {
                break (Ending::Steps, format!("reached touchdown {n}"));
            }
        }
        if options.paced && now > due + options.period {
            s.overruns += 1;
            due = now;
        }
        if let Some(t) = last_tick.replace(now) {
            intervals.push((now - t).as_secs_f64());
        }
        s.ticks += 1;
        let event = match hardware.read(options.period, &mut m) {
            Ok(Some(e)) => {
                missed = 0;
                s.feedback_received += 1;
                e
            }
            Ok(None) => {
                missed += 1;
                if missed >= options.lost_feedback_periods {
                    let ms = missed as f64 * options.period.as_secs_f64() * 1e3;
                    break (
                        Ending::LostFeedback,
                        format!("no feedback for {missed} periods ({ms:.1} ms)"),
                    );
                }
                pace(&mut due, options);
                continue;
            }
            Err(HardwareError::BadReading(why)) => break (Ending::BadReading, why),
            Err(HardwareError::Ended(why)) => break (Ending::RobotEnded, why),
            Err(e) => break (Ending::HardwareError, e.to_string()),
        };
        if let Some(what) = non_finite(&m) {
            break (
                Ending::BadReading,
                format!("non-finite {what} at t = {:.3} s", m.t),
            );
        }
        if event == Event::Touchdown {
            // The controller chooses the step; the next tick reads the robot after the impact
            // and commands the new swing (the modules hold the last command until then).
            if let Err(h) = hooks.before_touchdown(hardware, controller, &m) {
                break (h.ending, h.reason);
            }
            let td = controller.touchdown(&m);
            match hardware.touchdown(&td) {
                Ok(()) => {}
                Err(HardwareError::Ended(why)) => break (Ending::RobotEnded, why),
                Err(e) => break (Ending::HardwareError, e.to_string()),
            }
            s.touchdowns += 1;
            if let Err(h) = hooks.after_touchdown(hardware, controller, &m, &td) {
                break (h.ending, h.reason);
            }
            continue;
        }
        if let Err(h) = hooks.before_tick(hardware, controller) {
            break (h.ending, h.reason);
        }
        controller.tick(&m, &mut force);
        let q = controller.estimate();
        if !q.phi[..k].iter().chain(&q.dphi[..k]).all(|v| v.is_finite()) {
            break (
                Ending::BadEstimate,
                format!("the state estimate went non-finite at t = {:.3} s", m.t),
            );
        }
        if let Some(why) = hardware.check_estimate(q) {
            break (
                Ending::BadEstimate,
                format!(
                    "at t = {:.3} s the state estimate left the robot's range: {why}",
                    m.t
                ),
            );
        }
        if let Err(h) = hooks.after_control(hardware, controller, &m, &force) {
            break (h.ending, h.reason);
        }
        match hardware.send(&force, &controller.position_loops()) {
            Ok(clamped) => {
                s.commands_sent += 1;
                s.clamped_commands += u64::from(clamped);
            }
            Err(e) => break (Ending::HardwareError, e.to_string()),
        }
        if let Err(h) = hooks.after_send(hardware, controller) {
            break (h.ending, h.reason);
        }
        pace(&mut due, options);
    };
    s.ending = ending;
    s.reason = reason;
    match hardware.stop() {
        Ok(()) => s.commands_sent += 1,
        Err(e) => s
            .reason
            .push_str(&format!("; the zero-effort command at the end failed: {e}")),
    }
    s.seconds = start.elapsed().as_secs_f64();
    s.final_step = controller.step_index();
    intervals.sort_by(f64::total_cmp);
    if let Some(mid) = intervals.get(intervals.len() / 2) {
        s.loop_hz_p50 = 1.0 / mid.max(1e-9);
    }
    s
}

/// The first non-finite entry of a measurement, named.
fn non_finite(m: &Measurement) -> Option<&'static str> {
    if !m.t.is_finite() {
        Some("time")
    } else if !m.encoders.iter().all(|e| e.is_finite()) {
        Some("encoder")
    } else if !(m.imu_angle.is_finite() && m.imu_rate.is_finite()) {
        Some("IMU angle or rate")
    } else {
        None
    }
}

/// Sleeps until the next due time (the loop keeps its own rate), if paced.
fn pace(due: &mut Instant, options: &LoopOptions) {
    if !options.paced {
        return;
    }
    *due += options.period;
    let now = Instant::now();
    if *due > now {
        std::thread::sleep(*due - now);
    }
}
