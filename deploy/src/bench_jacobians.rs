//! `footfall bench jacobians`: time and accuracy of the analytic Jacobians of P against forward
//! and central differences (thesis Table 7.1), as `footfall_launch::bench_jacobians` measures them.

use std::fmt::Write as _;

use anyhow::Result;
use footfall_launch::bench_jacobians::{
    compute, default_slope, total_ticks, JacobianBenchReport, JacobianBenchRequest, THESIS_S,
};
use footfall_model::ModelKind;

use crate::args::{check_slope, ModelArg};
use crate::output::show_report;
use crate::output::{describe_slope, name_values, table, Column};
use clap::Args;

/// Time analytic Jacobians of P against forward and central differences (thesis Table 7.1).
#[derive(Debug, Args)]
#[command(
    allow_negative_numbers = true,
    long_about = "Time one evaluation of P without Jacobians, with analytic A, B, and with forward and central \
                  differences (median over --samples runs, after a warm-up), and measure each method's error \
                  against a reference (central differences at rtol 1e-13). Finite differences use the step \
                  with the smallest error from a sweep over 1e-3 ... 1e-8. The CGW runs at its passive 3° gait \
                  with u = [0.2, 0.3, 2, 1, 0.5, 0.2] so that every column of B is nontrivial; the thesis' \
                  Table 7.1 is shown beside. Progress goes to stderr.\n\n\
                  Example:\n  \
                  footfall bench jacobians --model cgw\n  \
                  footfall bench jacobians --model cgw --samples 50 --json"
)]
pub struct BenchArgs {
    /// Walking model.
    #[arg(long, value_enum, default_value = "cgw")]
    pub model: ModelArg,
    /// Terrain slope, rad, positive downhill in +x [default: 0.05236 (3°) for cgw and nip, 0 for five-link].
    #[arg(long, value_name = "RAD")]
    pub slope: Option<f64>,
    /// Timed runs per method (each a full evaluation of P); the median is reported.
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub samples: usize,
    /// Print one JSON object instead of the table (progress still goes to stderr).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: BenchArgs) -> Result<()> {
    let kind = ModelKind::from(a.model);
    let slope = a.slope.unwrap_or_else(|| default_slope(kind));
    check_slope(slope)?;
    let req = JacobianBenchRequest {
        kind,
        slope,
        samples: a.samples,
    };
    show_report(total_ticks(a.samples), a.json, render, |on| {
        compute(&req, on)
    })
}

fn ms(s: f64) -> String {
    format!("{:.3} ms", s * 1e3)
}

/// The columns of the table: the method, its time, error and FD step, and the thesis' time.
const COLUMNS: [Column; 8] = [
    Column::left("", "method", 9),
    Column::right(" ", "time", 10),
    Column::right(" ", "/analytic", 10),
    Column::right(" ", "FD step", 8),
    Column::right(" ", "error", 11),
    Column::right(" ", "error*", 11),
    Column::right("  | ", "thesis", 9),
    Column::right(" ", "/analytic", 10),
];

/// The human-readable table, with the thesis' Table 7.1 beside.
pub fn render(r: &JacobianBenchReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Jacobians of P: {} on {}",
        r.model,
        describe_slope(r.slope_rad)
    );
    let _ = writeln!(s, "  x = {}", name_values(&r.state_names, &r.state));
    let _ = writeln!(s, "  u = {}", name_values(&r.control_names, &r.control));
    let _ = writeln!(
        s,
        "  rtol {:e}, atol {:e}; one rollout: {} accepted / {} rejected steps, {} rhs evaluations, t_c = {:.4} s",
        r.rtol, r.atol, r.accepted_steps, r.rejected_steps, r.rhs_evals, r.t_c
    );
    let _ = writeln!(
        s,
        "  times: median of {} runs after {} warm-up runs",
        r.samples, r.warmup
    );
    let _ = writeln!(s);
    let mut rollout = vec![
        "rollout".to_string(),
        ms(r.rollout_s),
        format!("{:.2}x", 1.0 / r.analytic_over_rollout),
    ];
    rollout.extend(["-"; 5].map(String::from));
    let mut rows = vec![rollout];
    let t = &r.vs_tight_analytic;
    let methods = [
        ("analytic", r.analytic_s, 1.0, None),
        (
            "forward",
            r.forward_s,
            r.forward_over_analytic,
            Some(r.forward_step),
        ),
        (
            "central",
            r.central_s,
            r.central_over_analytic,
            Some(r.central_step),
        ),
    ];
    let errors = [
        [r.analytic_error, t.analytic_error],
        [r.forward_error, t.forward_error],
        [r.central_error, t.central_error],
    ];
    for (((name, time, ratio, h), [err, err_t]), thesis) in
        methods.into_iter().zip(errors).zip(THESIS_S)
    {
        rows.push(vec![
            name.to_string(),
            ms(time),
            format!("{ratio:.2}x"),
            h.map_or_else(|| "-".to_string(), |h| format!("{h:.0e}")),
            format!("{err:.2e}"),
            format!("{err_t:.2e}"),
            ms(thesis),
            format!("{:.1}x", thesis / THESIS_S[0]),
        ]);
    }
    s.push_str(&table(&COLUMNS, &rows));
    let _ = writeln!(s);
    let _ = writeln!(s, "  thesis: Table 7.1 (CGW), beside for comparison");
    let _ = writeln!(
        s,
        "  error:  max |J - J_ref| / max(1, |J_ref|) over [A | B], J_ref = Richardson-extrapolated central differences at rtol {:e}, steps {:e} and half that;",
        r.reference_rtol, r.reference_fd_step
    );
    let _ = writeln!(
        s,
        "          J_ref differs from analytic Jacobians at that rtol by {:.2e}, so smaller errors are not resolved",
        r.reference_check
    );
    let _ = writeln!(
        s,
        "  error*: the same against analytic Jacobians at rtol {:e}",
        r.reference_rtol
    );
    let _ = writeln!(
        s,
        "  FD step: the step (relative to max(1, |v|)) with the smallest error in the sweep 1e-3 ... 1e-8; {} / {} rollouts per Jacobian",
        r.forward_rollouts, r.central_rollouts
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_has_every_method_and_the_thesis_beside() {
        let req = JacobianBenchRequest {
            kind: ModelKind::Cgw,
            slope: default_slope(ModelKind::Cgw),
            samples: 3,
        };
        let text = render(&compute(&req, &|_| {}).unwrap());
        assert!(
            text.contains("0.930 ms") && text.contains("14.0x"),
            "{text}"
        );
        for method in ["rollout", "analytic", "forward", "central"] {
            assert!(
                text.lines().any(|l| l.trim_start().starts_with(method)),
                "{text}"
            );
        }
    }
}
