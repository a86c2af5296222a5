//! The NIP's curves of capture and equal energy (thesis Ch. 5, App. C), our own App. C
//! regressions of them, how far the thesis' Tables C.1 and C.2 are from them (as printed and
//! transposed), and the five cases of Fig 5.4 in the phase portrait of Fig 5.6.
//!
//! The exact curves are [`crate::energy`]'s, on the model's own impact map. The phase-portrait
//! trajectories are the NIP's stance phase θ̈ = (g/l) sin θ (θ the stance leg's angle from the
//! vertical, positive leaning back, as everywhere in footfall) by fixed-step RK4 from the
//! library's post-impact states.

use footfall_model::models::InvertedPendulum;
use footfall_model::{Terrain, GRAVITY};
use serde::Serialize;

use super::{energy_at, model_at, CurveLine, CurvesError, FitReport, OnProgress, Progress};
use crate::energy::{
    curve_of_capture, curve_of_equal_energy, post_impact_state, pre_impact_state, sample_curve,
    table_error, Curve, Regression, ThesisTable,
};

/// Grid points per input for the samples and the table errors (41 × 41, as the planner's notes).
pub const DEFAULT_GRID: usize = 41;
/// Default regression order of the curve of capture (Table C.1's).
pub const DEFAULT_ORDER: usize = 6;
/// The table domains are μ ± this many σ in each input ([`table_error`]'s domain).
pub const DOMAIN_SIGMAS: f64 = 1.5;

/// Pre-impact local energy of the Fig 5.4 / 5.6 cases, J.
pub const PHASE_E_MINUS: f64 = 12.0;
/// Step height of the Fig 5.4 / 5.6 cases, m: a step down. On level ground there is no curve of
/// equal energy (every impact loses E⁻ - E⁺ = ½ml²θ̇⁻² sin²2α > 0), so case (d) needs Δz < 0.
pub const PHASE_DZ: f64 = -0.1;
/// Phase-portrait integration: fixed RK4 step, s; horizon, s; stop beyond this |θ|, rad.
const RK4_STEP: f64 = 1e-3;
const HORIZON_S: f64 = 1.5;
pub const THETA_STOP: f64 = 0.6;

/// Δz of the capture and equal-energy curves a figure draws, m (inside Tables C.1's and C.2's
/// domains), and the energies per curve.
pub const CAPTURE_DZ: [f64; 5] = [-0.3, -0.15, 0.0, 0.15, 0.3];
pub const EQUAL_DZ: [f64; 5] = [-0.45, -0.35, -0.25, -0.15, -0.05];
pub const CURVE_POINTS: usize = 81;
/// Phase-portrait window, rad, and energy levels, J (besides the separatrix and E⁻).
pub const THETA_MAX: f64 = 0.7;
pub const LEVELS: [f64; 4] = [8.5, 9.25, 11.0, 13.5];

/// What to compute.
#[derive(Debug, Clone, Copy)]
pub struct CurvesRequest {
    /// Regression order of the curve of capture.
    pub order: usize,
    /// Regression order of the curve of equal energy.
    pub order_equal: usize,
    /// Grid points per input.
    pub grid: usize,
}

/// The NIP's parameters.
#[derive(Debug, Clone, Serialize)]
pub struct Parameters {
    pub mgl_j: f64,
    pub leg_m: f64,
    pub mass_kg: f64,
    pub g_mps2: f64,
}

/// One case of Fig 5.4 (all from E⁻ = [`PHASE_E_MINUS`], Δz = [`PHASE_DZ`]).
#[derive(Debug, Clone, Serialize)]
pub struct PhaseCase {
    /// "a" .. "e".
    pub case: &'static str,
    pub description: &'static str,
    pub dx_m: f64,
    /// Pre-impact (θ⁻, θ̇⁻) of the stance leg, rad and rad/s.
    pub pre_impact: [f64; 2],
    /// Post-impact (θ⁺, θ̇⁺) of the new stance leg.
    pub post_impact: [f64; 2],
    pub e_plus_j: f64,
    /// "walks on", "comes to rest upright" or "falls back".
    pub fate: &'static str,
    /// The post-impact trajectory (θ, θ̇), for the plot.
    #[serde(skip)]
    pub path: Vec<(f64, f64)>,
}

/// Everything `footfall curves` reports. The top-level fit is the curve of capture.
#[derive(Debug, Clone, Serialize)]
pub struct CurvesReport {
    pub model: &'static str,
    pub parameters: Parameters,
    pub grid: usize,
    #[serde(flatten)]
    pub capture: FitReport,
    pub equal_energy: FitReport,
    /// Max |table - exact| of Table C.1 as printed (rows = powers of Δz*), over its μ ± 1.5σ on
    /// the grid, and the points compared.
    pub table_c1_max_error_m: f64,
    pub table_c1_points: usize,
    pub table_c2_max_error_m: f64,
    pub table_c2_points: usize,
    /// The same with the tables read transposed (rows = powers of E*).
    pub table_c1_transposed_max_error_m: f64,
    pub table_c2_transposed_max_error_m: f64,
    /// Both tables are closer to the exact curves read transposed.
    pub tables_transposed: bool,
    pub table_finding: String,
    /// Pre-impact energy (J) and step height (m) of the Fig 5.4 cases.
    pub phase_e_minus_j: f64,
    pub phase_dz_m: f64,
    /// The five cases of Fig 5.4 at E⁻ = 12 J, Δz = -0.1 m.
    pub phase_cases: Vec<PhaseCase>,
    /// Wall time of the computation, s: the library leaves it 0 for the caller to fill.
    pub elapsed_s: f64,
}

/// The thesis' NIP, mgl = 10 J, l = 1 m (the curves do not depend on the terrain).
pub fn thesis_nip() -> Result<InvertedPendulum, CurvesError> {
    model_at(InvertedPendulum::thesis(Terrain::flat()), || {
        "building the thesis NIP (mgl = 10 J, l = 1 m)".into()
    })
}

/// Reject orders and grids the fits cannot use.
pub fn check_request(r: &CurvesRequest) -> Result<(), CurvesError> {
    for (name, order) in [("--order", r.order), ("--order-equal", r.order_equal)] {
        if order == 0 || order > super::MAX_ORDER {
            return Err(CurvesError::Request(format!(
                "{name} must be between 1 and {}, got {order}",
                super::MAX_ORDER
            )));
        }
    }
    let (lo, hi) = super::GRID_RANGE;
    if r.grid < lo || r.grid > hi {
        return Err(CurvesError::Request(format!(
            "--grid must be between {lo} and {hi}, got {}",
            r.grid
        )));
    }
    Ok(())
}

/// Progress units of [`nip_curves`] on a `grid`: both samplings and the four table errors.
pub fn total_ticks(grid: usize) -> u64 {
    6 * (grid * grid) as u64
}

fn fit_curve(
    nip: &InvertedPendulum,
    curve: Curve,
    table: ThesisTable,
    order: usize,
    grid: usize,
    progress: OnProgress,
) -> Result<FitReport, CurvesError> {
    let domain = Regression::thesis_table(table).domain(DOMAIN_SIGMAS);
    progress(Progress::Stage(&format!("sampling the {curve}")));
    let mut last = 0;
    let samples = sample_curve(
        nip,
        curve,
        domain.0,
        domain.1,
        grid,
        grid,
        &mut |done, _| {
            progress(Progress::Advance((done - last) as u64));
            last = done;
        },
    );
    let name = match table {
        ThesisTable::C1NipCapture => "C.1",
        ThesisTable::C2NipEqualEnergy => "C.2",
        ThesisTable::C3CgwCapture => "C.3",
    };
    FitReport::fit(curve, name, &samples, order, domain, || {
        format!(
            "fitting the {curve} (order {order}) to {} samples of a {grid} × {grid} grid (a larger --grid may help)",
            samples.len()
        )
    })
}

/// Sample, fit, compare the thesis tables and build the Fig 5.4 cases.
pub fn nip_curves(req: &CurvesRequest, progress: OnProgress) -> Result<CurvesReport, CurvesError> {
    check_request(req)?;
    let nip = thesis_nip()?;
    let n = req.grid;
    let capture = fit_curve(
        &nip,
        Curve::Capture,
        ThesisTable::C1NipCapture,
        req.order,
        n,
        progress,
    )?;
    let equal_energy = fit_curve(
        &nip,
        Curve::EqualEnergy,
        ThesisTable::C2NipEqualEnergy,
        req.order_equal,
        n,
        progress,
    )?;
    let c1 = Regression::thesis_table(ThesisTable::C1NipCapture);
    let c2 = Regression::thesis_table(ThesisTable::C2NipEqualEnergy);
    let mut errors = Vec::with_capacity(4);
    for (label, table, curve) in [
        ("Table C.1 as printed", c1.clone(), Curve::Capture),
        ("Table C.2 as printed", c2.clone(), Curve::EqualEnergy),
        ("Table C.1 transposed", c1.transposed(), Curve::Capture),
        ("Table C.2 transposed", c2.transposed(), Curve::EqualEnergy),
    ] {
        progress(Progress::Stage(&format!(
            "{label} against the exact {curve}"
        )));
        errors.push(table_error(&nip, &table, curve, n));
        progress(Progress::Advance((n * n) as u64));
    }
    let [(p1, n1), (p2, n2), (t1, _), (t2, _)] = [errors[0], errors[1], errors[2], errors[3]];
    let tables_transposed = t1 < p1 && t2 < p2;
    let table_finding = if tables_transposed {
        format!(
            "As printed (row n = power of Δz*), Tables C.1 and C.2 are up to {p1:.3} m and {p2:.3} m \
             from the exact NIP curves (mgl = {mgl} J, l = {l} m); read transposed (row n = power of E*) \
             they are within {t1:.3} m and {t2:.3} m, the regressions' own accuracy: the thesis' tables \
             have the roles of E* and Δz* swapped.",
            mgl = nip.mgl(),
            l = nip.leg
        )
    } else {
        format!(
            "Tables C.1 and C.2 are up to {p1:.3} m and {p2:.3} m from the exact NIP curves as printed \
             and {t1:.3} m and {t2:.3} m read transposed: on this grid the transposition does not bring \
             both closer."
        )
    };
    progress(Progress::Stage("Fig 5.4 cases"));
    let phase_cases = phase_cases(&nip, PHASE_E_MINUS, PHASE_DZ)?;
    Ok(CurvesReport {
        model: "nip",
        parameters: Parameters {
            mgl_j: nip.mgl(),
            leg_m: nip.leg,
            mass_kg: nip.mass,
            g_mps2: GRAVITY,
        },
        grid: n,
        capture,
        equal_energy,
        table_c1_max_error_m: p1,
        table_c1_points: n1,
        table_c2_max_error_m: p2,
        table_c2_points: n2,
        table_c1_transposed_max_error_m: t1,
        table_c2_transposed_max_error_m: t2,
        tables_transposed,
        table_finding,
        phase_e_minus_j: PHASE_E_MINUS,
        phase_dz_m: PHASE_DZ,
        phase_cases,
        elapsed_s: 0.0,
    })
}

/// θ̈ = (g/l) sin θ, one RK4 step of `h`.
fn rk4(g_over_l: f64, (th, w): (f64, f64), h: f64) -> (f64, f64) {
    let f = |th: f64, w: f64| (w, g_over_l * th.sin());
    let (k1t, k1w) = f(th, w);
    let (k2t, k2w) = f(th + 0.5 * h * k1t, w + 0.5 * h * k1w);
    let (k3t, k3w) = f(th + 0.5 * h * k2t, w + 0.5 * h * k2w);
    let (k4t, k4w) = f(th + h * k3t, w + h * k3w);
    (
        th + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t),
        w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w),
    )
}

/// The stance phase from (θ, θ̇) for [`HORIZON_S`] or until |θ| > [`THETA_STOP`], including the
/// start and the first point past the stop.
pub fn stance_path(g_over_l: f64, start: (f64, f64)) -> Vec<(f64, f64)> {
    let steps = (HORIZON_S / RK4_STEP).round() as usize;
    let mut out = Vec::with_capacity(steps + 1);
    let mut s = start;
    out.push(s);
    for _ in 0..steps {
        s = rk4(g_over_l, s, RK4_STEP);
        out.push(s);
        if s.0.abs() > THETA_STOP || !s.0.is_finite() {
            break;
        }
    }
    out
}

/// The five steps of Fig 5.4 from E⁻ = `e`, Δz = `dz`, with their post-impact trajectories.
pub fn phase_cases(nip: &InvertedPendulum, e: f64, dz: f64) -> Result<Vec<PhaseCase>, CurvesError> {
    let at = || format!("E⁻ = {e} J, Δz = {dz} m");
    let cap = energy_at(curve_of_capture(nip, e, dz), || {
        format!("the curve of capture at {}", at())
    })?;
    let eq = energy_at(curve_of_equal_energy(nip, e, dz), || {
        format!("the curve of equal energy at {}", at())
    })?;
    // (a) and (e) a quarter of the spacing between the curves beyond them, (c) half-way
    let d = cap - eq;
    let shorter = if eq - 0.25 * d > 0.05 * nip.leg {
        eq - 0.25 * d
    } else {
        0.5 * eq
    };
    let cases = [
        ("a", "beyond the curve of capture", cap + 0.25 * d),
        ("b", "on the curve of capture", cap),
        ("c", "between equal energy and capture", eq + 0.5 * d),
        ("d", "on the curve of equal energy", eq),
        ("e", "shorter than equal energy", shorter),
    ];
    let g_over_l = GRAVITY / nip.leg;
    let mgl = nip.mgl();
    cases
        .into_iter()
        .map(|(case, description, dx)| {
            let what = || format!("Fig 5.4 case ({case}): Δx = {dx} m");
            let pre = energy_at(pre_impact_state(nip, e, dx, dz), what)?;
            let post = energy_at(post_impact_state(nip, e, dx, dz), what)?;
            let e_plus = nip.local_energy(&post);
            let fate = if (e_plus - mgl).abs() <= 1e-6 * mgl {
                "comes to rest upright"
            } else if e_plus > mgl {
                "walks on"
            } else {
                "falls back"
            };
            let start = (post.phi[0], post.dphi[0]);
            Ok(PhaseCase {
                case,
                description,
                dx_m: dx,
                pre_impact: [pre.phi[0], pre.dphi[0]],
                post_impact: [start.0, start.1],
                e_plus_j: e_plus,
                fate,
                path: stance_path(g_over_l, start),
            })
        })
        .collect()
}

/// The level set E = ½ml²θ̇² + mgl cos θ over |θ| ≤ `theta_max` as polylines (θ, θ̇): for
/// E ≥ mgl the upper and the lower branch; below, the closed arcs on either side of upright.
pub fn energy_contour(
    mgl: f64,
    ml2: f64,
    level: f64,
    theta_max: f64,
    n: usize,
) -> Vec<Vec<(f64, f64)>> {
    let rate = |th: f64| (2.0 * (level - mgl * th.cos()) / ml2).max(0.0).sqrt();
    let grid = |a: f64, b: f64| (0..n).map(move |i| a + (b - a) * i as f64 / (n - 1).max(1) as f64);
    if level >= mgl {
        let upper: Vec<_> = grid(-theta_max, theta_max).map(|t| (t, rate(t))).collect();
        let lower: Vec<_> = upper.iter().map(|&(t, w)| (t, -w)).collect();
        return vec![upper, lower];
    }
    let th0 = (level / mgl).clamp(-1.0, 1.0).acos();
    if th0 >= theta_max {
        return vec![];
    }
    // right arc from (θmax, -w) through (θ0, 0) to (θmax, w); the left one mirrored
    let mut right: Vec<(f64, f64)> = grid(theta_max, th0).map(|t| (t, -rate(t))).collect();
    right.extend(grid(th0, theta_max).skip(1).map(|t| (t, rate(t))));
    let left = right.iter().map(|&(t, w)| (-t, w)).collect();
    vec![right, left]
}

/// The NIP's exact curve and its regression at each Δz of `dzs`.
pub fn nip_curve_lines(
    nip: &InvertedPendulum,
    f: &FitReport,
    dzs: &[f64],
    n: usize,
) -> Vec<CurveLine> {
    let exact = |e: f64, dz: f64| crate::energy::curve(nip, f.curve, e, dz).ok();
    super::curve_lines(f, dzs, n, &super::serial_map, &exact)
}

/// A line through (θ, θ̇) points.
pub type Polyline = Vec<(f64, f64)>;

/// What the `footfall curves --model nip` figure draws besides the report: the exact curves and
/// their fits at [`CAPTURE_DZ`] and [`EQUAL_DZ`], and the phase portrait's energy contours.
#[derive(Debug, Clone)]
pub struct NipFigure {
    pub capture_lines: Vec<CurveLine>,
    pub equal_lines: Vec<CurveLine>,
    /// The contours at [`LEVELS`], each as its polylines.
    pub levels: Vec<(f64, Vec<Polyline>)>,
    /// The separatrix E = mgl and the pre-impact level E⁻ of the Fig 5.4 cases.
    pub separatrix: Vec<Vec<(f64, f64)>>,
    pub e_minus: Vec<Vec<(f64, f64)>>,
    /// |θ̇| bound of the window, rad/s (the E = 14 J contour at |θ| = [`THETA_MAX`]).
    pub rate_max: f64,
}

/// The data of the NIP figure for report `r`.
pub fn nip_figure(r: &CurvesReport) -> Result<NipFigure, CurvesError> {
    let nip = thesis_nip()?;
    let mgl = r.parameters.mgl_j;
    let ml2 = r.parameters.mass_kg * r.parameters.leg_m * r.parameters.leg_m;
    let contour = |level: f64| energy_contour(mgl, ml2, level, THETA_MAX, 201);
    Ok(NipFigure {
        capture_lines: nip_curve_lines(&nip, &r.capture, &CAPTURE_DZ, CURVE_POINTS),
        equal_lines: nip_curve_lines(&nip, &r.equal_energy, &EQUAL_DZ, CURVE_POINTS),
        levels: LEVELS.iter().map(|&l| (l, contour(l))).collect(),
        separatrix: contour(mgl),
        e_minus: contour(r.phase_e_minus_j),
        rate_max: (2.0 * (14.0 - mgl * THETA_MAX.cos()) / ml2).sqrt(),
    })
}
