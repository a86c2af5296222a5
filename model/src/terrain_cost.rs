//! The terrain-cost point cloud: how bad it is to put a foot at x (thesis §4.2, Fig 4.6, §7.3.2).
//!
//! [`CostCloud`] is the 1-D terrain-cost point cloud `(x, cost ≥ 0)`. A terrain file may give it
//! explicitly ([`Terrain::cost`]); otherwise it is derived from the profile
//! ([`CostCloud::from_terrain_in`], [`DeriveParams`]): as in §7.3.2, stepping near corners,
//! vertical faces and slope breaks costs more, changing height costs more, and a gap costs the
//! most, with extra edge cost at its lips. It depends on the terrain alone, so the simulated
//! robot, perception and the planner share it; the planner's local polynomial fits to it live in
//! `footfall_planner::terrain_cost`.

use crate::terrain::{Ground, Terrain};

/// Most samples a derived cloud holds; a longer range is sampled more coarsely than
/// [`DeriveParams::spacing`] (only matters for huge ranges such as [`Terrain::flat`]'s ±1e6 m).
pub const MAX_DERIVED_SAMPLES: usize = 1_000_000;

/// Edge terms `exp(-|x - x_k| / edge_width)` are skipped beyond this many e-folding distances
/// (e^-40 ≈ 4e-18, below f64 resolution next to any nonzero cost).
const EDGE_CUTOFF: f64 = 40.0;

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

/// Why an explicit cost cloud was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    /// Point `index` of the input (before sorting) is not a finite `[x, cost ≥ 0]`.
    #[error("terrain-cost point {index}: {reason}")]
    BadPoint { index: usize, reason: String },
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
    pub fn from_points(mut points: Vec<[f64; 2]>) -> Result<CostCloud, CloudError> {
        for (index, &[x, c]) in points.iter().enumerate() {
            let reason = if !(x.is_finite() && c.is_finite()) {
                format!("numbers must be finite, got [{x}, {c}]")
            } else if c < 0.0 {
                format!("cost must be >= 0, got {c} at x = {x}")
            } else {
                continue;
            };
            return Err(CloudError::BadPoint { index, reason });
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
