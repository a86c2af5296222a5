//! The energy method for the NIP (thesis Ch. 5, App. C): the curves of capture and of equal
//! energy on the model's own impact map, and the App. C regressions.

use footfall_model::models::InvertedPendulum;
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::{Terrain, GRAVITY};
use footfall_planner::energy::*;

fn thesis_nip() -> InvertedPendulum {
    InvertedPendulum::thesis(Terrain::flat()).unwrap()
}

/// A NIP with the given mgl (J) and leg length (m).
fn nip(mgl: f64, l: f64) -> InvertedPendulum {
    InvertedPendulum::new(mgl / (GRAVITY * l), l, Terrain::flat()).unwrap()
}

/// How the inverted pendulum θ̈ = (g/l) sin θ, started at (θ, θ̇), ends up.
#[derive(Debug, PartialEq)]
enum Fate {
    /// θ passed 0 (over the top: walks on) at this time.
    PassedUpright(f64),
    /// θ̇ changed sign with θ still > 0 (fell back) at this time.
    FellBack(f64),
    /// Neither within the horizon: the last (θ, θ̇).
    Hovering(f64, f64),
}

fn simulate(g_over_l: f64, mut th: f64, mut w: f64, horizon: f64) -> Fate {
    let dt = 1e-3;
    let f = |th: f64, w: f64| (w, g_over_l * th.sin());
    let mut t = 0.0;
    while t < horizon {
        let k1 = f(th, w);
        let k2 = f(th + 0.5 * dt * k1.0, w + 0.5 * dt * k1.1);
        let k3 = f(th + 0.5 * dt * k2.0, w + 0.5 * dt * k2.1);
        let k4 = f(th + dt * k3.0, w + dt * k3.1);
        th += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        w += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        t += dt;
        if th < 0.0 {
            return Fate::PassedUpright(t);
        }
        if w > 0.0 {
            return Fate::FellBack(t);
        }
    }
    Fate::Hovering(th, w)
}

#[test]
fn a_step_on_the_curve_of_capture_comes_to_rest_upright() {
    let w = thesis_nip();
    let g_over_l = GRAVITY / w.leg;
    for (e, dz) in [(14.0, 0.1), (12.0, 0.0), (18.0, -0.2), (20.0, 0.3)] {
        let dx = curve_of_capture(&w, e, dz).unwrap();
        assert!(dx > 0.0 && dx < 2.0 * w.leg, "Δx = {dx}");
        let e_plus = post_impact_energy(&w, e, dx, dz).unwrap();
        assert!(
            (e_plus - w.mgl()).abs() < 1e-9,
            "E⁺ = {e_plus} at E⁻ {e}, Δz {dz}"
        );
        let q = post_impact_state(&w, e, dx, dz).unwrap();
        // on the new leg, leaning back and moving forward: the homoclinic orbit to upright
        assert!(q.phi[0] > 0.05 && q.dphi[0] < 0.0, "{q:?}");
        // within 3.5 s (e^{-√(g/l) t} ≈ 2e-5) neither over the top nor back
        match simulate(g_over_l, q.phi[0], q.dphi[0], 3.5) {
            Fate::Hovering(th, rate) => {
                assert!(th < 1e-3 && rate.abs() < 3e-3, "θ {th}, θ̇ {rate}")
            }
            other => panic!("on the curve of capture at E {e}, Δz {dz}: {other:?}"),
        }
        // a millimetre short walks on, a millimetre long falls back
        let short = post_impact_state(&w, e, dx - 1e-3, dz).unwrap();
        assert!(w.local_energy(&short) > w.mgl());
        let fate = simulate(g_over_l, short.phi[0], short.dphi[0], 5.0);
        assert!(matches!(fate, Fate::PassedUpright(_)), "{fate:?}");
        let long = post_impact_state(&w, e, dx + 1e-3, dz).unwrap();
        assert!(w.local_energy(&long) < w.mgl());
        let fate = simulate(g_over_l, long.phi[0], long.dphi[0], 5.0);
        assert!(matches!(fate, Fate::FellBack(_)), "{fate:?}");
    }
}

#[test]
fn a_step_on_the_curve_of_equal_energy_keeps_its_energy() {
    for w in [thesis_nip(), nip(25.0, 0.8)] {
        for (e, dz) in [
            (12.0, -0.1),
            (18.2337, -0.2576),
            (22.0, -0.35),
            (10.5, -0.02),
        ] {
            let (e, dz) = (e * w.mgl() / 10.0, dz * w.leg);
            let dx = curve_of_equal_energy(&w, e, dz).unwrap();
            let e_plus = post_impact_energy(&w, e, dx, dz).unwrap();
            assert!((e_plus - e).abs() < 1e-9, "E⁺ {e_plus} vs E⁻ {e}");
            // shorter gains, longer loses
            assert!(post_impact_energy(&w, e, dx - 0.005, dz).unwrap() > e);
            assert!(post_impact_energy(&w, e, dx + 0.005, dz).unwrap() < e);
        }
    }
    // both curves on one walker: the equal-energy step is short of the capture step
    let w = thesis_nip();
    let (e, dz) = (15.0, -0.2);
    assert!(curve_of_equal_energy(&w, e, dz).unwrap() < curve_of_capture(&w, e, dz).unwrap());
}

#[test]
fn the_curve_of_capture_moves_out_with_energy_and_in_with_height() {
    let w = thesis_nip();
    let by_energy: Vec<f64> = [10.5, 12.0, 14.0, 17.0, 21.0, 26.0]
        .iter()
        .map(|&e| curve_of_capture(&w, e, 0.0).unwrap())
        .collect();
    assert!(by_energy.windows(2).all(|p| p[1] > p[0]), "{by_energy:?}");
    let by_height: Vec<f64> = [-0.4, -0.2, 0.0, 0.1, 0.2, 0.3]
        .iter()
        .map(|&dz| curve_of_capture(&w, 16.0, dz).unwrap())
        .collect();
    assert!(by_height.windows(2).all(|p| p[1] < p[0]), "{by_height:?}");
    // and with the walker: in local terms Δx = l F(E/mgl, Δz/l)
    let dx = curve_of_capture(&w, 15.0, 0.1).unwrap();
    let big = curve_of_capture(&nip(20.0, 2.0), 30.0, 0.2).unwrap();
    assert!((big - 2.0 * dx).abs() < 1e-9, "{big} vs 2 × {dx}");
}

/// The pre-impact angles from the foot positions, computed here independently of the library.
fn angles(l: f64, dx: f64, dz: f64) -> (f64, f64) {
    let d = (dx * dx + dz * dz).sqrt();
    let h = (l * l - d * d / 4.0).sqrt();
    // the hip above the midpoint, along the upward normal of the feet's chord
    let hip = [dx / 2.0 - dz / d * h, dz / 2.0 + dx / d * h];
    let phi1 = (-hip[0]).atan2(hip[1]);
    let phi2 = (-(dx - hip[0])).atan2(dz - hip[1]);
    (phi1, phi2)
}

#[test]
fn post_impact_energy_obeys_5_4() {
    for w in [thesis_nip(), nip(7.0, 0.6)] {
        let (m, l, mgl) = (w.mass, w.leg, w.mgl());
        for (e, dx, dz) in [
            (12.0, 0.6, 0.0),
            (15.0, 0.9, 0.2),
            (20.0, 1.2, -0.3),
            (11.0, 0.3, -0.1),
        ] {
            let (e, dx, dz) = (e * mgl / 10.0, dx * l, dz * l);
            let (phi1, phi2) = angles(l, dx, dz);
            // (5.5), with θ̇⁻ < 0 forward
            let rate2 = 2.0 / (m * l * l) * (e - mgl * phi1.cos());
            let de = post_impact_energy(&w, e, dx, dz).unwrap() - e;
            // (5.4) as model/tests/physics.rs writes it in this code's angles
            let rhs = -0.5 * m * l * l * rate2 * (phi2 - phi1).sin().powi(2)
                - mgl * (phi2.cos() + phi1.cos());
            assert!((de - rhs).abs() < 1e-10, "ΔE {de} vs (5.4) {rhs}");
            // and with (5.1) folded in: ΔE = -(E⁻ - mgl cos θ1) sin²θ2 - mg Δz, as in (5.6)-(5.7)
            let rhs = -(e - mgl * phi1.cos()) * (phi2 - phi1).sin().powi(2) - m * GRAVITY * dz;
            assert!((de - rhs).abs() < 1e-10, "ΔE {de} vs (5.6) {rhs}");
        }
    }
}

#[test]
fn post_impact_energy_matches_a_full_step_of_the_model() {
    // a real rollout on flat ground: the energies at its impact are what the energy method says
    let w = thesis_nip();
    let any = footfall_model::AnyWalker::Nip(w.clone());
    let mut d = StepData::new(&any);
    for (x, u) in [([0.0, 0.4, -1.4], 0.45), ([0.0, 0.5, -2.0], 0.7)] {
        step(&any, &mut d, &x, &[u], None, &Settings::default()).unwrap();
        let (qm, qp) = (d.q_minus, d.q_plus);
        let dx = qp.base[0] - qm.base[0];
        assert!(
            dx > 0.1 && (qp.base[1] - qm.base[1]).abs() < 1e-12,
            "Δx {dx} for u {u}"
        );
        let e_plus = post_impact_energy(&w, w.local_energy(&qm), dx, 0.0).unwrap();
        assert!((e_plus - w.local_energy(&qp)).abs() < 1e-10, "{e_plus}");
    }
}

#[test]
fn regression_fit_recovers_a_polynomial() {
    let p = |e: f64, z: f64| {
        0.3 + 0.1 * e - 0.02 * e * e + 0.5 * z - 0.3 * e * z + 2.0 * z * z * z - 1e-3 * e * e * e
    };
    let mut samples = vec![];
    for i in 0..15 {
        for j in 0..11 {
            let (e, z) = (8.0 + i as f64, -0.4 + 0.08 * j as f64);
            samples.push([e, z, p(e, z)]);
        }
    }
    for order in [3, 4, 6] {
        let r = Regression::fit(&samples, order).unwrap();
        assert_eq!(r.order, order);
        assert_eq!(r.c.len(), order + 1);
        assert!(r
            .c
            .iter()
            .enumerate()
            .all(|(n, row)| row.len() == order + 1 - n));
        assert!((r.mu_e - 15.0).abs() < 1e-12 && (r.mu_dz - 0.0).abs() < 1e-12);
        // population std of 8..=22 and of 11 points 0.08 apart
        assert!((r.sigma_e - (224.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert!((r.sigma_dz - 0.08 * 10.0f64.sqrt()).abs() < 1e-12);
        for (e, z) in [(9.3, 0.11), (21.7, -0.37), (15.5, 0.0)] {
            assert!(
                (r.eval(e, z) - p(e, z)).abs() < 1e-9,
                "order {order}: {}",
                r.eval(e, z) - p(e, z)
            );
        }
    }
    // a cubic is not a quadratic
    let r = Regression::fit(&samples, 2).unwrap();
    assert!((r.eval(9.3, 0.11) - p(9.3, 0.11)).abs() > 1e-4);
    // too few samples, or samples that do not vary, are errors
    assert!(Regression::fit(&samples[..5], 3).is_err());
    let flat: Vec<[f64; 3]> = (0..20).map(|i| [i as f64, 0.1, 1.0]).collect();
    assert!(Regression::fit(&flat, 2).is_err());
    assert!(Regression::fit(&[[f64::NAN, 0.0, 0.0]; 20], 1).is_err());
}

#[test]
fn thesis_tables_parse_with_their_shapes() {
    for (t, order, key) in [
        (ThesisTable::C1NipCapture, 6, 1.0236),
        (ThesisTable::C2NipEqualEnergy, 4, 0.4126),
        (ThesisTable::C3CgwCapture, 5, 0.3510),
    ] {
        let r = Regression::thesis_table(t);
        assert_eq!(r.order, order, "{t:?}");
        assert_eq!(r.c.len(), order + 1);
        for (n, row) in r.c.iter().enumerate() {
            assert_eq!(row.len(), order + 1 - n, "{t:?} row {n}");
        }
        assert_eq!(r.c[0][0], key);
        assert_eq!(r.eval(r.mu_e, r.mu_dz), r.c[0][0]);
        // one σ up in E only sums row 0 (the powers of E*); in Δz only, the first column
        let row0: f64 = r.c[0].iter().sum();
        let col0: f64 = r.c.iter().map(|row| row[0]).sum();
        assert!((r.eval(r.mu_e + r.sigma_e, r.mu_dz) - row0).abs() < 1e-12);
        assert!((r.eval(r.mu_e, r.mu_dz + r.sigma_dz) - col0).abs() < 1e-12);
        // transposed, the roles swap
        let t2 = r.transposed();
        assert_eq!(t2.transposed(), r);
        assert!(t2
            .c
            .iter()
            .enumerate()
            .all(|(n, row)| row.len() == order + 1 - n));
        assert!((t2.eval(r.mu_e + r.sigma_e, r.mu_dz) - col0).abs() < 1e-12);
        assert!((t2.eval(r.mu_e, r.mu_dz + r.sigma_dz) - row0).abs() < 1e-12);
    }
    let c1 = Regression::thesis_table(ThesisTable::C1NipCapture);
    assert_eq!(
        (c1.mu_e, c1.sigma_e, c1.mu_dz, c1.sigma_dz),
        (14.5588, 4.0225, 0.0283, 0.2898)
    );
    assert_eq!(c1.c[6][0], -0.0002);
    assert_eq!(c1.c[1][5], 0.0129);
}

/// The exact curve on a held-out grid over μ ± kσ of `r` (the centres of a 15 × 15 grid's
/// cells), with the RMS of |r - exact| there and the exact curve's own standard deviation: the
/// RMS error of the best constant, the scale an RMS error is judged against (R² = 1 - rms²/sd²).
fn rms_and_spread(w: &InvertedPendulum, r: &Regression, c: Curve, k: f64) -> (f64, f64, usize) {
    let (er, zr) = r.domain(k);
    let n = 14;
    let (he, hz) = (
        (er.1 - er.0) / (2 * n) as f64,
        (zr.1 - zr.0) / (2 * n) as f64,
    );
    let held = sample_curve(
        w,
        c,
        (er.0 + he, er.1 - he),
        (zr.0 + hz, zr.1 - hz),
        n,
        n,
        &mut |_, _| {},
    );
    let m = held.len() as f64;
    let rms = (held
        .iter()
        .map(|p| (r.eval(p[0], p[1]) - p[2]).powi(2))
        .sum::<f64>()
        / m)
        .sqrt();
    let mean = held.iter().map(|p| p[2]).sum::<f64>() / m;
    let sd = (held.iter().map(|p| (p[2] - mean).powi(2)).sum::<f64>() / m).sqrt();
    (rms, sd, held.len())
}

/// The finding of the module notes: read with rows as powers of E* (transposed), Tables C.1 and
/// C.2 are the NIP's curves at mgl = 10 J, l = 1 m; read as printed they are not. Judged against
/// the exact curve's own spread on a held-out grid, over the table's core (±1σ) and its whole
/// domain (±1.5σ): transposed, a table explains at least 90 % of the curve's variance
/// (rms < √0.1 sd); as printed it does worse than the curve's mean value would (rms > sd).
#[test]
fn thesis_tables_match_the_exact_curves_only_transposed() {
    let w = thesis_nip();
    for t in [ThesisTable::C1NipCapture, ThesisTable::C2NipEqualEnergy] {
        let curve = t.nip_curve().unwrap();
        let printed = Regression::thesis_table(t);
        let table = printed.transposed();
        for k in [1.0, 1.5] {
            let (rms, sd, n) = rms_and_spread(&w, &table, curve, k);
            assert!(n > 140, "{t:?} ±{k}σ: {n} points");
            assert!(
                rms < 0.1f64.sqrt() * sd,
                "{t:?} transposed, ±{k}σ: rms {rms} vs sd {sd}"
            );
            let (rms, sd, _) = rms_and_spread(&w, &printed, curve, k);
            assert!(rms > sd, "{t:?} as printed, ±{k}σ: rms {rms} vs sd {sd}");
        }
    }
    // C.1 as printed falls with energy at its mean point; the curve of capture of every NIP
    // rises with energy (∂E⁺/∂E⁻ = cos²2α > 0 and E⁺ falls with Δx at the root)
    let c1 = Regression::thesis_table(ThesisTable::C1NipCapture);
    assert!(c1.c[0][1] < 0.0);
    let (e, dz) = (c1.mu_e, c1.mu_dz);
    for w in [nip(10.0, 1.0), nip(5.0, 0.5), nip(12.0, 1.5)] {
        let slope =
            curve_of_capture(&w, e + 0.1, dz).unwrap() - curve_of_capture(&w, e, dz).unwrap();
        assert!(slope > 0.0);
    }
}

#[test]
fn sampling_and_table_error() {
    let w = thesis_nip();
    let mut calls = vec![];
    let s = sample_curve(
        &w,
        Curve::Capture,
        (9.0, 20.0),
        (-0.3, 0.3),
        6,
        5,
        &mut |i, n| calls.push((i, n)),
    );
    assert_eq!(calls.len(), 30);
    assert_eq!(calls.last(), Some(&(30, 30)));
    // E = 9 J < mgl cannot be captured stepping up or level
    assert!(s.len() < 30 && s.len() > 15, "{}", s.len());
    assert!(s
        .iter()
        .all(|p| (p[2] - curve_of_capture(&w, p[0], p[1]).unwrap()).abs() == 0.0));
    // a regression of the exact curve (15 coefficients on the 24 samples), judged between its
    // samples, at the centres of the grid's cells: no worse than twice its worst error at them,
    // and explaining 99 % of the curve's variance there (rms < 0.1 sd)
    let fit = Regression::fit(&s, 4).unwrap();
    let train = s
        .iter()
        .map(|p| (fit.eval(p[0], p[1]) - p[2]).abs())
        .fold(0.0, f64::max);
    let (he, hz) = (11.0 / 10.0, 0.6 / 8.0);
    let held = sample_curve(
        &w,
        Curve::Capture,
        (9.0 + he, 20.0 - he),
        (-0.3 + hz, 0.3 - hz),
        5,
        4,
        &mut |_, _| {},
    );
    assert!(held.len() > 10, "{}", held.len());
    let d: Vec<f64> = held.iter().map(|p| fit.eval(p[0], p[1]) - p[2]).collect();
    let max = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rms = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
    let mean = held.iter().map(|p| p[2]).sum::<f64>() / held.len() as f64;
    let sd = (held.iter().map(|p| (p[2] - mean).powi(2)).sum::<f64>() / held.len() as f64).sqrt();
    assert!(max <= 2.0 * train, "held-out {max} vs training {train}");
    assert!(rms < 0.1 * sd, "held-out rms {rms} vs sd {sd}");
    // table_error compares over the fit's own μ ± 1.5σ
    let (max, count) = table_error(&w, &fit, Curve::Capture, 7);
    assert!(count > 20 && max.is_finite(), "{max} {count}");
    // nothing to compare: a domain where no step exists
    let nowhere = Regression {
        order: 0,
        mu_e: 5.0,
        sigma_e: 0.1,
        mu_dz: 0.5,
        sigma_dz: 0.01,
        c: vec![vec![1.0]],
    };
    let (max, count) = table_error(&w, &nowhere, Curve::Capture, 5);
    assert!(max.is_nan() && count == 0);
}

#[test]
fn no_root_and_bad_inputs_are_errors() {
    let w = thesis_nip();
    // barely above mgl, no step up can be captured, and level equal energy needs a step down
    assert!(matches!(
        curve_of_capture(&w, 10.2, 0.5),
        Err(EnergyError::NoRoot { .. })
    ));
    assert!(matches!(
        curve_of_equal_energy(&w, 15.0, 0.1),
        Err(EnergyError::NoRoot { .. })
    ));
    // a step beyond two legs
    assert!(matches!(
        curve_of_capture(&w, 15.0, 2.5),
        Err(EnergyError::NoRoot { .. })
    ));
    for bad in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            curve_of_capture(&w, bad, 0.0),
            Err(EnergyError::NonFinite { .. })
        ));
        assert!(matches!(
            curve_of_equal_energy(&w, 12.0, bad),
            Err(EnergyError::NonFinite { .. })
        ));
        assert!(post_impact_energy(&w, 12.0, bad, 0.0).is_err());
    }
    assert!(matches!(
        post_impact_energy(&w, 12.0, -0.1, 0.0),
        Err(EnergyError::NotForward { .. })
    ));
    assert!(matches!(
        post_impact_energy(&w, 12.0, 2.1, 0.0),
        Err(EnergyError::OutOfReach { .. })
    ));
    // a walker with 5 J never reaches a 0.4 m level step (it needs 9.8 J there)
    assert!(matches!(
        post_impact_energy(&w, 5.0, 0.4, 0.0),
        Err(EnergyError::Unreachable { .. })
    ));
    // feet nearly one above the other: the hip is below the upper one
    assert!(matches!(
        post_impact_energy(&w, 20.0, 0.05, -0.6),
        Err(EnergyError::HipBelowFoot { .. })
    ));
    let mut broken = w.clone();
    broken.leg = f64::NAN;
    assert!(matches!(
        curve_of_capture(&broken, 15.0, 0.0),
        Err(EnergyError::BadWalker { .. })
    ));
}

/// max and RMS of |table - exact| over μ ± kσ on an n × n grid, and how many points compared.
fn errors(w: &InvertedPendulum, r: &Regression, c: Curve, k: f64, n: usize) -> (f64, f64, usize) {
    let (er, zr) = r.domain(k);
    let s = sample_curve(w, c, er, zr, n, n, &mut |_, _| {});
    let d: Vec<f64> = s.iter().map(|p| r.eval(p[0], p[1]) - p[2]).collect();
    let max = d.iter().fold(f64::NAN, |m, v| m.max(v.abs()));
    let rms = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
    (max, rms, d.len())
}

fn gradient(f: impl Fn(f64, f64) -> f64, e: f64, dz: f64) -> (f64, f64) {
    let (he, hz) = (1e-4, 1e-5);
    (
        (f(e + he, dz) - f(e - he, dz)) / (2.0 * he),
        (f(e, dz + hz) - f(e, dz - hz)) / (2.0 * hz),
    )
}

/// The numbers behind the module notes of `energy.rs`. Slow (about a minute):
/// `cargo test --release -p footfall-planner --test energy -- --ignored --nocapture`.
#[test]
#[ignore]
fn investigation_of_the_thesis_tables() {
    let tables = [ThesisTable::C1NipCapture, ThesisTable::C2NipEqualEnergy];
    let w10 = thesis_nip();
    println!("## A. at mgl = 10 J, l = 1 m");
    for t in tables {
        let c = t.nip_curve().unwrap();
        for (name, r) in [
            ("as printed", Regression::thesis_table(t)),
            ("transposed", Regression::thesis_table(t).transposed()),
        ] {
            let exact = |e: f64, z: f64| curve(&w10, c, e, z).unwrap_or(f64::NAN);
            let (e, z) = (r.mu_e, r.mu_dz);
            println!(
                "{t:?} {name}: table_error(n=41) {:?}; ±1σ (max, rms, n) {:.4?}; \
                 at mean table {:.4} exact {:.4}; grad table {:.4?} exact {:.4?}",
                table_error(&w10, &r, c, 41),
                errors(&w10, &r, c, 1.0, 21),
                r.eval(e, z),
                exact(e, z),
                gradient(|a, b| r.eval(a, b), e, z),
                gradient(exact, e, z),
            );
        }
    }
    println!("## B. scans (table_error n=21: max, count | ±1σ n=21: max, rms, count)");
    for t in tables {
        let c = t.nip_curve().unwrap();
        for (name, r) in [
            ("as printed", Regression::thesis_table(t)),
            ("transposed", Regression::thesis_table(t).transposed()),
        ] {
            let mut rows = vec![];
            for i in 0..=50 {
                rows.push((5.0 + 0.5 * i as f64, 1.0));
            }
            for i in 0..=34 {
                rows.push((10.0, 0.3 + 0.05 * i as f64));
            }
            let mut best_rms = (f64::INFINITY, 0.0, 0.0);
            let mut best_max = (f64::INFINITY, 0.0, 0.0);
            for (mgl, l) in rows {
                let w = nip(mgl, l);
                let (mx, cnt) = table_error(&w, &r, c, 21);
                let core = errors(&w, &r, c, 1.0, 21);
                println!(
                    "{t:?} {name} mgl {mgl:5.2} l {l:4.2}: {mx:8.4} {cnt:3} | {:7.4} {:7.4} {:3}",
                    core.0, core.1, core.2
                );
                // only parameter sets that cover at least 80 % of the core grid
                if core.2 * 5 >= 441 * 4 {
                    if core.1 < best_rms.0 {
                        best_rms = (core.1, mgl, l);
                    }
                    if mx < best_max.0 {
                        best_max = (mx, mgl, l);
                    }
                }
            }
            println!("{t:?} {name}: best ±1σ rms {best_rms:?}, best table_error {best_max:?}");
        }
    }
    println!("## C. refined 2-D search, transposed tables (objective: ±1σ rms, n=15)");
    for t in tables {
        let c = t.nip_curve().unwrap();
        let r = Regression::thesis_table(t).transposed();
        let mut best = (f64::INFINITY, 0.0, 0.0, 0);
        for i in 0..=20 {
            for j in 0..=20 {
                let (mgl, l) = (9.0 + 0.1 * i as f64, 0.9 + 0.01 * j as f64);
                let (_, rms, cnt) = errors(&nip(mgl, l), &r, c, 1.0, 15);
                if cnt * 5 >= 225 * 4 && rms < best.0 {
                    best = (rms, mgl, l, cnt);
                }
            }
        }
        let w = nip(best.1, best.2);
        println!(
            "{t:?}: best (rms, mgl, l, n) {best:?}; there table_error(n=41) {:?}, \
             ±1σ {:.4?}; at mgl 10 l 1: ±1σ(n=15) {:.4?}",
            table_error(&w, &r, c, 41),
            errors(&w, &r, c, 1.0, 21),
            errors(&w10, &r, c, 1.0, 15),
        );
    }
    println!("## D. at the tables' mean points");
    for t in tables {
        let c = t.nip_curve().unwrap();
        let r = Regression::thesis_table(t);
        let mut line = format!("{t:?} table {:.4}; exact:", r.c[0][0]);
        for (mgl, l) in [
            (10.0, 1.0),
            (5.0, 1.0),
            (7.5, 1.0),
            (12.5, 1.0),
            (20.0, 1.0),
            (10.0, 0.5),
            (10.0, 0.8),
            (10.0, 1.2),
            (10.0, 2.0),
        ] {
            let v = curve(&nip(mgl, l), c, r.mu_e, r.mu_dz)
                .map(|v| format!("{v:.4}"))
                .unwrap_or("none".into());
            line += &format!(" ({mgl}, {l}) {v};");
        }
        println!("{line}");
    }
    println!("## E. own regressions at mgl = 10 J, l = 1 m");
    for (t, order) in [
        (ThesisTable::C1NipCapture, 6),
        (ThesisTable::C2NipEqualEnergy, 4),
    ] {
        let c = t.nip_curve().unwrap();
        let table = Regression::thesis_table(t);
        for k in [1.5, 1.0] {
            let (er, zr) = table.domain(k);
            let samples = sample_curve(&w10, c, er, zr, 41, 41, &mut |_, _| {});
            let fit = Regression::fit(&samples, order).unwrap();
            let worst = samples.iter().fold((0.0, [0.0; 3]), |w, p| {
                let d = (fit.eval(p[0], p[1]) - p[2]).abs();
                if d > w.0 {
                    (d, *p)
                } else {
                    w
                }
            });
            let on = worst.0;
            let mut sorted: Vec<f64> = samples
                .iter()
                .map(|p| (fit.eval(p[0], p[1]) - p[2]).abs())
                .collect();
            sorted.sort_by(f64::total_cmp);
            let p99 = sorted[sorted.len() * 99 / 100];
            let rms = (samples
                .iter()
                .map(|p| (fit.eval(p[0], p[1]) - p[2]).powi(2))
                .sum::<f64>()
                / samples.len() as f64)
                .sqrt();
            // validation on a staggered grid inside the same box
            let h = ((er.1 - er.0) / 80.0, (zr.1 - zr.0) / 80.0);
            let val = sample_curve(
                &w10,
                c,
                (er.0 + h.0, er.1 - h.0),
                (zr.0 + h.1, zr.1 - h.1),
                40,
                40,
                &mut |_, _| {},
            );
            let off = val
                .iter()
                .map(|p| (fit.eval(p[0], p[1]) - p[2]).abs())
                .fold(0.0, f64::max);
            let tt = table.transposed();
            let tab = samples
                .iter()
                .map(|p| (tt.eval(p[0], p[1]) - p[2]).abs())
                .fold(0.0, f64::max);
            println!(
                "{t:?} order {order} over ±{k}σ: {} samples, max fit error {on:.4} at \
                 (E, Δz, Δx) {:.3?} (p99 {p99:.4}, rms {rms:.4}), staggered {off:.4} over {}; \
                 transposed table there {tab:.4}; fit μ/σ E {:.4}/{:.4} Δz {:.4}/{:.4}; c00 {:.4}",
                samples.len(),
                worst.1,
                val.len(),
                fit.mu_e,
                fit.sigma_e,
                fit.mu_dz,
                fit.sigma_dz,
                fit.c[0][0]
            );
        }
    }
}
