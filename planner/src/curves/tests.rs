use super::cgw::cgw_curves;
use super::five_link::five_link_curves;
use super::nip::*;
use super::*;
use crate::energy::{sample_curve, Curve, Regression, ThesisTable};
use footfall_model::GRAVITY;

const QUIET: OnProgress = &|_| {};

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
    let r = nip_curves(&req, QUIET).unwrap();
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
    let table = Regression::thesis_table(ThesisTable::C1NipCapture);
    let (lo, hi) = table.domain(DOMAIN_SIGMAS);
    let samples = sample_curve(&nip, Curve::Capture, lo, hi, 9, 9, &mut |_, _| {});
    let ours = samples
        .iter()
        .map(|s| (table.eval(s[0], s[1]) - s[2]).abs())
        .fold(0.0, f64::max);
    assert!((ours - r.table_c1_max_error_m).abs() < 1e-12);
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
    let r = cgw_curves(3, 5, &serial_map, QUIET).unwrap();
    assert_eq!(r.capture.samples, 25);
    assert_eq!(r.capture.coefficients.len(), 4);
    assert!(
        r.capture.max_fit_error_m < 0.05,
        "{}",
        r.capture.max_fit_error_m
    );
    assert!(r.table_c3_max_error_m > 0.3 && r.table_c3_transposed_max_error_m > 0.3);
    assert!(r.table_finding.contains("Table C.3 is not reproduced"));
    assert!(check_order_and_grid(5, 4).is_err() && check_order_and_grid(0, 9).is_err());
}

#[test]
fn five_link_small_grid_fits() {
    let r = five_link_curves(2, 3, &serial_map, QUIET).unwrap();
    assert_eq!(r.capture.samples, 9);
    assert_eq!(r.capture.coefficients.len(), 3);
    assert!(
        r.capture.max_fit_error_m < 0.01,
        "{}",
        r.capture.max_fit_error_m
    );
    assert!(r.bent_vs_straight_m[0] > r.bent_vs_straight_m[1]);
    assert!(r.finding.contains("moves the capture point"));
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
