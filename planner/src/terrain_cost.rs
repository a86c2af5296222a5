//! Terrain cost: a point cloud of how bad it is to put a foot at x, and the local convex
//! quadratic the optimizer sees around each nominal foothold (thesis §4.2, Fig 4.6, §7.3.2).
//!
//! * [`CostCloud`] is the 1-D terrain-cost point cloud `(x, cost ≥ 0)`. A terrain file may give it
//!   explicitly ([`Terrain::cost`]); otherwise it is derived from the profile
//!   ([`CostCloud::from_terrain_in`], [`DeriveParams`]): as in §7.3.2, stepping near corners,
//!   vertical faces and slope breaks costs more, changing height costs more, and a gap costs the
//!   most, with extra edge cost at its lips.
//! * [`fit_local`] fits, around a nominal foothold, a local polynomial to the cloud points within
//!   ± `window_fraction` (20 %) of the nominal step (Fig 4.6). The polynomial is quadratic and
//!   convex with curvature at least a small ε — a constrained least-squares problem solved with
//!   clarabel through [`crate::qp`] — so the terrain cost never vanishes from the Hessian of the
//!   foothold cost.

use footfall_model::terrain::{Ground, Terrain};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};

use crate::qp::{self, QpError};

/// Most samples a derived cloud holds; a longer range is sampled more coarsely than
/// [`DeriveParams::spacing`] (only matters for huge ranges such as [`Terrain::flat`]'s ±1e6 m).
pub const MAX_DERIVED_SAMPLES: usize = 1_000_000;

/// Edge terms `exp(-|x - x_k| / edge_width)` are skipped beyond this many e-folding distances
/// (e^-40 ≈ 4e-18, below f64 resolution next to any nonzero cost).
const EDGE_CUTOFF: f64 = 40.0;

/// Ridge added to the scaled normal equations of the fit (relative to their O(1) entries). It only
/// matters when the window holds fewer than three distinct abscissae, where it picks the
/// smallest-norm fit instead of an arbitrary one; otherwise it perturbs the coefficients by ~1e-10
/// relative.
const RIDGE: f64 = 1e-10;

/// A 1-D terrain-cost point cloud: (x, cost ≥ 0) sorted by x.
///
/// Every point is finite with cost ≥ 0; several points may share an x.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CostCloud {
    pub points: Vec<[f64; 2]>,
}

/// How a cost is derived from a profile when a terrain gives none.
///
/// At a sample x outside the gaps,
/// `cost(x) = base + edge · Σ_k exp(-|x - x_k| / edge_width)
///            + height_change · |height(x + edge_width) - height(x - edge_width)|`,
/// where the x_k are the terrain's kinks ([`Terrain::kinks`]: corners, vertical faces, slope
/// breaks) and the lips of its gaps, each x once. Strictly inside a gap
/// `cost(x) = gap + edge · Σ_k exp(-|x - x_k| / edge_width)`.
///
/// Parameters should be finite. An `edge_width` ≤ 0 switches the edge and height-change terms
/// off; a `spacing` that is not positive and finite is replaced by the default; a resulting
/// negative or NaN cost is clamped to 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DeriveParams {
    /// Sample spacing, m (default 0.01).
    pub spacing: f64,
    /// Cost of plain flat ground (default 0.0).
    pub base: f64,
    /// Peak cost at a corner / vertical face / slope break / gap lip (default 1.0).
    pub edge: f64,
    /// E-folding distance of the edge cost, m; also the half-width over which height changes
    /// are measured (default 0.05).
    pub edge_width: f64,
    /// Cost per m of |height change| within ± edge_width (default 5.0).
    pub height_change: f64,
    /// Cost inside a gap (default 5.0), plus the edge cost of its lips.
    pub gap: f64,
}

impl Default for DeriveParams {
    fn default() -> Self {
        DeriveParams {
            spacing: 0.01,
            base: 0.0,
            edge: 1.0,
            edge_width: 0.05,
            height_change: 5.0,
            gap: 5.0,
        }
    }
}

/// Why a cost cloud or a local fit was rejected.
#[derive(Debug, thiserror::Error)]
pub enum CostError {
    /// Point `index` of the input (before sorting) is not a finite `[x, cost ≥ 0]`.
    #[error("terrain-cost point {index}: {reason}")]
    BadPoint { index: usize, reason: String },
    /// The fit window around `center` holds only `found` points (fewer than
    /// [`FitParams::min_points`]).
    #[error("terrain-cost fit at x = {center}: only {found} cost points in the fit window")]
    TooFewPoints { center: f64, found: usize },
    /// The constrained least-squares QP failed, or the fit was given bad numbers
    /// ([`QpError::Data`]: a non-finite center, a non-positive window, a negative ε).
    #[error("terrain-cost fit: {0}")]
    Qp(#[from] QpError),
}

impl CostCloud {
    /// The terrain's explicit `cost` points (sorted by x), or the cloud derived from the profile
    /// over the terrain's [`Terrain::x_range`].
    ///
    /// For [`Terrain::flat`], whose range is ±1e6 m, a derived cloud over the whole range would be
    /// coarse (at most [`MAX_DERIVED_SAMPLES`] samples); derive it over a window with
    /// [`CostCloud::from_terrain_in`] instead.
    ///
    /// Explicit points of a hand-built (unvalidated) terrain are sanitized: non-finite points are
    /// dropped and negative costs clamped to 0.
    pub fn from_terrain(terrain: &Terrain, params: &DeriveParams) -> CostCloud {
        match &terrain.cost {
            Some(points) => CostCloud::sanitized(points),
            None => {
                let (x0, x1) = terrain.x_range();
                derive(terrain, x0, x1, params)
            }
        }
    }

    /// Like [`CostCloud::from_terrain`] but over `[x0, x1]` only (the bounds may come in either
    /// order): the terrain's explicit points in that range, or the cloud derived on a grid
    /// `x0, x0 + spacing, …` that ends exactly at x1. Non-finite bounds give an empty cloud.
    pub fn from_terrain_in(
        terrain: &Terrain,
        x0: f64,
        x1: f64,
        params: &DeriveParams,
    ) -> CostCloud {
        let (x0, x1) = if x1 < x0 { (x1, x0) } else { (x0, x1) };
        match &terrain.cost {
            Some(points) => {
                let all = CostCloud::sanitized(points);
                CostCloud {
                    points: all.window(x0, x1).to_vec(),
                }
            }
            None => derive(terrain, x0, x1, params),
        }
    }

    /// Explicit points (validated: finite, cost >= 0; sorted by x here, stably).
    pub fn from_points(mut points: Vec<[f64; 2]>) -> Result<CostCloud, CostError> {
        for (index, &[x, c]) in points.iter().enumerate() {
            let reason = if !(x.is_finite() && c.is_finite()) {
                format!("numbers must be finite, got [{x}, {c}]")
            } else if c < 0.0 {
                format!("cost must be >= 0, got {c} at x = {x}")
            } else {
                continue;
            };
            return Err(CostError::BadPoint { index, reason });
        }
        points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        Ok(CostCloud { points })
    }

    /// Points with x0 <= x <= x1 (slice of the sorted points; binary search). Empty when
    /// x1 < x0 or a bound is NaN.
    pub fn window(&self, x0: f64, x1: f64) -> &[[f64; 2]] {
        if x0.is_nan() || x1.is_nan() || x1 < x0 {
            return &[];
        }
        let p = &self.points;
        let lo = p.partition_point(|q| q[0] < x0);
        let hi = p.partition_point(|q| q[0] <= x1);
        &p[lo..hi.max(lo)]
    }

    /// Linear interpolation of the cloud at x (clamped at the ends) — handy for plotting.
    ///
    /// Where several points share an x, the last of them is used from that x on. NaN for an
    /// empty cloud or a NaN x.
    pub fn at(&self, x: f64) -> f64 {
        let p = &self.points;
        let (Some(first), Some(last)) = (p.first(), p.last()) else {
            return f64::NAN;
        };
        if x.is_nan() {
            return f64::NAN;
        }
        let hi = p.partition_point(|q| q[0] <= x); // first point strictly right of x
        if hi == 0 {
            return first[1];
        }
        if hi >= p.len() {
            return last[1];
        }
        let (a, b) = (p[hi - 1], p[hi]); // a.x <= x < b.x
        a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0])
    }

    /// Sorted copy of possibly unvalidated points: non-finite dropped, cost clamped to >= 0.
    fn sanitized(points: &[[f64; 2]]) -> CostCloud {
        let mut points: Vec<[f64; 2]> = points
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|&[x, c]| [x, c.max(0.0)])
            .collect();
        points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        CostCloud { points }
    }
}

/// The derived cloud over [x0, x1] (x0 <= x1 or empty); see [`DeriveParams`].
fn derive(terrain: &Terrain, x0: f64, x1: f64, params: &DeriveParams) -> CostCloud {
    if !(x0.is_finite() && x1.is_finite() && x0 <= x1) {
        return CostCloud { points: Vec::new() };
    }
    let mut spacing = params.spacing;
    if !(spacing.is_finite() && spacing > 0.0) {
        spacing = DeriveParams::default().spacing;
    }
    let span = x1 - x0;
    // Number of grid intervals; the 1e-9 absorbs rounding when span is a multiple of spacing.
    let mut intervals = (span / spacing - 1e-9).ceil().max(0.0);
    if intervals + 1.0 > MAX_DERIVED_SAMPLES as f64 {
        intervals = (MAX_DERIVED_SAMPLES - 1) as f64;
        spacing = span / intervals;
    }
    let intervals = intervals as usize;

    // Edge locations: kinks and gap lips, sorted, each once.
    let mut edges = terrain.kinks();
    edges.extend(terrain.gaps.iter().flat_map(|g| [g[0], g[1]]));
    edges.retain(|x| x.is_finite());
    edges.sort_by(f64::total_cmp);
    edges.dedup();

    let w = params.edge_width;
    let edges_on = w > 0.0 && w.is_finite();
    let cost_at = |x: f64| -> f64 {
        let mut edge_sum = 0.0;
        if edges_on {
            let reach = EDGE_CUTOFF * w;
            let lo = edges.partition_point(|&e| e < x - reach);
            let hi = edges.partition_point(|&e| e <= x + reach);
            edge_sum = edges[lo..hi.max(lo)]
                .iter()
                .map(|&e| (-(x - e).abs() / w).exp())
                .sum();
        }
        let c = match terrain.ground(x) {
            Ground::Gap { .. } => params.gap + params.edge * edge_sum,
            Ground::Solid { .. } => {
                let dz = if edges_on {
                    (terrain.height(x + w) - terrain.height(x - w)).abs()
                } else {
                    0.0
                };
                params.base + params.edge * edge_sum + params.height_change * dz
            }
        };
        // NaN → 0 as well (f64::max ignores a NaN operand).
        c.max(0.0)
    };

    let points = (0..=intervals)
        .map(|i| {
            let x = if i == intervals {
                x1
            } else {
                x0 + i as f64 * spacing
            };
            [x, cost_at(x)]
        })
        .collect();
    CostCloud { points }
}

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
