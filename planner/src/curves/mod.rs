//! The energy method's curves as data (thesis Ch. 5, 6.1, App. C): the NIP's curves of capture
//! and equal energy, the CGW's curve of capture under policy U and the 5-link's capture boundary
//! over the swing-leg length, each sampled on a grid, fitted with App. C's polynomial
//! ([`Regression::fit`]) and compared with the thesis' tables; and the lines a figure draws
//! (the exact curve and its fit at a few step heights, energy contours, Fig 5.4's trajectories).
//!
//! Everything here returns data and does no I/O. Grids of expensive points (a CGW or 5-link
//! point is a scan and bisection of whole steps) are evaluated through a [`GridMap`] the caller
//! supplies, so a command may spread them over threads; [`serial_map`] evaluates them in order.

pub mod cgw;
pub mod five_link;
pub mod nip;

use serde::Serialize;

use crate::energy::{Curve, EnergyError, Regression};

/// Smallest and largest grid (points per input).
pub const GRID_RANGE: (usize, usize) = (3, 201);
/// Largest regression order.
pub const MAX_ORDER: usize = 10;

/// What went wrong computing the curves. Points without a root are skipped, not errors.
#[derive(Debug, thiserror::Error)]
pub enum CurvesError {
    /// An order or grid the fit cannot use; the message names the option.
    #[error("{0}")]
    Request(String),
    /// A curve, a fit or a walker failed; `what` says which.
    #[error("{what}")]
    Energy {
        what: String,
        #[source]
        source: EnergyError,
    },
    #[error("{what}")]
    Model {
        what: String,
        #[source]
        source: footfall_model::ModelError,
    },
}

/// Attach what was being computed to an [`EnergyError`].
pub(crate) fn energy_at<T>(
    r: Result<T, EnergyError>,
    what: impl FnOnce() -> String,
) -> Result<T, CurvesError> {
    r.map_err(|source| CurvesError::Energy {
        what: what(),
        source,
    })
}

/// Attach what was being computed to a [`footfall_model::ModelError`].
pub(crate) fn model_at<T>(
    r: Result<T, footfall_model::ModelError>,
    what: impl FnOnce() -> String,
) -> Result<T, CurvesError> {
    r.map_err(|source| CurvesError::Model {
        what: what(),
        source,
    })
}

/// Progress of a long computation: a new stage, or this many more units of work done.
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    Stage(&'a str),
    Advance(u64),
}

/// A progress sink (a command's progress bar; `&|_| {}` for none).
pub type OnProgress<'a> = &'a (dyn Fn(Progress) + Sync);

/// The function a [`GridMap`] evaluates at each point: Δx or `None` where there is no root.
pub type PointFn<'a> = &'a (dyn Fn(f64, f64) -> Option<f64> + Sync);

/// Evaluates a [`PointFn`] at every point and returns the results in the points' order.
pub type GridMap<'a> = &'a dyn Fn(&[(f64, f64)], PointFn) -> Vec<Option<f64>>;

/// A [`GridMap`] that evaluates the points one after the other.
pub fn serial_map(points: &[(f64, f64)], f: PointFn) -> Vec<Option<f64>> {
    points.iter().map(|&(a, b)| f(a, b)).collect()
}

/// Grid coordinate i of n over [r.0, r.1] (the midpoint for n = 1).
pub fn grid_at(r: (f64, f64), n: usize, i: usize) -> f64 {
    if n <= 1 {
        0.5 * (r.0 + r.1)
    } else {
        r.0 + (r.1 - r.0) * i as f64 / (n - 1) as f64
    }
}

/// The `n` × `n` grid over `a` × `b`, the first input outermost.
pub fn grid_points(a: (f64, f64), b: (f64, f64), n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| (grid_at(a, n, i), grid_at(b, n, j)))
        .collect()
}

/// Sample `f` on the `n` × `n` grid through `map`, keeping the points with a root, as
/// (first input, second input, Δx).
pub fn sample_grid(
    a: (f64, f64),
    b: (f64, f64),
    n: usize,
    map: GridMap,
    f: PointFn,
) -> Vec<[f64; 3]> {
    let points = grid_points(a, b, n);
    let values = map(&points, f);
    points
        .iter()
        .zip(values)
        .filter_map(|(&(x, y), v)| v.map(|dx| [x, y, dx]))
        .collect()
}

/// Reject a regression order and grid the fit cannot use (it needs (O + 1)(O + 2)/2 samples).
pub fn check_order_and_grid(order: usize, grid: usize) -> Result<(), CurvesError> {
    if order == 0 || order > MAX_ORDER {
        return Err(CurvesError::Request(format!(
            "--order must be between 1 and {MAX_ORDER}, got {order}"
        )));
    }
    let (lo, hi) = GRID_RANGE;
    if grid < lo || grid > hi {
        return Err(CurvesError::Request(format!(
            "--grid must be between {lo} and {hi}, got {grid}"
        )));
    }
    let terms = (order + 1) * (order + 2) / 2;
    if grid * grid < terms {
        return Err(CurvesError::Request(format!(
            "an order {order} fit needs at least {terms} samples: --grid {grid} gives {}",
            grid * grid
        )));
    }
    Ok(())
}

/// Max and rms of |r - exact| over samples (E, second input, Δx).
pub fn fit_errors(r: &Regression, samples: &[[f64; 3]]) -> (f64, f64) {
    let e: Vec<f64> = samples
        .iter()
        .map(|s| (r.eval(s[0], s[1]) - s[2]).abs())
        .collect();
    let max = e.iter().copied().fold(0.0, f64::max);
    let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
    (max, rms)
}

/// One curve's regression. JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    pub curve: Curve,
    /// The thesis table whose domain was sampled ("C.1" or "C.2").
    pub table: &'static str,
    pub order: usize,
    /// App. C layout: row n = power of Δz*, entry m = power of E* (row n has order + 1 - n
    /// entries).
    pub coefficients: Vec<Vec<f64>>,
    /// [μ_E (J), μ_Δz (m)] of the samples.
    pub mu: [f64; 2],
    /// [σ_E (J), σ_Δz (m)] of the samples (population standard deviation).
    pub sigma: [f64; 2],
    /// Max |fit - exact| over the samples, m.
    pub max_fit_error_m: f64,
    /// RMS of |fit - exact| over the samples, m.
    pub rms_fit_error_m: f64,
    /// The sampled box: E (J) and Δz (m), the table's μ ± 1.5σ.
    pub domain_e_j: [f64; 2],
    pub domain_dz_m: [f64; 2],
    /// Grid points with an exact root (used for the fit) out of grid².
    pub samples: usize,
    #[serde(skip)]
    pub regression: Regression,
}

impl FitReport {
    /// Fit `samples` at `order` and describe the fit; `what` names the curve in the error.
    pub fn fit(
        curve: Curve,
        table: &'static str,
        samples: &[[f64; 3]],
        order: usize,
        domain: ((f64, f64), (f64, f64)),
        what: impl FnOnce() -> String,
    ) -> Result<FitReport, CurvesError> {
        let regression = energy_at(Regression::fit(samples, order), what)?;
        let (max_fit_error_m, rms_fit_error_m) = fit_errors(&regression, samples);
        let (e_range, dz_range) = domain;
        Ok(FitReport {
            curve,
            table,
            order,
            coefficients: regression.c.clone(),
            mu: [regression.mu_e, regression.mu_dz],
            sigma: [regression.sigma_e, regression.sigma_dz],
            max_fit_error_m,
            rms_fit_error_m,
            domain_e_j: [e_range.0, e_range.1],
            domain_dz_m: [dz_range.0, dz_range.1],
            samples: samples.len(),
            regression,
        })
    }
}

/// One Δz of a curve for a figure: the exact curve over E (split where it has no root) and the
/// regression at the same E.
#[derive(Debug, Clone)]
pub struct CurveLine {
    pub dz: f64,
    /// Runs of (E, Δx) where the exact curve exists.
    pub exact: Vec<Vec<(f64, f64)>>,
    pub fit: Vec<Vec<(f64, f64)>>,
}

/// The exact curve and its regression `f` at each Δz of `dzs`, on `n` energies over the fit's
/// domain (runs split where the exact curve has no root), evaluated through `map`.
pub fn curve_lines(
    f: &FitReport,
    dzs: &[f64],
    n: usize,
    map: GridMap,
    exact: PointFn,
) -> Vec<CurveLine> {
    let [e0, e1] = f.domain_e_j;
    let es: Vec<f64> = (0..n)
        .map(|i| e0 + (e1 - e0) * i as f64 / (n - 1).max(1) as f64)
        .collect();
    let points: Vec<(f64, f64)> = dzs
        .iter()
        .flat_map(|&dz| es.iter().map(move |&e| (e, dz)))
        .collect();
    let values = map(&points, exact);
    dzs.iter()
        .enumerate()
        .map(|(k, &dz)| {
            let mut exact: Vec<Vec<(f64, f64)>> = vec![];
            let mut fit: Vec<Vec<(f64, f64)>> = vec![];
            let mut open = false;
            for (i, &e) in es.iter().enumerate() {
                match values[k * n + i] {
                    Some(dx) => {
                        if !open {
                            exact.push(vec![]);
                            fit.push(vec![]);
                            open = true;
                        }
                        if let (Some(a), Some(b)) = (exact.last_mut(), fit.last_mut()) {
                            a.push((e, dx));
                            b.push((e, f.regression.eval(e, dz)));
                        }
                    }
                    None => open = false,
                }
            }
            CurveLine { dz, exact, fit }
        })
        .collect()
}

#[cfg(test)]
mod tests;
