//! Receding-horizon planning, once per step (thesis 6.2, Fig 6.6).
//!
//! At touchdown n the robot reports the section state it measured, x_n, and the controls it
//! executed, u_n. The plan for the steps after the next touchdown is made while the robot swings:
//!
//! 1. predict the next touchdown x_{n+1} = P(x_n, u_n) on the terrain as perceived now;
//! 2. stitch the seed: the previous plan's controls for the steps it still covers, then seed
//!    controls for the steps beyond it (the gait's, or the energy method's when it finds them);
//! 3. SLQ over N steps from x_{n+1}, within a deadline: past it the best iterate is returned;
//!    a seed that SLQ cannot improve is returned as it is. Something is always returned.
//! 4. for the CGW, the first step's feedback gains K_0 at touchdowns a few millimetres and
//!    hundredths of a rad/s off x*_{n+1} ([`first_step_gain_check`]): gains that make the
//!    walker fall there, where smaller ones do not, are scaled down before the plan is sent.
//! 5. for the plan message and the report: how each planned touchdown was placed
//!    ([`Placement`]: by the energy method in the replan that first planned the step landing
//!    there, kept since as the prefix, or by the gait's fallback) and the curve of capture at it
//!    as an energy ([`capture_energy`] at x*_i under u*_i).
//!
//! The replan is warm when the previous plan still applies (it was made for the touchdowns
//! from n on and its remaining steps seed this one, over ground perceived the same): SLQ then
//! reuses that plan's A_n, B_n for the steps that start within [`MpcSettings::reuse_tol`] of
//! where they were computed ([`slq::solve_seeded`]), and linearizes only the others (at least
//! the new last step), and stops once a further full step is predicted to gain less than
//! [`MpcSettings::warm_tol`] of its cost: the next replan goes on from this plan (a real-time
//! iteration), so the iterations a replan leaves are not lost. With a deadline the energy-method seeder gives up at
//! [`MpcSettings::seed_time_limit`] deadlines after the start; with [`MpcSettings::budget_seeder`]
//! it also gets an evaluation budget from the time left. With
//! [`MpcSettings::seed_in_background`] a real-time replan waits for its seed search
//! [`SEED_INLINE_SHARE`] of its deadline at most; a longer search goes on in the background
//! while the robot keeps its plan, and seeds the replan after it ends (`seeding`).
//!
//! No I/O: the planner node feeds it messages and publishes what it returns.

use std::time::{Duration, Instant};

use footfall_model::feedback::{feedback_law, FEEDBACK_LIMIT_FRACTION};
use footfall_model::gait::Gait;
use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::terrain::Terrain;
use footfall_model::{AnyWalker, ModelKind, Walker};
use nalgebra::DVector;

use crate::foothold_problem::{foothold_problem, slq_poincare, FootholdSettings};
use crate::seed::{capture_energy, SeedPhase, SeedSettings};
use crate::slq::{self, Bounds, SlqSolution, Status, WarmStart};
use crate::terrain_cost::CostCloud;
use crate::PlanError;

mod seeding;

pub use seeding::SEED_INLINE_SHARE;
use seeding::{Looked, Pending, SeedOutcome};

/// When a real-time replan must be done.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Deadline {
    /// At this instant.
    At(Instant),
    /// `fraction` of the predicted duration of the step under way after `since` (when its
    /// touchdown was received): the plan is for the touchdown that ends that step, so a long
    /// step leaves more time and a short one less.
    OfStep { since: Instant, fraction: f64 },
}

impl Deadline {
    /// The instant, for a step under way predicted to take `t_c` seconds.
    pub fn resolve(self, t_c: f64) -> Instant {
        match self {
            Deadline::At(d) => d,
            Deadline::OfStep { since, fraction } => {
                since + Duration::from_secs_f64((fraction * t_c).max(0.0))
            }
        }
    }
}

/// How the horizon is planned.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSettings {
    /// Horizon N, steps.
    pub steps: usize,
    pub method: JacobianMethod,
    /// SLQ iterations of the first plan (the robot waits for it) at most.
    pub max_iterations: usize,
    /// SLQ iterations of a replan while walking at most, in both clocks, so that a real-time
    /// replan whose iterations fit its deadline is the lockstep one; `None`:
    /// [`default_replan_iterations`]. Capped by `max_iterations`.
    pub replan_iterations: Option<usize>,
    /// Gaps are planned as this much wider on each side, m: footholds keep clear of the lips by
    /// more than the robot's execution error.
    pub gap_margin_m: f64,
    /// Warm start: reuse the previous plan's A_n, B_n where it still applies (see the module
    /// docs); `false`: every replan linearizes all N steps afresh.
    pub warm_start: bool,
    /// How far a step may start from where the previous plan's A, B were computed for a warm
    /// start to reuse them ([`slq::SlqOptions::reuse_tol`]); `None`: [`default_reuse_tol`].
    pub reuse_tol: Option<f64>,
    /// A warm-started replan is converged when its backward pass predicts less than this
    /// fraction of its cost to gain ([`slq::SlqOptions::warm_tol`]): the next replan goes on
    /// from its plan. 0: iterate as a cold solve does; `None`: [`default_warm_tol`].
    pub warm_tol: Option<f64>,
    /// With a deadline, give the energy-method seeder a budget of evaluations of P from the time
    /// left ([`SEED_SHARE_OF_DEADLINE`]), so that it cannot hold the plan back past the deadline.
    /// Off by default: on the 5-link's generated courses (BENCHMARKS.md, issue 12) the budget
    /// turned the seeder's long searches where a box comes into view into safe stops (fewer
    /// deadline misses, fewer crossings, as many falls).
    pub budget_seeder: bool,
    /// With a deadline d after the replan's start, the seeder's searches give up at this many
    /// d after the start (`None`: no limit but [`SeedSettings::max_rollouts`]). At the planner
    /// node's deadline of 0.75 of the step under way the default 2.5 is about two periods: a
    /// seed found later comes after the touchdowns it starts with, and the failing searches of
    /// the 5-link before a box, 2000 evaluations of P (about 3 s), left the robot 4-7
    /// touchdowns behind its planner (BENCHMARKS.md, stop 27). With
    /// [`MpcSettings::seed_in_background`] the limit holds for the background search. Lockstep
    /// plans have no deadline.
    pub seed_time_limit: Option<f64>,
    /// Real time: a seed search still running at [`SEED_INLINE_SHARE`] of the deadline goes on
    /// in the background and the replan keeps the previous plan (module `seeding`); off (the
    /// default), the replan waits for its search, up to [`MpcSettings::seed_time_limit`], and
    /// its plan may come after the deadline. Off because on this 2-core machine the 5-link's
    /// long searches (0.3-0.9 s, mostly failing ones before gaps) then end a step or two
    /// later than the late plan would have come, and real-time walks stood more often
    /// (BENCHMARKS.md, stop 30, 5-link seeds 1-100: 85 / 15 / 0 with it, 98 / 1 / 1 without);
    /// where the cores keep up (a laptop planning for the robot) it removes the seeder's
    /// deadline misses.
    pub seed_in_background: bool,
    /// Check the new plan's first step's feedback gains at touchdowns perturbed from the
    /// predicted one by [`gain_check_deltas`] (for the models that have them): where the
    /// feedback law falls in the physics and smaller gains fall less, K_0 is scaled down
    /// ([`first_step_gain_check`]).
    pub gain_check: bool,
    /// Threads that linearize SLQ's rollouts ([`slq::SlqOptions::threads`]; the plan is
    /// bit-identical for any number). 1: on the caller's thread.
    pub threads: usize,
}

/// How far the ground may differ between the previous plan's terrain and the one seen now, m,
/// for that plan's linearization of a step over it to be reused.
const SAME_GROUND_M: f64 = 2e-3;

/// SLQ stops this long before the replan's deadline: for what follows it here and in the
/// planner node (the gap check, the plan message) and the scheduler's jitter on a loaded machine.
const DEADLINE_MARGIN: Duration = Duration::from_millis(5);

/// With a deadline, the share of the time left that the seeder may take.
const SEED_SHARE_OF_DEADLINE: f64 = 0.4;

/// The seeder's budget never drops below this many evaluations of P: its candidates for one
/// new step with their lookahead (30 for the 5-link) and a few more; less only makes it fail.
const SEED_BUDGET_FLOOR: usize = 100;

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            steps: 5,
            method: JacobianMethod::Analytic,
            max_iterations: 20,
            replan_iterations: None,
            gap_margin_m: 0.05,
            warm_start: true,
            reuse_tol: None,
            warm_tol: None,
            budget_seeder: false,
            seed_time_limit: Some(2.5),
            seed_in_background: false,
            gain_check: true,
            threads: 1,
        }
    }
}

/// One receding-horizon update.
#[derive(Debug, Clone)]
pub struct Replan {
    /// Step `i` of `plan` is executed at touchdown `first_step + i`.
    pub first_step: u64,
    /// x*_0 is the predicted pre-impact state of touchdown `first_step`.
    pub plan: SlqSolution,
    /// How many of the seed's steps came from the previous plan.
    pub stitched_steps: usize,
    /// What the robot should know about this plan (a fallback seed, a stale map, ...).
    pub warnings: Vec<String>,
    /// `None` for a new plan starting at the next touchdown. Otherwise why not: `plan` is the
    /// previous plan kept (the robot continues it), or it has no steps at all (no plan walks in
    /// the planner's model: the robot stops rather than execute a seed that falls).
    pub continued_reason: Option<String>,
    /// Where the replan's time went and what it reused.
    pub timing: ReplanTiming,
    /// How each planned touchdown x*_0.. of `plan` was placed (one per state of `plan.x`).
    pub placement: Vec<Placement>,
    /// The curve of capture at each step's touchdown x*_i under its controls u*_i, as an
    /// energy ([`capture_energy`]; NaN where it has none), J: what the energy method keeps the
    /// touchdown's energy above. One per step of `plan`.
    pub capture_energy_j: Vec<f64>,
}

/// How a planned touchdown's foothold was placed: by the energy method's seeder (thesis 6.2,
/// Fig 6.6 (2)), in the replan that first planned the step that lands there (the later replans
/// keep it as their prefix and SLQ moves it), or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Placement {
    /// Not known: the touchdown under way of a first plan, or a step taken from a background
    /// search's own prefix.
    Unknown,
    /// The gait's controls seeded the step that lands there: the energy method found none (or
    /// did not run).
    Gait,
    /// The energy method chose the step that lands there, with what it did to the energy
    /// relative to the curve of equal energy (never [`SeedPhase::Prefix`]).
    EnergyMethod(SeedPhase),
}

/// The curve of capture at each step's touchdown x*_i under u*_i ([`capture_energy`], NaN where
/// it has none).
fn capture_energies<W: Walker>(w: &W, plan: &SlqSolution) -> Vec<f64> {
    plan.u
        .iter()
        .zip(&plan.x)
        .map(|(u, x)| capture_energy(w, x.as_slice(), u.as_slice()).unwrap_or(f64::NAN))
        .collect()
}

/// The default [`MpcSettings::reuse_tol`] of a model: how far (in section coordinates: m, rad,
/// rad/s) a step may start from where the previous plan's A, B were computed for the replan to
/// reuse them. Chosen where the replan stays within `planner/tests/mpc_warm.rs`'s tolerance of
/// the fresh linearization's (5 mm, 0.1 % of the cost) for the CGW (at 0.1, driven by its toe
/// impulses, it took more iterations and ended elsewhere). For the 5-link, 0 (reuse only at the
/// exact point): with 0.1 or 0.02 a replan agreed with the fresh one within 1e-6 m in
/// `mpc_warm.rs`, but over a 12-step walk on flat ground (`deploy/tests/stack.rs`) the plans
/// drifted to steps 4 % longer than the gait's (0.377 m against 0.362 m; 0.367 m without reuse):
/// SLQ converging on reused A, B stops where they say, not at the optimum of the exact map.
pub fn default_reuse_tol(kind: ModelKind) -> f64 {
    match kind {
        ModelKind::FiveLink => 0.0,
        ModelKind::Cgw | ModelKind::Nip => 0.02,
    }
}

/// The default [`MpcSettings::replan_iterations`] of a model. The 5-link's 6: in real time its
/// replans iterate about 13 ms each ([`crate::foothold_problem::FIVE_LINK_SLQ_RTOL`]; 30 ms on
/// a loaded machine) against a deadline of about 340 ms, and without a cap the deadline cut the
/// 16 % of the lockstep replans that took 9-20 iterations (those where a newly seen obstacle
/// reseeds the plan), each a walk parting from lockstep's. The next replan goes on from the
/// capped plan. With it and SLQ at 1e-7, generated courses 1-100 are crossed 98 times in
/// lockstep (99 before) and in real time (98 of the walks footstep for footstep the lockstep
/// ones, against 21 of 50 before; BENCHMARKS.md, stop 36). The
/// CGW and the NIP: uncapped (20, `max_iterations`); the CGW's real-time walks already keep
/// their lockstep footholds.
pub fn default_replan_iterations(kind: ModelKind) -> Option<usize> {
    match kind {
        ModelKind::FiveLink => Some(FIVE_LINK_REPLAN_ITERATIONS),
        ModelKind::Cgw | ModelKind::Nip => None,
    }
}

/// [`default_replan_iterations`] of the 5-link.
pub const FIVE_LINK_REPLAN_ITERATIONS: usize = 6;

/// The default [`MpcSettings::warm_tol`] of a model: 1e-3 for every model. The CGW's takes its warm
/// replan from 4 iterations to 1 (2.5 % of a step to 0.74 %) with its lockstep campaigns
/// unchanged (200 courses: 197 / 3 / 0 against 197 / 2 / 1). The 5-link kept the cold rule
/// while its seed searches made real-time walks stand (stop 32); with the searches at
/// [`crate::seed::FIVE_LINK_SEED_RTOL`] its real-time walks on seeds 1-50 keep lockstep's
/// footholds within 1 cm in 21 walks against 7 with the cold rule, plans p50 117 ms against
/// 172, 49 / 1 / 0 either way, lockstep 49 / 1 / 0 against 50 / 0 / 0 (BENCHMARKS.md, stop 35).
pub fn default_warm_tol(_kind: ModelKind) -> f64 {
    slq::SlqOptions::default().warm_tol
}

/// Where a replan's time went.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplanTiming {
    /// Predicting the next touchdown, s.
    pub predict_s: f64,
    /// Stitching and checking the seed (the energy method), s.
    pub seed_s: f64,
    /// Evaluations of P the seeder spent on new steps, and its budget.
    pub seed_rollouts: usize,
    pub seed_budget: usize,
    /// SLQ, s.
    pub solve_s: f64,
    /// Steps of the seed's rollout that reused the previous plan's A, B (0: a cold start).
    pub reused_linearizations: usize,
    /// max |x_{n+1} - x*_1| over the section coordinates: the predicted next touchdown against
    /// the previous plan's (`None` without a previous plan for it).
    pub prediction_error: Option<f64>,
    /// Leading steps over ground perceived as the previous plan saw it (those may reuse).
    pub same_ground_steps: usize,
    /// The first step's feedback-gain check ([`first_step_gain_check`]), when it ran.
    pub gain_check: Option<GainCheck>,
    /// Real time: the replan's deadline.
    pub deadline: Option<Instant>,
    /// Real time: a seed search was left running in the background (this replan's, or an
    /// earlier one's still going); the previous plan was kept.
    pub seed_pending: bool,
    /// The prefix came from the seed a background search started at this touchdown found.
    pub seed_from_background: Option<u64>,
}

impl Replan {
    /// Foothold x of the touching foot at each planned touchdown (x_stance + step).
    pub fn footholds(&self) -> Vec<f64> {
        self.plan
            .x
            .iter()
            .take(self.plan.u.len())
            .map(|x| x[0] + x[1])
            .collect()
    }
}

/// The planner's state between steps: the walker, its gait and the last plan.
pub struct Mpc {
    walker: AnyWalker,
    gait: Gait,
    settings: MpcSettings,
    last: Option<(u64, SlqSolution)>,
    /// How each touchdown of the last plan was placed (one per state of its `x`).
    last_placed: Vec<Placement>,
    /// The terrain the last plan was made on (gaps widened).
    last_terrain: Option<Terrain>,
    data: StepData,
    /// The control bounds the robot clips the executed controls to.
    bounds: Bounds,
    /// The last replan's prediction of the touchdown under way: (its index, x).
    predicted: Option<(u64, Vec<f64>)>,
    /// Real time: a seed search that outlived its replan's wait (module `seeding`).
    pending: Option<Pending>,
}

impl Mpc {
    /// SLQ's iteration limit for the plan about to be made: [`MpcSettings::max_iterations`] for
    /// the first, [`MpcSettings::replan_iterations`] once there is a plan being walked.
    fn iterations_now(&self) -> usize {
        let cap = self
            .settings
            .replan_iterations
            .or_else(|| default_replan_iterations(self.walker.kind()));
        match (&self.last, cap) {
            (Some(_), Some(cap)) => cap.min(self.settings.max_iterations),
            _ => self.settings.max_iterations,
        }
    }

    pub fn new(walker: AnyWalker, gait: Gait, settings: MpcSettings) -> Mpc {
        let data = StepData::new(&walker);
        let bounds = FootholdSettings::for_mpc(walker.kind(), 1, 0.0).bounds;
        Mpc {
            bounds,
            predicted: None,
            pending: None,
            walker,
            gait,
            settings,
            last: None,
            last_placed: Vec::new(),
            last_terrain: None,
            data,
        }
    }

    pub fn walker(&self) -> &AnyWalker {
        &self.walker
    }

    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// max |x_n - x̂_n| over the section coordinates: the measured touchdown `n` against the
    /// prediction of it the last replan started from (`None` without one for `n`). Large where
    /// the robot's step was not the one planned.
    pub fn touchdown_error(&self, n: u64, x_n: &[f64]) -> Option<f64> {
        let (m, x) = self.predicted.as_ref()?;
        (*m == n && x.len() == x_n.len()).then(|| {
            x.iter()
                .zip(x_n)
                .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()))
        })
    }

    /// The last plan and the touchdown its step 0 is for.
    pub fn last(&self) -> Option<&(u64, SlqSolution)> {
        self.last.as_ref()
    }

    /// Real time: the touchdown whose replan left a seed search running in the background, if
    /// one was left and the replan after it has not yet looked.
    pub fn seed_search_pending(&self) -> Option<u64> {
        self.pending.as_ref().map(|p| p.first)
    }

    /// Wait at most `timeout` for a seed search left in the background to end; whether none
    /// is left running.
    pub fn wait_for_seed_search(&mut self, timeout: Duration) -> bool {
        self.pending.as_mut().is_none_or(|p| p.wait(timeout))
    }

    /// Plan touchdowns n+1 .. n+N from touchdown n's measured state `x_n` and executed `u_n`,
    /// over the perceived `terrain` and its `cloud`; in real time by `deadline` (lockstep: none).
    pub fn replan(
        &mut self,
        n: u64,
        x_n: &[f64],
        u_n: &[f64],
        terrain: Terrain,
        cloud: &CostCloud,
        deadline: Option<Deadline>,
    ) -> Result<Replan, PlanError> {
        let started = Instant::now();
        let mut timing = ReplanTiming::default();
        // the step under way is predicted by the physics; the plan keeps the planning margins
        let physical = self.walker.with_planning_margins(false).on(terrain.clone());
        let widened = widen_gaps(terrain, self.settings.gap_margin_m);
        let mut warnings = Vec::new();
        // 1. the next touchdown, on the terrain as it is, at SLQ's integrator tolerance: where
        //    the robot lands where the previous plan said, its x* is this prediction bit for bit
        step(
            &physical,
            &mut self.data,
            x_n,
            u_n,
            None,
            &slq_poincare(self.walker.kind()),
        )?;
        let x1 = DVector::from_column_slice(&self.data.x_next);
        self.predicted = Some((n + 1, self.data.x_next.clone()));
        let deadline = deadline.map(|d| d.resolve(self.data.t_c));
        timing.deadline = deadline;
        // the stance foot and the touchdown under way are where they are: the gaps' widening
        // stops short of them (a foot that landed within the margin of a lip would otherwise
        // leave the planner no state to plan from, and the robot on its stale plan)
        let committed = [x1[0], x1[0] + x1[1]];
        let walker = self.walker.with_planning_margins(true).on(clear_of(
            widened,
            &physical.terrain().gaps,
            &committed,
        ));
        let nu = walker.nu();
        let one_step = started.elapsed();
        timing.predict_s = one_step.as_secs_f64();
        let seeding = Instant::now();
        // 2. the stitched seed: the previous plan's remaining controls, then the energy method
        //    (6.2) for the steps beyond it, over the terrain as perceived now
        let n_steps = self.settings.steps;
        let first = n + 1;
        let mut prefix: Vec<Vec<f64>> = Vec::new();
        // how the touchdowns the prefix's controls lead to were placed, and the one under way
        let mut prefix_placed: Vec<Placement> = Vec::new();
        let mut first_placed = Placement::Unknown;
        if let Some((f, prev)) = &self.last {
            if *f <= first {
                let skip = (first - f) as usize;
                first_placed = self
                    .last_placed
                    .get(skip)
                    .copied()
                    .unwrap_or(Placement::Unknown);
            }
            if *f <= first && !matches!(prev.status, Status::Infeasible(_)) {
                let skip = (first - f) as usize;
                prefix.extend(
                    prev.u
                        .iter()
                        .skip(skip)
                        .take(n_steps.saturating_sub(1))
                        .map(|u| u.as_slice().to_vec()),
                );
                prefix_placed.extend((0..prefix.len()).map(|j| {
                    self.last_placed
                        .get(skip + j + 1)
                        .copied()
                        .unwrap_or(Placement::Unknown)
                }));
            }
        }
        let nominal = DVector::from_column_slice(&self.gait.u);
        let mut ss = SeedSettings::for_gait(&walker, &self.gait);
        let full_budget = ss.max_rollouts;
        if let Some(d) = deadline.filter(|_| self.settings.budget_seeder) {
            ss.max_rollouts = seed_budget(d, one_step, full_budget);
        }
        if let (Some(d), Some(limit)) = (deadline, self.settings.seed_time_limit) {
            ss.deadline = Some(started + d.saturating_duration_since(started).mul_f64(limit));
        }
        let x1s = x1.as_slice().to_vec();
        let rebudget = deadline
            .filter(|_| self.settings.budget_seeder)
            .map(|d| (d, one_step, full_budget));
        // real time: a search that outlived an earlier replan's wait, if it has ended, gives
        // this horizon its prefix (the steps lockstep's seed would have had); while it runs, no
        // other starts
        let mut prefix_from_last = true;
        if let Some(mut p) = self.pending.take() {
            // the search this replan would run is most likely that one: wait for it a while
            if let Some(d) = deadline {
                let budget = d.saturating_duration_since(started);
                let until = started + budget.mul_f64(0.5 * SEED_INLINE_SHARE);
                p.wait(until.saturating_duration_since(Instant::now()));
            }
            let (prefix_len, last_first) = (p.prefix_len, self.last.as_ref().map(|l| l.0));
            match p.look() {
                Looked::Running(p) => self.pending = Some(p),
                Looked::Done(f, out) if out.found && f <= first => {
                    let skip = (first - f) as usize;
                    // the search extended the prefix the plan made at f was optimized from:
                    // that plan's steps, then the new ones; else the search's own steps
                    let extended = out.stitched > 0
                        && out.stitched == prefix_len
                        && last_first == Some(f)
                        && self
                            .last
                            .as_ref()
                            .is_some_and(|l| l.1.u.len() == prefix_len);
                    if extended && skip <= prefix_len {
                        let new = out.controls[prefix_len..]
                            .iter()
                            .map(|u| u.as_slice().to_vec());
                        let kept = prefix.len();
                        prefix.extend(new);
                        prefix.truncate(n_steps.saturating_sub(1));
                        prefix_placed.truncate(kept);
                        prefix_placed.extend(out.placed.iter().skip(prefix_len).copied());
                        prefix_placed.resize(prefix.len(), Placement::Unknown);
                        timing.seed_from_background = Some(f);
                    } else if skip < out.controls.len() {
                        prefix = out
                            .controls
                            .iter()
                            .skip(skip)
                            .take(n_steps.saturating_sub(1))
                            .map(|u| u.as_slice().to_vec())
                            .collect();
                        prefix_placed = out.placed.iter().skip(skip).copied().collect();
                        prefix_placed.resize(prefix.len(), Placement::Unknown);
                        prefix_from_last = false;
                        timing.seed_from_background = Some(f);
                    }
                }
                Looked::Done(f, out) => warnings.push(format!(
                    "the seed search started at touchdown {f} found nothing ({})",
                    out.warnings.join("; ")
                )),
                Looked::Lost(f) => warnings.push(format!(
                    "the seed search started at touchdown {f} ended without a result"
                )),
            }
        }
        // the seed search's outcome, or why this replan goes on without one
        let background = deadline.filter(|_| self.settings.seed_in_background);
        let searched: Result<SeedOutcome, String> = match background {
            None => Ok(seeding::seed_now(
                &walker, &x1s, &prefix, n_steps, &mut ss, &nominal, rebudget,
            )),
            Some(_) if self.pending.is_some() => {
                let (since, running) = self.pending.as_ref().map_or((first, 0.0), |p| {
                    (p.first, p.started.elapsed().as_secs_f64())
                });
                timing.seed_pending = true;
                Err(format!(
                    "the seed search started at touchdown {since} is still running ({:.0} ms); \
                     the previous plan kept",
                    running * 1e3
                ))
            }
            Some(d) => {
                let until = started
                    + d.saturating_duration_since(started)
                        .mul_f64(SEED_INLINE_SHARE);
                seeding::seed_until(
                    walker.clone(),
                    x1s.clone(),
                    prefix.clone(),
                    n_steps,
                    ss.clone(),
                    nominal.clone(),
                    rebudget,
                    first,
                    until,
                )
                .map_err(|pending| {
                    let why = if pending.is_some() {
                        timing.seed_pending = true;
                        format!(
                            "the seed search goes on in the background past {:.0} ms; the \
                             previous plan kept",
                            until.saturating_duration_since(started).as_secs_f64() * 1e3
                        )
                    } else {
                        "the seed search could not run; planned as far as the previous plan's \
                         steps walk"
                            .to_string()
                    };
                    self.pending = pending;
                    why
                })
            }
        };
        let out = searched.unwrap_or_else(|why| {
            seeding::seed_without_search(
                &walker,
                &mut self.data,
                &x1s,
                &prefix,
                n_steps,
                &nominal,
                why,
            )
        });
        timing.seed_rollouts = out.rollouts;
        timing.seed_budget = out.budget;
        // how many of the prefix's steps still walk on the terrain seen now (when the prefix was
        // not the previous plan's, counted for that plan below if it is needed)
        let prefix_walks = out.prefix_walks;
        let stitched = out.stitched;
        // the touchdown under way, then the one each seed control leads to: the prefix's as
        // they were placed, the new steps' as this seed placed them
        let placement: Vec<Placement> = std::iter::once(first_placed)
            .chain((0..out.controls.len()).map(|j| {
                if j < stitched {
                    prefix_placed.get(j).copied().unwrap_or(Placement::Unknown)
                } else {
                    out.placed.get(j).copied().unwrap_or(Placement::Unknown)
                }
            }))
            .collect();
        warnings.extend(out.warnings);
        let seed = out.controls;
        // shorter than N while a search for the new steps runs in the background
        let horizon = seed.len();
        timing.seed_s = seeding.elapsed().as_secs_f64();
        // 3. SLQ from x_{n+1}, warm when the previous plan applies: it covers the touchdowns
        //    from n+1 on, its remaining steps are this seed's prefix, and the ground under the
        //    steps it linearized is the same
        let planned_on = walker.terrain().clone();
        let mut warm = None;
        if let Some((f, prev)) = &self.last {
            let shift = first.saturating_sub(*f) as usize;
            if *f < first && shift < prev.x.len() {
                let e = x1
                    .iter()
                    .zip(prev.x[shift].iter())
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                timing.prediction_error = Some(e);
            }
            if let Some(old) = &self.last_terrain {
                if self.settings.warm_start && *f < first && stitched > 0 && prefix_from_last {
                    let steps = same_ground_steps(old, &planned_on, prev, shift);
                    timing.same_ground_steps = steps;
                    warm = Some(WarmStart {
                        previous: prev,
                        shift,
                        steps,
                    });
                }
            }
        }
        let mut ws = FootholdSettings::for_mpc(walker.kind(), horizon, x1[0]);
        ws.steps = horizon;
        let gaps = planned_on.gaps.clone();
        let mut problem = foothold_problem(walker, &self.gait, cloud, &ws, self.settings.method)?;
        problem.x0 = x1.clone();
        problem.options.max_iterations = self.iterations_now();
        problem.options.deadline = deadline.map(|d| d - DEADLINE_MARGIN);
        problem.options.threads = self.settings.threads.max(1);
        problem.options.reuse_tol = self
            .settings
            .reuse_tol
            .unwrap_or_else(|| default_reuse_tol(self.walker.kind()));
        problem.options.warm_tol = self
            .settings
            .warm_tol
            .unwrap_or_else(|| default_warm_tol(self.walker.kind()));
        debug_assert!(seed.iter().all(|u| u.len() == nu));
        let solving = Instant::now();
        // a model error in the solve (e.g. a grazing touchdown where a linearization needs the
        // impact time's gradient) is a plan that does not walk: the previous plan is kept as
        // far as it walks, as for any other, rather than a stop from the error
        // while the seed search runs in the background, no solve: the robot keeps the previous
        // plan as far as it walks (below), and the search has the cores
        let mut plan = if timing.seed_pending {
            no_solve(
                &problem.x0,
                "the energy-method seed of the new steps is still being searched".into(),
            )
        } else {
            match slq::solve_seeded(
                &mut problem.model,
                &problem.cost,
                &problem.x0,
                &seed,
                &problem.options,
                &[],
                warm,
            ) {
                Ok(plan) => plan,
                Err(PlanError::Model(e)) => no_solve(&problem.x0, format!("the solve failed: {e}")),
                Err(e) => return Err(e),
            }
        };
        timing.solve_s = solving.elapsed().as_secs_f64();
        if warm.is_some() {
            if let Some(l) = plan.log.first() {
                timing.reused_linearizations = horizon.saturating_sub(l.linearizations);
            }
        }
        // the step after the horizon is not rolled out: a last foothold just past a gap would
        // drop that swing into it, too late to replan (the seeder keeps its footholds clear)
        if !matches!(plan.status, Status::Infeasible(_)) {
            if let Some(why) = swing_over_gap(&plan.x, &gaps, ss.swing_margin) {
                plan.status = Status::Infeasible(why);
            }
        }
        if let Status::Infeasible(why) = &plan.status {
            // keep the last plan that walked: the robot goes on with its remaining steps, and
            // the next touchdown gets another try
            // only as far as it walks on the terrain seen now
            let mut kept_fails = None;
            if let Some((f, prev)) = &self.last {
                let covers = *f + prev.u.len() as u64 > first;
                // with the planning margins nothing walks: the steps that still walk in the
                // physics with only the swing foot's clearance over the gaps as mapped (the
                // robot's own feedback law from the predicted touchdown) are kept, one replan
                // at a time, rather than a stop that ends a walk the other margins and the
                // gaps' widening alone rule out; none: the stop
                let skip = first.saturating_sub(*f) as usize;
                let prefix_walks = if prefix_from_last {
                    prefix_walks
                } else {
                    let w = self
                        .walker
                        .with_planning_margins(true)
                        .on(planned_on.clone());
                    let rest: Vec<&[f64]> = prev
                        .u
                        .iter()
                        .skip(skip)
                        .take(n_steps.saturating_sub(1))
                        .map(|u| u.as_slice())
                        .collect();
                    seeding::walking_prefix(&w, &mut self.data, &x1s, &rest)
                };
                let (more, margins) = if !covers || prefix_walks > 0 {
                    (prefix_walks, "")
                } else {
                    let (n, fails) = physically_walking_steps(
                        &physical.with_gap_clearance_only(KEPT_STEP_GAP_CLEARANCE_M),
                        &mut self.data,
                        &x1s,
                        prev,
                        skip,
                        &self.bounds,
                    );
                    kept_fails = fails;
                    (
                        n,
                        " (they walk in the physics with the swing foot clear of the gaps as \
                         mapped, not with all the planning margins)",
                    )
                };
                if covers && more > 0 {
                    let prefix_walks = more;
                    let keep = (first - f) as usize + prefix_walks;
                    let reason = format!(
                        "no feasible plan ({why}); the robot keeps the plan made for touchdown \
                         {f}, {prefix_walks} more steps{margins}"
                    );
                    warnings.push(reason.clone());
                    let mut kept = prev.clone();
                    kept.u.truncate(keep);
                    kept.k_fb.truncate(keep);
                    kept.x.truncate(keep + 1);
                    kept.footholds.truncate(keep);
                    kept.energy.truncate(keep);
                    kept.step_period.truncate(keep);
                    let mut placement = self.last_placed.clone();
                    placement.resize(kept.x.len(), Placement::Unknown);
                    return Ok(Replan {
                        first_step: *f,
                        capture_energy_j: capture_energies(&physical, &kept),
                        plan: kept,
                        stitched_steps: 0,
                        continued_reason: Some(with_seed_warnings(reason, &warnings)),
                        warnings,
                        timing,
                        placement,
                    });
                }
            }
            // nothing left that walks: no steps at all, so the robot takes its capture step
            // instead of a seed that falls in the planner's own model
            let kept = match kept_fails {
                Some(e) => format!(
                    " (its next step, in the physics with {KEPT_STEP_GAP_CLEARANCE_M} m over the \
                     gaps as mapped: {e})"
                ),
                None => String::new(),
            };
            let reason = format!(
                "no feasible plan ({why}) and no previous plan that walks from here{kept}: stop"
            );
            warnings.push(reason.clone());
            let mut stop = plan;
            stop.u.clear();
            stop.k_fb.clear();
            stop.x.truncate(1);
            return Ok(Replan {
                first_step: first,
                plan: stop,
                stitched_steps: 0,
                continued_reason: Some(with_seed_warnings(reason, &warnings)),
                warnings,
                timing,
                placement: vec![first_placed],
                capture_energy_j: Vec::new(),
            });
        }
        // 4. the first step's feedback gains, checked at touchdowns off the prediction
        if let Some(deltas) =
            gain_check_deltas(self.walker.kind()).filter(|_| self.settings.gain_check)
        {
            let check = match (plan.x.first(), plan.u.first(), plan.k_fb.first()) {
                (Some(x0), Some(u0), Some(k0)) => {
                    let k: Vec<f64> = row_major(k0).collect();
                    Some(first_step_gain_check(
                        &physical,
                        &mut self.data,
                        x0.as_slice(),
                        u0.as_slice(),
                        &k,
                        &self.bounds,
                        deltas,
                    ))
                }
                _ => None,
            };
            if let Some(check) = check.as_ref().filter(|c| c.scale < 1.0) {
                if let Some(k) = plan.k_fb.first_mut() {
                    *k *= check.scale;
                }
                warnings.push(format!(
                    "the first step's feedback gains scaled by {}: at full gain the walker fell \
                     from {} of {} touchdowns off the prediction ({}), at this scale from {}",
                    check.scale,
                    check.falls_at_full_gain,
                    check.trials,
                    check.first_fall.as_deref().unwrap_or("-"),
                    check.falls
                ));
            }
            timing.gain_check = check;
        }
        let mut placement = placement;
        placement.resize(plan.x.len(), Placement::Unknown);
        let capture_energy_j = capture_energies(&physical, &plan);
        self.last = Some((first, plan.clone()));
        self.last_placed = placement.clone();
        self.last_terrain = Some(planned_on);
        Ok(Replan {
            first_step: first,
            plan,
            stitched_steps: stitched,
            warnings,
            continued_reason: None,
            timing,
            placement,
            capture_energy_j,
        })
    }
}

/// The plan of a solve that did not run or ended in a model error: no steps, x*_0 only,
/// infeasible with `why` as its reason.
fn no_solve(x0: &DVector<f64>, why: String) -> SlqSolution {
    SlqSolution {
        x: vec![x0.clone()],
        u: Vec::new(),
        k_fb: Vec::new(),
        footholds: Vec::new(),
        energy: Vec::new(),
        step_period: Vec::new(),
        cost: f64::NAN,
        status: Status::Infeasible(why),
        log: Vec::new(),
        solve_time_s: 0.0,
        constraint_violation: 0.0,
        a: Vec::new(),
        b: Vec::new(),
        linearized_at: Vec::new(),
    }
}

/// How far above a gap's lips (as mapped, not widened) the swing foot's path must stay for a
/// step of the previous plan to be kept when no plan walks with the planning margins, m. The
/// prediction of a swing from the predicted touchdown is off by millimetres near the stance
/// foot, where the straight-legged swing is lowest: at 3 mm (the planning margin) CGW course 193
/// kept a step whose swing the sim dropped into a 3.4 cm gap.
pub const KEPT_STEP_GAP_CLEARANCE_M: f64 = 0.01;

/// How many of `prev`'s steps from step `skip` on walk for `w` from the touchdown state `x`,
/// each executed as the controller does ([`feedback_law`] with the default trust region), and
/// why the first that does not walk fails (`None` when all walk).
pub fn physically_walking_steps<W: Walker>(
    w: &W,
    data: &mut StepData,
    x: &[f64],
    prev: &SlqSolution,
    skip: usize,
    bounds: &Bounds,
) -> (usize, Option<String>) {
    let mut x = x.to_vec();
    let mut u = vec![0.0; w.nu()];
    let mut k = Vec::new();
    let mut walked = 0;
    for i in skip..prev.u.len().min(prev.k_fb.len()).min(prev.x.len()) {
        k.clear();
        k.extend(row_major(&prev.k_fb[i]));
        feedback_law(
            prev.u[i].as_slice(),
            &k,
            &x,
            prev.x[i].as_slice(),
            bounds.lower.as_slice(),
            bounds.upper.as_slice(),
            FEEDBACK_LIMIT_FRACTION,
            &mut u,
        );
        if let Err(e) = step(w, data, &x, &u, None, &Settings::default()) {
            return (walked, Some(e.to_string()));
        }
        x.copy_from_slice(&data.x_next);
        walked += 1;
    }
    (walked, None)
}

/// How far, per section coordinate, the touchdowns at which [`first_step_gain_check`] tries a
/// plan's first feedback gains lie from the predicted one (each coordinate alone, both signs);
/// `None`: the model's gains are not checked.
///
/// CGW: 5 mm on the stance foot and the step, 0.03 and 0.05 rad/s on the rates, about the p90
/// of the measured touchdown's distance from its prediction in real time (0.05, max over the
/// coordinates). Its SLQ gains run to hundreds on near-passive steps: on generated course 66 in
/// real time a touchdown 4.7 mm short and 0.049 rad/s fast of the prediction turned the planned
/// front-toe impulse of 0.55 N s into 0 and the rear one from 6.3 into 7.2 N s, and the walker
/// fell back 1.07 s later, where the plan's own controls walk (`planner/tests/gain_check.rs`).
/// 5-link: not checked (its 20 perturbations would cost about 14 ms of a replan that is short
/// of time already, and no 5-link fall of this kind has been seen).
pub fn gain_check_deltas(kind: ModelKind) -> Option<&'static [f64]> {
    match kind {
        ModelKind::Cgw => Some(&[0.005, 0.005, 0.03, 0.05]),
        ModelKind::FiveLink | ModelKind::Nip => None,
    }
}

/// The scales of K_0 that [`first_step_gain_check`] tries, largest first (0: the plan's own
/// controls at any touchdown).
pub const GAIN_SCALES: [f64; 4] = [1.0, 0.5, 0.25, 0.0];

/// What [`first_step_gain_check`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct GainCheck {
    /// The scale chosen for K_0.
    pub scale: f64,
    /// Perturbed touchdowns from which the walker fell at the chosen scale, and at full gain.
    pub falls: usize,
    pub falls_at_full_gain: usize,
    /// Perturbed touchdowns tried per scale.
    pub trials: usize,
    /// Why the first fall at full gain fell.
    pub first_fall: Option<String>,
}

/// The scale of the plan's first feedback gains K_0 (of [`GAIN_SCALES`]) at which the walker
/// `w` falls from the fewest touchdowns x*_0 ± δ_i e_i, each step executed as the controller
/// executes it ([`feedback_law`] with the default trust region and `bounds`): the largest scale
/// with no fall, else the one with the fewest (the larger on a tie). Costs 2 n_x evaluations
/// of P when the full gains fall nowhere.
///
/// The gains are those of the plan's linearization; near a fall the map is far from linear and
/// the correction they ask for can be what makes the walker fall. The check asks the model
/// at the errors a touchdown actually has.
///
/// `x0`, `u0` and `k0` are x*_0, u*_0 and K_0 (row-major, n_u × n_x, as the plan message
/// carries it).
pub fn first_step_gain_check<W: Walker>(
    w: &W,
    data: &mut StepData,
    x0: &[f64],
    u0: &[f64],
    k0: &[f64],
    bounds: &Bounds,
    deltas: &[f64],
) -> GainCheck {
    let nx = x0.len().min(deltas.len());
    let (mut k, mut x, mut u) = (Vec::new(), x0.to_vec(), vec![0.0; u0.len()]);
    let mut best: Option<GainCheck> = None;
    let mut first_fall = None;
    let mut falls_at_full_gain = 0;
    for (si, &scale) in GAIN_SCALES.iter().enumerate() {
        k.clear();
        k.extend(k0.iter().map(|v| scale * v));
        let mut falls = 0;
        for i in 0..nx {
            for sign in [-1.0, 1.0] {
                x.copy_from_slice(x0);
                x[i] += sign * deltas[i];
                feedback_law(
                    u0,
                    &k,
                    &x,
                    x0,
                    bounds.lower.as_slice(),
                    bounds.upper.as_slice(),
                    FEEDBACK_LIMIT_FRACTION,
                    &mut u,
                );
                if let Err(e) = step(w, data, &x, &u, None, &Settings::default()) {
                    falls += 1;
                    if si == 0 && first_fall.is_none() {
                        first_fall = Some(format!("x{i} {:+}: {e}", sign * deltas[i]));
                    }
                }
            }
        }
        if si == 0 {
            falls_at_full_gain = falls;
        }
        if best.as_ref().is_none_or(|b| falls < b.falls) {
            best = Some(GainCheck {
                scale,
                falls,
                falls_at_full_gain,
                trials: 2 * nx,
                first_fall: None,
            });
        }
        if falls == 0 {
            break;
        }
    }
    let mut best = best.expect("GAIN_SCALES is not empty");
    best.falls_at_full_gain = falls_at_full_gain;
    best.first_fall = first_fall;
    best
}

/// The entries of `k` row by row: K as the plan message and the feedback law carry it.
fn row_major(k: &nalgebra::DMatrix<f64>) -> impl Iterator<Item = f64> + '_ {
    (0..k.nrows()).flat_map(move |r| (0..k.ncols()).map(move |c| k[(r, c)]))
}

/// The seeder's budget of evaluations of P with a `deadline`: its share of the time left, at
/// `one_step` per evaluation, at least [`SEED_BUDGET_FLOOR`] and at most `full`.
fn seed_budget(deadline: Instant, one_step: Duration, full: usize) -> usize {
    let left = deadline
        .saturating_duration_since(Instant::now())
        .as_secs_f64();
    let each = one_step.as_secs_f64().max(1e-6);
    let floor = SEED_BUDGET_FLOOR.min(full);
    ((SEED_SHARE_OF_DEADLINE * left / each) as usize).clamp(floor, full.max(floor))
}

/// How many leading steps of the new horizon (step i is the previous plan's step i + `shift`)
/// walk over ground that is the same, within [`SAME_GROUND_M`], on the terrain the previous plan
/// was made on (`old`) and on the one seen now: from the swing foot's lift-off (step j starts with
/// the swing foot at x_j's stance position) to past its touchdown, heights sampled every 5 mm
/// and gaps where they were.
fn same_ground_steps(old: &Terrain, now: &Terrain, prev: &SlqSolution, shift: usize) -> usize {
    if old.slope != now.slope {
        return 0;
    }
    let same_at = |x: f64| {
        let in_gap =
            |t: &Terrain| matches!(t.ground(x), footfall_model::terrain::Ground::Gap { .. });
        in_gap(old) == in_gap(now) && (old.height(x) - now.height(x)).abs() <= SAME_GROUND_M
    };
    let mut steps = 0;
    for j in shift..prev.u.len() {
        let (from, to) = (
            prev.x[j][0] - 0.02,
            prev.x[j + 1][0] + prev.x[j + 1][1] + 0.05,
        );
        if !(from.is_finite() && to.is_finite()) || to < from {
            break;
        }
        let samples = ((to - from) / 0.005).ceil() as usize;
        if !(0..=samples).all(|k| same_at(from + (to - from) * k as f64 / samples as f64)) {
            break;
        }
        steps += 1;
    }
    steps
}

/// Why a planned touchdown (after the first, which is already on its way) leaves the next swing
/// over a gap: its foothold within `margin` of one (see [`SeedSettings::swing_margin`]).
fn swing_over_gap(x: &[DVector<f64>], gaps: &[[f64; 2]], margin: f64) -> Option<String> {
    if margin <= 0.0 {
        return None;
    }
    x.iter().skip(1).find_map(|xk| {
        let f = xk[0] + xk[1];
        gaps.iter()
            .find(|g| f > g[0] - margin && f < g[1] + margin)
            .map(|g| {
                format!(
                    "the planned foothold {f:.3} m is within {margin} m of the gap [{:.3}, {:.3}]: \
                     the next swing would pass its foot over it",
                    g[0], g[1]
                )
            })
    })
}

/// The reason, with why the seeder could not help (its warnings this cycle) first.
fn with_seed_warnings(reason: String, warnings: &[String]) -> String {
    let seeding: Vec<&str> = warnings
        .iter()
        .filter(|w| w.contains("reseeded") || w.contains("seeded with the gait"))
        .map(|w| w.as_str())
        .collect();
    if seeding.is_empty() {
        reason
    } else {
        format!("{reason} [{}]", seeding.join("; "))
    }
}

/// The terrain `t` (its gaps widened from `true_gaps`) with each widened gap cut back so that
/// none of the points `keep` lies in it unless it lies in a true gap: a widened edge that
/// reaches past a kept point stops at that point.
pub fn clear_of(mut t: Terrain, true_gaps: &[[f64; 2]], keep: &[f64]) -> Terrain {
    let in_true = |p: f64| true_gaps.iter().any(|g| p > g[0] && p < g[1]);
    for g in t.gaps.iter_mut() {
        for &p in keep {
            if !(p > g[0] && p < g[1]) || in_true(p) {
                continue;
            }
            // p before every true gap the widened one holds, or past every one (between two
            // merged ones it stays: a rare case the planner then treats as the gap)
            let (lo, hi) = (g[0], g[1]);
            let inside = || {
                true_gaps
                    .iter()
                    .filter(move |tg| tg[0] >= lo && tg[1] <= hi)
            };
            if inside().all(|tg| p <= tg[0]) {
                g[0] = p;
            } else if inside().all(|tg| p >= tg[1]) {
                g[1] = p;
            }
        }
    }
    t.gaps.retain(|g| g[1] > g[0]);
    t
}

/// The terrain with every gap widened by `margin` on each side (merged where they meet).
pub fn widen_gaps(mut t: Terrain, margin: f64) -> Terrain {
    if margin <= 0.0 || t.gaps.is_empty() {
        return t;
    }
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(t.gaps.len());
    for g in &t.gaps {
        let w = [g[0] - margin, g[1] + margin];
        match out.last_mut() {
            Some(last) if w[0] <= last[1] => last[1] = last[1].max(w[1]),
            _ => out.push(w),
        }
    }
    t.gaps = out;
    t
}
