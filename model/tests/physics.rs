//! Physics invariants and the hybrid step's contracts.

mod common;

use footfall_model::gait::{find_gait, GaitSpec};
use footfall_model::integrate::{Dopri, Ending, OdeSystem, Tolerances};
use footfall_model::models::{angular_momentum_about, InvertedPendulum};
use footfall_model::poincare::{step, trajectory, JacobianMethod, Settings, StepData};
use footfall_model::{AnyWalker, Fall, FullState, ModelError, ModelKind, Terrain, Walker};

#[test]
fn energy_is_conserved_in_a_passive_swing() {
    for kind in [ModelKind::Cgw, ModelKind::Nip] {
        let (w, gait) = common::gait(kind);
        let tol = common::tight().tol;
        let mut energies = Vec::new();
        trajectory(&w, &gait.x, &w.passive_control(), &tol, &mut |_, q, _| {
            energies.push(w.energy(q))
        })
        .unwrap();
        let e0 = energies[0];
        let drift = energies
            .iter()
            .map(|e| (e - e0).abs() / e0.abs())
            .fold(0.0, f64::max);
        assert!(energies.len() > 10);
        assert!(drift <= 1e-9, "{kind:?}: relative energy drift {drift:e}");
    }
}

#[test]
fn angular_momentum_about_the_new_foot_is_conserved_through_impact() {
    for kind in [ModelKind::Cgw, ModelKind::Nip, ModelKind::FiveLink] {
        let (w, gait) = common::gait(kind);
        let mut d = StepData::new(&w);
        // without impulses (the CGW's toe impulses change it on purpose)
        let mut u = gait.u.clone();
        if kind == ModelKind::Cgw {
            u[0] = 0.0;
            u[1] = 0.0;
        }
        for scale in [1.0, 0.9, 1.1] {
            let mut x = gait.x.clone();
            for v in x.iter_mut().skip(2) {
                *v *= scale;
            }
            step(&w, &mut d, &x, &u, None, &Settings::default()).unwrap();
            let (qm, qp) = (d.q_minus, d.q_plus);
            let foot = w.chain().end_effector(qm.base, &qm.phi[..qm.n]);
            let (mut qm_dyn, mut qp_dyn) = (qm, qp);
            // the NIP's kinematic swing leg carries no momentum
            qm_dyn.n = w
                .chain()
                .dynamic_dof()
                .max(if kind == ModelKind::Nip { 2 } else { 0 });
            qp_dyn.n = qm_dyn.n;
            let l_minus = angular_momentum_about(w.chain(), &qm_dyn, foot);
            let l_plus = angular_momentum_about(w.chain(), &qp_dyn, qp.base);
            assert!(
                (l_plus - l_minus).abs() <= 1e-12 * l_minus.abs().max(1.0),
                "{kind:?}: L- = {l_minus}, L+ = {l_plus}"
            );
            assert!(l_minus.abs() > 1e-3, "{kind:?}: a trivial test");
            assert!((qp.base[0] - foot[0]).abs() < 1e-15 && (qp.base[1] - foot[1]).abs() < 1e-15);
        }
    }
}

#[test]
fn rear_toe_impulse_adds_energy_and_front_toe_impulse_removes_it() {
    let (w, gait) = common::gait(ModelKind::Cgw);
    let mut d = StepData::new(&w);
    let e_after = |d: &mut StepData, u: &[f64]| {
        step(&w, d, &gait.x, u, None, &Settings::default()).unwrap();
        w.energy(&d.q_plus)
    };
    let e0 = e_after(&mut d, &[0.0; 6]);
    let e_rear = e_after(&mut d, &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let e_front = e_after(&mut d, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(e_rear > e0 + 0.1, "rear toe: {e_rear} vs {e0}");
    assert!(e_front < e0 - 0.1, "front toe: {e_front} vs {e0}");
}

#[test]
fn section_maps_invert_each_other_on_the_section() {
    for kind in [ModelKind::Cgw, ModelKind::Nip, ModelKind::FiveLink] {
        let (w, gait) = common::gait(kind);
        let mut d = StepData::new(&w);
        step(&w, &mut d, &gait.x, &gait.u, None, &Settings::default()).unwrap();
        // q_end was produced by the physics, on the guard; D then D⁻¹ must give it back
        let q = d.q_end;
        let mut x = vec![0.0; w.nx()];
        w.project(&q, &gait.u, &mut x);
        let mut back = FullState::<f64>::zeros(q.n);
        w.unproject(&x, &mut back).unwrap();
        let k = if kind == ModelKind::Nip { 1 } else { q.n };
        for i in 0..k {
            // the same angle; the integrated one may have wound once around
            let d = (back.phi[i] - q.phi[i])
                .sin()
                .atan2((back.phi[i] - q.phi[i]).cos());
            assert!(
                d.abs() < 1e-12,
                "{kind:?} φ{i}: {} vs {}",
                back.phi[i],
                q.phi[i]
            );
            assert!((back.dphi[i] - q.dphi[i]).abs() < 1e-12, "{kind:?} φ̇{i}");
        }
        assert!(
            (back.base[0] - q.base[0]).abs() < 1e-15 && (back.base[1] - q.base[1]).abs() < 1e-12
        );
        // and x → D⁻¹ → D is the identity
        let mut x2 = vec![0.0; w.nx()];
        w.project(&back, &gait.u, &mut x2);
        for (a, b) in x.iter().zip(&x2) {
            assert!((a - b).abs() < 1e-12, "{kind:?}: {x:?} vs {x2:?}");
        }
    }
}

#[test]
fn passive_cgw_on_3_degrees_has_a_stable_period_one_gait() {
    let w =
        footfall_model::models::CompassGait::thesis(Terrain::sloped(common::SLOPE_3DEG)).unwrap();
    let u = vec![0.0; 6];
    // Newton from a rough guess, after a few passive steps
    let x = footfall_model::gait::settle(&w, &[0.0, 0.5, -1.2, 1.0], &u, 10, &Settings::default())
        .unwrap();
    let g = find_gait(&w, &x, &u, &GaitSpec::passive(), &Settings::default()).unwrap();
    assert!(g.residual < 1e-10);
    assert!(g.is_stable(), "eigenvalues {:?}", g.eigenvalues);
    assert_eq!(g.eigenvalues.len(), 3);
    // it is a fixed point: one more step returns the same state, one step further along
    let mut d = StepData::new(&w);
    step(&w, &mut d, &g.x, &u, None, &Settings::default()).unwrap();
    assert!((d.x_next[0] - g.step_length_m).abs() < 1e-9);
    for i in 1..4 {
        assert!((d.x_next[i] - g.x[i]).abs() < 1e-9);
    }
    assert!(g.period_s > 0.3 && g.period_s < 1.5 && g.step_length_m > 0.2 && g.step_length_m < 1.0);
}

#[test]
fn nip_post_impact_energy_obeys_5_4() {
    let (w, gait) = common::gait(ModelKind::Nip);
    let AnyWalker::Nip(nip) = &w else {
        unreachable!()
    };
    let mut d = StepData::new(&w);
    for (step_len, rate) in [(0.3, -1.0), (0.4, -1.6), (0.6, -2.2)] {
        let x = [0.0, step_len, rate];
        step(&w, &mut d, &x, &gait.u, None, &Settings::default()).unwrap();
        let (qm, qp) = (d.q_minus, d.q_plus);
        let (e_minus, e_plus) = (nip.local_energy(&qm), nip.local_energy(&qp));
        // (5.4): E⁺ - E⁻ = -(ml²/2) θ̇⁻² sin²θ2 - mgl (cos(θ1 + θ2) + cos θ1) - (-mgl cos θ1⁺ ...)
        // in the thesis' local form: with θ1 + θ2 the swing leg's absolute angle φ2,
        let (m, l) = (nip.mass, nip.leg);
        let inter = qm.phi[1] - qm.phi[0];
        let rhs = -0.5 * m * l * l * qm.dphi[0].powi(2) * inter.sin().powi(2)
            - nip.mgl() * (qm.phi[1].cos() + qm.phi[0].cos());
        assert!(
            (e_plus - e_minus - rhs).abs() < 1e-12,
            "ΔE {} vs (5.4) {}",
            e_plus - e_minus,
            rhs
        );
        // and on level ground this is the whole story: the world-frame energy only loses the
        // kinetic energy of the velocity component along the new leg
        assert!(w.energy(&qp) < w.energy(&qm));
    }
}

#[test]
fn nip_impact_matches_3_21() {
    let (w, _) = common::gait(ModelKind::Nip);
    let mut d = StepData::new(&w);
    step(
        &w,
        &mut d,
        &[0.0, 0.45, -1.3],
        &[0.4],
        None,
        &Settings::default(),
    )
    .unwrap();
    let (qm, qp) = (d.q_minus, d.q_plus);
    let two_alpha = std::f64::consts::PI - (qm.phi[1] - qm.phi[0]).abs();
    assert!((qp.dphi[0] - two_alpha.cos() * qm.dphi[0]).abs() < 1e-13);
    // the old swing leg, reversed, is the new stance leg
    let d = qp.phi[0] - (qm.phi[1] - std::f64::consts::PI);
    assert!(
        d.sin().abs() < 1e-12 && d.cos() > 0.0,
        "φ1⁺ = {}, φ2⁻ = {}",
        qp.phi[0],
        qm.phi[1]
    );
    let nip = InvertedPendulum::thesis(Terrain::flat()).unwrap();
    assert!((nip.mgl() - 10.0).abs() < 1e-12);
}

/// Free fall z'' = -g from z0 = 1 m with v0 = 2 m/s: the event z = 0 is at a known time.
struct Ball;
impl OdeSystem for Ball {
    fn dim(&self) -> usize {
        2
    }
    fn n_err(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, z: &[f64], dz: &mut [f64]) {
        dz[0] = z[1];
        dz[1] = -9.81;
    }
    fn guard(&mut self, _t: f64, y: &[f64]) -> f64 {
        y[0]
    }
    fn guard_rate(&mut self, _t: f64, _y: &[f64], dy: &[f64]) -> f64 {
        dy[0]
    }
    fn counts(&mut self, _t: f64, _y: &[f64]) -> bool {
        true
    }
    fn fall(&mut self, _t: f64, _y: &[f64]) -> Option<Fall> {
        None
    }
}

#[test]
fn events_are_located_to_1e_12_seconds() {
    let exact = (2.0 + (4.0f64 + 2.0 * 9.81).sqrt()) / 9.81;
    for rtol in [1e-6, 1e-9] {
        let mut z = [1.0, 2.0];
        let mut dp = Dopri::new(2);
        let tol = Tolerances {
            h_max: 0.3,
            ..Tolerances::default().with_rtol(rtol)
        };
        let Ending::Touchdown { t } = dp.integrate(&mut Ball, 0.0, &mut z, &tol).unwrap() else {
            panic!("no event")
        };
        assert!(
            (t - exact).abs() <= 1e-12,
            "rtol {rtol}: t = {t}, exact {exact}"
        );
        assert!(z[0].abs() < 1e-12);
    }
}

#[test]
fn touchdown_lies_on_the_guard() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        let (w, gait) = common::gait(kind);
        let mut d = StepData::new(&w);
        step(&w, &mut d, &gait.x, &gait.u, None, &Settings::default()).unwrap();
        let g = w.guard(&d.q_end, &gait.u);
        assert!(g.abs() < 1e-12, "{kind:?}: guard {g:e} at touchdown");
    }
}

#[test]
fn falls_and_bad_input_are_typed_errors() {
    let (w, gait) = common::gait(ModelKind::Cgw);
    let mut d = StepData::new(&w);
    let s = Settings::default();
    // too slow to vault over the stance leg: it falls back
    let slow = [0.0, gait.x[1], -0.05, 0.0];
    match step(&w, &mut d, &slow, &gait.u, None, &s) {
        Err(ModelError::Fell(Fall::HipBelowGround { .. } | Fall::NoTouchdown { .. })) => {}
        other => panic!("expected a fall, got {other:?}"),
    }
    let e = step(&w, &mut d, &[0.0, f64::NAN, -1.0, 0.0], &gait.u, None, &s).unwrap_err();
    assert!(e.to_string().contains("step"), "{e}");
    let e = step(
        &w,
        &mut d,
        &gait.x,
        &[0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0],
        None,
        &s,
    )
    .unwrap_err();
    assert!(e.to_string().contains("kp1"), "{e}");
    let e = step(&w, &mut d, &gait.x[..3], &gait.u, None, &s).unwrap_err();
    assert!(matches!(e, ModelError::Dimension { .. }), "{e}");
    let e = step(&w, &mut d, &[0.0, 2.5, -1.0, 0.0], &gait.u, None, &s).unwrap_err();
    assert!(e.to_string().contains("longer"), "{e}");
    // a foothold in a gap
    let t = Terrain::from_toml_str("profile = [[-5.0, 0.0], [5.0, 0.0]]\ngaps = [[0.4, 0.7]]\n")
        .unwrap();
    let wg = footfall_model::models::CompassGait::thesis(t).unwrap();
    let e = step(&wg, &mut d, &[0.0, 0.5, -1.4, 0.0], &[0.0; 6], None, &s).unwrap_err();
    assert!(e.to_string().contains("gap"), "{e}");
    // Jacobians are not computed for a walker that falls either
    assert!(step(
        &w,
        &mut d,
        &slow,
        &gait.u,
        Some(JacobianMethod::Analytic),
        &s
    )
    .is_err());
}

#[test]
fn a_swing_foot_over_a_gap_falls_in() {
    // a gap right where the passive gait would land: the foot passes the near lip and sinks
    let (w, gait) = common::gait(ModelKind::Cgw);
    let AnyWalker::Cgw(cgw) = &w else {
        unreachable!()
    };
    let x_land = gait.x[1] * 2.0;
    let text = format!(
        "profile = [[-5.0, 0.0], [20.0, 0.0]]\nslope = {}\ngaps = [[{}, {}]]\n",
        common::SLOPE_3DEG,
        x_land - 0.15,
        x_land + 0.3
    );
    let wg = cgw.on(Terrain::from_toml_str(&text).unwrap());
    let mut d = StepData::new(&wg);
    // the stance foot at 0, the touching foot at `step`: the next swing foot heads for the gap
    match step(&wg, &mut d, &gait.x, &gait.u, None, &Settings::default()) {
        Err(ModelError::Fell(Fall::FootInGap { x })) => {
            assert!(x > x_land - 0.15 && x < x_land + 0.3)
        }
        other => panic!("expected the foot in the gap, got {other:?}"),
    }
    // without the gap the same step lands
    assert!(step(&w, &mut d, &gait.x, &gait.u, None, &Settings::default()).is_ok());
}

#[test]
fn nip_foothold_in_a_gap_is_a_fall() {
    let t = Terrain::from_toml_str(
        "profile = [[-5.0, 0.0], [5.0, 0.0]]\nslope = 0.05\ngaps = [[0.7, 0.9]]\n",
    )
    .unwrap();
    let w = InvertedPendulum::thesis(t).unwrap();
    let mut d = StepData::new(&w);
    // stance foot at 0.4 after impact; the next foothold 0.4 further lies in the gap
    let e = step(
        &w,
        &mut d,
        &[0.0, 0.4, -1.6],
        &[0.4],
        None,
        &Settings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::Fell(Fall::FootInGap { .. })), "{e}");
    assert!(step(
        &w,
        &mut d,
        &[0.0, 0.4, -1.6],
        &[0.6],
        None,
        &Settings::default()
    )
    .is_ok());
}
