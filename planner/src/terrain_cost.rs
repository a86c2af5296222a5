//! Terrain cost as the optimizer sees it: local quadratics fitted to the terrain-cost point cloud
//! (thesis §4.2, Fig 4.6, §7.3.2).
//!
//! * The cloud itself ([`CostCloud`], [`DeriveParams`]) depends on the terrain alone and lives in
//!   [`footfall_model::terrain_cost`]; it is re-exported here.
//! * [`fit_free`] fits, around a foothold, the second-order polynomial of least squares to the
//!   cloud points within ± `window_fraction` (20 %) of the nominal step (Fig 4.6). It may be
//!   non-convex: on a bump's peak it curves down and its slope points off the peak. SLQ fits it
//!   around the current iterate's footholds ([`IterateFit`]), so the polynomials move with the
//!   footholds; SLQ's regularization μ keeps its H positive definite.
//! * [`fit_local`] is the convex variant (curvature at least ε, a constrained least-squares
//!   problem solved with clarabel through [`crate::qp`]), for callers that need a convex model.

pub use footfall_model::terrain_cost::{CloudError, CostCloud, DeriveParams, MAX_DERIVED_SAMPLES};
use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};

use crate::qp::{self, QpError};

/// Why a local fit was rejected.
#[derive(Debug, thiserror::Error)]
pub enum CostError {
    /// The fit window around `center` holds only `found` points (fewer than
    /// [`FitParams::min_points`]).
    #[error("terrain-cost fit at x = {center}: only {found} cost points in the fit window")]
    TooFewPoints { center: f64, found: usize },
    /// The constrained least-squares QP failed, or the fit was given bad numbers
    /// ([`QpError::Data`]: a non-finite center, a non-positive window, a negative ε).
    #[error("terrain-cost fit: {0}")]
    Qp(#[from] QpError),
}

/// Ridge added to the scaled normal equations of the fit (relative to their O(1) entries). It only
/// matters when the window holds fewer than three distinct abscissae, where it picks the
/// smallest-norm fit instead of an arbitrary one; otherwise it perturbs the coefficients by ~1e-10
/// relative.
const RIDGE: f64 = 1e-10;

/// A local convex quadratic terrain-cost polynomial around `center`:
/// p(x) = c0 + c1 (x - center) + c2 (x - center)², c2 >= eps.
///
/// `half_window` is the half-width of the window it was fitted on (`window_fraction ·
/// |nominal_step|`); the polynomial is meaningful there and merely convex outside.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LocalPoly {
    pub center: f64,
    pub c: [f64; 3],
    pub half_window: f64,
}

impl LocalPoly {
    /// p(x).
    pub fn value(&self, x: f64) -> f64 {
        let d = x - self.center;
        self.c[0] + d * (self.c[1] + d * self.c[2])
    }

    /// dp/dx at x: c1 + 2 c2 (x - center).
    pub fn gradient(&self, x: f64) -> f64 {
        self.c[1] + 2.0 * self.c[2] * (x - self.center)
    }

    /// d²p/dx² = 2 c2.
    pub fn hessian(&self) -> f64 {
        2.0 * self.c[2]
    }

    /// Where p is smallest (center - c1 / (2 c2)); may lie outside the fit window. Infinite or
    /// NaN only if c2 = 0, which a fit with eps > 0 never returns.
    pub fn argmin(&self) -> f64 {
        self.center - self.c[1] / (2.0 * self.c[2])
    }
}

/// Fit settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FitParams {
    /// Half-width of the fit window as a fraction of the nominal step length (default 0.2).
    pub window_fraction: f64,
    /// Smallest allowed curvature coefficient c2, in cost / m² (default 1e-3). Must be >= 0.
    pub eps: f64,
    /// Fewest cloud points the window must hold (default 3).
    pub min_points: usize,
}

impl Default for FitParams {
    fn default() -> Self {
        FitParams {
            window_fraction: 0.2,
            eps: 1e-3,
            min_points: 3,
        }
    }
}

/// Constrained least squares (clarabel via [`crate::qp`]): minimize Σ_i (p(x_i) - cost_i)² over
/// the cloud points within center ± window_fraction · |nominal_step|, subject to c2 >= eps.
///
/// The abscissa is scaled by the half-window and the costs by their largest magnitude in the
/// window for conditioning (the fit is in s = (x - center) / half_window, then converted back).
/// Clarabel's interior-point answer is then polished: the optimum's active set (bound inactive:
/// the unconstrained normal equations; active: c2 = eps and the normal equations of c0, c1) is
/// solved exactly and used when it agrees with clarabel's answer, so exact data is recovered to
/// rounding error and an active bound holds exactly.
///
/// Errors: [`CostError::TooFewPoints`] when fewer than `min_points` points (or none at all) lie in
/// the window; [`CostError::Qp`] with [`QpError::Data`] for a non-finite center, a window
/// half-width that is not positive and finite, or an eps that is negative or not finite.
pub fn fit_local(
    cloud: &CostCloud,
    center: f64,
    nominal_step: f64,
    params: &FitParams,
) -> Result<LocalPoly, CostError> {
    let h = params.window_fraction * nominal_step.abs();
    if !center.is_finite() {
        return Err(QpError::Data(format!("fit center must be finite, got {center}")).into());
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(QpError::Data(format!(
            "fit window half-width must be positive and finite, got {h} \
             (window_fraction {} x |nominal_step| {})",
            params.window_fraction,
            nominal_step.abs()
        ))
        .into());
    }
    if !(params.eps.is_finite() && params.eps >= 0.0) {
        return Err(QpError::Data(format!(
            "curvature bound eps must be finite and >= 0, got {}",
            params.eps
        ))
        .into());
    }
    let pts = cloud.window(center - h, center + h);
    if pts.len() < params.min_points || pts.is_empty() {
        return Err(CostError::TooFewPoints {
            center,
            found: pts.len(),
        });
    }

    // Scaled problem: y_i = cost_i / sigma ≈ b0 + b1 s_i + b2 s_i², s_i = (x_i - center) / h.
    // Floored at the curvature bound's own scale ε h², so that a window of tiny costs (the far
    // tail of an edge cost) does not turn the bound into a huge scaled number the QP cannot meet.
    let sigma = pts.iter().fold(0.0_f64, |m, p| m.max(p[1].abs()));
    let floor = (params.eps * h * h).max(f64::MIN_POSITIVE);
    let sigma = if sigma.is_finite() {
        sigma.max(floor)
    } else {
        1.0
    };
    let n = pts.len() as f64;
    // Normal equations (1/n) AᵀA b = (1/n) Aᵀy, plus the ridge.
    let mut m = Matrix3::<f64>::zeros();
    let mut r = Vector3::<f64>::zeros();
    for p in pts {
        let s = (p[0] - center) / h;
        let a = Vector3::new(1.0, s, s * s);
        m += a * a.transpose() / n;
        r += a * (p[1] / sigma / n);
    }
    m += Matrix3::identity() * RIDGE;
    // Bound on the scaled curvature: c2 = sigma b2 / h² >= eps.
    let beta = params.eps * h * h / sigma;

    // min bᵀ M b - 2 rᵀ b  ≡  ½ bᵀ (2M) b + (-2r)ᵀ b   s.t.  -b2 <= -beta.
    let p_qp = DMatrix::from_iterator(3, 3, (m * 2.0).iter().copied());
    let q_qp = DVector::from_iterator(3, (r * -2.0).iter().copied());
    let g_qp = DMatrix::from_row_slice(1, 3, &[0.0, 0.0, -1.0]);
    let h_qp = DVector::from_vec(vec![-beta]);
    let z = qp::solve(&p_qp, &q_qp, &g_qp, &h_qp)?;
    let b_ipm = Vector3::new(z[0], z[1], z[2]);
    let b = polish(&m, &r, beta, &b_ipm).unwrap_or(b_ipm);

    let c2 = (sigma * b[2] / (h * h)).max(params.eps);
    Ok(LocalPoly {
        center,
        c: [sigma * b[0], sigma * b[1] / h, c2],
        half_window: h,
    })
}

/// Weight of a point at scaled offset s = (x - center) / half_window in [`fit_free`]: (1 - s²)²
/// inside the window, 0 outside. It vanishes with its slope at the window's edges, so a point
/// enters or leaves the fit without a jump as the fit's center moves.
fn kernel(s: f64) -> (f64, f64) {
    if s.abs() >= 1.0 {
        return (0.0, 0.0);
    }
    let t = 1.0 - s * s;
    (t * t, -4.0 * s * t)
}

/// A local fit around a foothold and how its value there changes as the foothold moves.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MovingFit {
    /// The quadratic fitted around `poly.center`.
    pub poly: LocalPoly,
    /// d c0 / d center: the derivative of the terrain cost p_f(f) = c0(f) of a foothold f whose
    /// polynomial is fitted around f itself (the fit's own slope c1 is close to it but not equal).
    pub value_gradient: f64,
}

/// Weighted least squares (no constraint): the quadratic p(x) = c0 + c1 (x - center) + c2 (x -
/// center)² that best fits the cloud points within center ± `half_window`, each weighted by
/// (1 - s²)² for its scaled offset s (thesis §4.2: a second-order polynomial fitted to the data
/// around the foothold, any curvature: it curves down on a bump's peak). The weights make c0 a
/// smooth function of the center, whose derivative is returned with the fit.
///
/// Conditioned like [`fit_local`] (abscissae scaled by the half-window, costs by their largest
/// magnitude, the same tiny ridge, which only decides the fit when fewer than three distinct
/// abscissae carry weight); the 3×3 normal equations are solved directly.
///
/// Errors: [`CostError::TooFewPoints`] when fewer than `min_points` points (or none) lie strictly
/// inside the window; [`CostError::Qp`] with [`QpError::Data`] for a non-finite center or a
/// half-window that is not positive and finite.
pub fn fit_free(
    cloud: &CostCloud,
    center: f64,
    half_window: f64,
    min_points: usize,
) -> Result<MovingFit, CostError> {
    let h = half_window;
    if !center.is_finite() {
        return Err(QpError::Data(format!("fit center must be finite, got {center}")).into());
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(QpError::Data(format!(
            "fit window half-width must be positive and finite, got {h}"
        ))
        .into());
    }
    // the points strictly inside the window, walked over again rather than collected: SLQ
    // fits at every cost evaluation, and its iterations allocate nothing
    let window = cloud.window(center - h, center + h);
    let pts = || {
        window
            .iter()
            .filter(move |p| ((p[0] - center) / h).abs() < 1.0)
    };
    let found = pts().count();
    if found < min_points || found == 0 {
        return Err(CostError::TooFewPoints { center, found });
    }
    let sigma = pts().fold(0.0_f64, |m, p| m.max(p[1].abs()));
    if sigma == 0.0 || !sigma.is_finite() {
        // a window of zero cost: the zero polynomial, exactly
        return Ok(MovingFit {
            poly: LocalPoly {
                center,
                c: [0.0; 3],
                half_window: h,
            },
            value_gradient: 0.0,
        });
    }
    let n = found as f64;
    let mut m = Matrix3::<f64>::zeros();
    let mut r = Vector3::<f64>::zeros();
    for p in pts() {
        let s = (p[0] - center) / h;
        let a = Vector3::new(1.0, s, s * s);
        let (k, _) = kernel(s);
        m += a * a.transpose() * (k / n);
        r += a * (k * p[1] / sigma / n);
    }
    m += Matrix3::identity() * RIDGE;
    let chol = m
        .cholesky()
        .ok_or_else(|| QpError::Data(format!("terrain-cost fit at x = {center}: singular")))?;
    let b = chol.solve(&r);
    // d/d center of the normal equations M b = r: M db = dr - dM b, with ds/dcenter = -1/h
    let mut dm = Matrix3::<f64>::zeros();
    let mut dr = Vector3::<f64>::zeros();
    for p in pts() {
        let s = (p[0] - center) / h;
        let a = Vector3::new(1.0, s, s * s);
        let da = Vector3::new(0.0, -1.0 / h, -2.0 * s / h);
        let (k, dk) = kernel(s);
        let dk = -dk / h;
        dm += (a * a.transpose() * dk + (da * a.transpose() + a * da.transpose()) * k) / n;
        dr += (a * dk + da * k) * (p[1] / sigma / n);
    }
    let db = chol.solve(&(dr - dm * b));
    if !(b.iter().chain(db.iter()).all(|v| v.is_finite())) {
        return Err(QpError::Data(format!("terrain-cost fit at x = {center}: not finite")).into());
    }
    Ok(MovingFit {
        poly: LocalPoly {
            center,
            c: [sigma * b[0], sigma * b[1] / h, sigma * b[2] / (h * h)],
            half_window: h,
        },
        value_gradient: sigma * db[0],
    })
}

/// The terrain cost as SLQ sees it (thesis §4.2): the cloud, fitted by [`fit_free`] around
/// whatever foothold the iterate has, so that the polynomials follow the footholds as they move.
/// The cost of a foothold f is the value there of the fit around f, c0(f); its gradient is
/// d c0 / df ([`MovingFit::value_gradient`], exact, so the line search and the backward pass see
/// the same function) and its curvature the fit's 2 c2.
#[derive(Debug, Clone, PartialEq)]
pub struct IterateFit {
    /// Shared: every copy of a cost refers to the same cloud.
    pub cloud: Arc<CostCloud>,
    /// Half-width of the fit window, m (`window_fraction` × |nominal step|).
    pub half_window: f64,
    /// Fewest cloud points a window must hold for a fit (fewer: no terrain cost there).
    pub min_points: usize,
}

impl IterateFit {
    /// The fit around foothold `f`; `None` where the window holds too few points (beyond the
    /// known terrain: nothing to push the foothold with) or `f` is not finite.
    pub fn at(&self, f: f64) -> Option<MovingFit> {
        fit_free(&self.cloud, f, self.half_window, self.min_points).ok()
    }
}

/// Exact solution of min bᵀ M b - 2 rᵀ b s.t. b2 >= beta by the active set: the unconstrained
/// minimizer when it is feasible, else the minimizer with b2 = beta (for a convex problem with one
/// constraint one of the two is optimal). Returned only when it agrees with the interior-point
/// answer `b_ipm` to a loose tolerance (a guard against an ill-conditioned M); `None` keeps
/// `b_ipm`.
fn polish(
    m: &Matrix3<f64>,
    r: &Vector3<f64>,
    beta: f64,
    b_ipm: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let unconstrained = m.cholesky()?.solve(r);
    let b = if unconstrained[2] >= beta {
        unconstrained
    } else {
        // b2 = beta: solve the (b0, b1) block.
        let m2 = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let r2 = Vector2::new(r[0] - m[(0, 2)] * beta, r[1] - m[(1, 2)] * beta);
        let b01 = m2.cholesky()?.solve(&r2);
        Vector3::new(b01[0], b01[1], beta)
    };
    let agree = (b - b_ipm).amax() <= 1e-4 * (1.0 + b_ipm.amax());
    (agree && b.iter().all(|v| v.is_finite())).then_some(b)
}
