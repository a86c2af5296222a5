//! The 5-link's capture boundary with the swing-leg length at touchdown as an input (Fig 6.5).

use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{AnyWalker, ModelKind};
use footfall_planner::energy::{EnergyError, Regression};
use footfall_planner::energy_five_link::{
    capture_outcome, five_link_curve_of_capture, gait_kinetic_energy, sample_five_link_curve,
    FiveLinkCapture, Outcome,
};

/// Kinetic energy of the starting gait just before touchdown, J (about 3.13 J).
fn gait_energy() -> f64 {
    let (w, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let AnyWalker::FiveLink(w) = w else {
        panic!("not a 5-link")
    };
    gait_kinetic_energy(&w, &gait.x).unwrap()
}

#[test]
fn short_of_the_boundary_it_walks_on_beyond_it_falls_back() {
    let c = FiveLinkCapture::thesis().unwrap();
    let e = gait_energy();
    let dx = five_link_curve_of_capture(&c, e, 0.97).unwrap();
    println!("Δx_cp({e:.3} J, 0.97) = {dx:.4} m");
    assert!(dx > 0.3 && dx < 1.0, "{dx}");
    assert_eq!(
        capture_outcome(&c, e, dx - 0.01, 0.97).unwrap(),
        Outcome::WalksOn
    );
    assert_eq!(
        capture_outcome(&c, e, dx + 0.01, 0.97).unwrap(),
        Outcome::FallsBack
    );
}

#[test]
fn a_bent_swing_leg_pushes_the_capture_point_forward() {
    // Fig 6.5 (b): the same energy, the swing leg shorter at touchdown -> a longer safe step
    let c = FiveLinkCapture::thesis().unwrap();
    let e = gait_energy();
    let bent = five_link_curve_of_capture(&c, e, 0.85).unwrap();
    let straight = five_link_curve_of_capture(&c, e, 0.99).unwrap();
    println!("Δx_cp: l_swing 0.85 -> {bent:.4} m, 0.99 -> {straight:.4} m");
    assert!(bent > straight + 0.02, "{bent} vs {straight}");
}

#[test]
fn the_regression_fits_the_sampled_boundary() {
    let c = FiveLinkCapture::thesis().unwrap();
    let e = gait_energy();
    let (er, lr) = ((0.5 * e, 2.0 * e), (0.85, 0.99));
    let mut ticks = 0;
    let samples = sample_five_link_curve(&c, er, lr, 4, 4, &mut |done, total| {
        assert_eq!(total, 16);
        ticks = done;
    });
    assert_eq!(ticks, 16);
    assert_eq!(samples.len(), 16);
    // further with energy at every leg length
    for j in 0..4 {
        for i in 1..4 {
            assert!(
                samples[i * 4 + j][2] > samples[(i - 1) * 4 + j][2],
                "{samples:?}"
            );
        }
    }
    // 10 coefficients on 16 points: judged between them, at the centres of the grid's cells
    let r = Regression::fit(&samples, 3).unwrap();
    let (he, hl) = ((er.1 - er.0) / 6.0, (lr.1 - lr.0) / 6.0);
    let held = sample_five_link_curve(
        &c,
        (er.0 + he, er.1 - he),
        (lr.0 + hl, lr.1 - hl),
        3,
        3,
        &mut |_, _| {},
    );
    assert_eq!(held.len(), 9);
    let worst = held
        .iter()
        .map(|s| (r.eval(s[0], s[1]) - s[2]).abs())
        .fold(0.0, f64::max);
    println!(
        "order 3 fit: held-out max error {worst:.5} m, μ = ({}, {}), σ = ({}, {})",
        r.mu_e, r.mu_dz, r.sigma_e, r.sigma_dz
    );
    // 1 cm: a third of the seeder's 3 cm edge margin, so a foothold placed against the fit
    // keeps most of its margin
    assert!(worst < 0.01, "{worst}");
    assert!((r.mu_dz - 0.92).abs() < 1e-9);
}

#[test]
fn bad_inputs_are_errors() {
    let c = FiveLinkCapture::thesis().unwrap();
    assert!(matches!(
        five_link_curve_of_capture(&c, f64::NAN, 0.97),
        Err(EnergyError::NonFinite { .. })
    ));
    assert!(five_link_curve_of_capture(&c, 3.0, 1.2).is_err());
    assert!(matches!(
        capture_outcome(&c, 3.0, -0.1, 0.97),
        Err(EnergyError::NotForward { .. })
    ));
    assert!(five_link_curve_of_capture(&c, 3.0, 0.4).is_err());
    assert!(matches!(
        five_link_curve_of_capture(&c, -1.0, 0.97),
        Err(EnergyError::Unreachable { .. })
    ));
}
