//! Issue 11: the CGW on a 3° slope with a Gaussian cost band (peak 1, σ = 7 cm) centred on one
//! of its nominal footholds. The plan must move that foothold out of the band (|x - centre| >
//! 2σ) and bring the terrain cost at the footholds below 10 % of the nominal footholds'.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{ModelKind, Terrain};
use footfall_planner::foothold_problem::{foothold_problem, FootholdSettings};
use footfall_planner::terrain_cost::CostCloud;
use footfall_planner::{solve, Status};

const SIGMA: f64 = 0.07;
const SLOPE: f64 = 0.05235987755982989; // 3°

/// The band's cloud: 1 cm samples over [-1, 12] m.
fn band(centre: f64) -> CostCloud {
    let points = (-100..=1200)
        .map(|i| {
            let x = i as f64 * 0.01;
            [x, (-(x - centre).powi(2) / (2.0 * SIGMA * SIGMA)).exp()]
        })
        .collect();
    CostCloud::from_points(points).unwrap()
}

/// Plan 10 steps from x = 0 with the band centred on nominal foothold `k` (rounded to `grid`
/// m when given, as a terrain file would write it); the footholds' distances to the centre, the
/// terrain cost at the planned and at the nominal footholds.
fn plan_over_band(k: usize, grid: Option<f64>) -> (Vec<f64>, f64, f64, Status) {
    let terrain = Terrain::from_toml_str(&format!(
        "profile = [[-5.0, 0.0], [30.0, 0.0]]\nslope = {SLOPE}\n"
    ))
    .unwrap();
    let (w, gait) = starting_gait(ModelKind::Cgw, terrain.slope, &Settings::default()).unwrap();
    let s = FootholdSettings::for_model(ModelKind::Cgw, 10, 0.0);
    let nominal = (k + 2) as f64 * gait.step_length_m;
    let centre = grid.map_or(nominal, |g| (nominal / g).round() * g);
    let cloud = band(centre);
    let mut p =
        foothold_problem(w.on(terrain), &gait, &cloud, &s, JacobianMethod::Analytic).unwrap();
    assert!((p.nominal_footholds[k] - nominal).abs() < 1e-12);
    let plan = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).unwrap();
    let before: f64 = p.nominal_footholds.iter().map(|&f| cloud.at(f)).sum();
    let after: f64 = plan.footholds.iter().map(|&f| cloud.at(f)).sum();
    let off = plan.footholds.iter().map(|f| f - centre).collect();
    (off, before, after, plan.status)
}

fn check(k: usize, grid: Option<f64>) {
    let (off, before, after, status) = plan_over_band(k, grid);
    assert!(
        !matches!(status, Status::Infeasible(_)),
        "band on foothold {k}: {status}"
    );
    assert!(
        before > 0.9,
        "the nominal foothold {k} is on the peak: {before}"
    );
    for (i, d) in off.iter().enumerate() {
        assert!(
            d.abs() > 2.0 * SIGMA,
            "band on foothold {k} ({grid:?}): foothold {i} is {d:.4} m from the centre ({off:?})"
        );
    }
    assert!(
        after < 0.1 * before,
        "band on foothold {k} ({grid:?}): terrain cost at the footholds {before} -> {after}"
    );
}

#[test]
fn a_foothold_on_the_peak_of_a_cost_band_leaves_the_band() {
    // the case: centred on the fourth foothold to the centimetre
    check(3, Some(0.01));
}

#[test]
fn the_band_is_left_when_centred_exactly_and_on_other_footholds() {
    check(3, None);
    check(5, Some(0.01));
}
