//! `footfall curves`: the NIP's curves of capture and equal energy (thesis Ch. 5, App. C), our
//! own App. C regressions of them, how far the thesis' Tables C.1 and C.2 are from them (as
//! printed and transposed), and the five cases of Fig 5.4 in the phase portrait of Fig 5.6.
//!
//! Everything numerical is the planner's ([`footfall_planner::energy`]): the exact curves on the
//! model's own impact map, [`Regression::fit`] and [`table_error`]. The only dynamics here is the
//! phase-portrait trajectories, θ̈ = (g/l) sin θ by fixed-step RK4 from the library's post-impact
//! states (the NIP's stance phase, with θ the stance leg's angle from the vertical, positive
//! leaning back, as everywhere in footfall).

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::models::CompassGait;
use footfall_model::models::InvertedPendulum;
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, ModelKind, Walker};
use footfall_model::{Terrain, GRAVITY};
use footfall_planner::energy::{
    curve_of_capture, curve_of_equal_energy, post_impact_state, pre_impact_state, sample_curve,
    table_error, Curve, Regression, ThesisTable,
};
use footfall_planner::energy_cgw::{cgw_curve_of_capture, default_policy};
use footfall_planner::energy_five_link::{
    five_link_curve_of_capture, gait_kinetic_energy, grid_at, FiveLinkCapture,
};
use indicatif::ProgressBar;
use serde::Serialize;

/// Grid points per input for the samples and the table errors (41 × 41, as the planner's notes).
pub const DEFAULT_GRID: usize = 41;
/// Smallest and largest `--grid`.
pub const GRID_RANGE: (usize, usize) = (3, 201);
/// Default regression order of the curve of capture (Table C.1's).
pub const DEFAULT_ORDER: usize = 6;
/// Largest `--order` / `--order-equal`.
pub const MAX_ORDER: usize = 10;
/// The table domains are μ ± this many σ in each input (the planner's [`table_error`] domain).
pub const DOMAIN_SIGMAS: f64 = 1.5;

/// Pre-impact local energy of the Fig 5.4 / 5.6 cases, J.
pub const PHASE_E_MINUS: f64 = 12.0;
/// Step height of the Fig 5.4 / 5.6 cases, m: a step down. On level ground there is no curve of
/// equal energy (every impact loses E⁻ - E⁺ = ½ml²θ̇⁻² sin²2α > 0), so case (d) needs Δz < 0.
pub const PHASE_DZ: f64 = -0.1;
/// Phase-portrait integration: fixed RK4 step, s; horizon, s; stop beyond this |θ|, rad.
const RK4_STEP: f64 = 1e-3;
const HORIZON_S: f64 = 1.5;
const THETA_STOP: f64 = 0.6;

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
    pub elapsed_s: f64,
}

/// The thesis' NIP, mgl = 10 J, l = 1 m (the curves do not depend on the terrain).
pub fn thesis_nip() -> Result<InvertedPendulum> {
    InvertedPendulum::thesis(Terrain::flat())
        .context("building the thesis NIP (mgl = 10 J, l = 1 m)")
}

/// Reject orders and grids the fits cannot use.
pub fn check_request(r: &CurvesRequest) -> Result<()> {
    for (name, order) in [("--order", r.order), ("--order-equal", r.order_equal)] {
        if order == 0 || order > MAX_ORDER {
            bail!("{name} must be between 1 and {MAX_ORDER}, got {order}");
        }
    }
    let (lo, hi) = GRID_RANGE;
    if r.grid < lo || r.grid > hi {
        bail!("--grid must be between {lo} and {hi}, got {}", r.grid);
    }
    Ok(())
}

/// Progress ticks of [`compute`] on a `grid`: both samplings and the four table errors.
pub fn total_ticks(grid: usize) -> u64 {
    6 * (grid * grid) as u64
}

fn fit_curve(
    nip: &InvertedPendulum,
    curve: Curve,
    table: ThesisTable,
    order: usize,
    grid: usize,
    pb: &ProgressBar,
) -> Result<FitReport> {
    let (e_range, dz_range) = Regression::thesis_table(table).domain(DOMAIN_SIGMAS);
    let start = pb.position();
    pb.set_message(format!("sampling the {curve}"));
    let samples = sample_curve(nip, curve, e_range, dz_range, grid, grid, &mut |done, _| {
        pb.set_position(start + done as u64)
    });
    let name = match table {
        ThesisTable::C1NipCapture => "C.1",
        ThesisTable::C2NipEqualEnergy => "C.2",
        ThesisTable::C3CgwCapture => "C.3",
    };
    let regression = Regression::fit(&samples, order).with_context(|| {
        format!(
            "fitting the {curve} (order {order}) to {} samples of a {grid} × {grid} grid (a larger --grid may help)",
            samples.len()
        )
    })?;
    let errors: Vec<f64> = samples
        .iter()
        .map(|s| (regression.eval(s[0], s[1]) - s[2]).abs())
        .collect();
    let max_fit_error_m = errors.iter().copied().fold(0.0, f64::max);
    let rms_fit_error_m = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    Ok(FitReport {
        curve,
        table: name,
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

/// Sample, fit, compare the thesis tables and build the Fig 5.4 cases. Progress goes to `pb`.
pub fn compute(req: &CurvesRequest, pb: &ProgressBar) -> Result<CurvesReport> {
    check_request(req)?;
    let t0 = Instant::now();
    let nip = thesis_nip()?;
    let n = req.grid;
    let capture = fit_curve(
        &nip,
        Curve::Capture,
        ThesisTable::C1NipCapture,
        req.order,
        n,
        pb,
    )?;
    let equal_energy = fit_curve(
        &nip,
        Curve::EqualEnergy,
        ThesisTable::C2NipEqualEnergy,
        req.order_equal,
        n,
        pb,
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
        pb.set_message(format!("{label} against the exact {curve}"));
        errors.push(table_error(&nip, &table, curve, n));
        pb.inc((n * n) as u64);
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
    pb.set_message("Fig 5.4 cases");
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
        elapsed_s: t0.elapsed().as_secs_f64(),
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
pub fn phase_cases(nip: &InvertedPendulum, e: f64, dz: f64) -> Result<Vec<PhaseCase>> {
    let at = || format!("E⁻ = {e} J, Δz = {dz} m");
    let cap = curve_of_capture(nip, e, dz)
        .with_context(|| format!("the curve of capture at {}", at()))?;
    let eq = curve_of_equal_energy(nip, e, dz)
        .with_context(|| format!("the curve of equal energy at {}", at()))?;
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
            let pre = pre_impact_state(nip, e, dx, dz)
                .with_context(|| format!("Fig 5.4 case ({case}): Δx = {dx} m"))?;
            let post = post_impact_state(nip, e, dx, dz)
                .with_context(|| format!("Fig 5.4 case ({case}): Δx = {dx} m"))?;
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

/// One Δz of a curve for the plot: the exact curve over E (split where it has no root) and the
/// regression at the same E.
#[derive(Debug, Clone)]
pub struct CurveLine {
    pub dz: f64,
    /// Runs of (E, Δx) where the exact curve exists.
    pub exact: Vec<Vec<(f64, f64)>>,
    pub fit: Vec<Vec<(f64, f64)>>,
}

/// The exact curve and its regression `f` at each Δz of `dzs`, on `n` energies over the fit's
/// domain (runs split where the exact curve has no root).
fn lines_of<E>(
    f: &FitReport,
    dzs: &[f64],
    n: usize,
    exact_dx: impl Fn(f64, f64) -> Result<f64, E>,
) -> Vec<CurveLine> {
    let [e0, e1] = f.domain_e_j;
    dzs.iter()
        .map(|&dz| {
            let mut exact: Vec<Vec<(f64, f64)>> = vec![];
            let mut fit: Vec<Vec<(f64, f64)>> = vec![];
            let mut open = false;
            for i in 0..n {
                let e = e0 + (e1 - e0) * i as f64 / (n - 1).max(1) as f64;
                match exact_dx(e, dz) {
                    Ok(dx) => {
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
                    Err(_) => open = false,
                }
            }
            CurveLine { dz, exact, fit }
        })
        .collect()
}

/// The NIP's exact curve and its regression at each Δz of `dzs`.
pub fn curve_lines(nip: &InvertedPendulum, f: &FitReport, dzs: &[f64], n: usize) -> Vec<CurveLine> {
    lines_of(f, dzs, n, |e, dz| {
        footfall_planner::energy::curve(nip, f.curve, e, dz)
    })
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

/// A regression's coefficients in the App. C layout, with μ and σ.
fn coefficient_table(s: &mut String, f: &FitReport) {
    let order = f.coefficients.len().saturating_sub(1);
    let _ = write!(s, "    {:7}", "");
    for m in 0..=order {
        let _ = write!(s, " {:>9}", format!("E*^{m}"));
    }
    let _ = writeln!(s);
    for (n, row) in f.coefficients.iter().enumerate() {
        let _ = write!(s, "    {:7}", format!("Δz*^{n}"));
        for c in row {
            let _ = write!(s, " {c:>9.4}");
        }
        let _ = writeln!(s);
    }
}

fn fit_section(s: &mut String, f: &FitReport, grid: usize) {
    let _ = writeln!(
        s,
        "{} over Table {}'s domain E {:.3} .. {:.3} J, Δz {:.3} .. {:.3} m ({} of {} grid points have a root)",
        f.curve,
        f.table,
        f.domain_e_j[0],
        f.domain_e_j[1],
        f.domain_dz_m[0],
        f.domain_dz_m[1],
        f.samples,
        grid * grid
    );
    let _ = writeln!(
        s,
        "  order {} regression: μ_E = {:.4} J, σ_E = {:.4} J, μ_Δz = {:.4} m, σ_Δz = {:.4} m",
        f.order, f.mu[0], f.sigma[0], f.mu[1], f.sigma[1]
    );
    let _ = writeln!(
        s,
        "  max fit error {:.4} m, rms {:.4} m over the samples",
        f.max_fit_error_m, f.rms_fit_error_m
    );
    let _ = writeln!(
        s,
        "  coefficients c[n][m] of Δx = Σ c[n][m] E*^m Δz*^n (App. C layout: row n = power of Δz*):"
    );
    coefficient_table(s, f);
}

/// The human-readable report.
pub fn render(r: &CurvesReport) -> String {
    let mut s = String::new();
    let p = &r.parameters;
    let _ = writeln!(
        s,
        "NIP energy curves (thesis Ch. 5, App. C): mgl = {} J, l = {} m (m = {:.4} kg, g = {} m/s²); {} × {} grids, {:.2} s",
        p.mgl_j, p.leg_m, p.mass_kg, p.g_mps2, r.grid, r.grid, r.elapsed_s
    );
    let _ = writeln!(s);
    fit_section(&mut s, &r.capture, r.grid);
    let _ = writeln!(s);
    fit_section(&mut s, &r.equal_energy, r.grid);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "thesis tables against the exact curves (max |table - exact| over μ ± 1.5σ, {} × {} grid):",
        r.grid, r.grid
    );
    let _ = writeln!(
        s,
        "  Table C.1 (capture)       as printed {:>9.4} m   transposed {:>9.4} m   ({} points)",
        r.table_c1_max_error_m, r.table_c1_transposed_max_error_m, r.table_c1_points
    );
    let _ = writeln!(
        s,
        "  Table C.2 (equal energy)  as printed {:>9.4} m   transposed {:>9.4} m   ({} points)",
        r.table_c2_max_error_m, r.table_c2_transposed_max_error_m, r.table_c2_points
    );
    let _ = writeln!(s, "  {}", r.table_finding);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Fig 5.4 cases from E⁻ = {} J, Δz = {} m (θ from the vertical, positive leaning back):",
        r.phase_e_minus_j, r.phase_dz_m
    );
    let _ = writeln!(
        s,
        "  (a step down: on level ground every impact loses energy, so no step keeps it and case (d) needs Δz < 0)"
    );
    let _ = writeln!(
        s,
        "  case  Δx (m)   θ⁻ (rad)  θ̇⁻ (rad/s)  θ⁺ (rad)  θ̇⁺ (rad/s)  E⁺ (J)   step"
    );
    for c in &r.phase_cases {
        let _ = writeln!(
            s,
            "  ({})   {:.4}  {:>8.4}  {:>10.4}  {:>8.4}  {:>10.4}  {:>7.4}  {}: {}",
            c.case,
            c.dx_m,
            c.pre_impact[0],
            c.pre_impact[1],
            c.post_impact[0],
            c.post_impact[1],
            c.e_plus_j,
            c.description,
            c.fate
        );
    }
    s
}

// ---- the CGW: the curve of capture under policy U (thesis 6.1.1, Fig 6.4, Table C.3) ----

/// Default regression order of the CGW curve of capture (Table C.3's).
pub const CGW_DEFAULT_ORDER: usize = 5;
/// Default grid points per input for the CGW (9 × 9, as the planner's Table C.3 notes; every
/// point is a bisection of whole steps, so the grid is much smaller than the NIP's).
pub const CGW_DEFAULT_GRID: usize = 9;
/// The CGW domain is Table C.3's μ ± this many σ (the planner's tests and notes).
pub const CGW_DOMAIN_SIGMAS: f64 = 1.0;
/// Target step x_step^d of policy U, m (the planner's notes).
pub const CGW_STEP_TARGET: f64 = 0.5;
/// What E_[n-1] is (see `footfall_planner::energy_cgw`).
pub const CGW_ENERGY_DEFINITION: &str = "pre-impact kinetic energy, J";

/// Policy U's gains and target step.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyReport {
    /// K_p2, 1/s².
    pub kp2: f64,
    /// K_d2, 1/s.
    pub kd2: f64,
    /// x_step^d, m.
    pub step_target: f64,
}

/// Everything `footfall curves --model cgw` reports. The top-level fit is the curve of capture.
#[derive(Debug, Clone, Serialize)]
pub struct CgwCurvesReport {
    pub model: &'static str,
    pub energy_definition: &'static str,
    pub policy: PolicyReport,
    /// Leg length l, m, and total mass, kg, of the thesis' walker.
    pub leg_m: f64,
    pub mass_kg: f64,
    pub grid: usize,
    #[serde(flatten)]
    pub capture: FitReport,
    /// Max |Table C.3 - exact| over the samples, as printed (rows = powers of Δz*) and
    /// transposed (rows = powers of E*), and the rms.
    pub table_c3_max_error_m: f64,
    pub table_c3_transposed_max_error_m: f64,
    pub table_c3_rms_error_m: f64,
    pub table_c3_transposed_rms_error_m: f64,
    /// The exact curve and Table C.3 (printed, transposed) at the table's mean point, m.
    pub at_table_mean: [f64; 3],
    pub table_finding: String,
    pub elapsed_s: f64,
}

/// The thesis' CGW with policy U ([`default_policy`]: K_p2 = 100, K_d2 = 20, x_step^d = 0.5 m).
pub fn thesis_cgw() -> Result<CompassGait> {
    Ok(CompassGait::thesis(Terrain::flat())
        .context("building the thesis CGW")?
        .with_policy_u(default_policy(CGW_STEP_TARGET)))
}

/// Progress ticks of [`compute_cgw`] on a `grid`: one per grid point.
pub fn cgw_total_ticks(grid: usize) -> u64 {
    (grid * grid) as u64
}

/// Reject CGW orders and grids (the fit needs (O + 1)(O + 2)/2 samples).
pub fn check_cgw_request(order: usize, grid: usize) -> Result<()> {
    if order == 0 || order > MAX_ORDER {
        bail!("--order must be between 1 and {MAX_ORDER}, got {order}");
    }
    let (lo, hi) = GRID_RANGE;
    if grid < lo || grid > hi {
        bail!("--grid must be between {lo} and {hi}, got {grid}");
    }
    let terms = (order + 1) * (order + 2) / 2;
    if grid * grid < terms {
        bail!(
            "an order {order} fit needs at least {terms} samples: --grid {grid} gives {}",
            grid * grid
        );
    }
    Ok(())
}

/// [`cgw_curve_of_capture`] on the grid (the order of [`sample_cgw_curve`]), on two threads,
/// ticking `pb` per point. Points without a root are skipped.
fn sample_cgw(
    w: &CompassGait,
    e_range: (f64, f64),
    dz_range: (f64, f64),
    n: usize,
    pb: &ProgressBar,
) -> Vec<[f64; 3]> {
    let at = |r: (f64, f64), i: usize| r.0 + (r.1 - r.0) * i as f64 / (n - 1).max(1) as f64;
    let points: Vec<(f64, f64)> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| (at(e_range, i), at(dz_range, j)))
        .collect();
    let threads = std::thread::available_parallelism()
        .map(|t| t.get())
        .unwrap_or(1)
        .clamp(1, 2);
    let chunk = points.len().div_ceil(threads).max(1);
    let results: Vec<Option<[f64; 3]>> = std::thread::scope(|scope| {
        let handles: Vec<_> = points
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    part.iter()
                        .map(|&(e, dz)| {
                            let r = cgw_curve_of_capture(w, e, dz).ok().map(|dx| [e, dz, dx]);
                            pb.inc(1);
                            r
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    results.into_iter().flatten().collect()
}

/// Sample the CGW's curve of capture over Table C.3's μ ± 1σ, fit it and measure Table C.3
/// against it. Progress goes to `pb`.
pub fn compute_cgw(order: usize, grid: usize, pb: &ProgressBar) -> Result<CgwCurvesReport> {
    check_cgw_request(order, grid)?;
    let t0 = Instant::now();
    let w = thesis_cgw()?;
    let policy = *w.policy_u().context("the CGW has no policy U")?;
    let table = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let transposed = table.transposed();
    let (e_range, dz_range) = table.domain(CGW_DOMAIN_SIGMAS);
    pb.set_message("sampling the CGW curve of capture under policy U");
    let samples = sample_cgw(&w, e_range, dz_range, grid, pb);
    let regression = Regression::fit(&samples, order).with_context(|| {
        format!(
            "fitting the CGW curve of capture (order {order}) to {} samples of a {grid} × {grid} grid (a larger --grid may help)",
            samples.len()
        )
    })?;
    let errors = |r: &Regression| -> (f64, f64) {
        let e: Vec<f64> = samples
            .iter()
            .map(|s| (r.eval(s[0], s[1]) - s[2]).abs())
            .collect();
        let max = e.iter().copied().fold(0.0, f64::max);
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
        (max, rms)
    };
    let (max_fit_error_m, rms_fit_error_m) = errors(&regression);
    let (p_max, p_rms) = errors(&table);
    let (t_max, t_rms) = errors(&transposed);
    pb.set_message("the exact curve at Table C.3's mean point");
    let at_mu = cgw_curve_of_capture(&w, table.mu_e, table.mu_dz).with_context(|| {
        format!(
            "the CGW curve of capture at E = {} J, Δz = {} m",
            table.mu_e, table.mu_dz
        )
    })?;
    let at_table_mean = [
        at_mu,
        table.eval(table.mu_e, table.mu_dz),
        transposed.eval(table.mu_e, table.mu_dz),
    ];
    let table_finding = format!(
        "Table C.3 is not reproduced: as printed it is up to {p_max:.3} m (rms {p_rms:.3} m) from the exact \
         curve and transposed up to {t_max:.3} m (rms {t_rms:.3} m), while our own order-{order} fit is within \
         {max_fit_error_m:.4} m; at the table's mean point the exact step is {:.3} m and the table gives {:.3} m \
         ({:.3} m transposed). The thesis does not give its policy-U gains, target step, energy datum or capture \
         criterion; with ours (E_[n-1] = {CGW_ENERGY_DEFINITION}; a mechanical-energy reading of the table's \
         domain is unreachable) the table is not this walker's curve either way, though, as for C.1 and C.2, \
         only the transposed table has the physical signs (further with energy, shorter upwards; the \
         planner's notes).",
        at_table_mean[0], at_table_mean[1], at_table_mean[2]
    );
    let capture = FitReport {
        curve: Curve::Capture,
        table: "C.3",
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
    };
    Ok(CgwCurvesReport {
        model: "cgw",
        energy_definition: CGW_ENERGY_DEFINITION,
        policy: PolicyReport {
            kp2: policy.kp2,
            kd2: policy.kd2,
            step_target: policy.step_target,
        },
        leg_m: w.params.leg_length(),
        mass_kg: 2.0 * w.params.m_leg + w.params.m_hip,
        grid,
        capture,
        table_c3_max_error_m: p_max,
        table_c3_transposed_max_error_m: t_max,
        table_c3_rms_error_m: p_rms,
        table_c3_transposed_rms_error_m: t_rms,
        at_table_mean,
        table_finding,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

/// The exact CGW curve of capture and its regression at each Δz of `dzs`.
pub fn cgw_curve_lines(w: &CompassGait, f: &FitReport, dzs: &[f64], n: usize) -> Vec<CurveLine> {
    lines_of(f, dzs, n, |e, dz| cgw_curve_of_capture(w, e, dz))
}

/// The human-readable CGW report.
pub fn render_cgw(r: &CgwCurvesReport) -> String {
    let mut s = String::new();
    let p = &r.policy;
    let _ = writeln!(
        s,
        "CGW curve of capture under policy U (thesis 6.1.1, Fig 6.4, Table C.3): l = {} m, m = {} kg; \
         K_p2 = {} 1/s², K_d2 = {} 1/s, x_step^d = {} m; E_[n-1] = {}; {} × {} grid, {:.2} s",
        r.leg_m, r.mass_kg, p.kp2, p.kd2, p.step_target, r.energy_definition, r.grid, r.grid, r.elapsed_s
    );
    let _ = writeln!(s);
    fit_section(&mut s, &r.capture, r.grid);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Table C.3 against the exact curve (over the samples): as printed max {:.4} m (rms {:.4} m), \
         transposed max {:.4} m (rms {:.4} m)",
        r.table_c3_max_error_m,
        r.table_c3_rms_error_m,
        r.table_c3_transposed_max_error_m,
        r.table_c3_transposed_rms_error_m
    );
    let _ = writeln!(s, "  {}", r.table_finding);
    s
}

// ---- the 5-link: the capture boundary with the swing-leg length at touchdown (Fig 6.5) ----

/// Default regression order of the 5-link boundary.
pub const FIVE_LINK_DEFAULT_ORDER: usize = 3;
/// Default grid points per input (every point is a scan and bisection of whole 5-link steps,
/// about 0.2 s each).
pub const FIVE_LINK_DEFAULT_GRID: usize = 7;
/// The sampled energies are these multiples of the starting gait's pre-impact kinetic energy.
pub const FIVE_LINK_ENERGY_FACTORS: (f64, f64) = (0.5, 2.0);
/// The sampled swing-leg lengths at touchdown, fractions of the full leg (the planner's bounds on
/// l_swing).
pub const FIVE_LINK_L_SWING: (f64, f64) = (0.85, 0.99);

/// Everything `footfall curves --model five-link` reports. The top-level fit is the boundary;
/// its second input is the swing-leg length fraction (`mu[1]`, `sigma[1]`), not Δz.
#[derive(Debug, Clone, Serialize)]
pub struct FiveLinkCurvesReport {
    pub model: &'static str,
    pub energy_definition: &'static str,
    /// What the regression's second input is.
    pub second_input: &'static str,
    /// Full leg length, m, and total mass, kg (Table 7.2).
    pub leg_m: f64,
    pub mass_kg: f64,
    /// Controls [Kp3, Kp4, Kd3, Kd4, l_step, l_swing] of the swing after the impact.
    pub controls: [f64; 6],
    /// Pre-impact kinetic energy of the starting gait, J.
    pub gait_kinetic_energy_j: f64,
    pub grid: usize,
    #[serde(flatten)]
    pub capture: FitReport,
    /// The sampled leg lengths (fractions).
    pub domain_l_swing: [f64; 2],
    /// Δx_cp at the gait's energy with the swing leg at the shortest and the longest sampled
    /// length, m (Fig 6.5 (a) vs (b)).
    pub bent_vs_straight_m: [f64; 2],
    pub finding: String,
    /// The samples (E, l_swing, Δx), for the plot.
    pub samples: Vec<[f64; 3]>,
    pub elapsed_s: f64,
}

/// Progress ticks of [`compute_five_link`] on a `grid`: one per grid point, two for Fig 6.5.
pub fn five_link_total_ticks(grid: usize) -> u64 {
    (grid * grid + 2) as u64
}

/// The boundary on the grid, on two threads, ticking `pb` per point. Points without a root are
/// skipped.
fn sample_five_link(
    c: &FiveLinkCapture,
    e_range: (f64, f64),
    l_range: (f64, f64),
    n: usize,
    pb: &ProgressBar,
) -> Vec<[f64; 3]> {
    let points: Vec<(f64, f64)> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| (grid_at(e_range, n, i), grid_at(l_range, n, j)))
        .collect();
    let threads = std::thread::available_parallelism()
        .map(|t| t.get())
        .unwrap_or(1)
        .clamp(1, 2);
    let chunk = points.len().div_ceil(threads).max(1);
    let results: Vec<Option<[f64; 3]>> = std::thread::scope(|scope| {
        let handles: Vec<_> = points
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    part.iter()
                        .map(|&(e, l)| {
                            let r = five_link_curve_of_capture(c, e, l)
                                .ok()
                                .map(|dx| [e, l, dx]);
                            pb.inc(1);
                            r
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    results.into_iter().flatten().collect()
}

/// Sample the 5-link's capture boundary over E_[n-1] (0.5 to 2 times the starting gait's
/// pre-impact kinetic energy) and l_swing (0.85 .. 0.99), fit it at `order` and compare a bent
/// with a straight swing leg at the gait's energy (Fig 6.5). Progress goes to `pb`.
pub fn compute_five_link(
    order: usize,
    grid: usize,
    pb: &ProgressBar,
) -> Result<FiveLinkCurvesReport> {
    check_cgw_request(order, grid)?;
    let t0 = Instant::now();
    pb.set_message("the 5-link's starting gait");
    let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default())
        .context("finding the 5-link's starting gait")?;
    let AnyWalker::FiveLink(fl) = walker else {
        bail!("the starting gait is not the 5-link's");
    };
    let e_gait = gait_kinetic_energy(&fl, &gait.x)
        .context("the kinetic energy of the 5-link's starting gait")?;
    let c = FiveLinkCapture::thesis().context("building the 5-link")?;
    let e_range = (
        FIVE_LINK_ENERGY_FACTORS.0 * e_gait,
        FIVE_LINK_ENERGY_FACTORS.1 * e_gait,
    );
    let l_range = FIVE_LINK_L_SWING;
    pb.set_message("sampling the 5-link capture boundary");
    let samples = sample_five_link(&c, e_range, l_range, grid, pb);
    let regression = Regression::fit(&samples, order).with_context(|| {
        format!(
            "fitting the 5-link capture boundary (order {order}) to {} samples of a {grid} × {grid} grid (a larger --grid may help)",
            samples.len()
        )
    })?;
    let e: Vec<f64> = samples
        .iter()
        .map(|s| (regression.eval(s[0], s[1]) - s[2]).abs())
        .collect();
    let max_fit_error_m = e.iter().copied().fold(0.0, f64::max);
    let rms_fit_error_m = (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt();
    pb.set_message("Fig 6.5: bent and straight swing leg at the gait's energy");
    let at = |l: f64| {
        let r = five_link_curve_of_capture(&c, e_gait, l)
            .with_context(|| format!("the 5-link boundary at E = {e_gait:.3} J, l_swing = {l}"));
        pb.inc(1);
        r
    };
    let bent = at(l_range.0)?;
    let straight = at(l_range.1)?;
    let finding = format!(
        "At the gait's pre-impact kinetic energy ({e_gait:.3} J) the longest step that still vaults over the new \
         foot is {bent:.4} m with the swing leg at {:.2} of its length at touchdown and {straight:.4} m at {:.2}: \
         bending the swing leg {} the capture point {:.1} mm {} (Fig 6.5 (b) says forward).",
        l_range.0,
        l_range.1,
        if bent > straight { "moves" } else { "does not move" },
        (bent - straight).abs() * 1000.0,
        if bent > straight { "forward" } else { "back" }
    );
    let capture = FitReport {
        curve: Curve::Capture,
        table: "Fig 6.5",
        order,
        coefficients: regression.c.clone(),
        mu: [regression.mu_e, regression.mu_dz],
        sigma: [regression.sigma_e, regression.sigma_dz],
        max_fit_error_m,
        rms_fit_error_m,
        domain_e_j: [e_range.0, e_range.1],
        domain_dz_m: [l_range.0, l_range.1],
        samples: samples.len(),
        regression,
    };
    Ok(FiveLinkCurvesReport {
        model: "five-link",
        energy_definition: CGW_ENERGY_DEFINITION,
        second_input: "swing-leg length at touchdown, fraction of the full leg",
        leg_m: fl.leg_length(),
        mass_kg: fl.chain().total_mass(),
        controls: c.u,
        gait_kinetic_energy_j: e_gait,
        grid,
        capture,
        domain_l_swing: [l_range.0, l_range.1],
        bent_vs_straight_m: [bent, straight],
        finding,
        samples,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

/// The human-readable 5-link report.
pub fn render_five_link(r: &FiveLinkCurvesReport) -> String {
    let mut s = String::new();
    let f = &r.capture;
    let _ = writeln!(
        s,
        "5-link capture boundary with the swing-leg length at touchdown (thesis 6.1.2, Fig 6.5): leg {:.3} m, \
         m = {:.3} kg; controls after impact {:?}; E_[n-1] = {}; {} × {} grid, {:.2} s",
        r.leg_m, r.mass_kg, r.controls, r.energy_definition, r.grid, r.grid, r.elapsed_s
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "curve of capture over E {:.3} .. {:.3} J, l_swing {:.2} .. {:.2} ({} of {} grid points have a root)",
        f.domain_e_j[0],
        f.domain_e_j[1],
        r.domain_l_swing[0],
        r.domain_l_swing[1],
        f.samples,
        r.grid * r.grid
    );
    let _ = writeln!(
        s,
        "  order {} regression: μ_E = {:.4} J, σ_E = {:.4} J, μ_l = {:.4}, σ_l = {:.4}",
        f.order, f.mu[0], f.sigma[0], f.mu[1], f.sigma[1]
    );
    let _ = writeln!(
        s,
        "  max fit error {:.4} m, rms {:.4} m over the samples",
        f.max_fit_error_m, f.rms_fit_error_m
    );
    let _ = writeln!(
        s,
        "  coefficients c[n][m] of Δx = Σ c[n][m] E*^m l*^n (App. C layout: row n = power of l*):"
    );
    let order = f.coefficients.len().saturating_sub(1);
    let _ = write!(s, "    {:7}", "");
    for m in 0..=order {
        let _ = write!(s, " {:>9}", format!("E*^{m}"));
    }
    let _ = writeln!(s);
    for (n, row) in f.coefficients.iter().enumerate() {
        let _ = write!(s, "    {:7}", format!("l*^{n}"));
        for c in row {
            let _ = write!(s, " {c:>9.4}");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "  {}", r.finding);
    s
}

/// Write the 5-link figure: Δx_cp over E_[n-1], one colour per sampled swing-leg length, the
/// samples (dots) and the regression (dashed).
pub fn five_link_curves_figure(path: &std::path::Path, r: &FiveLinkCurvesReport) -> Result<()> {
    use crate::plot::{range, write_svg, FONT};
    use plotters::prelude::*;
    let draw = |root: &crate::plot::Area| -> Result<()> {
        root.fill(&WHITE)?;
        let f = &r.capture;
        let title = format!(
            "footfall curves: 5-link capture boundary vs swing-leg length at touchdown (Fig 6.5), order {} regression",
            f.order
        );
        let root = root.titled(&title, (FONT, 20))?;
        let [e0, e1] = f.domain_e_j;
        let mut ls: Vec<f64> = r.samples.iter().map(|s| s[1]).collect();
        ls.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        ls.sort_by(f64::total_cmp);
        ls.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let n = 41;
        let fit_line = |l: f64| -> Vec<(f64, f64)> {
            (0..n)
                .map(|i| {
                    let e = e0 + (e1 - e0) * i as f64 / (n - 1) as f64;
                    (e, f.regression.eval(e, l))
                })
                .collect()
        };
        let ys = r.samples.iter().map(|s| s[2]).chain(
            ls.iter()
                .flat_map(|&l| fit_line(l).into_iter().map(|p| p.1)),
        );
        let (y0, y1) = range(ys, false);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "curve of capture (walks on / falls back; E = pre-impact kinetic energy): dots simulated, dashed regression",
                (FONT, 17),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(e0..e1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("pre-impact kinetic energy E_[n-1] (J)")
            .y_desc("step Δx (m)")
            .light_line_style(WHITE)
            .draw()?;
        for (k, &l) in ls.iter().enumerate() {
            let t = if ls.len() > 1 {
                k as f64 / (ls.len() - 1) as f64
            } else {
                0.0
            };
            let colour = HSLColor(0.66 * (1.0 - t), 0.85, 0.45);
            chart
                .draw_series(DashedLineSeries::new(
                    fit_line(l),
                    6,
                    4,
                    colour.stroke_width(2),
                ))?
                .label(format!("l_swing = {l:.3}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(
                r.samples
                    .iter()
                    .filter(|s| (s[1] - l).abs() < 1e-12)
                    .map(|s| Circle::new((s[0], s[2]), 4, colour.filled())),
            )?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 13))
            .draw()?;
        Ok(())
    };
    write_svg(path, (1000, 700), draw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_keeps_the_energy_of_the_stance_phase() {
        let g_over_l = GRAVITY;
        let energy = |(th, w): (f64, f64)| 0.5 * w * w + g_over_l * th.cos();
        let start = (0.3, -2.0);
        let path = stance_path(g_over_l, start);
        assert!(path.len() > 10);
        let e0 = energy(start);
        for p in &path {
            assert!((energy(*p) - e0).abs() < 1e-9, "{p:?}");
        }
        // over the top: it leaves through θ < -0.6
        assert!(path.last().unwrap().0 < -THETA_STOP);
    }

    #[test]
    fn small_grid_fits_and_matches_the_library_table_error() {
        let req = CurvesRequest {
            order: 4,
            order_equal: 2,
            grid: 9,
        };
        let r = compute(&req, &ProgressBar::hidden()).unwrap();
        assert_eq!(r.capture.coefficients.len(), 5);
        assert_eq!(r.capture.coefficients[0].len(), 5);
        assert_eq!(r.equal_energy.coefficients.len(), 3);
        // the fit, judged off its 9 × 9 training grid (15 coefficients on at most 81 points):
        // at the centres of the grid's cells against the exact curve, no worse than twice its
        // worst training error and within 5 % of the curve's span there
        let nip = thesis_nip().unwrap();
        let (e, z) = (r.capture.domain_e_j, r.capture.domain_dz_m);
        let (he, hz) = ((e[1] - e[0]) / 16.0, (z[1] - z[0]) / 16.0);
        let held = sample_curve(
            &nip,
            Curve::Capture,
            (e[0] + he, e[1] - he),
            (z[0] + hz, z[1] - hz),
            8,
            8,
            &mut |_, _| {},
        );
        assert!(held.len() > 32, "{} held-out points", held.len());
        let fit = &r.capture.regression;
        let worst = held
            .iter()
            .map(|p| (fit.eval(p[0], p[1]) - p[2]).abs())
            .fold(0.0, f64::max);
        let rms = (held
            .iter()
            .map(|p| (fit.eval(p[0], p[1]) - p[2]).powi(2))
            .sum::<f64>()
            / held.len() as f64)
            .sqrt();
        let span = held.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max)
            - held.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        assert!(
            worst <= 2.0 * r.capture.max_fit_error_m,
            "held-out {worst} vs training {}",
            r.capture.max_fit_error_m
        );
        assert!(rms < 0.05 * span, "held-out rms {rms} vs span {span}");
        // table_error samples the same grid as our own samples: the points compared agree
        assert_eq!(r.table_c1_points, r.capture.samples);
        assert_eq!(r.table_c2_points, r.equal_energy.samples);
        let nip = thesis_nip().unwrap();
        let table = Regression::thesis_table(ThesisTable::C1NipCapture);
        let (lo, hi) = table.domain(DOMAIN_SIGMAS);
        let samples = sample_curve(&nip, Curve::Capture, lo, hi, 9, 9, &mut |_, _| {});
        let ours = samples
            .iter()
            .map(|s| (table.eval(s[0], s[1]) - s[2]).abs())
            .fold(0.0, f64::max);
        assert!((ours - r.table_c1_max_error_m).abs() < 1e-12);
        let text = render(&r);
        for key in ["Table C.1", "transposed", "E*^0", "Δz*^4", "(e)"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
    }

    #[test]
    fn fig_5_4_cases_have_their_fates() {
        let nip = thesis_nip().unwrap();
        let cases = phase_cases(&nip, PHASE_E_MINUS, PHASE_DZ).unwrap();
        let fates: Vec<_> = cases.iter().map(|c| c.fate).collect();
        assert_eq!(
            fates,
            [
                "falls back",
                "comes to rest upright",
                "walks on",
                "walks on",
                "walks on"
            ]
        );
        // (c) loses energy, (d) keeps it, (e) gains
        assert!(cases[2].e_plus_j < PHASE_E_MINUS);
        assert!((cases[3].e_plus_j - PHASE_E_MINUS).abs() < 1e-6);
        assert!(cases[4].e_plus_j > PHASE_E_MINUS);
        // the step shortens from (a) to (e), every impact lands leaning back and moving forward
        for w in cases.windows(2) {
            assert!(w[0].dx_m > w[1].dx_m);
        }
        for c in &cases {
            assert!(c.pre_impact[0] < 0.0 && c.post_impact[0] > 0.0, "{c:?}");
            assert!(c.post_impact[1] < 0.0, "{c:?}");
        }
        // (a) falls back past θ = 0.6, (b) stays near upright for the horizon
        assert!(cases[0].path.last().unwrap().0 > THETA_STOP);
        assert!(cases[1].path.last().unwrap().0.abs() < 0.1);
    }

    #[test]
    fn cgw_small_grid_fits_and_measures_table_c3() {
        let r = compute_cgw(3, 5, &ProgressBar::hidden()).unwrap();
        assert_eq!(r.capture.samples, 25);
        assert_eq!(r.capture.coefficients.len(), 4);
        assert!(
            r.capture.max_fit_error_m < 0.05,
            "{}",
            r.capture.max_fit_error_m
        );
        assert!(r.table_c3_max_error_m > 0.3 && r.table_c3_transposed_max_error_m > 0.3);
        assert!(render_cgw(&r).contains("Table C.3 is not reproduced"));
        assert!(check_cgw_request(5, 4).is_err() && check_cgw_request(0, 9).is_err());
    }

    #[test]
    fn five_link_small_grid_fits_and_renders() {
        let r = compute_five_link(2, 3, &ProgressBar::hidden()).unwrap();
        assert_eq!(r.capture.samples, 9);
        assert_eq!(r.capture.coefficients.len(), 3);
        assert!(
            r.capture.max_fit_error_m < 0.01,
            "{}",
            r.capture.max_fit_error_m
        );
        assert!(r.bent_vs_straight_m[0] > r.bent_vs_straight_m[1]);
        let text = render_five_link(&r);
        for key in ["Fig 6.5", "l*^2", "E*^0", "moves the capture point"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
    }

    #[test]
    fn bad_orders_and_grids_are_rejected() {
        let ok = CurvesRequest {
            order: 6,
            order_equal: 4,
            grid: 41,
        };
        assert!(check_request(&ok).is_ok());
        for bad in [
            CurvesRequest { order: 0, ..ok },
            CurvesRequest {
                order_equal: 11,
                ..ok
            },
            CurvesRequest { grid: 2, ..ok },
        ] {
            assert!(check_request(&bad).is_err(), "{bad:?}");
        }
    }
}
