//! The planner benchmark of `footfall bench plan`: how long an N-step SLQ plan takes, cold and
//! warm-started one step later, against the step period it has to fit in (thesis 7.1: planning
//! must run well within one step), as data for the command line to render.
//!
//! The CGW plans over the cost band of Fig 7.2 / 7.3 (`deploy/terrains/cgw-cost-band.toml`), the
//! 5-link over the box (`deploy/terrains/box.toml`); the caller passes the terrain in.

use anyhow::{bail, Context, Result};
use footfall_model::poincare::JacobianMethod;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::curves::{OnProgress, Progress};
use footfall_planner::plan_report::PlanSetup;
use footfall_planner::{solve, solve_warm};
use serde::Serialize;

use crate::bench_jacobians::check_samples;
use crate::timing::{median, timed};

/// The default horizon of the benchmark.
pub const STEPS: usize = 10;

/// Where the stance foot starts by default, m. The CGW starts at 0 as in Fig 7.2 / 7.3 (the
/// band lies across its fourth nominal foothold). The 5-link starts at 0.1 m: from 0 its gait's
/// open-loop controls (the seed) trip over the box and fall at the 7th step (the hip goes below
/// the ground), so there would be no plan to time; from 0.1 m the seed walks all 10 steps.
pub fn default_start_x(kind: ModelKind) -> f64 {
    match kind {
        ModelKind::FiveLink => 0.1,
        _ => 0.0,
    }
}

/// The targets for a warm replan, as a fraction of one step period: 1 % for the CGW,
/// 5 % for the 5-link. Reported, not enforced.
pub fn warm_target(kind: ModelKind) -> f64 {
    match kind {
        ModelKind::FiveLink => 0.05,
        _ => 0.01,
    }
}

/// The built-in terrain (a file of `deploy/terrains/`) the benchmark plans `kind` over: the
/// CGW over the cost band of Fig 7.2 / 7.3, the 5-link over the box.
pub fn terrain_file(kind: ModelKind) -> Result<&'static str> {
    match kind {
        ModelKind::Cgw => Ok("cgw-cost-band.toml"),
        ModelKind::FiveLink => Ok("box.toml"),
        ModelKind::Nip => {
            bail!("bench plan runs the cgw or the five-link (the NIP has no plan benchmark)")
        }
    }
}

#[derive(Debug, Clone)]
pub struct PlanBenchRequest {
    pub kind: ModelKind,
    pub samples: usize,
    pub steps: usize,
    pub start_x: f64,
    /// The terrain planned over, and the name of its file ([`terrain_file`]) for the report.
    pub terrain: Terrain,
    pub terrain_file: &'static str,
    /// Threads that linearize (`SlqOptions::threads`); None: the solver's default (1).
    pub threads: Option<usize>,
}

/// Everything the benchmark (`footfall bench plan`) reports. The JSON keys are the field names; times in s.
#[derive(Debug, Clone, Serialize)]
pub struct PlanBenchReport {
    pub model: &'static str,
    pub terrain: &'static str,
    pub steps: usize,
    pub start_x_m: f64,
    pub samples: usize,
    /// Threads that linearized the rollouts (`SlqOptions::threads`).
    pub threads: usize,
    /// Median wall time of a cold solve (from the gait's controls), analytic Jacobians.
    pub solve_s: f64,
    /// solve_s / iterations (the whole solve when it took none).
    pub iteration_s: f64,
    pub iterations: usize,
    pub status: String,
    /// Mean predicted step period of the cold plan.
    pub step_period_s: f64,
    /// Median of a warm replan one step later: horizon shifted by one step (no terrain term on
    /// the new last step), from the plan's x_1, seeded with its shifted controls, reusing its
    /// linearization of the unchanged steps (`solve_warm`).
    pub warm_solve_s: f64,
    pub warm_iterations: usize,
    pub warm_status: String,
    /// warm_solve_s / step_period_s, and the target it is compared with.
    pub warm_fraction_of_step: f64,
    pub warm_target_fraction: f64,
    pub warm_within_target: bool,
    /// solve_s / step_period_s.
    pub cold_fraction_of_step: f64,
    /// Median of the same cold solve with forward-difference Jacobians.
    pub fd_solve_s: f64,
    pub fd_iterations: usize,
    pub fd_status: String,
    pub fd_over_analytic: f64,
    /// Every timed run, s.
    pub solve_samples_s: Vec<f64>,
    pub warm_samples_s: Vec<f64>,
    pub fd_samples_s: Vec<f64>,
}

/// Total progress ticks of a run with `n` samples.
pub fn total_ticks(n: usize) -> u64 {
    (2 + 3 * n) as u64
}

/// Run the benchmark. Progress goes to `on` (stages and ticks; `&|_| {}` for none).
pub fn compute(req: &PlanBenchRequest, on: OnProgress) -> Result<PlanBenchReport> {
    check_samples(req.samples)?;
    let (terrain, file, n) = (&req.terrain, req.terrain_file, req.samples);
    let stage = |what: &str| on(Progress::Stage(what));

    stage("finding the starting gait");
    let (steps, start_x) = (req.steps, req.start_x);
    let mut s = PlanSetup::new(
        req.kind,
        terrain.clone(),
        steps,
        start_x,
        JacobianMethod::Analytic,
    )?;
    let mut fd = PlanSetup::new(
        req.kind,
        terrain.clone(),
        steps,
        start_x,
        JacobianMethod::Forward,
    )?;
    if let Some(t) = req.threads {
        s.problem.options.threads = t;
        fd.problem.options.threads = t;
    }
    // the warm replan stops as the stack's planner's does for this model
    s.problem.options.warm_tol = footfall_planner::mpc::default_warm_tol(req.kind);
    let threads = s.problem.options.threads;
    on(Progress::Advance(2));

    stage("cold solves (analytic Jacobians)");
    let p = &mut s.problem;
    let (solve_samples_s, plan) = timed(0, n, on, || {
        solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).context("cold solve")
    })?;

    if let Some(why) = plan.status.reason() {
        bail!(
            "the cold {steps}-step plan from x = {start_x} m is infeasible, nothing to time: {why} \
             (try another --start-x)"
        );
    }

    stage("warm replans one step later");
    let mut shifted = p.cost.clone();
    shifted.shift(None);
    if plan.x.len() < 2 {
        bail!("the cold plan has no steps");
    }
    // solve_warm starts from x_1 with the shifted controls and reuses the cold plan's
    // linearization of the N-1 steps the shift leaves unchanged
    let (warm_samples_s, warm) = timed(0, n, on, || {
        solve_warm(&mut p.model, &shifted, &plan, &p.options, &[]).context("warm solve")
    })?;

    stage("cold solves (forward differences)");
    let q = &mut fd.problem;
    let (fd_samples_s, fd_plan) = timed(0, n, on, || {
        solve(&mut q.model, &q.cost, &q.x0, &q.seed, &q.options).context("cold solve (FD)")
    })?;
    stage("done");

    let solve_s = median(&solve_samples_s);
    let warm_solve_s = median(&warm_samples_s);
    let fd_solve_s = median(&fd_samples_s);
    let iterations = plan.iterations();
    let step_period_s = if plan.step_period.is_empty() {
        f64::NAN
    } else {
        plan.step_period.iter().sum::<f64>() / plan.step_period.len() as f64
    };
    let warm_fraction_of_step = warm_solve_s / step_period_s;
    let target = warm_target(req.kind);
    Ok(PlanBenchReport {
        model: req.kind.name(),
        terrain: file,
        steps,
        start_x_m: start_x,
        samples: n,
        threads,
        solve_s,
        iteration_s: solve_s / iterations.max(1) as f64,
        iterations,
        status: plan.status.tag().to_string(),
        step_period_s,
        warm_solve_s,
        warm_iterations: warm.iterations(),
        warm_status: warm.status.tag().to_string(),
        warm_fraction_of_step,
        warm_target_fraction: target,
        warm_within_target: warm_fraction_of_step < target,
        cold_fraction_of_step: solve_s / step_period_s,
        fd_solve_s,
        fd_iterations: fd_plan.iterations(),
        fd_status: fd_plan.status.tag().to_string(),
        fd_over_analytic: fd_solve_s / solve_s,
        solve_samples_s,
        warm_samples_s,
        fd_samples_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_cgw_plan_is_timed_cold_warm_and_with_differences() {
        let text = include_str!("../../deploy/terrains/cgw-cost-band.toml");
        let req = PlanBenchRequest {
            kind: ModelKind::Cgw,
            samples: 1,
            steps: 3,
            start_x: 0.0,
            terrain: Terrain::from_toml_str(text).unwrap(),
            terrain_file: terrain_file(ModelKind::Cgw).unwrap(),
            threads: Some(2),
        };
        let ticks = std::sync::atomic::AtomicU64::new(0);
        let on = |p: Progress| {
            if let Progress::Advance(n) = p {
                ticks.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
            }
        };
        let r = compute(&req, &on).unwrap();
        assert_eq!(ticks.into_inner(), total_ticks(1));
        assert_eq!(
            (r.terrain, r.steps, r.samples, r.threads),
            ("cgw-cost-band.toml", 3, 1, 2)
        );
        assert_eq!(r.solve_samples_s.len(), 1);
        assert!(r.solve_s > 0.0 && r.warm_solve_s > 0.0 && r.fd_solve_s > 0.0);
        assert!(
            r.step_period_s > 0.2 && r.step_period_s < 2.0,
            "{}",
            r.step_period_s
        );
        assert_eq!(r.warm_target_fraction, 0.01);
        assert_eq!(
            r.warm_within_target,
            r.warm_fraction_of_step < r.warm_target_fraction
        );
    }

    #[test]
    fn the_nip_and_no_samples_are_errors() {
        assert!(terrain_file(ModelKind::Nip).is_err());
        let req = PlanBenchRequest {
            kind: ModelKind::Cgw,
            samples: 0,
            steps: 3,
            start_x: 0.0,
            terrain: Terrain::flat(),
            terrain_file: "flat.toml",
            threads: None,
        };
        assert!(compute(&req, &|_| {})
            .unwrap_err()
            .to_string()
            .contains("--samples"));
    }
}
