//! `footfall plan`: an N-step SLQ plan of a walker over a terrain file (thesis 4.2, 7.1): the
//! footholds, the motion between them and the feedback gains, with the solver's iteration log.
//!
//! The setup is the planner's own (`planner/tests/walk.rs`): the starting gait on the terrain's
//! slope, the terrain-cost cloud over the horizon, the local convex fits around the nominal
//! footholds ([`walk_problem`]) and one [`solve`] from the gait's controls.

use std::fmt::Write as _;

use anyhow::{bail, Context, Result};
use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{ModelKind, Terrain, Walker};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::walk::{walk_problem, WalkProblem, WalkSettings};
use footfall_planner::{solve, Plan, Status};
use serde::Serialize;

use crate::args::{MethodArg, ModelArg};
use crate::examples::read_terrain;
use crate::output::{check_plot_path, print_json, wrote_plot};
use crate::output::{describe_slope, fmt_num, unit_of};
use clap::Args;
use std::path::PathBuf;

/// Plan N steps over a terrain file with SLQ: footholds, motion and feedback gains at once.
#[derive(Debug, Args)]
#[command(
    allow_negative_numbers = true,
    long_about = "Plan N steps of a walker over a terrain file with SLQ between Poincaré maps (thesis 4.2, 7.1): \
                  one optimization picks the footholds, shapes the motion between them and returns the feedback \
                  gains. The walk starts from the model's starting gait on the terrain's slope (see `footfall \
                  gait`) with the stance foot at --start-x; the terrain cost is the file's `cost` cloud or, \
                  without one, derived from its profile (corners, faces, height changes and gaps cost more), and \
                  is fitted by a convex quadratic around each nominal foothold (costs below \
                  1e-9 count as 0). The cost tracks the gait, pushes the footholds off costly terrain and \
                  weights the last step heavily so that the gait returns.\n\n\
                  Prints the status, the iteration log (cost, max ‖u_ff‖, line-search step α, regularization μ, \
                  time) and per step the planned and nominal foothold, the terrain cost at both, the predicted \
                  energy and step period and the controls. --plot writes an SVG after the thesis' Fig 7.2 / 7.3: \
                  (a) the terrain cost with the footholds of every iteration, (b) the cost per iteration, (c) the \
                  state deviation from the nominal gait per step, scaled by its max, (d) the energy deviation \
                  from the seed per step. The seed's energies are those of the gait's controls rolled out from \
                  the start (the solver's iteration 0).\n\n\
                  Models: cgw and five-link on any terrain; the NIP only on a downhill slope. The exit status is \
                  0 whenever a plan was computed, whatever its status (converged, max_iterations, \
                  line_search_failed, infeasible); bad input exits 1.\n\n\
                  Examples:\n  \
                  footfall plan --model cgw --terrain deploy/terrains/cgw-cost-band.toml --plot plan.svg\n  \
                  footfall plan --model five-link --terrain deploy/terrains/box.toml --steps 6 --json"
)]
pub struct PlanArgs {
    /// Walking model.
    #[arg(long, value_enum)]
    pub model: ModelArg,
    /// Terrain file, TOML: profile, gaps, slope (rad, positive downhill), cost (see deploy/terrains/).
    #[arg(long, value_name = "FILE")]
    pub terrain: PathBuf,
    /// Steps in the horizon, 1 to 50.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub steps: usize,
    /// Stance-foot position at the start, m (x in the walking direction).
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub start_x: f64,
    /// How to compute the Jacobians A, B of every step.
    #[arg(long, value_enum, default_value = "analytic")]
    pub method: MethodArg,
    /// Write the Fig 7.2 / 7.3-style figure (four panels) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: PlanArgs) -> Result<()> {
    if let Some(path) = &a.plot {
        check_plot_path(path)?;
    }
    let req = PlanRequest {
        kind: a.model.into(),
        terrain_path: a.terrain,
        steps: a.steps,
        start_x: a.start_x,
        method: a.method.into(),
    };
    let (report, cloud) = compute(&req)?;
    if a.json {
        print_json(&report)?;
    } else {
        print!("{}", render(&report));
    }
    if a.json && report.status != "converged" {
        match &report.status_reason {
            Some(why) => eprintln!("warning: the plan is {}: {why}", report.status),
            None => eprintln!("warning: the plan did not converge ({})", report.status),
        }
    }
    if let Some(path) = &a.plot {
        if report.iteration_log.is_empty() {
            eprintln!(
                "warning: not writing {}: the plan is {} and has no iterations to draw",
                path.display(),
                report.status
            );
            return Ok(());
        }
        crate::figures::plan_figure(path, &report, &cloud)?;
        wrote_plot(path, a.json);
    }
    Ok(())
}

/// Longest horizon `footfall plan` accepts.
pub const MAX_STEPS: usize = 50;

/// Reject a horizon of no steps or more than [`MAX_STEPS`].
pub fn check_steps(steps: usize) -> Result<()> {
    if steps == 0 || steps > MAX_STEPS {
        bail!("--steps must be between 1 and {MAX_STEPS}, got {steps}");
    }
    Ok(())
}

/// Reject a start position that is not a finite number.
pub fn check_start_x(start_x: f64) -> Result<()> {
    if !start_x.is_finite() {
        bail!("--start-x must be a finite number of metres, got {start_x}");
    }
    Ok(())
}

/// A walker's plan, set up and ready to solve.
pub struct PlanSetup {
    pub kind: ModelKind,
    pub terrain: Terrain,
    pub gait: Gait,
    /// The terrain-cost cloud over the horizon (what the local fits were made on).
    pub cloud: CostCloud,
    pub problem: WalkProblem,
    pub method: JacobianMethod,
}

/// Find the starting gait on the terrain's slope, derive the cost cloud over the horizon and
/// set up the `steps`-step problem from the stance foot at `start_x`.
pub fn setup(
    kind: ModelKind,
    terrain: Terrain,
    steps: usize,
    start_x: f64,
    method: JacobianMethod,
) -> Result<PlanSetup> {
    check_steps(steps)?;
    check_start_x(start_x)?;
    if kind == ModelKind::Nip && terrain.slope <= 0.0 {
        bail!(
            "the NIP is passive: on level or uphill ground it has no period-one gait to plan from; \
             give it a terrain with a downhill `slope` > 0 (this terrain: {}), or plan the cgw or \
             five-link",
            describe_slope(terrain.slope)
        );
    }
    let settings = Settings::default();
    let (walker, gait) = starting_gait(kind, terrain.slope, &settings).with_context(|| {
        format!(
            "finding the {} gait on {}",
            kind.name(),
            describe_slope(terrain.slope)
        )
    })?;
    let walker = walker.on(terrain.clone());
    // the horizon and a margin on either side (a metre per step covers every model's step)
    let reach = (steps + 2) as f64 * gait.step_length_m.abs().max(1.0) + 2.0;
    let cloud = CostCloud::from_terrain_in(
        &terrain,
        start_x - 1.0,
        start_x + reach,
        &DeriveParams::default(),
    );
    let ws = WalkSettings::for_model(kind, steps, start_x);
    let problem = walk_problem(walker, &gait, &cloud, &ws, method).with_context(|| {
        let span = match (cloud.points.first(), cloud.points.last()) {
            (Some(a), Some(b)) => format!("the terrain cost covers x = {} .. {} m", a[0], b[0]),
            _ => "the terrain has no cost points near the walk".to_string(),
        };
        format!(
            "setting up the {steps}-step {} plan from x = {start_x} m ({span})",
            kind.name()
        )
    })?;
    Ok(PlanSetup {
        kind,
        terrain,
        gait,
        cloud,
        problem,
        method,
    })
}

/// Solve the problem from its seed.
pub fn solve_problem(p: &mut WalkProblem) -> Result<Plan> {
    solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).context("solving the plan")
}

/// The energies J at x_1..N of the problem's seed, as the solver's iteration 0 sees them.
pub fn seed_energies(p: &mut WalkProblem) -> Vec<f64> {
    footfall_planner::rollout::seed_energies(
        &mut p.model,
        &p.x0,
        &p.seed,
        p.options.bounds.as_ref(),
    )
}

/// A status as its JSON tag and, when infeasible, the reason.
pub fn status_parts(s: &Status) -> (String, Option<String>) {
    let v = serde_json::to_value(s).unwrap_or_default();
    let tag = v["status"].as_str().unwrap_or("unknown").to_string();
    let reason = v["reason"].as_str().map(str::to_string);
    (tag, reason)
}

/// One line of the solver's log, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct IterationLine {
    pub iteration: usize,
    pub cost: f64,
    /// max_n ‖u_ff,n‖ of the backward pass that led to this iterate (0 for the seed).
    pub uff_norm: f64,
    /// Accepted line-search step (0 for the seed).
    pub alpha: f64,
    pub mu: f64,
    /// Time since the start of the solve, s.
    pub time_s: f64,
}

/// Everything `footfall plan` reports. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    pub model: &'static str,
    pub terrain_file: String,
    pub terrain_name: String,
    pub slope_rad: f64,
    pub method: JacobianMethod,
    pub steps: usize,
    pub start_x_m: f64,
    /// "converged", "max_iterations", "line_search_failed" or "infeasible".
    pub status: String,
    /// Why the plan is infeasible (only then).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status_reason: Option<String>,
    /// Accepted SLQ iterations.
    pub iterations: usize,
    /// Final cost J.
    pub cost: f64,
    /// J of the seed and of every accepted iterate.
    pub cost_per_iteration: Vec<f64>,
    /// Planned footholds x_stance + step of x_1..N, m.
    pub footholds_x: Vec<f64>,
    /// The gait's footholds the terrain polynomials were fitted around, m.
    pub nominal_footholds_x: Vec<f64>,
    /// Terrain cost (the cloud, interpolated) at the planned and at the nominal footholds.
    pub footstep_cost: Vec<f64>,
    pub nominal_footstep_cost: Vec<f64>,
    pub solve_time_s: f64,
    /// Mean predicted step period, s.
    pub step_period_s: f64,
    /// Period and step length of the starting gait the plan tracks.
    pub gait_period_s: f64,
    pub gait_step_length_m: f64,
    /// Predicted period of every step, s.
    pub step_periods_s: Vec<f64>,
    /// Predicted mechanical energy at x_1..N, J.
    pub energy_j: Vec<f64>,
    /// The same under the seed (the gait's controls), J.
    pub seed_energy_j: Vec<f64>,
    /// energy_j - seed_energy_j, J.
    pub energy_deviation_j: Vec<f64>,
    pub control_names: Vec<&'static str>,
    /// u*_0..N-1 (u_n drives the step that ends at foothold n + 1).
    pub controls: Vec<Vec<f64>>,
    pub state_names: Vec<&'static str>,
    /// x*_0..N.
    pub states: Vec<Vec<f64>>,
    /// The gait's states x_d,0..N the plan tracks.
    pub nominal_states: Vec<Vec<f64>>,
    /// Footholds of the seed and of every accepted iterate.
    pub iteration_footholds: Vec<Vec<f64>>,
    pub iteration_log: Vec<IterationLine>,
}

/// What the user asked for.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    pub kind: ModelKind,
    pub terrain_path: std::path::PathBuf,
    pub steps: usize,
    pub start_x: f64,
    pub method: JacobianMethod,
}

/// Set up and solve a plan; the report and the cost cloud (for the plot).
pub fn compute(req: &PlanRequest) -> Result<(PlanReport, CostCloud)> {
    check_steps(req.steps)?;
    check_start_x(req.start_x)?;
    let terrain = read_terrain(&req.terrain_path)?;
    let mut s = setup(req.kind, terrain, req.steps, req.start_x, req.method)?;
    let seed_energy_j = seed_energies(&mut s.problem);
    let plan = solve_problem(&mut s.problem)?;
    let report = report(
        &s,
        &plan,
        seed_energy_j,
        &req.terrain_path.display().to_string(),
    );
    Ok((report, s.cloud))
}

fn vecs(v: &[nalgebra::DVector<f64>]) -> Vec<Vec<f64>> {
    v.iter().map(|x| x.iter().copied().collect()).collect()
}

/// The report of a solved plan.
pub fn report(
    s: &PlanSetup,
    plan: &Plan,
    seed_energy_j: Vec<f64>,
    terrain_file: &str,
) -> PlanReport {
    let p = &s.problem;
    let cloud = &s.cloud;
    let (status, status_reason) = status_parts(&plan.status);
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let energy_deviation_j = plan
        .energy
        .iter()
        .zip(&seed_energy_j)
        .map(|(e, e0)| e - e0)
        .collect();
    PlanReport {
        model: s.kind.name(),
        terrain_file: terrain_file.to_string(),
        terrain_name: s.terrain.name.clone(),
        slope_rad: s.terrain.slope,
        method: s.method,
        steps: p.seed.len(),
        start_x_m: p.x0[0],
        status,
        status_reason,
        iterations: plan.iterations(),
        cost: plan.cost,
        cost_per_iteration: plan.log.iter().map(|l| l.cost).collect(),
        footholds_x: plan.footholds.clone(),
        nominal_footholds_x: p.nominal_footholds.clone(),
        footstep_cost: plan.footholds.iter().map(|&f| cloud.at(f)).collect(),
        nominal_footstep_cost: p.nominal_footholds.iter().map(|&f| cloud.at(f)).collect(),
        solve_time_s: plan.solve_time_s,
        step_period_s: mean(&plan.step_period),
        gait_period_s: s.gait.period_s,
        gait_step_length_m: s.gait.step_length_m,
        step_periods_s: plan.step_period.clone(),
        energy_j: plan.energy.clone(),
        seed_energy_j,
        energy_deviation_j,
        control_names: p.model.walker.control_names().to_vec(),
        controls: vecs(&plan.u),
        state_names: p.model.walker.state_names().to_vec(),
        states: vecs(&plan.x),
        nominal_states: vecs(&p.cost.x_des),
        iteration_footholds: plan.log.iter().map(|l| l.footholds.clone()).collect(),
        iteration_log: plan
            .log
            .iter()
            .map(|l| IterationLine {
                iteration: l.iteration,
                cost: l.cost,
                uff_norm: l.uff_norm,
                alpha: l.alpha,
                mu: l.mu,
                time_s: l.time_s,
            })
            .collect(),
    }
}

fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v:.3e}")
    }
}

/// A column header with its unit.
fn header(name: &str) -> String {
    match unit_of(name) {
        "" => name.to_string(),
        u => format!("{name} ({u})"),
    }
}

/// The human-readable report.
pub fn render(r: &PlanReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "SLQ plan: {}, {} steps from x_stance = {} m, {} Jacobians",
        r.model,
        r.steps,
        fmt_num(r.start_x_m),
        match r.method {
            JacobianMethod::Analytic => "analytic",
            JacobianMethod::Forward => "forward-difference",
            JacobianMethod::Central => "central-difference",
        }
    );
    let _ = writeln!(
        s,
        "terrain: \"{}\" ({}), {}",
        r.terrain_name,
        r.terrain_file,
        describe_slope(r.slope_rad)
    );
    let status = match &r.status_reason {
        Some(reason) => format!("{} ({reason})", r.status),
        None => r.status.clone(),
    };
    let Some(&cost0) = r.cost_per_iteration.first() else {
        let _ = writeln!(s, "status: {status}, nothing to show");
        return s;
    };
    let _ = writeln!(
        s,
        "status: {status}, {} iterations, {:.3} s; cost {} -> {}",
        r.iterations,
        r.solve_time_s,
        sci(cost0),
        sci(r.cost)
    );

    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  {:>4}  {:>11}  {:>10}  {:>9}  {:>9}  {:>9}",
        "iter", "cost", "|u_ff|", "alpha", "mu", "time (s)"
    );
    for l in &r.iteration_log {
        let (uff, alpha) = if l.iteration == 0 {
            ("-".to_string(), "-".to_string())
        } else {
            (sci(l.uff_norm), format!("{}", l.alpha))
        };
        let _ = writeln!(
            s,
            "  {:>4}  {:>11}  {uff:>10}  {alpha:>9}  {:>9.1e}  {:>9.4}",
            l.iteration,
            sci(l.cost),
            l.mu,
            l.time_s
        );
    }

    let _ = writeln!(s);
    let cols: Vec<String> = r.control_names.iter().map(|n| header(n)).collect();
    let mut line = format!(
        "  {:>4}  {:>12}  {:>11}  {:>10}  {:>8}  {:>8}  {:>10}  {:>10}",
        "step",
        "foothold (m)",
        "nominal (m)",
        "shift (m)",
        "cost",
        "cost@nom",
        "energy (J)",
        "period (s)"
    );
    for c in &cols {
        let _ = write!(line, "  {c:>12}");
    }
    let _ = writeln!(s, "{line}");
    for n in 0..r.footholds_x.len() {
        let f = r.footholds_x[n];
        let f0 = r.nominal_footholds_x.get(n).copied().unwrap_or(f64::NAN);
        let mut line = format!(
            "  {:>4}  {f:>12.4}  {f0:>11.4}  {:>+10.4}  {:>8.4}  {:>8.4}  {:>10.4}  {:>10.4}",
            n + 1,
            f - f0,
            r.footstep_cost[n],
            r.nominal_footstep_cost.get(n).copied().unwrap_or(f64::NAN),
            r.energy_j.get(n).copied().unwrap_or(f64::NAN),
            r.step_periods_s.get(n).copied().unwrap_or(f64::NAN),
        );
        if let Some(u) = r.controls.get(n) {
            for (c, v) in cols.iter().zip(u) {
                let w = c.chars().count().max(12);
                let _ = write!(line, "  {:>w$}", format!("{v:.4}"));
            }
        }
        let _ = writeln!(s, "{line}");
    }
    let total = |v: &[f64]| v.iter().sum::<f64>();
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "terrain cost at the footholds: {:.4} planned, {:.4} nominal; mean step period {:.4} s \
         (gait: {:.4} s, step {:.4} m)",
        total(&r.footstep_cost),
        total(&r.nominal_footstep_cost),
        r.step_period_s,
        r.gait_period_s,
        r.gait_step_length_m
    );
    let _ = writeln!(
        s,
        "step n lands at the foothold of x_n under the controls u_(n-1); cost is the terrain cost cloud \
         at the foothold; energy is at the pre-impact state x_n"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const BAND: &str = include_str!("../terrains/cgw-cost-band.toml");

    #[test]
    fn limits_are_checked() {
        assert!(check_steps(0).is_err());
        assert!(check_steps(51).is_err());
        assert!(check_steps(50).is_ok());
        let e = check_start_x(f64::NAN).unwrap_err().to_string();
        assert!(e.contains("--start-x"), "{e}");
    }

    #[test]
    fn seed_energies_are_the_iteration_zero_rollout() {
        let terrain = Terrain::from_toml_str(BAND).unwrap();
        let mut s = setup(ModelKind::Cgw, terrain, 4, 0.0, JacobianMethod::Analytic).unwrap();
        let e0 = seed_energies(&mut s.problem);
        let p = &mut s.problem;
        let opts = footfall_planner::SlqOptions {
            max_iterations: 0,
            ..p.options.clone()
        };
        let plan0 = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &opts).unwrap();
        assert_eq!(e0, plan0.energy);
        let plan = solve_problem(&mut s.problem).unwrap();
        let r = report(&s, &plan, e0, "band");
        assert_eq!(r.status, "converged");
        assert_eq!(r.footholds_x.len(), 4);
        assert_eq!(r.energy_deviation_j.len(), 4);
        assert_eq!(r.iteration_footholds.len(), r.iterations + 1);
        let text = render(&r);
        for key in ["converged", "foothold (m)", "u_i1 (N s)", "|u_ff|"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
    }

    #[test]
    fn tiny_edge_tails_do_not_break_the_fits() {
        // 10 five-link steps over the box: nominal footholds 3.26 m and 3.62 m see only the
        // ~1e-12 tails of the box's edge cost
        let terrain = Terrain::from_toml_str(include_str!("../terrains/box.toml")).unwrap();
        let s = setup(
            ModelKind::FiveLink,
            terrain,
            10,
            0.0,
            JacobianMethod::Analytic,
        )
        .unwrap();
        // the setup (whose fits used to fail here) succeeded, on a cloud that has such tails
        assert!(s.cloud.points.iter().any(|p| p[1] > 0.0 && p[1] < 1e-9));
        assert_eq!(s.problem.cost.terrain.len(), 10);
    }

    #[test]
    fn the_nip_on_flat_ground_is_a_clear_error() {
        let e = setup(
            ModelKind::Nip,
            Terrain::flat(),
            4,
            0.0,
            JacobianMethod::Analytic,
        )
        .err()
        .unwrap();
        let msg = format!("{e:#}");
        assert!(msg.contains("NIP") && msg.contains("slope"), "{msg}");
    }
}
