//! `footfall bench jacobians`: time and accuracy of the analytic Jacobians of P against forward
//! and central differences (thesis Table 7.1).

use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{max_rel_error, step, JacobianMethod, Settings, StepData};
use footfall_model::{AnyWalker, ModelKind, Walker};
use indicatif::ProgressBar;
use nalgebra::DMatrix;
use serde::Serialize;

use crate::common::{describe_slope, name_values};

/// Finite-difference steps (relative to max(1, |v|)) tried for forward and central differences.
pub const FD_STEPS: [f64; 11] = [1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8];

/// The CGW controls of the benchmark: the gait's, with both toe impulses and all hip gains on so
/// that every column of B is nontrivial.
pub const CGW_BENCH_CONTROLS: [f64; 6] = [0.2, 0.3, 2.0, 1.0, 0.5, 0.2];

/// Relative tolerance of the reference integration.
pub const REFERENCE_RTOL: f64 = 1e-13;
/// Central-difference step of the reference.
pub const REFERENCE_FD_STEP: f64 = 1e-5;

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
    /// The reference: central differences at rtol 1e-13 and step 1e-5; `reference_check` is
    /// its max_rel_error against analytic Jacobians at the same tolerance.
    pub reference_rtol: f64,
    pub reference_fd_step: f64,
    pub reference_check: f64,
    /// Integrator statistics of one rollout (the analytic rollout takes the same steps).
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub rhs_evals: usize,
    /// Rollouts per finite-difference Jacobian (1 + n_p and 1 + 2 n_p, n_p = n_x + n_u).
    pub forward_rollouts: usize,
    pub central_rollouts: usize,
    pub t_c: f64,
}

/// [A | B] of the last evaluation.
fn ab(d: &StepData) -> DMatrix<f64> {
    let (nx, nu) = (d.a.ncols(), d.b.ncols());
    DMatrix::from_fn(d.a.nrows(), nx + nu, |i, j| if j < nx { d.a[(i, j)] } else { d.b[(i, j - nx)] })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

struct Point<'a> {
    w: &'a AnyWalker,
    x: &'a [f64],
    u: &'a [f64],
}

impl Point<'_> {
    fn eval(&self, d: &mut StepData, m: Option<JacobianMethod>, s: &Settings) -> Result<()> {
        step(self.w, d, self.x, self.u, m, s)?;
        Ok(())
    }

    fn jacobian(&self, d: &mut StepData, m: JacobianMethod, s: &Settings) -> Result<DMatrix<f64>> {
        self.eval(d, Some(m), s)?;
        Ok(ab(d))
    }

    /// Median wall time of one evaluation over `n` runs after `WARMUP` untimed ones.
    fn time(&self, d: &mut StepData, m: Option<JacobianMethod>, s: &Settings, n: usize, pb: &ProgressBar) -> Result<f64> {
        for _ in 0..WARMUP {
            self.eval(d, m, s)?;
            pb.inc(1);
        }
        let mut t = Vec::with_capacity(n);
        for _ in 0..n {
            let start = Instant::now();
            step(self.w, black_box(&mut *d), black_box(self.x), black_box(self.u), m, s)?;
            t.push(start.elapsed().as_secs_f64());
            pb.inc(1);
        }
        Ok(median(&mut t))
    }

    /// Errors of a method against the reference over the step sweep; the best (step, error).
    fn sweep(
        &self,
        d: &mut StepData,
        m: JacobianMethod,
        base: &Settings,
        reference: &DMatrix<f64>,
        pb: &ProgressBar,
    ) -> (Vec<(f64, Option<f64>)>, Option<(f64, f64)>) {
        let mut rows = Vec::new();
        let mut best: Option<(f64, f64)> = None;
        for h in FD_STEPS {
            let s = Settings { fd_step: h, ..*base };
            let err = self.jacobian(d, m, &s).ok().map(|j| max_rel_error(&j, reference));
            if let Some(e) = err {
                if best.is_none_or(|(_, be)| e < be) {
                    best = Some((h, e));
                }
            }
            rows.push((h, err));
            pb.inc(1);
        }
        (rows, best)
    }
}

/// Total progress ticks of a run with `n` samples.
pub fn total_ticks(n: usize) -> u64 {
    (2 + 1 + 2 * FD_STEPS.len() + 4 * (WARMUP + n)) as u64
}

/// Run the benchmark. Progress goes to `pb` (use `ProgressBar::hidden()` for none).
pub fn run(req: &BenchRequest, pb: &ProgressBar) -> Result<BenchReport> {
    if req.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let settings = Settings::default();
    pb.set_message("finding the starting gait");
    let (w, gait) = starting_gait(req.kind, req.slope, &settings)
        .with_context(|| format!("finding the {} gait on {}", req.kind.name(), describe_slope(req.slope)))?;
    let x = gait.x.clone();
    let mut u = gait.u.clone();
    if req.kind == ModelKind::Cgw {
        u.copy_from_slice(&CGW_BENCH_CONTROLS);
    }
    let p = Point { w: &w, x: &x, u: &u };
    let np = w.nx() + w.nu();
    let mut d = StepData::new(&w);
    let ctx = || format!("stepping {} from {} under {}", req.kind.name(), name_values(w.state_names(), &x), name_values(w.control_names(), &u));

    pb.set_message("reference Jacobians (rtol 1e-13)");
    let tight = Settings { tol: settings.tol.with_rtol(REFERENCE_RTOL), fd_step: REFERENCE_FD_STEP };
    let reference = p.jacobian(&mut d, JacobianMethod::Central, &tight).with_context(ctx)?;
    pb.inc(1);
    let analytic_tight = p.jacobian(&mut d, JacobianMethod::Analytic, &tight).with_context(ctx)?;
    pb.inc(1);
    let reference_check = max_rel_error(&analytic_tight, &reference);

    pb.set_message("errors");
    let analytic_error = max_rel_error(&p.jacobian(&mut d, JacobianMethod::Analytic, &settings).with_context(ctx)?, &reference);
    pb.inc(1);
    pb.set_message("forward-difference step sweep");
    let (forward_sweep, fbest) = p.sweep(&mut d, JacobianMethod::Forward, &settings, &reference, pb);
    pb.set_message("central-difference step sweep");
    let (central_sweep, cbest) = p.sweep(&mut d, JacobianMethod::Central, &settings, &reference, pb);
    let (forward_step, forward_error) = fbest.context("forward differences failed at every step size")?;
    let (central_step, central_error) = cbest.context("central differences failed at every step size")?;

    let n = req.samples;
    pb.set_message("timing the plain rollout");
    let rollout_s = p.time(&mut d, None, &settings, n, pb).with_context(ctx)?;
    let stats = d.stats;
    let t_c = d.t_c;
    pb.set_message("timing analytic Jacobians");
    let analytic_s = p.time(&mut d, Some(JacobianMethod::Analytic), &settings, n, pb).with_context(ctx)?;
    pb.set_message("timing forward differences");
    let fs = Settings { fd_step: forward_step, ..settings };
    let forward_s = p.time(&mut d, Some(JacobianMethod::Forward), &fs, n, pb).with_context(ctx)?;
    pb.set_message("timing central differences");
    let cs = Settings { fd_step: central_step, ..settings };
    let central_s = p.time(&mut d, Some(JacobianMethod::Central), &cs, n, pb).with_context(ctx)?;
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
        analytic_error,
        forward_error,
        central_error,
        forward_step,
        central_step,
        forward_sweep,
        central_sweep,
        reference_rtol: REFERENCE_RTOL,
        reference_fd_step: REFERENCE_FD_STEP,
        reference_check,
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
    let _ = writeln!(s, "Jacobians of P: {} on {}", r.model, describe_slope(r.slope_rad));
    let _ = writeln!(s, "  x = {}", name_values(&r.state_names, &r.state));
    let _ = writeln!(s, "  u = {}", name_values(&r.control_names, &r.control));
    let _ = writeln!(
        s,
        "  median of {} runs after {} warm-up runs; rtol {:e}, atol {:e}; one rollout: {} accepted / {} rejected steps, {} rhs evaluations, t_c = {:.4} s",
        r.samples, r.warmup, r.rtol, r.atol, r.accepted_steps, r.rejected_steps, r.rhs_evals, r.t_c
    );
    let _ = writeln!(s);
    let thesis_note = if r.model == "cgw" { "thesis Table 7.1 (CGW)" } else { "thesis Table 7.1 (CGW, other model)" };
    let _ = writeln!(
        s,
        "  {:<10} {:>11} {:>11} {:>14} {:>10}   {}",
        "method", "time", "/ analytic", "max rel error", "FD step", thesis_note
    );
    let _ = writeln!(s, "  {:<10} {:>11} {:>11} {:>14} {:>10}", "rollout", ms(r.rollout_s), format!("{:.2}x", 1.0 / r.analytic_over_rollout), "-", "-");
    let rows = [
        ("analytic", r.analytic_s, 1.0, r.analytic_error, None, THESIS_S[0]),
        ("forward", r.forward_s, r.forward_over_analytic, r.forward_error, Some(r.forward_step), THESIS_S[1]),
        ("central", r.central_s, r.central_over_analytic, r.central_error, Some(r.central_step), THESIS_S[2]),
    ];
    for (name, t, ratio, err, h, thesis) in rows {
        let h = h.map_or_else(|| "-".to_string(), |h| format!("{h:.0e}"));
        let _ = writeln!(
            s,
            "  {name:<10} {:>11} {:>11} {:>14.3e} {h:>10}   {:>9} {:>6}",
            ms(t),
            format!("{ratio:.2}x"),
            err,
            ms(thesis),
            format!("{:.1}x", thesis / THESIS_S[0]),
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  errors are max |J - J_ref| / max(1, |J_ref|) over [A | B]; reference: central differences at rtol {:e}, step {:e} \
         (agrees with analytic at that tolerance to {:.2e})",
        r.reference_rtol, r.reference_fd_step, r.reference_check
    );
    let _ = writeln!(
        s,
        "  finite differences use the step with the smallest error in the sweep 1e-3 ... 1e-8 ({} / {} rollouts per Jacobian)",
        r.forward_rollouts, r.central_rollouts
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn small_run_is_consistent() {
        let req = BenchRequest { kind: ModelKind::Cgw, slope: default_slope(ModelKind::Cgw), samples: 3 };
        let r = run(&req, &ProgressBar::hidden()).unwrap();
        assert_eq!(r.control, CGW_BENCH_CONTROLS.to_vec());
        for t in [r.rollout_s, r.analytic_s, r.forward_s, r.central_s] {
            assert!(t > 0.0 && t.is_finite());
        }
        assert!(r.reference_check < 1e-5, "reference check {}", r.reference_check);
        assert!(r.analytic_error < 1e-5, "analytic error {}", r.analytic_error);
        assert!(FD_STEPS.contains(&r.forward_step) && FD_STEPS.contains(&r.central_step));
        assert_eq!(r.forward_sweep.len(), FD_STEPS.len());
        assert_eq!(r.forward_rollouts, 11);
        assert_eq!(r.central_rollouts, 21);
        let text = render(&r);
        assert!(text.contains("0.930 ms") && text.contains("14.0x"), "{text}");
    }
}
