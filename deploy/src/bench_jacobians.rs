//! `footfall bench jacobians`: time and accuracy of the analytic Jacobians of P against forward
//! and central differences (thesis Table 7.1).

use std::fmt::Write as _;
use std::hint::black_box;

use anyhow::{anyhow, bail, Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::jacobian_accuracy::{
    jacobian_accuracy, TightErrors, ACCURACY_TICKS, REFERENCE_FD_STEP, REFERENCE_RTOL,
};
use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::{ModelKind, Walker};
use indicatif::ProgressBar;
use serde::Serialize;

use crate::output::{describe_slope, name_values};
use crate::timing::{median, timed};

use crate::args::{check_slope, ModelArg};
use crate::output::{print_json, progress_bar};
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
    let req = BenchRequest {
        kind,
        slope,
        samples: a.samples,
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

/// The CGW controls of the benchmark: the gait's, with both toe impulses and all hip gains on so
/// that every column of B is nontrivial.
pub const CGW_BENCH_CONTROLS: [f64; 6] = [0.2, 0.3, 2.0, 1.0, 0.5, 0.2];

/// Untimed evaluations before each timed series.
pub const WARMUP: usize = 5;

/// Thesis Table 7.1, CGW: analytic, forward, central, in seconds.
pub const THESIS_S: [f64; 3] = [0.93e-3, 6.85e-3, 12.99e-3];

/// The slope the benchmark runs on when none is given: 3° downhill for the CGW (its passive
/// gait) and the NIP, flat for the 5-link.
pub fn default_slope(kind: ModelKind) -> f64 {
    match kind {
        ModelKind::Cgw | ModelKind::Nip => 3f64.to_radians(),
        ModelKind::FiveLink => 0.0,
    }
}

#[derive(Debug, Clone)]
pub struct BenchRequest {
    pub kind: ModelKind,
    pub slope: f64,
    pub samples: usize,
}

/// Everything `footfall bench jacobians` reports. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub model: &'static str,
    pub slope_rad: f64,
    pub state_names: Vec<&'static str>,
    pub control_names: Vec<&'static str>,
    pub state: Vec<f64>,
    pub control: Vec<f64>,
    pub samples: usize,
    pub warmup: usize,
    pub rtol: f64,
    pub atol: f64,
    /// Medians of one evaluation, s.
    pub rollout_s: f64,
    pub analytic_s: f64,
    pub forward_s: f64,
    pub central_s: f64,
    pub forward_over_analytic: f64,
    pub central_over_analytic: f64,
    pub analytic_over_rollout: f64,
    /// max_rel_error of [A | B] against the reference.
    pub analytic_error: f64,
    pub forward_error: f64,
    pub central_error: f64,
    /// The best finite-difference steps (relative), used for the timings and errors above.
    pub forward_step: f64,
    pub central_step: f64,
    /// [step, error] of the sweeps (error null where the step failed).
    pub forward_sweep: Vec<(f64, Option<f64>)>,
    pub central_sweep: Vec<(f64, Option<f64>)>,
    /// The reference: Richardson-extrapolated central differences at rtol 1e-13; `reference_check` is
    /// its max_rel_error against analytic Jacobians at the same tolerance.
    pub reference_rtol: f64,
    pub reference_fd_step: f64,
    pub reference_check: f64,
    /// The same errors against analytic Jacobians at rtol 1e-13 (a reference without the
    /// O(h²) truncation error of central differences).
    pub vs_tight_analytic: TightErrors,
    /// Integrator statistics of one rollout (the analytic rollout takes the same steps).
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub rhs_evals: usize,
    /// Rollouts per finite-difference Jacobian (1 + n_p and 1 + 2 n_p, n_p = n_x + n_u).
    pub forward_rollouts: usize,
    pub central_rollouts: usize,
    pub t_c: f64,
}

/// Total progress ticks of a run with `n` samples.
pub fn total_ticks(n: usize) -> u64 {
    (ACCURACY_TICKS + 4 * (WARMUP + n)) as u64
}

/// Run the benchmark. Progress goes to `pb` (use `ProgressBar::hidden()` for none).
pub fn compute(req: &BenchRequest, pb: &ProgressBar) -> Result<BenchReport> {
    if req.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let settings = Settings::default();
    pb.set_message("finding the starting gait");
    let (w, gait) = starting_gait(req.kind, req.slope, &settings).with_context(|| {
        format!(
            "finding the {} gait on {}",
            req.kind.name(),
            describe_slope(req.slope)
        )
    })?;
    let x = gait.x.clone();
    let mut u = gait.u.clone();
    if req.kind == ModelKind::Cgw {
        u.copy_from_slice(&CGW_BENCH_CONTROLS);
    }
    let np = w.nx() + w.nu();
    let mut d = StepData::new(&w);
    let n = req.samples;
    // the median wall time of one evaluation of P after WARMUP untimed ones
    let time = |d: &mut StepData, m: Option<JacobianMethod>, s: &Settings| -> Result<f64> {
        let (t, _) = timed(WARMUP, n, pb, || {
            Ok(step(
                &w,
                black_box(&mut *d),
                black_box(&x),
                black_box(&u),
                m,
                s,
            )?)
        })?;
        Ok(median(&t))
    };
    let ctx = || {
        format!(
            "stepping {} from {} under {}",
            req.kind.name(),
            name_values(w.state_names(), &x),
            name_values(w.control_names(), &u)
        )
    };

    let tick = &mut |stage: &str| {
        if stage.is_empty() {
            pb.inc(1);
        } else {
            pb.set_message(stage.to_string());
        }
    };
    let acc = jacobian_accuracy(&w, &mut d, &x, &u, &settings, tick)
        .with_context(ctx)?
        .map_err(|why| anyhow!(why))?;
    let (forward_step, central_step) = (acc.forward.best_step, acc.central.best_step);
    pb.set_message("timing the plain rollout");
    let rollout_s = time(&mut d, None, &settings).with_context(ctx)?;
    let stats = d.stats;
    let t_c = d.t_c;
    pb.set_message("timing analytic Jacobians");
    let analytic_s = time(&mut d, Some(JacobianMethod::Analytic), &settings).with_context(ctx)?;
    pb.set_message("timing forward differences");
    let fs = Settings {
        fd_step: forward_step,
        ..settings
    };
    let forward_s = time(&mut d, Some(JacobianMethod::Forward), &fs).with_context(ctx)?;
    pb.set_message("timing central differences");
    let cs = Settings {
        fd_step: central_step,
        ..settings
    };
    let central_s = time(&mut d, Some(JacobianMethod::Central), &cs).with_context(ctx)?;
    pb.set_message("done");

    Ok(BenchReport {
        model: req.kind.name(),
        slope_rad: req.slope,
        state_names: w.state_names().to_vec(),
        control_names: w.control_names().to_vec(),
        state: x.clone(),
        control: u.clone(),
        samples: n,
        warmup: WARMUP,
        rtol: settings.tol.rtol,
        atol: settings.tol.atol,
        rollout_s,
        analytic_s,
        forward_s,
        central_s,
        forward_over_analytic: forward_s / analytic_s,
        central_over_analytic: central_s / analytic_s,
        analytic_over_rollout: analytic_s / rollout_s,
        analytic_error: acc.analytic_error,
        forward_error: acc.forward.best_error,
        central_error: acc.central.best_error,
        forward_step,
        central_step,
        forward_sweep: acc.forward.rows,
        central_sweep: acc.central.rows,
        reference_rtol: REFERENCE_RTOL,
        reference_fd_step: REFERENCE_FD_STEP,
        reference_check: acc.reference_check,
        vs_tight_analytic: acc.vs_tight_analytic,
        accepted_steps: stats.accepted,
        rejected_steps: stats.rejected,
        rhs_evals: stats.rhs_evals,
        forward_rollouts: 1 + np,
        central_rollouts: 1 + 2 * np,
        t_c,
    })
}

fn ms(s: f64) -> String {
    format!("{:.3} ms", s * 1e3)
}

/// The human-readable table, with the thesis' Table 7.1 beside.
pub fn render(r: &BenchReport) -> String {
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
    let _ = writeln!(
        s,
        "  {:<9} {:>10} {:>10} {:>8} {:>11} {:>11}  | {:>9} {:>10}",
        "method", "time", "/analytic", "FD step", "error", "error*", "thesis", "/analytic"
    );
    let _ = writeln!(
        s,
        "  {:<9} {:>10} {:>10} {:>8} {:>11} {:>11}  | {:>9} {:>10}",
        "rollout",
        ms(r.rollout_s),
        format!("{:.2}x", 1.0 / r.analytic_over_rollout),
        "-",
        "-",
        "-",
        "-",
        "-"
    );
    let t = &r.vs_tight_analytic;
    let rows = [
        (
            "analytic",
            r.analytic_s,
            1.0,
            None,
            r.analytic_error,
            t.analytic_error,
            THESIS_S[0],
        ),
        (
            "forward",
            r.forward_s,
            r.forward_over_analytic,
            Some(r.forward_step),
            r.forward_error,
            t.forward_error,
            THESIS_S[1],
        ),
        (
            "central",
            r.central_s,
            r.central_over_analytic,
            Some(r.central_step),
            r.central_error,
            t.central_error,
            THESIS_S[2],
        ),
    ];
    for (name, time, ratio, h, err, err_t, thesis) in rows {
        let h = h.map_or_else(|| "-".to_string(), |h| format!("{h:.0e}"));
        let _ = writeln!(
            s,
            "  {name:<9} {:>10} {:>10} {h:>8} {err:>11.2e} {err_t:>11.2e}  | {:>9} {:>10}",
            ms(time),
            format!("{ratio:.2}x"),
            ms(thesis),
            format!("{:.1}x", thesis / THESIS_S[0]),
        );
    }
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
    use footfall_model::jacobian_accuracy::FD_STEPS;

    #[test]
    fn small_run_is_consistent() {
        let req = BenchRequest {
            kind: ModelKind::Cgw,
            slope: default_slope(ModelKind::Cgw),
            samples: 3,
        };
        let r = compute(&req, &ProgressBar::hidden()).unwrap();
        assert_eq!(r.control, CGW_BENCH_CONTROLS.to_vec());
        for t in [r.rollout_s, r.analytic_s, r.forward_s, r.central_s] {
            assert!(t > 0.0 && t.is_finite());
        }
        assert!(
            r.reference_check < 1e-5,
            "reference check {}",
            r.reference_check
        );
        assert!(
            r.analytic_error < 1e-5,
            "analytic error {}",
            r.analytic_error
        );
        assert!(FD_STEPS.contains(&r.forward_step) && FD_STEPS.contains(&r.central_step));
        assert_eq!(r.forward_sweep.len(), FD_STEPS.len());
        assert_eq!(r.forward_rollouts, 11);
        assert_eq!(r.central_rollouts, 21);
        let text = render(&r);
        assert!(
            text.contains("0.930 ms") && text.contains("14.0x"),
            "{text}"
        );
    }
}
