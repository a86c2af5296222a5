//! The Jacobian benchmark of `footfall bench jacobians` (thesis Table 7.1): the time of one
//! evaluation of P without Jacobians, with analytic A, B and with forward and central
//! differences (median over the samples, after a warm-up), and each method's error against a
//! reference ([`footfall_model::jacobian_accuracy`]), as data for the command line to render.

use std::hint::black_box;

use anyhow::{anyhow, bail, Context, Result};
use footfall_model::gait::starting_gait;
pub use footfall_model::jacobian_accuracy::CGW_BENCH_CONTROLS;
use footfall_model::jacobian_accuracy::{
    jacobian_accuracy, TightErrors, ACCURACY_TICKS, REFERENCE_FD_STEP, REFERENCE_RTOL,
};
use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::text::{describe_slope, name_values};
use footfall_model::{ModelKind, Walker};
use footfall_planner::curves::{OnProgress, Progress};
use serde::Serialize;

use crate::timing::{median, timed};

/// Reject a benchmark of no timed runs.
pub fn check_samples(samples: usize) -> Result<()> {
    if samples == 0 {
        bail!("--samples must be at least 1");
    }
    Ok(())
}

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
pub struct JacobianBenchRequest {
    pub kind: ModelKind,
    pub slope: f64,
    pub samples: usize,
}

/// Everything the benchmark (`footfall bench jacobians`) reports. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct JacobianBenchReport {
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

/// Run the benchmark. Progress goes to `on` (stages and ticks; `&|_| {}` for none).
pub fn compute(req: &JacobianBenchRequest, on: OnProgress) -> Result<JacobianBenchReport> {
    check_samples(req.samples)?;
    let stage = |what: &str| on(Progress::Stage(what));
    let settings = Settings::default();
    stage("finding the starting gait");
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
        let (t, _) = timed(WARMUP, n, on, || {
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

    let tick = &mut |what: &str| {
        if what.is_empty() {
            on(Progress::Advance(1));
        } else {
            stage(what);
        }
    };
    let acc = jacobian_accuracy(&w, &mut d, &x, &u, &settings, tick)
        .with_context(ctx)?
        .map_err(|why| anyhow!(why))?;
    let (forward_step, central_step) = (acc.forward.best_step, acc.central.best_step);
    stage("timing the plain rollout");
    let rollout_s = time(&mut d, None, &settings).with_context(ctx)?;
    let stats = d.stats;
    let t_c = d.t_c;
    stage("timing analytic Jacobians");
    let analytic_s = time(&mut d, Some(JacobianMethod::Analytic), &settings).with_context(ctx)?;
    stage("timing forward differences");
    let fs = Settings {
        fd_step: forward_step,
        ..settings
    };
    let forward_s = time(&mut d, Some(JacobianMethod::Forward), &fs).with_context(ctx)?;
    stage("timing central differences");
    let cs = Settings {
        fd_step: central_step,
        ..settings
    };
    let central_s = time(&mut d, Some(JacobianMethod::Central), &cs).with_context(ctx)?;
    stage("done");

    Ok(JacobianBenchReport {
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

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_model::jacobian_accuracy::FD_STEPS;

    #[test]
    fn small_run_is_consistent() {
        let req = JacobianBenchRequest {
            kind: ModelKind::Cgw,
            slope: default_slope(ModelKind::Cgw),
            samples: 3,
        };
        let stages = std::sync::Mutex::new(Vec::new());
        let ticks = std::sync::atomic::AtomicU64::new(0);
        let on = |p: Progress| match p {
            Progress::Stage(s) => stages.lock().unwrap().push(s.to_string()),
            Progress::Advance(n) => {
                ticks.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
            }
        };
        let r = compute(&req, &on).unwrap();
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
        assert_eq!(ticks.into_inner(), total_ticks(3));
        assert_eq!(
            stages.into_inner().unwrap().last().map(String::as_str),
            Some("done")
        );
    }

    #[test]
    fn no_samples_is_an_error() {
        let req = JacobianBenchRequest {
            kind: ModelKind::Cgw,
            slope: 0.0,
            samples: 0,
        };
        let e = compute(&req, &|_| {}).unwrap_err().to_string();
        assert!(e.contains("--samples"), "{e}");
    }
}
