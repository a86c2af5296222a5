//! SLQ between Poincaré maps (thesis 4.2.1 steps 1-7, App. A): one optimizer that places the
//! footholds, shapes the motion between them and returns the feedback gains that stabilize it.
//!
//! ```text
//! 1-3  rollout(U*)            X*, A_n, B_n, J          (4.7), (4.9)-(4.11), (4.20)
//! 4    backward_pass          u_ff,n, K_n, S_n, s_n    (4.25)-(4.31)
//! 5-6  line_search            U ← U* + α u_ff + K (x - x*), the α of least cost
//! 7    until ‖u_ff‖ < tol
//! ```
//!
//! Bounds on the controls (App. A.1) are handled in the backward pass: where the unconstrained
//! step u* + u_ff would leave the box, the stage's quadratic model is minimized over the box with
//! clarabel, and the feedback gains of the controls at a bound are zeroed (the free controls'
//! gains solve the reduced system), so every returned plan satisfies its bounds. With no bound
//! active nothing changes: the result is the unconstrained SLQ bit for bit.

use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector};

use crate::problem::{Cost, CostScratch, StepEval, StepModel};
use crate::PlanError;

mod backward;
mod linearize;
#[cfg(test)]
mod tests;
mod warm;

use backward::{backward_pass, BackwardScratch};
use linearize::Counting;
pub use warm::WarmStart;

/// A constraint g_n(x) ≤ 0 on the section state x_n, n = 1..N (App. A.1; the energy method puts
/// the curve of capture here, 8.2). It is enforced to first order on the control that leads to
/// the state: in stage n-1 of the backward pass, ∂g/∂x B δu ≤ -g(x_n) joins the stage QP, and the
/// line search accepts no step that makes the worst violation worse.
pub trait SectionConstraint {
    /// g_n(x) and ∂g_n/∂x, or None when there is no constraint on x_n.
    fn eval(&self, n: usize, x: &DVector<f64>) -> Option<(f64, DVector<f64>)>;
}

/// Box bounds on the controls of every step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bounds {
    pub lower: DVector<f64>,
    pub upper: DVector<f64>,
}

impl Bounds {
    fn clamp(&self, u: &mut DVector<f64>) {
        for i in 0..u.len() {
            u[i] = u[i].clamp(self.lower[i], self.upper[i]);
        }
    }
}

/// Solver settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SlqOptions {
    pub max_iterations: usize,
    /// Converged when max_n ‖u_ff,n‖ falls below this (step 7).
    pub tol_uff: f64,
    /// Or when an accepted step improves the cost by less than this, relative to max(1, |J|).
    pub tol_cost: f64,
    /// Regularization μ added to H = L_uu + Bᵀ S B: start, factor, limits.
    pub mu_init: f64,
    pub mu_factor: f64,
    pub mu_min: f64,
    pub mu_max: f64,
    /// Line-search step fractions tried, largest first.
    pub alphas: Vec<f64>,
    pub bounds: Option<Bounds>,
    /// Stop iterating at this instant and return the best iterate so far
    /// ([`Status::Deadline`]); `None` iterates until convergence or `max_iterations`, which is
    /// what makes a plan independent of the machine's speed.
    #[serde(skip)]
    pub deadline: Option<Instant>,
    /// Threads that linearize a rollout's steps (the caller's and `threads - 1` helpers started
    /// per solve, see `slq/linearize.rs`); 1 (or 0) linearizes on the caller's thread. The plan is
    /// bit-identical either way. Default 1: on the shared 2-core machine two threads did not
    /// pay (BENCHMARKS.md), and in the real-time stack the planner's second thread takes CPU
    /// from the sim and controller of the same session.
    #[serde(skip)]
    pub threads: usize,
    /// A warm start ([`solve_seeded`]) reuses a previous plan's A_n, B_n for a step whose state
    /// is within this of where they were computed (each component, absolutely) and whose
    /// controls are within it relative to max(1, |u|); 0 reuses only at bit-identical inputs,
    /// which keeps the plan bit-identical to a cold solve from the same seed. See `slq/warm.rs`.
    pub reuse_tol: f64,
    /// A warm-started solve (one that reuses a previous plan, [`solve_seeded`]) is also
    /// converged when the backward pass predicts that the full step gains less than this
    /// fraction of the cost itself: its plan is replanned one step later from where it ends, so
    /// the replans carry on the iterations a single one leaves (the real-time iteration of
    /// receding-horizon optimal control). 0 keeps the cold solve's rule (`tol_uff`, `tol_cost`).
    /// See BENCHMARKS.md (stop 32).
    pub warm_tol: f64,
}

impl Default for SlqOptions {
    fn default() -> Self {
        SlqOptions {
            max_iterations: 30,
            tol_uff: 1e-3,
            tol_cost: 1e-6,
            mu_init: 0.1,
            mu_factor: 10.0,
            mu_min: 1e-9,
            mu_max: 1e8,
            alphas: (0..12).map(|i| 0.5f64.powi(i)).collect(),
            bounds: None,
            deadline: None,
            threads: 1,
            reuse_tol: 0.0,
            warm_tol: 1e-3,
        }
    }
}

/// How a solve ended: data, not an error.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "status", content = "reason", rename_all = "snake_case")]
pub enum Status {
    Converged,
    MaxIterations,
    LineSearchFailed,
    /// The deadline came first: the plan is the best iterate found by then.
    Deadline,
    /// The seed itself cannot be rolled out (a fall, a foothold out of reach).
    Infeasible(String),
}

impl Status {
    /// The outcome's tag, as serialized: `converged`, `max_iterations`, `line_search_failed`,
    /// `deadline` or `infeasible`.
    pub fn tag(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max_iterations",
            Status::LineSearchFailed => "line_search_failed",
            Status::Deadline => "deadline",
            Status::Infeasible(_) => "infeasible",
        }
    }

    /// Why the seed is infeasible; `None` for the other outcomes.
    pub fn reason(&self) -> Option<&str> {
        match self {
            Status::Infeasible(why) => Some(why),
            _ => None,
        }
    }
}

/// The tag, and for an infeasible seed its reason: `infeasible: <reason>`.
impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.reason() {
            Some(why) => write!(f, "{}: {why}", self.tag()),
            None => f.write_str(self.tag()),
        }
    }
}

/// One line of the iteration log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IterationLog {
    pub iteration: usize,
    pub cost: f64,
    pub uff_norm: f64,
    pub alpha: f64,
    pub mu: f64,
    pub time_s: f64,
    /// Footholds of the iterate, f(x_1..N).
    pub footholds: Vec<f64>,
    /// Steps linearized (P evaluated with A, B) since the previous line: for iteration 0 the
    /// seed's rollout (N cold, 1 for a warm start that reuses N-1), then the line search and the
    /// accepted iterate's linearization.
    pub linearizations: usize,
}

/// An N-step plan: per step u*, x*, K and the predictions, plus how the solve went.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SlqSolution {
    /// Pre-impact states x*_0..N.
    pub x: Vec<DVector<f64>>,
    /// Controls u*_0..N-1.
    pub u: Vec<DVector<f64>>,
    /// Feedback gains K_n: execute u_n = u*_n + K_n (x_n - x*_n).
    pub k_fb: Vec<DMatrix<f64>>,
    /// Predicted footholds f(x_1..N).
    pub footholds: Vec<f64>,
    /// Predicted pre-impact energies of x_1..N, J.
    pub energy: Vec<f64>,
    /// Predicted step durations, s.
    pub step_period: Vec<f64>,
    pub cost: f64,
    pub status: Status,
    pub log: Vec<IterationLog>,
    pub solve_time_s: f64,
    /// Worst violation max(0, g_n(x_n)) of the section constraints (0 without any).
    pub constraint_violation: f64,
    /// The linearization A_n, B_n along x*, u* (what a warm start reuses).
    pub a: Vec<DMatrix<f64>>,
    pub b: Vec<DMatrix<f64>>,
    /// The (x, u) each A_n, B_n was computed at: (x*_n, u*_n), or a nearby point of an earlier
    /// plan where a warm start reused its Jacobians ([`SlqOptions::reuse_tol`]).
    #[serde(skip)]
    pub linearized_at: Vec<(DVector<f64>, DVector<f64>)>,
}

impl SlqSolution {
    pub fn iterations(&self) -> usize {
        self.log.len().saturating_sub(1)
    }

    /// The plan one step later, for a warm start: drop step 0, repeat the last control.
    pub fn shifted_controls(&self) -> Vec<DVector<f64>> {
        let mut u: Vec<DVector<f64>> = self.u.iter().skip(1).cloned().collect();
        if let Some(last) = self.u.last() {
            u.push(last.clone());
        }
        u
    }
}

/// A trajectory with its linearization. Every rollout of a solve has the horizon's full length
/// (N + 1 states, N controls and Jacobians), made once and overwritten by each rollout into it.
struct Rollout {
    x: Vec<DVector<f64>>,
    u: Vec<DVector<f64>>,
    /// Valid once the rollout is linearized.
    a: Vec<DMatrix<f64>>,
    b: Vec<DMatrix<f64>>,
    /// Where each A_n, B_n was computed: the rollout's own (x_n, u_n), or a nearby point of an
    /// earlier plan a warm start took them from. Valid once linearized.
    at: Vec<(DVector<f64>, DVector<f64>)>,
    t_c: Vec<f64>,
    energy: Vec<f64>,
    cost: f64,
}

impl Rollout {
    /// A rollout of `n` steps to be overwritten.
    fn zeros(nx: usize, nu: usize, n: usize) -> Self {
        Rollout {
            x: vec![DVector::zeros(nx); n + 1],
            u: vec![DVector::zeros(nu); n],
            a: vec![DMatrix::zeros(nx, nx); n],
            b: vec![DMatrix::zeros(nx, nu); n],
            at: vec![(DVector::zeros(nx), DVector::zeros(nu)); n],
            t_c: vec![f64::NAN; n],
            energy: vec![f64::NAN; n],
            cost: 0.0,
        }
    }

    /// Its A_n, B_n were computed at its own (x_n, u_n).
    fn linearized_here(&mut self) {
        for ((x, u), (xa, ua)) in self.x.iter().zip(&self.u).zip(&mut self.at) {
            xa.copy_from(x);
            ua.copy_from(u);
        }
    }
}

/// The result of a backward pass.
struct Gains {
    /// Predicted cost change of the full step, Σ u_ffᵀ g + ½ u_ffᵀ H u_ff (negative).
    expected: f64,
    uff: Vec<DVector<f64>>,
    k: Vec<DMatrix<f64>>,
    uff_norm: f64,
}

impl Gains {
    /// Gains of `n` steps to be overwritten by a backward pass.
    fn zeros(nx: usize, nu: usize, n: usize) -> Self {
        Gains {
            expected: 0.0,
            uff: vec![DVector::zeros(nu); n],
            k: vec![DMatrix::zeros(nu, nx); n],
            uff_norm: 0.0,
        }
    }
}

/// The temporaries of a rollout: P's evaluation, the cost's, and the policy's δx and K δx.
struct Scratch {
    eval: StepEval,
    cost: CostScratch,
    dx: DVector<f64>,
    kdx: DVector<f64>,
}

impl Scratch {
    fn new(nx: usize, nu: usize) -> Self {
        Scratch {
            eval: StepEval::new(nx, nu),
            cost: CostScratch::new(nx, nu),
            dx: DVector::zeros(nx),
            kdx: DVector::zeros(nu),
        }
    }
}

/// Everything a solve's iterations write, made once before the first: past the seed's rollout,
/// an iteration (backward pass, line search, linearization, log line) allocates nothing on the
/// caller's thread (`planner/tests/no_alloc.rs` counts it), but where a section constraint
/// becomes active or a stage's box QP falls back on clarabel (both stage QPs are clarabel's;
/// the box is solved by an exact active set first, see `slq/backward.rs`), and when linearizing
/// on several threads ([`SlqOptions::threads`]).
struct Workspace {
    /// The line search's trial and the best trial so far; the accepted one is swapped with the
    /// current iterate.
    trial: Rollout,
    best: Rollout,
    /// The last successful backward pass's gains, and the buffer the next one writes.
    gains: Gains,
    spare: Gains,
    backward: BackwardScratch,
    scratch: Scratch,
    /// The log lines' foothold vectors, one per line a solve can write.
    log_pool: Vec<Vec<f64>>,
}

impl Workspace {
    fn new(nx: usize, nu: usize, n: usize, max_iterations: usize) -> Self {
        Workspace {
            trial: Rollout::zeros(nx, nu, n),
            best: Rollout::zeros(nx, nu, n),
            gains: Gains::zeros(nx, nu, n),
            spare: Gains::zeros(nx, nu, n),
            backward: BackwardScratch::new(nx, nu),
            scratch: Scratch::new(nx, nu),
            log_pool: (0..=max_iterations)
                .map(|_| Vec::with_capacity(n))
                .collect(),
        }
    }
}

/// Solve the N-step problem from `x0`, starting from the seed `u_init`.
///
/// ```
/// use footfall_planner::{solve, Cost, LinearModel, SlqOptions, Status, Weights};
/// use nalgebra::{DMatrix, DVector};
///
/// // a double integrator pushed to rest at 1 over 5 steps
/// let mut model = LinearModel {
///     a: DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]),
///     b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
///     c: DVector::zeros(2),
/// };
/// let n = 5;
/// let cost = Cost {
///     weights: Weights {
///         q: DVector::from_vec(vec![1.0, 0.1]),
///         r: DVector::from_vec(vec![0.01]),
///         q_final: DVector::from_vec(vec![100.0, 100.0]),
///         terrain: 0.0,
///     },
///     x_des: vec![DVector::from_vec(vec![1.0, 0.0]); n + 1],
///     u_des: vec![DVector::zeros(1); n],
///     foothold: DVector::zeros(2),
///     terrain: vec![None; n],
///     terrain_fit: None,
/// };
/// let plan = solve(&mut model, &cost, &DVector::zeros(2), &vec![DVector::zeros(1); n], &SlqOptions::default()).unwrap();
/// assert_eq!(plan.status, Status::Converged);
/// assert!((plan.x[n][0] - 1.0).abs() < 0.1);
/// ```
pub fn solve<M: StepModel>(
    model: &mut M,
    cost: &Cost,
    x0: &DVector<f64>,
    u_init: &[DVector<f64>],
    opts: &SlqOptions,
) -> Result<SlqSolution, PlanError> {
    solve_constrained(model, cost, x0, u_init, opts, &[])
}

/// [`solve`] with constraints on the section states.
pub fn solve_constrained<M: StepModel>(
    model: &mut M,
    cost: &Cost,
    x0: &DVector<f64>,
    u_init: &[DVector<f64>],
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
) -> Result<SlqSolution, PlanError> {
    solve_from(model, cost, x0, u_init, opts, constraints, None)
}

/// The receding-horizon replan one step after `previous` (6.2): start from its x_1, seed with its
/// controls shifted by one step, and reuse its linearization for the N-1 steps the shift leaves
/// unchanged (the same inputs give the same states and Jacobians), so the seed's rollout costs
/// one linearized step instead of N. `cost` must already be shifted ([`Cost::shift`]).
pub fn solve_warm<M: StepModel>(
    model: &mut M,
    cost: &Cost,
    previous: &SlqSolution,
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
) -> Result<SlqSolution, PlanError> {
    if previous.x.len() < 2 || previous.a.len() != previous.u.len() {
        return Err(PlanError::Input(
            "the previous plan has no linearized trajectory to shift".into(),
        ));
    }
    let seed = previous.shifted_controls();
    let warm = WarmStart {
        previous,
        shift: 1,
        steps: usize::MAX,
    };
    solve_seeded(
        model,
        cost,
        &previous.x[1],
        &seed,
        opts,
        constraints,
        Some(warm),
    )
}

/// [`solve_constrained`] from the seed `u_init`, reusing the linearization of a previous plan
/// where the seed's rollout passes where it was computed (within [`SlqOptions::reuse_tol`]; see
/// [`WarmStart`]). The receding-horizon planner's replan ([`crate::mpc`]): the seed is the
/// previous plan's remaining controls, stitched to new ones, from the predicted next touchdown.
/// A `warm` without a linearization is ignored (a cold solve).
pub fn solve_seeded<M: StepModel>(
    model: &mut M,
    cost: &Cost,
    x0: &DVector<f64>,
    u_init: &[DVector<f64>],
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
    warm: Option<WarmStart<'_>>,
) -> Result<SlqSolution, PlanError> {
    let warm = warm.filter(|w| w.usable());
    solve_from(model, cost, x0, u_init, opts, constraints, warm)
}

#[allow(clippy::too_many_arguments)]
fn solve_from<M: StepModel>(
    model: &mut M,
    cost: &Cost,
    x0: &DVector<f64>,
    u_init: &[DVector<f64>],
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
    warm: Option<WarmStart<'_>>,
) -> Result<SlqSolution, PlanError> {
    let start = Instant::now();
    let n = cost.horizon();
    check_inputs(model, cost, x0, u_init, opts)?;
    let (nx, nu) = (model.nx(), model.nu());
    let mut u0: Vec<DVector<f64>> = u_init.to_vec();
    if let Some(b) = &opts.bounds {
        u0.iter_mut().for_each(|u| b.clamp(u));
    }
    let mut ws = Workspace::new(nx, nu, n, opts.max_iterations);
    let model = &mut Counting::new(model, opts.threads, n);
    // steps 1-3: the seed's rollout, linearization and cost
    let first = match warm {
        Some(w) => warm::shifted_rollout(model, cost, x0, &u0, w, opts.reuse_tol, &mut ws.scratch),
        None => {
            let mut r = Rollout::zeros(nx, nu, n);
            rollout(
                model,
                cost,
                x0,
                &u0,
                None,
                1.0,
                opts,
                true,
                &mut r,
                &mut ws.scratch,
            )
            .map(|()| r)
        }
    };
    let mut cur = match first {
        Ok(r) => r,
        Err(PlanError::Model(e)) => {
            return Ok(infeasible(
                x0,
                &u0,
                n,
                format!("the seed does not walk: {e}"),
                start,
            ));
        }
        Err(e) => return Err(e),
    };
    let mut log = Vec::with_capacity(opts.max_iterations + 1);
    log.push(log_line(
        0,
        &cur,
        cost,
        (0.0, 0.0, opts.mu_init),
        model,
        start,
        &mut ws.log_pool,
    ));
    let mut mu = opts.mu_init;
    let mut status = Status::MaxIterations;
    // Whether `ws.gains` holds a backward pass's gains (the last one that succeeded), and
    // whether they are those of the returned trajectory at the μ of the final pass.
    let mut have_gains = false;
    let mut final_gains = false;
    // Whether the line search has rejected every step since the last accepted one: μ then grows
    // until u_ff is tiny, which is not convergence.
    let mut rejected = false;
    // Past the seed's rollout, no evaluation of P starts that would end after the deadline less
    // the time of a backward pass (for the returned gains): the solve returns by the deadline
    // with the best linearized iterate, not one iteration after it.
    if let Some(d) = opts.deadline {
        model.arm(d, Duration::ZERO);
    }
    for it in 1..=opts.max_iterations {
        // no time left for a backward pass and a trial rollout
        if opts.deadline.is_some_and(|d| Instant::now() >= d) || model.out_of_time(n, false) {
            status = Status::Deadline;
            break;
        }
        // step 4, with the regularization schedule when H is not positive definite
        let mu_before = mu;
        let backward_started = Instant::now();
        let passed = loop {
            if backward_pass(
                cost,
                &cur,
                mu,
                opts,
                constraints,
                &mut ws.spare,
                &mut ws.backward,
            )? {
                break true;
            }
            if mu < opts.mu_max {
                mu = (mu * opts.mu_factor).max(opts.mu_min);
            } else {
                break false;
            }
        };
        if let Some(d) = opts.deadline {
            model.arm(d, backward_started.elapsed());
        }
        if !passed {
            status = Status::LineSearchFailed;
            break;
        }
        std::mem::swap(&mut ws.gains, &mut ws.spare);
        have_gains = true;
        let gains = &ws.gains;
        // step 7, and its cheaper twin: the backward pass already predicts too small a gain
        let predicted = -gains.expected / cur.cost.abs().max(1.0);
        // A small step is convergence only when the regularization did not make it small: after
        // a rejected line search it is a failure; after μ was raised to make H positive definite
        // (a non-convex terrain term) the small step is tried like any other.
        let small = gains.uff_norm < opts.tol_uff
            || predicted < 0.1 * opts.tol_cost
            || (warm.is_some() && -gains.expected < opts.warm_tol * cur.cost.abs());
        if small && (rejected || mu <= mu_before) {
            // these gains, about the returned trajectory at the μ of the final pass below, are
            // that pass's: it is not run again
            final_gains = mu >= opts.mu_min;
            status = if rejected {
                Status::LineSearchFailed
            } else {
                Status::Converged
            };
            break;
        }
        // steps 5-6: the accepted trial comes back in `ws.best`
        let (found, out_of_time) = line_search(
            model,
            cost,
            x0,
            &cur,
            gains,
            opts,
            constraints,
            (&mut ws.trial, &mut ws.best),
            &mut ws.scratch,
        )?;
        let uff_norm = gains.uff_norm;
        match found {
            Some(alpha) if out_of_time => {
                // the best linearized trial by the deadline
                std::mem::swap(&mut cur, &mut ws.best);
                log.push(log_line(
                    it,
                    &cur,
                    cost,
                    (uff_norm, alpha, mu),
                    model,
                    start,
                    &mut ws.log_pool,
                ));
                status = Status::Deadline;
                break;
            }
            None if out_of_time => {
                status = Status::Deadline;
                break;
            }
            Some(alpha) => {
                rejected = false;
                let improvement = (cur.cost - ws.best.cost) / cur.cost.abs().max(1.0);
                std::mem::swap(&mut cur, &mut ws.best);
                mu = (mu / opts.mu_factor).max(opts.mu_min);
                log.push(log_line(
                    it,
                    &cur,
                    cost,
                    (uff_norm, alpha, mu),
                    model,
                    start,
                    &mut ws.log_pool,
                ));
                if improvement < opts.tol_cost {
                    status = Status::Converged;
                    break;
                }
            }
            None if mu < opts.mu_max => {
                rejected = true;
                mu = (mu * opts.mu_factor).max(opts.mu_min);
            }
            None => {
                status = Status::LineSearchFailed;
                break;
            }
        }
    }
    // the gains that go with the returned trajectory: one more backward pass about it
    let k_fb = if final_gains {
        std::mem::take(&mut ws.gains.k)
    } else if backward_pass(
        cost,
        &cur,
        mu.max(opts.mu_min),
        opts,
        constraints,
        &mut ws.spare,
        &mut ws.backward,
    )? {
        std::mem::take(&mut ws.spare.k)
    } else if have_gains {
        std::mem::take(&mut ws.gains.k)
    } else {
        vec![DMatrix::zeros(nu, nx); n]
    };
    let footholds = (1..=n).map(|i| cost.foothold.dot(&cur.x[i])).collect();
    let constraint_violation = violation(constraints, &cur.x);
    Ok(SlqSolution {
        constraint_violation,
        linearized_at: std::mem::take(&mut cur.at),
        a: std::mem::take(&mut cur.a),
        b: std::mem::take(&mut cur.b),
        footholds,
        energy: cur.energy.clone(),
        step_period: cur.t_c.clone(),
        cost: cur.cost,
        x: cur.x,
        u: cur.u,
        k_fb,
        status,
        log,
        solve_time_s: start.elapsed().as_secs_f64(),
    })
}

fn check_inputs<M: StepModel>(
    model: &M,
    cost: &Cost,
    x0: &DVector<f64>,
    u_init: &[DVector<f64>],
    opts: &SlqOptions,
) -> Result<(), PlanError> {
    let (nx, nu, n) = (model.nx(), model.nu(), cost.horizon());
    let bad = |what: &str| Err(PlanError::Input(what.to_string()));
    if n == 0 {
        return bad("the horizon has no steps");
    }
    if x0.len() != nx || u_init.len() != n || u_init.iter().any(|u| u.len() != nu) {
        return bad(&format!("expected x0 of {nx} and {n} controls of {nu}"));
    }
    if cost.x_des.len() != n + 1 || cost.weights.q.len() != nx || cost.weights.r.len() != nu {
        return bad("cost dimensions do not match the model");
    }
    if !x0.iter().all(|v| v.is_finite()) {
        return bad("x0 has a non-finite entry");
    }
    for (i, u) in u_init.iter().enumerate() {
        if !u.iter().all(|v| v.is_finite()) {
            return bad(&format!(
                "the seed control of step {i} has a non-finite entry"
            ));
        }
    }
    let finite = |v: &DVector<f64>| v.iter().all(|x| x.is_finite());
    if !cost.x_des.iter().chain(&cost.u_des).all(finite)
        || !finite(&cost.weights.q)
        || !finite(&cost.weights.r)
        || !finite(&cost.weights.q_final)
        || !cost.weights.terrain.is_finite()
    {
        return bad("the cost has a non-finite entry");
    }
    if let Some(b) = &opts.bounds {
        if b.lower.len() != nu
            || b.upper.len() != nu
            || (0..nu)
                .any(|i| b.lower[i].is_nan() || b.upper[i].is_nan() || b.lower[i] > b.upper[i])
        {
            return bad("bounds need lower <= upper for every control");
        }
    }
    Ok(())
}

fn infeasible(
    x0: &DVector<f64>,
    u: &[DVector<f64>],
    n: usize,
    reason: String,
    start: Instant,
) -> SlqSolution {
    SlqSolution {
        x: vec![x0.clone()],
        u: u.to_vec(),
        k_fb: vec![DMatrix::zeros(u.first().map_or(0, |v| v.len()), x0.len()); n],
        footholds: vec![],
        energy: vec![],
        step_period: vec![],
        cost: f64::INFINITY,
        status: Status::Infeasible(reason),
        constraint_violation: 0.0,
        a: vec![],
        b: vec![],
        linearized_at: vec![],
        log: vec![],
        solve_time_s: start.elapsed().as_secs_f64(),
    }
}

fn log_line<M: StepModel>(
    it: usize,
    r: &Rollout,
    cost: &Cost,
    (uff, alpha, mu): (f64, f64, f64),
    model: &mut Counting<'_, M>,
    start: Instant,
    pool: &mut Vec<Vec<f64>>,
) -> IterationLog {
    let mut footholds = pool.pop().unwrap_or_default();
    footholds.clear();
    footholds.extend((1..r.x.len()).map(|i| cost.foothold.dot(&r.x[i])));
    IterationLog {
        linearizations: std::mem::take(&mut model.linearized),
        iteration: it,
        cost: r.cost,
        uff_norm: uff,
        alpha,
        mu,
        time_s: start.elapsed().as_secs_f64(),
        footholds,
    }
}

/// Roll out the policy u_n = u_ref,n + α u_ff,n + K_n (x_n - x_ref,n) (just U when `policy` is
/// None), clamped to the bounds, with Jacobians along the way, into `r`.
#[allow(clippy::too_many_arguments)]
fn rollout<M: StepModel>(
    model: &mut Counting<'_, M>,
    cost: &Cost,
    x0: &DVector<f64>,
    u_ref: &[DVector<f64>],
    policy: Option<(&Rollout, &Gains)>,
    alpha: f64,
    opts: &SlqOptions,
    jacobians: bool,
    r: &mut Rollout,
    s: &mut Scratch,
) -> Result<(), PlanError> {
    let n = u_ref.len();
    r.x[0].copy_from(x0);
    // on several threads, A, B are computed after the rollout, all steps at once
    let inline = jacobians && !model.parallel();
    for i in 0..n {
        let u = &mut r.u[i];
        u.copy_from(&u_ref[i]);
        if let Some((nominal, g)) = policy {
            // u += α u_ff + K (x - x_ref), summed as that expression is
            r.x[i].sub_to(&nominal.x[i], &mut s.dx);
            g.k[i].mul_to(&s.dx, &mut s.kdx);
            for j in 0..u.len() {
                u[j] += g.uff[i][j] * alpha + s.kdx[j];
            }
        }
        if let Some(b) = &opts.bounds {
            b.clamp(u);
        }
        model.step(&r.x[i], &r.u[i], inline, &mut s.eval)?;
        r.x[i + 1].copy_from(&s.eval.x_next);
        if inline {
            r.a[i].copy_from(&s.eval.a);
            r.b[i].copy_from(&s.eval.b);
        }
        r.t_c[i] = s.eval.t_c;
        r.energy[i] = s.eval.energy;
    }
    if inline {
        r.linearized_here();
    } else if jacobians {
        linearize(model, r, &mut s.eval)?;
    }
    r.cost = cost.total_in(&r.x, &r.u, &mut s.cost);
    Ok(())
}

/// Worst violation of the section constraints along a trajectory.
fn violation(constraints: &[&dyn SectionConstraint], xs: &[DVector<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (n, x) in xs.iter().enumerate().skip(1) {
        for c in constraints {
            if let Some((g, _)) = c.eval(n, x) {
                worst = worst.max(g);
            }
        }
    }
    worst
}

/// A and B along a rollout's own states and controls (the same inputs give the same states).
/// On [`SlqOptions::threads`] threads.
fn linearize<M: StepModel>(
    model: &mut Counting<'_, M>,
    r: &mut Rollout,
    eval: &mut StepEval,
) -> Result<(), PlanError> {
    model.linearize(&r.x, &r.u, eval, &mut r.a, &mut r.b)?;
    r.linearized_here();
    Ok(())
}

/// Steps 5-6: try α = 1, ½, … and keep the trial of least cost (thesis 4.2.1, step 6), among
/// those that lower the cost without worsening the worst section-constraint violation. The
/// trials stop once the cost rises again past an acceptable one (the minimum over α has been
/// passed) or the α run out. Never accepts a cost increase. Returns the accepted trial's α (the
/// trial itself, linearized, is left in `best`) and whether the deadline ended the trials (the
/// best trial is then returned only if it is linearized already).
#[allow(clippy::too_many_arguments)]
fn line_search<M: StepModel>(
    model: &mut Counting<'_, M>,
    cost: &Cost,
    x0: &DVector<f64>,
    cur: &Rollout,
    gains: &Gains,
    opts: &SlqOptions,
    constraints: &[&dyn SectionConstraint],
    (trial, best): (&mut Rollout, &mut Rollout),
    s: &mut Scratch,
) -> Result<(Option<f64>, bool), PlanError> {
    let allowed = violation(constraints, &cur.x).max(1e-6);
    // The full step is usually the best: linearize along it right away. Shorter trials roll out
    // without Jacobians and the chosen one is linearized afterwards (every trial, on several
    // threads: the chosen one's steps are then linearized all at once).
    // The α of the trial in `best`, and whether it is linearized.
    let mut found: Option<(f64, bool)> = None;
    for (i, &alpha) in opts.alphas.iter().enumerate() {
        let jac = i == 0 && !model.parallel();
        match rollout(
            model,
            cost,
            x0,
            &cur.u,
            Some((cur, gains)),
            alpha,
            opts,
            jac,
            trial,
            s,
        ) {
            Ok(()) => {
                // past an acceptable trial, a costlier one means the minimum over α is behind us
                if found.is_some() && trial.cost.is_finite() && trial.cost >= best.cost {
                    break;
                }
                if trial.cost.is_finite()
                    && trial.cost < cur.cost
                    && violation(constraints, &trial.x) <= allowed
                {
                    std::mem::swap(trial, best);
                    found = Some((alpha, jac));
                }
            }
            Err(PlanError::Model(_)) => continue,
            Err(PlanError::Deadline) => {
                return Ok((found.filter(|f| f.1).map(|f| f.0), true));
            }
            Err(e) => return Err(e),
        }
    }
    match found {
        Some((alpha, linearized)) => {
            if !linearized {
                match linearize(model, best, &mut s.eval) {
                    Err(PlanError::Deadline) => return Ok((None, true)),
                    r => r?,
                }
            }
            Ok((Some(alpha), false))
        }
        None => Ok((None, false)),
    }
}
