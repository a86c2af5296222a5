//! `footfall step`: one evaluation of the Poincaré map P and its Jacobians A, B
//! (`footfall_model::report::step_from`).

use std::fmt::Write as _;

use anyhow::Result;
use footfall_model::poincare::JacobianMethod;
use footfall_model::report::step_from;
pub use footfall_model::report::StepReport;
use footfall_model::terrain::Terrain;
use footfall_model::{AnyWalker, ModelKind, Walker};

use crate::args::{check_len, parse_values};
use crate::args::{resolve_slope, MethodArg, ModelArg};
use crate::output::print_json;
use crate::output::{describe_slope, matrix_table, name_values, unit_of};
use clap::Args;

/// Take one step of the Poincaré map P and print A = ∂P/∂x, B = ∂P/∂u.
#[derive(Debug, Args)]
#[command(
    allow_negative_numbers = true,
    long_about = "Take one step of the Poincaré map from a pre-impact section state x under the once-per-step \
                  controls u: print x_next = P(x, u), the swing duration t_c, the Jacobians A = ∂P/∂x and \
                  B = ∂P/∂u, and the mechanical energy before and after.\n\n\
                  Without --state or --control the starting gait's are used (see `footfall gait`). The starting \
                  gait is found in any case when it exists: the CGW's hip PD acts about its swing trajectory.\n\n\
                  Example:\n  \
                  footfall step --model cgw --state 0,0.5,-1.2,1.0 --control 0,0.3,2,1,0.5,0.2 --method central\n  \
                  footfall step --model cgw --json"
)]
pub struct StepArgs {
    /// Walking model.
    #[arg(long, value_enum)]
    pub model: ModelArg,
    /// Terrain slope, rad, positive downhill in +x [default: 0 for cgw and five-link, 0.05236 (3°) for nip].
    #[arg(long, value_name = "RAD")]
    pub slope: Option<f64>,
    /// Pre-impact section state x, comma-separated: cgw x_stance,step (m), dtheta1,dtheta2 (rad/s); nip
    /// x_stance,step (m), dtheta1 (rad/s); five-link x_stance,step (m), knee_stance,knee_swing,torso (rad),
    /// dtheta1..dtheta5 (rad/s) [default: the starting gait's].
    #[arg(long, value_name = "X1,X2,...", allow_hyphen_values = true)]
    pub state: Option<String>,
    /// Once-per-step controls u, comma-separated: cgw u_i1,u_i2 (N s), kp1,kp2 (N m/rad), kd1,kd2 (N m s/rad);
    /// nip next_step (m); five-link kp3,kp4 (N m/rad), kd3,kd4 (N m s/rad), l_step (m), l_swing (fraction of
    /// leg length) [default: the starting gait's].
    #[arg(long, value_name = "U1,U2,...", allow_hyphen_values = true)]
    pub control: Option<String>,
    /// How to compute A and B.
    #[arg(long, value_enum, default_value = "analytic")]
    pub method: MethodArg,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: StepArgs) -> Result<()> {
    let kind = ModelKind::from(a.model);
    let (slope, note) = resolve_slope(kind, a.slope)?;
    let req = StepRequest {
        kind,
        slope,
        state: a.state,
        control: a.control,
        method: a.method.into(),
    };
    let (report, mut notes) = compute(&req)?;
    if a.json {
        for n in &notes {
            eprintln!("warning: {n}");
        }
        print_json(&report)
    } else {
        if let Some(n) = note {
            notes.insert(0, n);
        }
        print!("{}", render(&report, &notes));
        Ok(())
    }
}

/// What the user asked for.
#[derive(Debug, Clone)]
pub struct StepRequest {
    pub kind: ModelKind,
    pub slope: f64,
    /// Comma-separated section state, or `None` for the starting gait's.
    pub state: Option<String>,
    /// Comma-separated controls, or `None` for the starting gait's.
    pub control: Option<String>,
    pub method: JacobianMethod,
}

fn parse_opt(option: &str, text: &Option<String>, names: &[&str]) -> Result<Option<Vec<f64>>> {
    match text {
        None => Ok(None),
        Some(t) => {
            let v = parse_values(option, t)?;
            check_len(option, names, &v)?;
            Ok(Some(v))
        }
    }
}

fn terrain(slope: f64) -> Terrain {
    if slope == 0.0 {
        Terrain::flat()
    } else {
        Terrain::sloped(slope)
    }
}

/// Evaluate one step; the report and the warnings to show with the human output.
pub fn compute(req: &StepRequest) -> Result<(StepReport, Vec<String>)> {
    // the names, to validate the inputs before the (slower) gait search
    let bare = AnyWalker::new(req.kind, terrain(req.slope))?;
    let state = parse_opt("--state", &req.state, bare.state_names())?;
    let control = parse_opt("--control", &req.control, bare.control_names())?;
    let (report, note) = step_from(req.kind, req.slope, bare, state, control, req.method)?;
    Ok((report, note.into_iter().collect()))
}

fn method_name(m: JacobianMethod) -> &'static str {
    match m {
        JacobianMethod::Analytic => "analytic (sensitivities + impact-time gradient)",
        JacobianMethod::Forward => "forward differences",
        JacobianMethod::Central => "central differences",
    }
}

/// The human-readable report.
pub fn render(r: &StepReport, notes: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model    {} on {}", r.model, describe_slope(r.slope_rad));
    for n in notes {
        let _ = writeln!(s, "note     {n}");
    }
    let _ = writeln!(
        s,
        "state    {}  ({})",
        name_values(&r.state_names, &r.state),
        r.state_source
    );
    let _ = writeln!(
        s,
        "control  {}  ({})",
        name_values(&r.control_names, &r.control),
        r.control_source
    );
    let _ = writeln!(s, "method   {}", method_name(r.method));
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "t_c      {:.6} s  ({} accepted / {} rejected integrator steps, {} rhs evaluations)",
        r.t_c, r.stats.accepted_steps, r.stats.rejected_steps, r.stats.rhs_evals
    );
    let _ = writeln!(s, "x_next:");
    let w = r.state_names.iter().map(|n| n.len()).max().unwrap_or(0);
    for ((name, v), x) in r.state_names.iter().zip(&r.x_next).zip(&r.state) {
        let _ = writeln!(
            s,
            "  {name:w$} = {v:>12.6} {:<6} (was {x:.6})",
            unit_of(name)
        );
    }
    let _ = writeln!(s, "energy (total mechanical, potential from z = 0):");
    let _ = writeln!(s, "  before (pre-impact)    {:>12.6} J", r.energy_before_j);
    let _ = writeln!(
        s,
        "  just after impact      {:>12.6} J",
        r.energy_after_impact_j
    );
    let _ = writeln!(s, "  after (next touchdown) {:>12.6} J", r.energy_after_j);
    let _ = writeln!(s);
    let row_names: Vec<String> = r.state_names.iter().map(|n| format!("{n}'")).collect();
    let _ = writeln!(s, "A = ∂x_next/∂x (rows: x_next, columns: x):");
    s.push_str(&matrix_table(&r.a, &row_names, &r.state_names));
    let _ = writeln!(s, "B = ∂x_next/∂u (rows: x_next, columns: u):");
    s.push_str(&matrix_table(&r.b, &row_names, &r.control_names));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(state: Option<&str>, control: Option<&str>) -> StepRequest {
        StepRequest {
            kind: ModelKind::Cgw,
            slope: 3f64.to_radians(),
            state: state.map(Into::into),
            control: control.map(Into::into),
            method: JacobianMethod::Analytic,
        }
    }

    #[test]
    fn renders_the_step_from_the_starting_gait() {
        let (r, notes) = compute(&req(None, None)).unwrap();
        assert_eq!(r.state_source, "starting gait");
        let text = render(&r, &notes);
        assert!(text.contains("A = ") && text.contains("dtheta2'") && text.contains("kd2"));
    }

    #[test]
    fn rejects_bad_inputs_early() {
        let e = compute(&req(Some("0,0.5"), Some("0,0,0,0,0,0")))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--state needs 4 values (x_stance, step, dtheta1, dtheta2), got 2"
        );
        let e = compute(&req(None, Some("0,x,0,0,0,0")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--control") && e.contains("`x`"), "{e}");
    }

    #[test]
    fn library_errors_are_errors() {
        // a step longer than two legs reach
        let e = compute(&req(Some("0,2.5,-1,1"), Some("0,0,0,0,0,0"))).unwrap_err();
        assert!(format!("{e:#}").contains("infeasible"), "{e:#}");
    }
}
