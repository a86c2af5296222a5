//! The compass gait walker's curve of capture under policy U (thesis 6.1.1, Fig 6.4, Table C.3):
//! the step Δx between walking on and falling back ([`cgw_curve_of_capture`]), sampled over
//! Table C.3's μ ± 1σ, fitted and compared with the table as printed and transposed.

use footfall_model::models::CompassGait;
use footfall_model::Terrain;
use serde::Serialize;

use super::{
    check_order_and_grid, energy_at, fit_errors, model_at, sample_grid, CurveLine, CurvesError,
    FitReport, GridMap, OnProgress, Progress,
};
use crate::energy::{Curve, Regression, ThesisTable};
use crate::energy_cgw::{
    cgw_curve_of_capture, cgw_curve_of_capture_as, default_policy, CaptureReading, CaptureTest,
    EnergyDatum, HipLaw, PolicyU,
};

/// Default regression order of the CGW curve of capture (Table C.3's).
pub const CGW_DEFAULT_ORDER: usize = 5;
/// Default grid points per input for the CGW (9 × 9, as the planner's Table C.3 notes; every
/// point is a bisection of whole steps, so the grid is much smaller than the NIP's).
pub const CGW_DEFAULT_GRID: usize = 9;
/// The CGW domain is Table C.3's μ ± this many σ (the planner's tests and notes).
pub const CGW_DOMAIN_SIGMAS: f64 = 1.0;
/// Target step x_step^d of policy U, m (the planner's notes).
pub const CGW_STEP_TARGET: f64 = 0.5;
/// What E_[n-1] is (see [`crate::energy_cgw`]).
pub const CGW_ENERGY_DEFINITION: &str = "pre-impact kinetic energy, J";
/// Energies per curve a figure draws (each point is a bisection of whole steps).
pub const CGW_CURVE_POINTS: usize = 13;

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
pub fn thesis_cgw() -> Result<CompassGait, CurvesError> {
    Ok(model_at(CompassGait::thesis(Terrain::flat()), || {
        "building the thesis CGW".into()
    })?
    .with_policy_u(default_policy(CGW_STEP_TARGET)))
}

/// Progress units of [`cgw_curves`] on a `grid`: one per grid point (advanced by the caller's
/// [`GridMap`]).
pub fn cgw_total_ticks(grid: usize) -> u64 {
    (grid * grid) as u64
}

/// Sample the CGW's curve of capture over Table C.3's μ ± 1σ through `map`, fit it and measure
/// Table C.3 against it.
pub fn cgw_curves(
    order: usize,
    grid: usize,
    map: GridMap,
    progress: OnProgress,
) -> Result<CgwCurvesReport, CurvesError> {
    check_order_and_grid(order, grid)?;
    let w = thesis_cgw()?;
    let policy = *w
        .policy_u()
        .ok_or_else(|| CurvesError::Request("the CGW has no policy U".into()))?;
    let table = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let transposed = table.transposed();
    let domain = table.domain(CGW_DOMAIN_SIGMAS);
    progress(Progress::Stage(
        "sampling the CGW curve of capture under policy U",
    ));
    let point = |e: f64, dz: f64| cgw_curve_of_capture(&w, e, dz).ok();
    let samples = sample_grid(domain.0, domain.1, grid, map, &point);
    let capture = FitReport::fit(Curve::Capture, "C.3", &samples, order, domain, || {
        format!(
            "fitting the CGW curve of capture (order {order}) to {} samples of a {grid} × {grid} grid (a larger --grid may help)",
            samples.len()
        )
    })?;
    let max_fit_error_m = capture.max_fit_error_m;
    let (p_max, p_rms) = fit_errors(&table, &samples);
    let (t_max, t_rms) = fit_errors(&transposed, &samples);
    progress(Progress::Stage("the exact curve at Table C.3's mean point"));
    let at_mu = energy_at(cgw_curve_of_capture(&w, table.mu_e, table.mu_dz), || {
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
         ({:.3} m transposed). The thesis does not give its policy-U gains or target step; with ours \
         (E_[n-1] = {CGW_ENERGY_DEFINITION}) the table is not this walker's curve either way, though, as \
         for C.1 and C.2, only the transposed table has the physical signs (further with energy, shorter \
         upwards). Nor under the thesis' own definitions (total energy, Fig 6.2's reduced model, (6.2) as \
         printed or the computed torque; planner/examples/table_c3.rs): the table's mean energy is below \
         the potential of every configuration it describes.",
        at_table_mean[0], at_table_mean[1], at_table_mean[2]
    );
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
        elapsed_s: 0.0,
    })
}

/// The exact CGW curve of capture and its regression at the low end, middle and high end of the
/// sampled Δz, on [`CGW_CURVE_POINTS`] energies through `map` (for the figure).
pub fn cgw_curve_lines(r: &CgwCurvesReport, map: GridMap) -> Result<Vec<CurveLine>, CurvesError> {
    let w = thesis_cgw()?;
    let [z0, z1] = r.capture.domain_dz_m;
    let point = |e: f64, dz: f64| cgw_curve_of_capture(&w, e, dz).ok();
    Ok(super::curve_lines(
        &r.capture,
        &[z0, 0.5 * (z0 + z1), z1],
        CGW_CURVE_POINTS,
        map,
        &point,
    ))
}

/// One reading of Table C.3 measured against the curve of capture it defines.
#[derive(Debug, Clone, Serialize)]
pub struct TableC3Reading {
    pub law: HipLaw,
    pub reading: CaptureReading,
    /// Grid points (of grid²) with a curve of capture under this reading.
    pub points_with_root: usize,
    /// Max / rms |Table C.3 - exact| over those points, as printed and transposed, m (NaN where
    /// no point has a root).
    pub printed_max_m: f64,
    pub printed_rms_m: f64,
    pub transposed_max_m: f64,
    pub transposed_rms_m: f64,
    /// The exact curve at the table's mean point (None: no root there), m.
    pub at_table_mean_m: Option<f64>,
    /// The exact curve's range over the points with a root, m.
    pub span_m: [f64; 2],
}

/// The readings of Table C.3 compared by [`table_c3_readings`]: each hip law under each energy
/// datum and capture test (the post-impact test does not depend on the law: measured once, with
/// the computed torque).
pub fn table_c3_reading_list() -> Vec<(HipLaw, CaptureReading)> {
    let mut out = vec![];
    for energy in [EnergyDatum::Kinetic, EnergyDatum::Total] {
        for test in [
            CaptureTest::StanceAngle,
            CaptureTest::ComPostImpact,
            CaptureTest::ComRigid,
        ] {
            for law in [HipLaw::ComputedTorque, HipLaw::Thesis62] {
                if test == CaptureTest::ComPostImpact && law == HipLaw::Thesis62 {
                    continue;
                }
                out.push((law, CaptureReading { energy, test }));
            }
        }
    }
    out
}

/// Table C.3 against the thesis CGW's curve of capture under every reading of
/// [`table_c3_reading_list`] with `policy`'s gains and target (its law is replaced by each
/// reading's), each sampled on a `grid` × `grid` grid over the table's μ ± 1σ through `map`;
/// `progress` advances one unit per grid point per reading.
pub fn table_c3_readings(
    policy: PolicyU,
    grid: usize,
    map: GridMap,
    progress: OnProgress,
) -> Result<Vec<TableC3Reading>, CurvesError> {
    check_order_and_grid(1, grid)?;
    let base = thesis_cgw()?;
    let table = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let transposed = table.transposed();
    let domain = table.domain(CGW_DOMAIN_SIGMAS);
    let mut out = vec![];
    for (law, reading) in table_c3_reading_list() {
        let w = base.clone().with_policy_u(PolicyU { law, ..policy });
        let point = |e: f64, dz: f64| cgw_curve_of_capture_as(&w, reading, e, dz).ok();
        let samples = sample_grid(domain.0, domain.1, grid, map, &point);
        progress(Progress::Advance((grid * grid) as u64));
        let nan = (f64::NAN, f64::NAN);
        let (p, t) = if samples.is_empty() {
            (nan, nan)
        } else {
            (
                fit_errors(&table, &samples),
                fit_errors(&transposed, &samples),
            )
        };
        let lo = samples.iter().map(|s| s[2]).fold(f64::INFINITY, f64::min);
        let hi = samples
            .iter()
            .map(|s| s[2])
            .fold(f64::NEG_INFINITY, f64::max);
        out.push(TableC3Reading {
            law,
            reading,
            points_with_root: samples.len(),
            printed_max_m: p.0,
            printed_rms_m: p.1,
            transposed_max_m: t.0,
            transposed_rms_m: t.1,
            at_table_mean_m: cgw_curve_of_capture_as(&w, reading, table.mu_e, table.mu_dz).ok(),
            span_m: [lo, hi],
        });
    }
    Ok(out)
}

/// Whether Table C.3's own points can be states of the thesis' walker when E_[n-1] is total
/// energy ([`EnergyDatum::Total`]): on a `grid` × `grid` grid over the table's μ ± 1σ, the
/// potential 𝒰⁻ of the pre-impact configuration at the table's Δx (printed and transposed)
/// against E_[n-1]. Returns, for printed and transposed, the points where E_[n-1] ≥ 𝒰⁻ (out of
/// those where the table's Δx is a step the legs reach) and the smallest 𝒰⁻ - E_[n-1] over the
/// grid, J.
pub fn table_c3_total_energy_reach(grid: usize) -> Result<[(usize, usize, f64); 2], CurvesError> {
    check_order_and_grid(1, grid)?;
    let w = thesis_cgw()?;
    let table = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let transposed = table.transposed();
    let (er, zr) = table.domain(CGW_DOMAIN_SIGMAS);
    let mut out = [(0, 0, f64::INFINITY); 2];
    for (k, t) in [&table, &transposed].into_iter().enumerate() {
        for &(e, dz) in &super::grid_points(er, zr, grid) {
            let dx = t.eval(e, dz);
            let Ok(u) = crate::energy_cgw::pre_impact_potential(&w, dx, dz) else {
                continue;
            };
            out[k].1 += 1;
            if e >= u {
                out[k].0 += 1;
            }
            out[k].2 = out[k].2.min(u - e);
        }
    }
    Ok(out)
}
