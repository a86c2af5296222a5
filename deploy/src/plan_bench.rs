//! `footfall bench plan`: how long a 10-step SLQ plan takes, cold and warm-started, against the
//! step period it has to fit in (thesis 7.1: planning must run well within one step).
//!
//! The CGW plans over the cost band of Fig 7.2 / 7.3 (`terrains/cgw-cost-band.toml`), the 5-link
//! over the box (`terrains/box.toml`); both files are compiled in, so this runs from any
//! directory.

use std::fmt::Write as _;

use anyhow::{bail, Context, Result};
use footfall_model::poincare::JacobianMethod;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::{solve, solve_warm};
use indicatif::ProgressBar;
use serde::Serialize;

use crate::args::ModelArg;
use crate::output::{print_json, progress_bar};
use crate::plan_cmd::setup;
use crate::timing::{median, timed};
use clap::Args;

/// Time a 10-step SLQ plan: cold, warm-started one step later, and with finite differences.
#[derive(Debug, Args)]
#[command(
    long_about = "Time a 10-step (--steps) SLQ plan, median over --samples solves each: a cold solve from the gait's \
                  controls with analytic Jacobians, a warm replan one step later (the horizon shifted by one \
                  step with no terrain term on the new last step, from the plan's x_1, seeded with its shifted \
                  controls), and the cold solve with forward-difference Jacobians. Reports the iterations, the \
                  time per iteration, the mean predicted step period and the warm replan as a fraction of one \
                  step (targets: < 1% for the CGW, < 5% for the 5-link; reported, not enforced). The CGW plans \
                  over the cost band of Fig 7.2 / 7.3 (deploy/terrains/cgw-cost-band.toml) from x = 0, the \
                  5-link over deploy/terrains/box.toml from x = 0.1 m (from 0 the seed, its gait's open-loop \
                  controls, falls on the box at the 7th step); both files are built in. Progress goes to \
                  stderr.\n\n\
                  Examples:\n  \
                  footfall bench plan --model cgw\n  \
                  footfall bench plan --model five-link --samples 3 --json"
)]
pub struct BenchPlanArgs {
    /// Walking model: cgw (cost band) or five-link (box).
    #[arg(long, value_enum, default_value = "cgw")]
    pub model: ModelArg,
    /// Timed solves of each kind (cold, warm, finite differences); the median is reported.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub samples: usize,
    /// Steps in the horizon, 1 to 50.
    #[arg(long, value_name = "N", default_value_t = STEPS)]
    pub steps: usize,
    /// Stance-foot position at the start, m [default: 0 for cgw, 0.1 for five-link].
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub start_x: Option<f64>,
    /// Print one JSON object instead of the table (progress still goes to stderr).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: BenchPlanArgs) -> Result<()> {
    let kind = ModelKind::from(a.model);
    let req = PlanBenchRequest {
        kind,
        samples: a.samples,
        steps: a.steps,
        start_x: a.start_x.unwrap_or_else(|| default_start_x(kind)),
    };
    let pb = progress_bar(total_ticks(a.samples));
    let report = compute(&req, &pb);
    pb.finish_and_clear();
    let report = report?;
    if a.json {
        print_json(&report)
    } else {
        print!("{}", render(&report));
        Ok(())
    }
}

pub const CGW_TERRAIN: &str = include_str!("../terrains/cgw-cost-band.toml");
pub const BOX_TERRAIN: &str = include_str!("../terrains/box.toml");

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

#[derive(Debug, Clone)]
pub struct PlanBenchRequest {
    pub kind: ModelKind,
    pub samples: usize,
    pub steps: usize,
    pub start_x: f64,
}

/// Everything `footfall bench plan` reports. The JSON keys are the field names; times in s.
#[derive(Debug, Clone, Serialize)]
pub struct PlanBenchReport {
    pub model: &'static str,
    pub terrain: &'static str,
    pub steps: usize,
    pub start_x_m: f64,
    pub samples: usize,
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

/// Run the benchmark. Progress goes to `pb` (use `ProgressBar::hidden()` for none).
pub fn compute(req: &PlanBenchRequest, pb: &ProgressBar) -> Result<PlanBenchReport> {
    if req.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let (text, file) = match req.kind {
        ModelKind::Cgw => (CGW_TERRAIN, "cgw-cost-band.toml"),
        ModelKind::FiveLink => (BOX_TERRAIN, "box.toml"),
        ModelKind::Nip => {
            bail!("bench plan runs the cgw or the five-link (the NIP has no plan benchmark)")
        }
    };
    let terrain = Terrain::from_toml_str(text).with_context(|| format!("the built-in {file}"))?;
    let n = req.samples;

    pb.set_message("finding the starting gait");
    let (steps, start_x) = (req.steps, req.start_x);
    let mut s = setup(
        req.kind,
        terrain.clone(),
        steps,
        start_x,
        JacobianMethod::Analytic,
    )?;
    let mut fd = setup(req.kind, terrain, steps, start_x, JacobianMethod::Forward)?;
    pb.inc(2);

    pb.set_message("cold solves (analytic Jacobians)");
    let p = &mut s.problem;
    let (solve_samples_s, plan) = timed(0, n, pb, || {
        solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).context("cold solve")
    })?;

    if let Some(why) = plan.status.reason() {
        bail!(
            "the cold {steps}-step plan from x = {start_x} m is infeasible, nothing to time: {why} \
             (try another --start-x)"
        );
    }

    pb.set_message("warm replans one step later");
    let mut shifted = p.cost.clone();
    shifted.shift(None);
    if plan.x.len() < 2 {
        anyhow::bail!("the cold plan has no steps");
    }
    // solve_warm starts from x_1 with the shifted controls and reuses the cold plan's
    // linearization of the N-1 steps the shift leaves unchanged
    let (warm_samples_s, warm) = timed(0, n, pb, || {
        solve_warm(&mut p.model, &shifted, &plan, &p.options, &[]).context("warm solve")
    })?;

    pb.set_message("cold solves (forward differences)");
    let q = &mut fd.problem;
    let (fd_samples_s, fd_plan) = timed(0, n, pb, || {
        solve(&mut q.model, &q.cost, &q.x0, &q.seed, &q.options).context("cold solve (FD)")
    })?;
    pb.set_message("done");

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

fn ms(s: f64) -> String {
    format!("{:.2} ms", s * 1e3)
}

/// The human-readable table.
pub fn render(r: &PlanBenchReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "SLQ plan timing: {}, {} steps from x_stance = {} m on terrains/{}, median of {} solves each",
        r.model,
        r.steps,
        r.start_x_m,
        r.terrain,
        r.samples
    );
    let _ = writeln!(s, "  mean predicted step period {:.4} s", r.step_period_s);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  {:<26} {:>11} {:>6} {:>12} {:>9}  status",
        "solve", "time", "iters", "per iter", "of a step"
    );
    let rows = [
        ("cold, analytic", r.solve_s, r.iterations, &r.status),
        (
            "warm (shifted), analytic",
            r.warm_solve_s,
            r.warm_iterations,
            &r.warm_status,
        ),
        (
            "cold, forward differences",
            r.fd_solve_s,
            r.fd_iterations,
            &r.fd_status,
        ),
    ];
    for (name, t, it, status) in rows {
        let _ = writeln!(
            s,
            "  {name:<26} {:>11} {it:>6} {:>12} {:>8.2}%  {status}",
            ms(t),
            ms(t / it.max(1) as f64),
            100.0 * t / r.step_period_s
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  warm replan: {:.2}% of a step (target < {:.0}%: {}); forward differences {:.1}x the analytic solve",
        100.0 * r.warm_fraction_of_step,
        100.0 * r.warm_target_fraction,
        if r.warm_within_target { "met" } else { "not met" },
        r.fd_over_analytic
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_terrains_parse() {
        assert!(Terrain::from_toml_str(CGW_TERRAIN).is_ok());
        assert!(Terrain::from_toml_str(BOX_TERRAIN).is_ok());
    }
}
