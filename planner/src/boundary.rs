//! The capture boundary's search, shared by the compass gait walker's curve of capture
//! ([`crate::energy_cgw::cgw_curve_of_capture`], (6.3)) and the 5-link's capture boundary
//! ([`crate::energy_five_link::five_link_curve_of_capture`], Fig 6.5): the step length Δx between
//! walking on (shorter) and falling back (longer), as the first walk-on → fall-back change on an
//! evenly spaced scan, bisected to a tolerance.

use crate::energy::EnergyError;
use crate::energy_cgw::Outcome;

/// Where and how finely [`capture_boundary`] looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundarySearch {
    /// Shortest step of the scan, m.
    pub dx_min: f64,
    /// Longest step of the scan, m.
    pub dx_max: f64,
    /// Points of the scan, endpoints included (at least 2).
    pub scan_points: usize,
    /// The bracket's length at which bisection stops, m.
    pub tol_m: f64,
}

/// The first walk-on → fall-back change of `fate` on the scan of `search` (steps where `fate`
/// decides nothing are skipped), bisected until the bracket is shorter than `search.tol_m`; the
/// bracket's midpoint. `Ok(None)` if the scan finds no change, [`EnergyError::NoDecision`] if a
/// step inside the bracket decides nothing.
///
/// ```
/// use footfall_planner::boundary::{capture_boundary, BoundarySearch};
/// use footfall_planner::energy_cgw::Outcome;
///
/// let search = BoundarySearch { dx_min: 0.0, dx_max: 1.0, scan_points: 11, tol_m: 1e-9 };
/// let fate = |dx: f64| Some(if dx < 0.3337 { Outcome::WalksOn } else { Outcome::FallsBack });
/// let dx = capture_boundary(&search, fate).unwrap().unwrap();
/// assert!((dx - 0.3337).abs() < 1e-9);
/// ```
pub fn capture_boundary(
    search: &BoundarySearch,
    mut fate: impl FnMut(f64) -> Option<Outcome>,
) -> Result<Option<f64>, EnergyError> {
    let BoundarySearch {
        dx_min,
        dx_max,
        scan_points: n,
        tol_m,
    } = *search;
    let mut prev: Option<(f64, Outcome)> = None;
    let mut bracket = None;
    for i in 0..n {
        let dx = dx_min + (dx_max - dx_min) * i as f64 / (n - 1) as f64;
        let Some(o) = fate(dx) else {
            continue;
        };
        if let Some((pdx, Outcome::WalksOn)) = prev {
            if o == Outcome::FallsBack {
                bracket = Some((pdx, dx));
                break;
            }
        }
        prev = Some((dx, o));
    }
    let Some((mut lo, mut hi)) = bracket else {
        return Ok(None);
    };
    while hi - lo > tol_m {
        let mid = 0.5 * (lo + hi);
        match fate(mid) {
            Some(Outcome::WalksOn) => lo = mid,
            Some(Outcome::FallsBack) => hi = mid,
            None => return Err(EnergyError::NoDecision { dx: mid }),
        }
    }
    Ok(Some(0.5 * (lo + hi)))
}
