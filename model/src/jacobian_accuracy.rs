//! How accurate the Jacobians A = ∂P/∂x, B = ∂P/∂u of the Poincaré map are (thesis Table 7.1):
//! the analytic ones (forward sensitivities, App. B) and forward and central differences, each
//! against a reference, with the finite-difference step chosen by a sweep.
//!
//! The reference is central differences at rtol 1e-13, Richardson-extrapolated from the steps h
//! and h/2, (4 C(h/2) - C(h)) / 3, whose truncation error is O(h⁴): with h = 1e-3 that is ~1e-12,
//! and the integration noise at rtol 1e-13 divided by h stays near 1e-10. Errors are
//! [`max_rel_error`] of [A | B].

use nalgebra::DMatrix;
use serde::Serialize;

use crate::poincare::{max_rel_error, step, JacobianMethod, Settings, StepData};
use crate::{ModelError, Walker};

/// Finite-difference steps (relative to max(1, |v|)) tried for forward and central differences.
pub const FD_STEPS: [f64; 11] = [
    1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8,
];
/// The CGW controls of Table 7.1's benchmark (`footfall bench jacobians`, the criterion bench):
/// the gait's, with both toe impulses and all hip gains on so that every column of B is
/// nontrivial.
pub const CGW_BENCH_CONTROLS: [f64; 6] = [0.2, 0.3, 2.0, 1.0, 0.5, 0.2];
/// Relative tolerance of the reference integration.
pub const REFERENCE_RTOL: f64 = 1e-13;
/// Central-difference step of the reference (see the module docs).
pub const REFERENCE_FD_STEP: f64 = 1e-3;

/// Errors of the three methods against one reference.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TightErrors {
    pub analytic_error: f64,
    pub forward_error: f64,
    pub central_error: f64,
}

/// A finite-difference step sweep: (step, error or `None` where the step failed), and the
/// best step, its error and its [A | B].
#[derive(Debug, Clone)]
pub struct Sweep {
    pub rows: Vec<(f64, Option<f64>)>,
    pub best_step: f64,
    pub best_error: f64,
    pub best: DMatrix<f64>,
}

/// The accuracy of every method at one (x, u).
#[derive(Debug, Clone)]
pub struct JacobianAccuracy {
    /// max_rel_error of analytic Jacobians at [`REFERENCE_RTOL`] against the reference.
    pub reference_check: f64,
    /// max_rel_error of analytic Jacobians at the given settings against the reference.
    pub analytic_error: f64,
    pub forward: Sweep,
    pub central: Sweep,
    /// The same errors against analytic Jacobians at rtol 1e-13 (a reference without the
    /// O(h²) truncation error of central differences).
    pub vs_tight_analytic: TightErrors,
}

/// Progress units of [`jacobian_accuracy`]: the reference, the tight analytic Jacobians, the
/// analytic ones and both sweeps.
pub const ACCURACY_TICKS: usize = 3 + 2 * FD_STEPS.len();

fn jacobian<W: Walker>(
    w: &W,
    d: &mut StepData,
    x: &[f64],
    u: &[f64],
    m: JacobianMethod,
    s: &Settings,
) -> Result<DMatrix<f64>, ModelError> {
    step(w, d, x, u, Some(m), s)?;
    Ok(d.ab())
}

fn sweep<W: Walker>(
    w: &W,
    d: &mut StepData,
    (x, u): (&[f64], &[f64]),
    m: JacobianMethod,
    base: &Settings,
    reference: &DMatrix<f64>,
    tick: &mut dyn FnMut(&str),
) -> Option<Sweep> {
    let mut rows = Vec::new();
    let mut best: Option<(f64, f64, DMatrix<f64>)> = None;
    for h in FD_STEPS {
        let s = Settings {
            fd_step: h,
            ..*base
        };
        let jac = jacobian(w, d, x, u, m, &s).ok();
        let err = jac.as_ref().map(|j| max_rel_error(j, reference));
        if let (Some(e), Some(j)) = (err, jac) {
            if best.as_ref().is_none_or(|(_, be, _)| e < *be) {
                best = Some((h, e, j));
            }
        }
        rows.push((h, err));
        tick("");
    }
    best.map(|(best_step, best_error, best)| Sweep {
        rows,
        best_step,
        best_error,
        best,
    })
}

/// Measure the analytic, forward- and central-difference Jacobians of P at (x, u) against the
/// reference. `tick(stage)` is called when a stage starts (a non-empty name) and after each
/// unit of work (an empty one). `Ok(None)` when a finite-difference sweep failed at every step.
pub fn jacobian_accuracy<W: Walker>(
    w: &W,
    d: &mut StepData,
    x: &[f64],
    u: &[f64],
    settings: &Settings,
    tick: &mut dyn FnMut(&str),
) -> Result<Result<JacobianAccuracy, &'static str>, ModelError> {
    tick("reference Jacobians (rtol 1e-13)");
    let tight = Settings {
        tol: settings.tol.with_rtol(REFERENCE_RTOL),
        fd_step: REFERENCE_FD_STEP,
    };
    let coarse = jacobian(w, d, x, u, JacobianMethod::Central, &tight)?;
    let half = Settings {
        fd_step: 0.5 * REFERENCE_FD_STEP,
        ..tight
    };
    let fine = jacobian(w, d, x, u, JacobianMethod::Central, &half)?;
    let reference = (fine * 4.0 - coarse) / 3.0;
    tick("");
    let analytic_tight = jacobian(w, d, x, u, JacobianMethod::Analytic, &tight)?;
    tick("");
    let reference_check = max_rel_error(&analytic_tight, &reference);
    tick("errors");
    let analytic = jacobian(w, d, x, u, JacobianMethod::Analytic, settings)?;
    let analytic_error = max_rel_error(&analytic, &reference);
    tick("");
    tick("forward-difference step sweep");
    let forward = sweep(
        w,
        d,
        (x, u),
        JacobianMethod::Forward,
        settings,
        &reference,
        tick,
    );
    tick("central-difference step sweep");
    let central = sweep(
        w,
        d,
        (x, u),
        JacobianMethod::Central,
        settings,
        &reference,
        tick,
    );
    let Some(forward) = forward else {
        return Ok(Err("forward differences failed at every step size"));
    };
    let Some(central) = central else {
        return Ok(Err("central differences failed at every step size"));
    };
    let vs_tight_analytic = TightErrors {
        analytic_error: max_rel_error(&analytic, &analytic_tight),
        forward_error: max_rel_error(&forward.best, &analytic_tight),
        central_error: max_rel_error(&central.best, &analytic_tight),
    };
    Ok(Ok(JacobianAccuracy {
        reference_check,
        analytic_error,
        forward,
        central,
        vs_tight_analytic,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::starting_gait;
    use crate::ModelKind;

    #[test]
    fn analytic_jacobians_of_the_cgw_match_the_reference() {
        let settings = Settings::default();
        let (w, gait) = starting_gait(ModelKind::Cgw, 3f64.to_radians(), &settings).unwrap();
        let mut d = StepData::new(&w);
        let mut ticks = 0;
        let acc = jacobian_accuracy(&w, &mut d, &gait.x, &gait.u, &settings, &mut |s| {
            ticks += usize::from(s.is_empty())
        })
        .unwrap()
        .unwrap();
        assert_eq!(ticks, ACCURACY_TICKS);
        assert!(acc.reference_check < 1e-6, "{}", acc.reference_check);
        assert!(acc.analytic_error < 1e-5, "{}", acc.analytic_error);
        assert_eq!(acc.forward.rows.len(), FD_STEPS.len());
        assert!(acc.central.best_error <= acc.forward.best_error * 10.0);
    }
}
