//! The planner node: once per step, from the latest touchdown and terrain map, plan the next N
//! steps (footholds, motion, gains) with the `footfall-planner` library and publish `plan` and
//! `planner/status`.
//!
//! The node has the shape every footfall node has:
//! - [`PlannerConfig`]: its public serde configuration, `Default` the one source of defaults;
//! - [`PlannerNode::on_impact`]: the pure step from a touchdown and the map made before it to the
//!   `plan` and `planner/status` messages, tested without a network, and used by
//!   `footfall replay --check-planner` to recompute a recorded session's plans bit for bit;
//! - [`run`]: the zenoh loop around it, until `stop` is set.

pub mod convert;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use footfall_model::actuator::FiveLinkSpec;
use footfall_model::gait::starting_gait_of;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{ModelKind, Walker};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{NetError, Node};
use footfall_msgs::node::NodeConfig;
use footfall_msgs::{Clock, Impact, PlanMsg, PlannerStatus, TerrainCost, TerrainMap, Topic};
use footfall_planner::foothold_problem::FootholdSettings;
use footfall_planner::mpc::{Deadline, Mpc, MpcSettings, ReplanTiming};
use footfall_planner::Bounds;
use serde::{Deserialize, Serialize};

pub use convert::{perceived, plan_msg, MapHistory};

/// The planner node's configuration (a JSON5 file; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Model to plan for: `cgw` or `five-link`.
    pub model: String,
    /// Slope of the nominal gait and of the prior ground where nothing is mapped, rad.
    pub slope: f64,
    /// Horizon N, steps.
    pub steps: usize,
    /// SLQ iterations of the first plan at most.
    pub max_iterations: usize,
    /// SLQ iterations of each replan while walking at most, in both clocks (so that a real-time
    /// replan is the lockstep one when its iterations fit the deadline); `null`: the model's
    /// default (`footfall_planner::mpc::default_replan_iterations`: 6 for the 5-link, none
    /// but `max_iterations` for the CGW).
    pub replan_iterations: Option<usize>,
    /// Gaps are planned this much wider on each side, m.
    pub gap_margin_m: f64,
    /// Realtime: the replan's deadline, from the touchdown's arrival, as a fraction of the
    /// predicted duration of the step under way (the plan is for the touchdown that ends it).
    pub deadline_fraction: f64,
    /// Realtime: the energy-method seeder gives up this many deadlines after the solve starts
    /// (2.5 at the default deadline: about two step periods; past 0.4 of the deadline it goes
    /// on in the background); `null`: it searches up to its evaluation budget however long
    /// that takes.
    pub seed_time_limit: Option<f64>,
    /// Realtime: a seed search still running at 0.4 of the deadline goes on in the background
    /// while the robot keeps its plan (`footfall_planner::mpc::MpcSettings::seed_in_background`;
    /// off: the plan waits for the search and may miss its deadline).
    pub seed_in_background: bool,
    /// Check the first step's feedback gains at touchdowns off the prediction and scale them
    /// down where they make the walker fall (`footfall_planner::mpc::first_step_gain_check`;
    /// the CGW's; the 5-link's are not checked).
    pub gain_check: bool,
    /// Warm starts reuse the previous plan's Jacobians of steps that start within this of where
    /// they were computed (section coordinates; controls relative; 0: only at the very point);
    /// `null`: the model's default (`footfall_planner::mpc::default_reuse_tol`).
    pub reuse_tol: Option<f64>,
    /// A warm-started replan stops when its next full step is predicted to gain less than this
    /// fraction of the cost; the next replan goes on from it (0: iterate to the cold solve's
    /// tolerances; `null`: the model's default, `footfall_planner::mpc::default_warm_tol`:
    /// 1e-3).
    pub warm_tol: Option<f64>,
    /// Threads that linearize each SLQ iteration's steps (`footfall_planner::slq::SlqOptions::
    /// threads`); the plan is the same bit for bit with any number. 1: the planner's own thread.
    pub threads: usize,
    pub clock: Clock,
    /// Lockstep: how long to wait for the map a touchdown needs (of exactly the scans published
    /// before it), s.
    pub map_wait_s: f64,
    /// Real time: how long to wait for that map, s, counted in the deadline; then the newest map
    /// is planned on. Perception publishes a map a few milliseconds after each scan, so in the
    /// common case a real-time replan plans on the lockstep one's map.
    pub realtime_map_wait_s: f64,
    /// The 5-link's actuators and inertias: the robot's (`footfall sim` gives the planner the
    /// simulated robot's).
    pub five_link: FiveLinkSpec,
    pub net: NetConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            model: "cgw".into(),
            slope: 0.0,
            steps: 5,
            max_iterations: 20,
            replan_iterations: None,
            gap_margin_m: 0.05,
            deadline_fraction: 0.75,
            seed_time_limit: MpcSettings::default().seed_time_limit,
            seed_in_background: MpcSettings::default().seed_in_background,
            gain_check: MpcSettings::default().gain_check,
            reuse_tol: None,
            warm_tol: None,
            threads: 1,
            clock: Clock::Lockstep,
            map_wait_s: 10.0,
            realtime_map_wait_s: 0.02,
            five_link: FiveLinkSpec::default(),
            net: NetConfig::default(),
        }
    }
}

impl NodeConfig for PlannerConfig {
    fn net_mut(&mut self) -> &mut NetConfig {
        &mut self.net
    }
    fn set_clock(&mut self, clock: Clock) {
        self.clock = clock;
    }
}

/// Why the planner node could not start or went down.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("planner config: model `{0}`: {1}")]
    Model(String, String),
    #[error("the planner node plans for cgw or five-link, not {0}")]
    Unsupported(&'static str),
    #[error("no nominal gait for {model}")]
    Gait {
        model: &'static str,
        #[source]
        source: footfall_model::ModelError,
    },
    #[error(transparent)]
    Net(#[from] NetError),
}

/// What one planning cycle produced.
#[derive(Debug, Clone)]
pub struct Cycle {
    /// The plan message to publish. One without steps (status `stop`) when nothing walks in the
    /// planner's model or planning failed: the robot stops instead of executing a falling seed.
    pub plan: Option<PlanMsg>,
    pub status: PlannerStatus,
    /// Where the replan's time went (none when planning failed).
    pub timing: Option<ReplanTiming>,
}

/// The planner's state between touchdowns: the receding-horizon optimizer and its settings.
pub struct PlannerNode {
    cfg: PlannerConfig,
    kind: ModelKind,
    mpc: Mpc,
    bounds: Bounds,
    period_s: f64,
}

impl PlannerNode {
    /// The planner for `cfg.model`, warm on its nominal gait.
    pub fn new(cfg: PlannerConfig) -> Result<PlannerNode, NodeError> {
        let kind: ModelKind = cfg
            .model
            .parse()
            .map_err(|e: String| NodeError::Model(cfg.model.clone(), e))?;
        if kind == ModelKind::Nip {
            return Err(NodeError::Unsupported(kind.name()));
        }
        let (walker, gait) =
            starting_gait_of(kind, cfg.slope, &Settings::default(), &cfg.five_link).map_err(
                |source| NodeError::Gait {
                    model: kind.name(),
                    source,
                },
            )?;
        let period_s = gait.period_s;
        let bounds = FootholdSettings::for_mpc(kind, 1, 0.0).bounds;
        let mpc = Mpc::new(
            walker,
            gait,
            MpcSettings {
                steps: cfg.steps,
                method: JacobianMethod::Analytic,
                max_iterations: cfg.max_iterations,
                replan_iterations: cfg.replan_iterations,
                gap_margin_m: cfg.gap_margin_m,
                warm_start: true,
                reuse_tol: cfg.reuse_tol,
                warm_tol: cfg.warm_tol,
                budget_seeder: false,
                seed_time_limit: cfg.seed_time_limit,
                seed_in_background: cfg.seed_in_background,
                gain_check: cfg.gain_check,
                threads: cfg.threads,
            },
        );
        Ok(PlannerNode {
            cfg,
            kind,
            mpc,
            bounds,
            period_s,
        })
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// The nominal gait's step period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The deadline of the replan from touchdown `step`, received at `since`: none in lockstep,
    /// `deadline_fraction` of the step under way in real time, except from touchdown 0, the
    /// start, for which the robot waits (the simulated robot in both clocks).
    pub fn deadline(&self, step: u64, since: Instant) -> Option<Deadline> {
        (self.cfg.clock == Clock::Realtime && step > 0).then_some(Deadline::OfStep {
            since,
            fraction: self.cfg.deadline_fraction,
        })
    }

    /// One planning cycle: from touchdown `impact` and the map and cost to plan on (none: the
    /// prior ground), the `plan` and `planner/status` messages. `warnings` are carried into the
    /// status. Deterministic in lockstep; in real time the solve stops at [`Self::deadline`]
    /// after now.
    pub fn on_impact(
        &mut self,
        impact: &Impact,
        map: Option<&TerrainMap>,
        cost: Option<&TerrainCost>,
        warnings: Vec<String>,
    ) -> Cycle {
        self.on_impact_since(impact, map, cost, warnings, Instant::now())
    }

    /// [`Self::on_impact`] with the deadline (and the reported solve time) counted from
    /// `started`, the impact's arrival: what the node spent waiting for its map counts.
    pub fn on_impact_since(
        &mut self,
        impact: &Impact,
        map: Option<&TerrainMap>,
        cost: Option<&TerrainCost>,
        mut warnings: Vec<String>,
        started: Instant,
    ) -> Cycle {
        let (terrain, cloud) = perceived(map, cost, self.cfg.slope, &mut warnings);
        let deadline = self.deadline(impact.step, started);
        let on_terrain = self.mpc.walker().on(terrain.clone());
        // the robot's touchdown is in its odometry frame, the map in SLAM's: plan in the map's
        // (so a correction of the pose moves the plan, not the robot) and send the plan back
        // in the robot's frame
        let shift = map.map_or(0.0, TerrainMap::odom_to_map_x);
        let mut x = impact.x.clone();
        if let Some(x0) = x.first_mut() {
            *x0 += shift;
        }
        if let Some(e) = self.mpc.touchdown_error(impact.step, &x) {
            tracing::info!(
                step = impact.step,
                touchdown_error = e,
                "the measured touchdown against the prediction planned from"
            );
        }
        let result = self
            .mpc
            .replan(impact.step, &x, &impact.u, terrain, &cloud, deadline);
        let solve = started.elapsed().as_secs_f64();
        let deadline_s = result
            .as_ref()
            .ok()
            .and_then(|r| r.timing.deadline)
            .map_or(0.0, |d| d.saturating_duration_since(started).as_secs_f64());
        let mut status = PlannerStatus {
            step: impact.step,
            solve_time_s: solve,
            deadline_s,
            // a replan that failed before its deadline was set (the step under way falls in
            // the prediction: the robot is stopping) missed nothing
            deadline_missed: deadline.is_some() && deadline_s > 0.0 && solve > deadline_s,
            ..Default::default()
        };
        let timing = result.as_ref().ok().map(|r| r.timing.clone());
        let plan = match result {
            Ok(r) => {
                warnings.extend(r.warnings.iter().cloned());
                let mut msg = plan_msg(&r, &on_terrain, impact.step, &self.bounds, solve);
                to_robot_frame(&mut msg, shift);
                status.iterations = msg.iterations;
                status.cost = msg.cost;
                status.status = msg.status.clone();
                status.continued_reason = msg.continued_reason.clone();
                Some(msg)
            }
            Err(e) => {
                // no steps: the robot takes its capture step rather than wait for a plan
                status.status = "failed".into();
                warnings.push(format!("no plan: {e}"));
                status.continued_reason = format!("planning failed ({e}): stop");
                Some(PlanMsg {
                    first_step: impact.step + 1,
                    based_on_impact: impact.step,
                    nx: self.mpc.walker().nx() as u32,
                    nu: self.mpc.walker().nu() as u32,
                    u_min: self.bounds.lower.iter().copied().collect(),
                    u_max: self.bounds.upper.iter().copied().collect(),
                    solve_time_s: solve,
                    status: "stop".into(),
                    continued_reason: status.continued_reason.clone(),
                    ..Default::default()
                })
            }
        };
        status.warnings = warnings;
        Cycle {
            plan,
            status,
            timing,
        }
    }
}

/// Move a plan made in the map's frame into the robot's odometry frame: `shift` (the map's
/// [`TerrainMap::odom_to_map_x`]) off every step's stance-foot position x*_n[0] and foothold.
pub fn to_robot_frame(msg: &mut PlanMsg, shift: f64) {
    if shift == 0.0 {
        return;
    }
    let nx = msg.nx as usize;
    if nx > 0 {
        for x in msg.x.chunks_mut(nx) {
            x[0] -= shift;
        }
    }
    for f in &mut msg.footholds {
        *f -= shift;
    }
}

/// Run the planner node until `stop` is set.
pub fn run(cfg: &PlannerConfig, stop: &AtomicBool) -> Result<(), NodeError> {
    let mut planner = PlannerNode::new(cfg.clone())?;
    let lockstep = cfg.clock == Clock::Lockstep;
    let mut node = Node::open("planner", &cfg.net)?;
    let sub_impact = node.subscriber::<Impact>(Topic::Impact)?;
    let sub_map = node.subscriber::<TerrainMap>(Topic::Map)?;
    let sub_cost = node.subscriber::<TerrainCost>(Topic::Cost)?;
    let mut pub_plan = node.publisher::<PlanMsg>(Topic::Plan)?;
    let mut pub_status = node.publisher::<PlannerStatus>(Topic::PlannerStatus)?;
    node.announce_config(cfg)?;
    node.declare_ready()?;
    let mut maps = MapHistory::default();
    tracing::info!(
        model = planner.kind().name(),
        clock = %cfg.clock,
        steps = cfg.steps,
        "planner up"
    );
    while !stop.load(Ordering::Relaxed) {
        let Some(first) = sub_impact.recv_timeout(Duration::from_millis(100)) else {
            maps.pull(sub_map.drain(), sub_cost.drain());
            continue;
        };
        // the newest impact only: an older one is already history
        let impact = sub_impact.latest().unwrap_or(first);
        if impact.model != planner.kind().name() {
            tracing::warn!(model = %impact.model, "impact from another model ignored");
            continue;
        }
        maps.pull(sub_map.drain(), sub_cost.drain());
        let received = Instant::now();
        let mut warnings = Vec::new();
        // the map made from exactly the scans published before this touchdown, so that the plan
        // does not depend on how far perception has got since: lockstep waits for it, real time
        // a bounded moment inside its deadline
        let want = impact.last_scan_seq;
        let wait_s = if lockstep {
            cfg.map_wait_s
        } else {
            cfg.realtime_map_wait_s
        };
        let end = received + Duration::from_secs_f64(wait_s.max(0.0));
        while maps.exact(want).is_none() && Instant::now() < end {
            std::thread::sleep(Duration::from_millis(1));
            maps.pull(sub_map.drain(), sub_cost.drain());
        }
        let (map, cost) = match maps.exact(want) {
            Some((m, c)) => (Some(m.clone()), Some(c.clone())),
            None => {
                let newest = maps.map.back().map_or_else(
                    || "none yet: the prior ground".to_string(),
                    |m| format!("that of scan {}", m.last_scan_seq),
                );
                warnings.push(format!(
                    "no map of scan {want} after {wait_s:.3} s; planning on the newest ({newest})"
                ));
                (maps.map.back().cloned(), maps.cost.back().cloned())
            }
        };
        let Cycle {
            plan,
            mut status,
            timing,
        } = planner.on_impact_since(&impact, map.as_ref(), cost.as_ref(), warnings, received);
        match plan {
            Some(mut msg) => {
                pub_plan.publish(&mut msg, impact.header.stamp_ns)?;
                tracing::info!(
                    step = impact.step,
                    first = msg.first_step,
                    iterations = msg.iterations,
                    solve_ms = status.solve_time_s * 1e3,
                    status = %msg.status,
                    "plan"
                );
                if let Some(t) = &timing {
                    tracing::info!(
                        step = impact.step,
                        predict_ms = t.predict_s * 1e3,
                        seed_ms = t.seed_s * 1e3,
                        seed_rollouts = t.seed_rollouts,
                        seed_budget = t.seed_budget,
                        slq_ms = t.solve_s * 1e3,
                        reused = t.reused_linearizations,
                        same_ground = t.same_ground_steps,
                        prediction_error = t.prediction_error.unwrap_or(f64::NAN),
                        gain_scale = t.gain_check.as_ref().map_or(f64::NAN, |g| g.scale),
                        gain_falls = t.gain_check.as_ref().map_or(0, |g| g.falls_at_full_gain),
                        deadline_ms = status.deadline_s * 1e3,
                        seed_pending = t.seed_pending,
                        seed_from = t.seed_from_background.map_or(-1, |f| f as i64),
                        "replan timing"
                    );
                }
            }
            None => tracing::warn!(step = impact.step, "planning failed"),
        }
        for w in &status.warnings {
            tracing::warn!(step = impact.step, "{w}");
        }
        pub_status.publish(&mut status, impact.header.stamp_ns)?;
    }
    tracing::info!(
        impacts = sub_impact.received(),
        invalid_impacts = sub_impact.invalid(),
        invalid_maps = sub_map.invalid(),
        invalid_costs = sub_cost.invalid(),
        "planner stopping"
    );
    node.close()?;
    Ok(())
}
