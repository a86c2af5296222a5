//! The robot side's topics, one implementation for the robot and the simulated robot: what the
//! control loop publishes (`robot/feedback` every tick, `robot/state` at its rate, `robot/impact`
//! at every touchdown), the plans it takes from `plan`, the planner's liveliness (its loss is the
//! controller's safe stop), and the record of where each step's controls came from.
//!
//! [`RobotTopics`] holds the publishers and the subscriber; the [`Hooks`](crate::control_loop::Hooks)
//! of `footfall-bridge` ([`BridgeHooks`]) and of the simulated robot (`sim_node`) call it.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use footfall_controller::{
    Controller, ExecutablePlan, GroundMap, Measurement, Mode, StepPlan, StepSource, Touchdown,
};
use footfall_model::Walker;
use footfall_msgs::net::{Liveliness, NetError, Node, Publisher, Subscriber};
use footfall_msgs::{Feedback, Impact, PlanMsg, RobotState, TerrainMap, Topic};
use serde::{Deserialize, Serialize};

use crate::control_loop::{Ending, Hooks, Stop};

/// A touchdown that ran on an older plan, and why no newer plan covered it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContinuedStep {
    pub step: u64,
    pub reason: String,
}

/// What became of the plans and where each step's controls came from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    pub plans_received: u64,
    pub plans_rejected: u64,
    /// Where each touchdown's controls came from: plan, continued_plan, nominal, capture_step.
    pub step_sources: Vec<String>,
    /// Why each `continued_plan` step ran on an older plan, in step order.
    pub continued_plan_reasons: Vec<ContinuedStep>,
    /// Why the controller took its capture step (the safe stop), if it did.
    pub stop_reason: Option<String>,
    /// How often the planner's liveliness token was seen to come up, and to go away.
    pub planner_up: u64,
    pub planner_lost: u64,
    /// How long each outage of the planner lasted until it came back, s (wall clock).
    pub planner_outages_s: Vec<f64>,
}

/// What the robot knows of the plans made from each touchdown: the planner's reason when the
/// plan it sent was not a new one (an older plan sent again, or a stop), or why the controller
/// refused it.
#[derive(Debug, Default)]
struct PlanLog {
    /// based_on_impact → (the planner's `continued_reason`, the controller's refusal).
    made_from: BTreeMap<u64, (String, Option<String>)>,
    /// The newest impact a received plan was made from.
    newest: Option<u64>,
}

impl PlanLog {
    /// Why touchdown `n`, run on an older plan (`continued_plan`) or on the capture step, had no
    /// new plan: the plan for it is made from touchdown n - 1.
    fn reason(&self, n: u64) -> String {
        let from = n.saturating_sub(1);
        match self.made_from.get(&from) {
            Some((why, _)) if !why.is_empty() => why.clone(),
            Some((_, Some(e))) => format!("the plan made from touchdown {from} was refused: {e}"),
            Some(_) => format!(
                "the plan made from touchdown {from} does not cover touchdown {n} from the \
                 measured state"
            ),
            None => match self.made_from.keys().next_back() {
                Some(k) => format!(
                    "no plan made from touchdown {from} had arrived (the newest was made from \
                     touchdown {k})"
                ),
                None => format!("no plan had arrived by touchdown {n}"),
            },
        }
    }
}

pub fn source_code(s: StepSource) -> u8 {
    match s {
        StepSource::Plan => 0,
        StepSource::ContinuedPlan => 1,
        StepSource::Nominal => 2,
        StepSource::CaptureStep => 3,
    }
}

pub fn source_name(s: StepSource) -> &'static str {
    match s {
        StepSource::Plan => "plan",
        StepSource::ContinuedPlan => "continued_plan",
        StepSource::Nominal => "nominal",
        StepSource::CaptureStep => "capture_step",
    }
}

/// The controller's plan from a message (sizes were validated on receipt).
pub fn plan_from_msg(m: &PlanMsg) -> ExecutablePlan {
    let (nx, nu) = (m.nx as usize, m.nu as usize);
    let steps = (0..m.steps())
        .map(|i| StepPlan {
            x: m.x[i * nx..(i + 1) * nx].to_vec(),
            u: m.u[i * nu..(i + 1) * nu].to_vec(),
            k: m.k[i * nu * nx..(i + 1) * nu * nx].to_vec(),
        })
        .collect();
    ExecutablePlan {
        first_step: m.first_step,
        steps,
        u_min: m.u_min.clone(),
        u_max: m.u_max.clone(),
    }
}

/// Nanoseconds of a time in seconds (negative times are 0).
pub fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// The robot side's publishers, its plan subscriber and the planner's liveliness.
pub struct RobotTopics {
    model: String,
    feedback: Publisher<Feedback>,
    state: Publisher<RobotState>,
    impact: Publisher<Impact>,
    plans: Subscriber<PlanMsg>,
    /// Perception's map: the steps walked without a planner are checked against it.
    maps: Subscriber<TerrainMap>,
    planner: Liveliness,
    log: PlanLog,
    /// The planner's liveliness as the controller was last told it.
    told_alive: bool,
    /// Since when the planner is gone (after it had been up).
    lost_since: Option<Instant>,
    /// Where the steps' controls came from.
    pub record: PlanRecord,
}

impl RobotTopics {
    /// Declares them on `node` for a robot walking `model` (its name, as in `robot/impact`).
    pub fn declare(node: &Node, model: &str) -> Result<RobotTopics, NetError> {
        Ok(RobotTopics {
            model: model.into(),
            feedback: node.publisher(Topic::Feedback)?,
            state: node.publisher(Topic::State)?,
            impact: node.publisher(Topic::Impact)?,
            plans: node.subscriber(Topic::Plan)?,
            maps: node.subscriber(Topic::Map)?,
            planner: node.watch("planner")?,
            log: PlanLog::default(),
            told_alive: false,
            lost_since: None,
            record: PlanRecord::default(),
        })
    }

    /// Whether the planner's liveliness token is up.
    pub fn planner_alive(&mut self) -> bool {
        self.planner.alive()
    }

    /// Wait at most `timeout` for a subscriber of `robot/impact` (the planner's).
    pub fn wait_for_planner_subscription(&self, timeout: Duration) -> bool {
        self.impact.wait_for_subscribers(timeout)
    }

    /// Plans dropped as invalid on receipt.
    pub fn plans_invalid(&self) -> u64 {
        self.plans.invalid()
    }

    /// The newest impact a received plan was made from.
    pub fn newest_plan_from(&self) -> Option<u64> {
        self.log.newest
    }

    /// Hand the newest map, every plan that has arrived and the planner's liveliness to the
    /// controller.
    pub fn take_plans(&mut self, ctl: &mut Controller) {
        self.take_map(ctl);
        while let Some(p) = self.plans.try_recv() {
            self.deliver(&p, ctl);
        }
        let alive = self.planner.alive();
        if alive != self.told_alive {
            if alive {
                self.record.planner_up += 1;
                if let Some(since) = self.lost_since.take() {
                    let s = since.elapsed().as_secs_f64();
                    self.record.planner_outages_s.push(s);
                    tracing::warn!(
                        outage_s = s,
                        "the planner is back after {s:.2} s: its plans are taken again"
                    );
                }
            } else {
                self.record.planner_lost += 1;
                self.lost_since = Some(Instant::now());
                tracing::warn!("the planner is gone: the controller walks on the steps it has whose footholds the map shows as ground, then takes the capture step");
            }
            self.told_alive = alive;
        }
        ctl.set_planner_alive(alive);
    }

    /// Hand the newest map that has arrived (if any) to the controller.
    pub fn take_map(&mut self, ctl: &mut Controller) {
        if let Some(m) = self.maps.latest() {
            // the map is in SLAM's frame, the controller's steps in its odometry frame
            ctl.set_ground(GroundMap {
                x0: m.x0 - m.odom_to_map_x(),
                dx: m.dx,
                heights: m.heights,
                flags: m.flags,
            });
        }
    }

    /// Wait at most `timeout` for a plan made from touchdown `based_on` or later, handing the
    /// controller whatever arrives; false if none came or the planner went away (the
    /// controller is told so).
    pub fn wait_plan(&mut self, ctl: &mut Controller, based_on: u64, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(p) = self.plans.recv_timeout(Duration::from_millis(50)) {
                // the map the plan was made on has come first (perception publishes it before
                // the planner plans on it)
                self.take_map(ctl);
                let fresh = p.based_on_impact >= based_on;
                self.deliver(&p, ctl);
                if fresh {
                    return true;
                }
            }
            if !self.planner.alive() {
                ctl.set_planner_alive(false);
                return false;
            }
        }
        false
    }

    /// Hand a received plan to the controller and note what became of it. A plan without
    /// steps is the planner's stop: nothing it finds walks from touchdown `first_step` on, so
    /// the controller drops its held steps from there ([`Controller::stop_at`]) and takes its
    /// capture step at that touchdown.
    fn deliver(&mut self, p: &PlanMsg, ctl: &mut Controller) {
        let log = &mut self.log;
        log.newest = log.newest.max(Some(p.based_on_impact));
        ctl.set_planner_answered(p.based_on_impact);
        let refused = if p.steps() == 0 {
            self.record.plans_received += 1;
            if ctl.stop_at(p.first_step) {
                tracing::warn!(
                    from = p.first_step,
                    reason = %p.continued_reason,
                    "the planner's stop: the held plan's steps from this touchdown on are dropped, the capture step is next"
                );
            }
            None
        } else {
            match ctl.set_plan(plan_from_msg(p)) {
                Ok(()) => {
                    self.record.plans_received += 1;
                    None
                }
                Err(e) => {
                    self.record.plans_rejected += 1;
                    tracing::warn!(reason = %e, "plan rejected by the controller");
                    Some(e.to_string())
                }
            }
        };
        log.made_from
            .insert(p.based_on_impact, (p.continued_reason.clone(), refused));
        if log.made_from.len() > 64 {
            log.made_from.pop_first();
        }
    }

    /// `robot/feedback`: what the tick read (`m`) and commanded (`force`), with the estimate's
    /// rates.
    pub fn publish_feedback(
        &mut self,
        ctl: &Controller,
        m: &Measurement,
        force: &[f64],
    ) -> Result<(), NetError> {
        let k = force.len();
        let mut fb = Feedback {
            position: m.encoders.clone(),
            velocity: ctl.estimate().dphi[..k].to_vec(),
            effort: force.to_vec(),
            imu_angle: m.imu_angle,
            imu_rate: m.imu_rate,
            contact: m.contact,
            ..Default::default()
        };
        self.feedback.publish(&mut fb, ns(m.t))
    }

    /// `robot/state`: the controller's estimate and mode at time `t`.
    pub fn publish_state(&mut self, ctl: &Controller, t: f64) -> Result<(), NetError> {
        let est = ctl.estimate();
        let walker = ctl.walker();
        let n = est.n;
        let hip = walker
            .chain()
            .joint(est.base, &est.phi[..n], walker.hip_joint());
        let mut st = RobotState {
            step: ctl.step_index(),
            time_in_step_s: ctl.time_in_step(),
            mode: match ctl.mode() {
                Mode::Walking => 0,
                Mode::SafeStop => 1,
                Mode::Stopped => 2,
            },
            stance_x: est.base[0],
            stance_z: est.base[1],
            hip_x: hip[0],
            hip_z: hip[1],
            phi: est.phi[..n].to_vec(),
            dphi: est.dphi[..n].to_vec(),
            energy_j: ctl.energy(),
            ..Default::default()
        };
        self.state.publish(&mut st, ns(t))
    }

    /// `robot/impact` of touchdown `step` with the post-impact state `x` and the step's
    /// controls `u` (touchdown 0, the start, has no [`Touchdown`]).
    pub fn publish_impact(
        &mut self,
        step: u64,
        x: &[f64],
        u: &[f64],
        source: StepSource,
        last_scan_seq: u64,
        t: f64,
    ) -> Result<(), NetError> {
        let mut imp = Impact {
            step,
            model: self.model.clone(),
            x: x.to_vec(),
            u: u.to_vec(),
            source: source_code(source),
            last_scan_seq,
            ..Default::default()
        };
        self.impact.publish(&mut imp, ns(t))
    }

    /// Note where touchdown `td`'s controls came from (and why, when not from a new plan),
    /// then publish its impact.
    pub fn touchdown(
        &mut self,
        td: &Touchdown,
        ground_stop: Option<&str>,
        last_scan_seq: u64,
        t: f64,
    ) -> Result<(), NetError> {
        self.record.step_sources.push(source_name(td.source).into());
        match td.source {
            StepSource::ContinuedPlan => {
                let reason = self.log.reason(td.step);
                tracing::info!(step = td.step, %reason, "continued plan");
                self.record.continued_plan_reasons.push(ContinuedStep {
                    step: td.step,
                    reason,
                });
            }
            StepSource::CaptureStep if self.record.stop_reason.is_none() => {
                let alive = self.planner.alive();
                self.record.stop_reason = Some(match ground_stop {
                    Some(why) if alive => {
                        let last = td.step.saturating_sub(1);
                        tracing::warn!(step = td.step, %why, "the planner has not answered touchdown {last} and the next step of its last plan is not on mapped ground: the capture step");
                        format!("the planner has not answered touchdown {last} (a late plan, or the link is down); {why}")
                    }
                    Some(why) => {
                        tracing::warn!(step = td.step, %why, "the planner is gone and the next step of its last plan is not on mapped ground: the capture step");
                        format!("the planner is gone; {why}")
                    }
                    None if alive => self.log.reason(td.step),
                    None => "the planner is gone".into(),
                });
            }
            _ => {}
        }
        self.publish_impact(td.step, &td.x, &td.u, td.source, last_scan_seq, t)
    }
}

impl RobotTopics {
    /// Why the walker stood without a capture step (see [`stood_reason`]), from what the robot
    /// knows of the plans now.
    pub fn stood_reason(&self, n: u64) -> String {
        stood_reason(&self.log, &self.record, n)
    }
}

/// Why the walker stood without a capture step: the physics' stand (it fell back into double
/// support in the swing after touchdown `n`, or at that touchdown's impact) on controls the
/// controller took from a plan, so no stop reason was recorded. Says where those controls came
/// from and what the planner said of the step under way in its plan made from touchdown `n`
/// (its prediction of touchdown n + 1 from the measured state), when that plan has arrived.
fn stood_reason(log: &PlanLog, record: &PlanRecord, n: u64) -> String {
    // touchdown 0 is the start: step_sources[i] is touchdown i + 1's
    let source = usize::try_from(n)
        .ok()
        .and_then(|n| n.checked_sub(1))
        .and_then(|i| record.step_sources.get(i))
        .map_or("nominal", String::as_str);
    let planned = match source {
        "plan" => format!(" (the plan made from touchdown {})", n.saturating_sub(1)),
        "continued_plan" => " (an older plan: see continued_plan_reasons)".to_string(),
        _ => String::new(),
    };
    let planner = match log.made_from.get(&n) {
        Some((why, _)) if !why.is_empty() => format!("the planner, from touchdown {n}: {why}"),
        Some(_) => format!(
            "the planner's prediction from touchdown {n} walked (it sent a new plan for \
             touchdown {}): the robot's step is not the predicted one",
            n + 1
        ),
        None => format!("no plan made from touchdown {n} had arrived"),
    };
    format!(
        "the walker fell back into double support after touchdown {n}, on {source} controls\
         {planned}, with no capture step; {planner}"
    )
}

/// A network error as the loop's ending.
pub fn network(e: NetError) -> Stop {
    Stop {
        ending: Ending::Network,
        reason: e.to_string(),
    }
}

/// `footfall-bridge`'s hooks on any hardware: plans and liveliness before every controller
/// tick and before each touchdown, feedback every tick, state every `state_every` ticks, the
/// impact at each touchdown.
pub struct BridgeHooks {
    pub topics: RobotTopics,
    pub state_every: u64,
    /// Whether the planner's liveliness is the controller's: off, the controller is always told
    /// the planner is up, so without plans it walks its nominal gait (bring-up, benchmarks).
    pub watch_planner: bool,
    ticks: u64,
}

impl BridgeHooks {
    pub fn new(topics: RobotTopics, state_every: u64) -> BridgeHooks {
        BridgeHooks {
            topics,
            state_every: state_every.max(1),
            watch_planner: true,
            ticks: 0,
        }
    }

    fn take_plans(&mut self, ctl: &mut Controller) {
        self.topics.take_plans(ctl);
        if !self.watch_planner {
            ctl.set_planner_alive(true);
        }
    }
}

impl<H: ?Sized> Hooks<H> for BridgeHooks {
    fn before_tick(&mut self, _hw: &mut H, ctl: &mut Controller) -> Result<(), Stop> {
        self.take_plans(ctl);
        Ok(())
    }

    fn after_control(
        &mut self,
        _hw: &mut H,
        ctl: &Controller,
        m: &Measurement,
        force: &[f64],
    ) -> Result<(), Stop> {
        self.topics
            .publish_feedback(ctl, m, force)
            .map_err(network)?;
        if self.ticks.is_multiple_of(self.state_every) {
            self.topics.publish_state(ctl, m.t).map_err(network)?;
        }
        self.ticks += 1;
        Ok(())
    }

    fn before_touchdown(
        &mut self,
        _hw: &mut H,
        ctl: &mut Controller,
        _m: &Measurement,
    ) -> Result<(), Stop> {
        self.take_plans(ctl);
        Ok(())
    }

    fn after_touchdown(
        &mut self,
        _hw: &mut H,
        ctl: &Controller,
        m: &Measurement,
        td: &Touchdown,
    ) -> Result<(), Stop> {
        self.topics
            .touchdown(td, ctl.ground_stop(), 0, m.t)
            .map_err(network)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stand_without_a_capture_step_says_where_its_controls_came_from_and_what_the_planner_said()
    {
        let mut log = PlanLog::default();
        let record = PlanRecord {
            step_sources: vec!["plan".into(), "plan".into(), "continued_plan".into()],
            ..PlanRecord::default()
        };
        // no plan from touchdown 2 yet
        let r = stood_reason(&log, &record, 2);
        assert!(
            r.contains("after touchdown 2, on plan controls (the plan made from touchdown 1)"),
            "{r}"
        );
        assert!(
            r.contains("no plan made from touchdown 2 had arrived"),
            "{r}"
        );
        // the planner's stop: its reason is carried
        log.made_from.insert(
            2,
            (
                "planning failed (the walker fell: the swing foot fell into a gap): stop".into(),
                None,
            ),
        );
        let r = stood_reason(&log, &record, 2);
        assert!(
            r.contains("the planner, from touchdown 2: planning failed (the walker fell"),
            "{r}"
        );
        // a fresh plan: the prediction walked
        log.made_from.insert(3, (String::new(), None));
        let r = stood_reason(&log, &record, 3);
        assert!(
            r.contains("on continued_plan controls (an older plan"),
            "{r}"
        );
        assert!(r.contains("prediction from touchdown 3 walked"), "{r}");
        assert!(!r.is_empty());
    }
}
