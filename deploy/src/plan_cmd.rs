//! `footfall plan`: an N-step SLQ plan of a walker over a terrain file (thesis 4.2, 7.1): the
//! footholds, the motion between them and the feedback gains, with the solver's iteration log.
//!
//! The setup and the solve are the planner's ([`PlanSetup::new`], `footfall_planner::plan_setup`):
//! this module reads the terrain file, prints the report and draws the figure.

use std::fmt::Write as _;

use anyhow::Result;
use footfall_model::poincare::JacobianMethod;
use footfall_model::ModelKind;
pub use footfall_planner::plan_report::{PlanReport, PlanSetup};
use footfall_planner::plan_setup::check_horizon;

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
                  is fitted by a quadratic (of any curvature) around each foothold of the current iterate, \
                  refitted as the footholds move (costs below 1e-9 count as 0); the line search takes the \
                  step of least cost. The cost tracks the gait, pushes the footholds off costly terrain and \
                  weights the last step heavily so that the gait returns.\n\n\
                  Prints the status, the iteration log (cost, max ‖u_ff‖, line-search step α, regularization μ, \
                  time) and per step the planned and nominal foothold, the terrain cost at both, the predicted \
                  energy and step period and the controls. --plot writes an SVG after the thesis' Fig 7.2 / 7.3: \
                  (a) the terrain cost with the footholds of every iteration, (b) the cost per iteration, (c) the \
                  state deviation from the nominal gait per step, scaled by its max, (d) the energy deviation \
                  from the seed per step, (e) the walker at every planned touchdown over the terrain, shaded by \
                  its terrain cost, to scale. The seed's energies are those of the gait's controls rolled out from \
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
    /// Write the Fig 7.2 / 7.3-style figure (five panels, the walker at every planned touchdown
    /// among them) to this file: SVG, or PNG when it ends in .png.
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
    let (report, setup) = compute(&req)?;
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
        footfall_figures::plan_figure(path, &report, &setup.cloud, &setup.terrain)?;
        wrote_plot(path, a.json);
    }
    Ok(())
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

/// Set up and solve a plan (the limits checked before the terrain file is read); the report
/// and the setup it was solved in (its terrain and cost cloud, for the plot).
pub fn compute(req: &PlanRequest) -> Result<(PlanReport, PlanSetup)> {
    check_horizon(req.steps, req.start_x)?;
    let terrain = read_terrain(&req.terrain_path)?;
    let mut s = PlanSetup::new(req.kind, terrain, req.steps, req.start_x, req.method)?;
    let report = s.solve_report(&req.terrain_path.display().to_string())?;
    Ok((report, s))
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
