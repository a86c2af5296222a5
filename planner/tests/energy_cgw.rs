//! The compass gait walker's curve of capture under policy U (thesis 6.1.1, Table C.3).

use footfall_model::models::cgw::PolicyU;
use footfall_model::models::{CompassGait, FullState, Walker};
use footfall_model::poincare::{max_rel_error, step, JacobianMethod, Settings, StepData};
use footfall_model::Terrain;
use footfall_planner::energy::{Regression, ThesisTable};
use footfall_planner::energy_cgw::*;

fn walker(target: f64) -> CompassGait {
    CompassGait::thesis(Terrain::flat())
        .unwrap()
        .with_policy_u(default_policy(target))
}

#[test]
fn policy_u_tracks_the_desired_inter_leg_acceleration_exactly() {
    let w = walker(0.5);
    let p = *w.policy_u().unwrap();
    let leg = w.params.leg_length();
    let ch = w.chain();
    let mut data = ch.create_data();
    let states = [
        ([0.3, 2.6], [-1.2, 0.4]),
        ([-0.1, 3.3], [-0.8, 2.5]),
        ([0.05, 3.0], [0.3, -1.0]),
        ([0.4, 2.4], [-2.0, -3.0]),
    ];
    for (phi, dphi) in states {
        let mut q = [0.0; 2];
        w.control_force(0.1, &phi, &dphi, &[0.0; 6], &mut q);
        assert_eq!(q[0], -q[1], "a hip torque acts as [-τ, τ]");
        let mut dd = [0.0; 2];
        ch.forward_dynamics(&mut data, &phi, &dphi, &q, &mut dd);
        let want = p.desired_acceleration(leg, phi[1] - phi[0], dphi[1] - dphi[0]);
        assert!(
            (dd[1] - dd[0] - want).abs() < 1e-10 * want.abs().max(1.0),
            "θ̈2 = {} vs θ̈2_d = {want} at φ = {phi:?}, φ̇ = {dphi:?}",
            dd[1] - dd[0]
        );
        // and the torque is not trivially zero
        assert!(q[1].abs() > 1e-3);
    }
    // at the target with no relative motion θ̈2_d vanishes: the legs move as one rigid body
    let th2 = p.theta2_target(leg);
    assert!(p.desired_acceleration(leg, th2, 0.0).abs() < 1e-12);
    // θ2_d is the inter-leg angle of a level step of the target length
    let alpha = (0.5f64 / 2.0 / leg).asin();
    assert!((th2 - (std::f64::consts::PI + 2.0 * alpha)).abs() < 1e-12);
    // without policy U the walker is passive
    let passive = CompassGait::thesis(Terrain::flat()).unwrap();
    let mut q = [1.0; 2];
    passive.control_force(0.1, &[0.3, 2.6], &[-1.2, 0.4], &[0.0; 6], &mut q);
    assert_eq!(q, [0.0, 0.0]);
}

#[test]
fn steps_either_side_of_the_curve_of_capture_walk_on_and_fall_back() {
    let w = walker(0.5);
    for (e, dz) in [(30.0, -0.1), (60.8, -0.15), (10.0, 0.0)] {
        let dx = cgw_curve_of_capture(&w, e, dz).unwrap();
        assert!(dx > 0.2 && dx < 1.9, "Δx = {dx}");
        assert_eq!(
            capture_outcome(&w, e, dx - 1e-3, dz).unwrap(),
            Outcome::WalksOn
        );
        assert_eq!(
            capture_outcome(&w, e, dx + 1e-3, dz).unwrap(),
            Outcome::FallsBack
        );
        assert_eq!(
            capture_outcome(&w, e, 0.5 * dx, dz).unwrap(),
            Outcome::WalksOn
        );
    }
    // a walker with no energy left falls back from any step up
    assert!(cgw_curve_of_capture(&w, 5.0, 0.1).is_err());
}

#[test]
fn the_curve_of_capture_moves_out_with_energy_and_in_with_height() {
    let w = walker(0.5);
    let dx: Vec<f64> = [10.0, 30.0, 60.0, 100.0]
        .iter()
        .map(|&e| cgw_curve_of_capture(&w, e, -0.15).unwrap())
        .collect();
    assert!(dx.windows(2).all(|p| p[1] > p[0]), "{dx:?}");
    let up = cgw_curve_of_capture(&w, 60.0, 0.0).unwrap();
    assert!(
        up < dx[2],
        "higher steps must be shorter: {up} vs {}",
        dx[2]
    );
}

/// Policy U as (6.2) prints it: the model's hip torque against the equation evaluated here from
/// the walker's parameters, and it is not the computed torque (θ̈2 misses θ̈2_d away from rest).
#[test]
fn policy_u_as_printed_is_equation_6_2() {
    let exact = walker(0.5);
    let p = PolicyU {
        law: HipLaw::Thesis62,
        ..*exact.policy_u().unwrap()
    };
    let w = CompassGait::thesis(Terrain::flat())
        .unwrap()
        .with_policy_u(p);
    let (m, lt, lc) = (w.params.m_leg, w.params.l_thigh, w.params.l_calf);
    let g = footfall_model::GRAVITY;
    let ch = w.chain();
    let mut data = ch.create_data();
    let mut worst_tracking = 0.0f64;
    for (phi, dphi) in [
        ([0.3, 2.6], [-1.2, 0.4]),
        ([-0.1, 3.3], [-0.8, 2.5]),
        ([0.05, 3.0], [0.3, -1.0]),
        ([0.4, 2.4], [-2.0, -3.0]),
    ] {
        let (th1, th2) = (phi[0], phi[1] - phi[0]);
        let (dth1, dth2) = (dphi[0], dphi[1] - dphi[0]);
        // (6.1) and (6.2), written out
        let th2_d = std::f64::consts::PI + 2.0 * (0.5f64 / (2.0 * (lt + lc))).asin();
        let dd2_d = -p.kp2 * (th2 - th2_d) - p.kd2 * dth2;
        let tau = m * lt * lt * dd2_d
            + m * (lc + lt) * lt * (th1 - th2).sin() * dth1 * dth2
            + m * lc * g * th2.sin();
        let mut q = [0.0; 2];
        w.control_force(0.1, &phi, &dphi, &[0.0; 6], &mut q);
        assert_eq!(q[0], -q[1], "a hip torque acts as [-τ, τ]");
        assert!(
            (q[1] - tau).abs() <= 1e-12 * tau.abs().max(1.0),
            "τ2 {} vs (6.2) {tau} at φ = {phi:?}, φ̇ = {dphi:?}",
            q[1]
        );
        let mut dd = [0.0; 2];
        ch.forward_dynamics(&mut data, &phi, &dphi, &q, &mut dd);
        worst_tracking = worst_tracking.max((dd[1] - dd[0] - dd2_d).abs());
    }
    assert!(
        worst_tracking > 1.0,
        "(6.2) tracks θ̈2_d within {worst_tracking} rad/s²: indistinguishable from the computed torque"
    );
}

#[test]
fn analytic_jacobians_match_central_differences_with_policy_u() {
    for law in [HipLaw::ComputedTorque, HipLaw::Thesis62] {
        jacobians_with_policy_u(law);
    }
}

fn jacobians_with_policy_u(law: HipLaw) {
    // stiff enough to carry the foot ahead before mid-stance (no scuff)
    let w = CompassGait::thesis(Terrain::flat())
        .unwrap()
        .with_policy_u(PolicyU {
            kp2: 900.0,
            kd2: 60.0,
            step_target: 0.5,
            law,
        });
    let s = Settings {
        tol: Settings::default().tol.with_rtol(1e-12),
        fd_step: 1e-5,
    };
    let mut d = StepData::new(&w);
    // short steps with energy to spare: the walker vaults and its leg swings to the target
    for (e, dx, u) in [
        (10.0, 0.3, [0.0; 6]),
        (12.0, 0.35, [0.2, 0.3, 0.0, 0.0, 0.0, 0.0]),
    ] {
        let (_, x) = pre_impact_section(&w, e, dx, 0.0).unwrap();
        step(&w, &mut d, &x, &u, Some(JacobianMethod::Analytic), &s).unwrap();
        assert!(d.x_next[1] > 0.3, "{law:?}: touchdown step {}", d.x_next[1]);
        let (a, b) = (d.a.clone(), d.b.clone());
        step(&w, &mut d, &x, &u, Some(JacobianMethod::Central), &s).unwrap();
        let (ea, eb) = (max_rel_error(&a, &d.a), max_rel_error(&b, &d.b));
        assert!(
            ea <= 1e-6,
            "{law:?}: A error {ea:.2e}\nanalytic {a}\ncentral {}",
            d.a
        );
        assert!(
            eb <= 1e-6,
            "{law:?}: B error {eb:.2e}\nanalytic {b}\ncentral {}",
            d.b
        );
        assert!(a.amax() > 1e-3 && b.amax() > 1e-6);
        // the gains in u are unused under policy U
        for j in 2..6 {
            assert!(b.column(j).amax() == 0.0);
        }
    }
}

#[test]
fn energy_definition_and_pre_impact_state() {
    let w = walker(0.5);
    let (walker, x) = pre_impact_section(&w, 40.0, 0.6, -0.1).unwrap();
    let mut q = FullState::<f64>::zeros(2);
    walker.unproject(&x, &mut q).unwrap();
    let t = walker
        .chain()
        .kinetic_energy([0.0; 2], &q.phi[..2], &q.dphi[..2]);
    assert!((t - 40.0).abs() < 1e-9);
    assert!(x[2] < 0.0 && x[3] == 0.0);
    // 𝒯 + 𝒰 with 𝒰 from the stance foot
    let u = pre_impact_potential(&w, 0.6, -0.1).unwrap();
    assert!((walker.energy(&q) - (40.0 + u)).abs() < 1e-9);
    // the swing foot is on the step
    let foot = walker.chain().end_effector(q.base, &q.phi[..2]);
    assert!((foot[0] - 0.6).abs() < 1e-12 && (foot[1] + 0.1).abs() < 1e-12);
    assert!(pre_impact_section(&w, 40.0, 2.5, 0.0).is_err());
    assert!(pre_impact_section(&w, f64::NAN, 0.5, 0.0).is_err());
}

/// Table C.3 is not this walker's curve under this reading of E_[n-1], printed or transposed;
/// our own order-3 fit is, judged on a held-out grid. (The module notes' order-5 fit on 81
/// points is `compare_table`'s, unverified.)
#[test]
fn table_c3_against_the_computed_curve() {
    let w = walker(0.5);
    let t = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let tt = t.transposed();
    let (er, zr) = t.domain(1.0);
    let s = sample_cgw_curve(&w, er, zr, 5, 5);
    assert_eq!(s.len(), 25, "every point of μ ± σ has a root");
    // held out: the centres of the training grid's cells
    let (he, hz) = ((er.1 - er.0) / 8.0, (zr.1 - zr.0) / 8.0);
    let held = sample_cgw_curve(&w, (er.0 + he, er.1 - he), (zr.0 + hz, zr.1 - hz), 4, 4);
    assert_eq!(held.len(), 16);
    let rms = |r: &Regression, pts: &[[f64; 3]]| {
        (pts.iter()
            .map(|p| (r.eval(p[0], p[1]) - p[2]).powi(2))
            .sum::<f64>()
            / pts.len() as f64)
            .sqrt()
    };
    // the scale of the question: how far the curve itself varies over the domain
    let span = s.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max)
        - s.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    assert!(span > 0.1, "the curve spans {span} m");
    // our fit (10 coefficients on 25 points) between its training points: within 2 % of the span
    let fit = Regression::fit(&s, 3).unwrap();
    assert!(
        rms(&fit, &held) < 0.02 * span,
        "own fit held-out rms {} vs span {span}",
        rms(&fit, &held)
    );
    // the table, either way, is off by more than the curve's whole span: not this curve
    assert!(
        rms(&t, &s) > span && rms(&tt, &s) > span,
        "{} {} vs span {span}",
        rms(&t, &s),
        rms(&tt, &s)
    );
    // the curve rises with energy and falls with height; only the transposed table agrees in sign
    let (e0, z0) = (t.mu_e, t.mu_dz);
    let de = |r: &dyn Fn(f64, f64) -> f64| r(e0 + 1.0, z0) - r(e0 - 1.0, z0);
    let dz = |r: &dyn Fn(f64, f64) -> f64| r(e0, z0 + 0.01) - r(e0, z0 - 0.01);
    let exact = |e: f64, z: f64| cgw_curve_of_capture(&w, e, z).unwrap();
    assert!(de(&exact) > 0.0 && dz(&exact) < 0.0);
    assert!(de(&|e, z| tt.eval(e, z)) > 0.0 && dz(&|e, z| tt.eval(e, z)) < 0.0);
    assert!(de(&|e, z| t.eval(e, z)) < 0.0 && dz(&|e, z| t.eval(e, z)) > 0.0);
}

#[test]
#[ignore]
/// Prints the curve at a few points (run with --ignored --nocapture).
fn explore() {
    let w = walker(0.5);
    for e in [5.0, 10.0, 26.0, 60.8, 96.0] {
        for dz in [-0.3, -0.15, 0.0, 0.1] {
            let t = std::time::Instant::now();
            let r = cgw_curve_of_capture(&w, e, dz);
            println!(
                "E {e} dz {dz}: {r:?}  U- {:?} ({:?})",
                r.as_ref().ok().map(|dx| pre_impact_potential(&w, *dx, dz)),
                t.elapsed()
            );
        }
    }
}

#[test]
#[ignore]
/// The numbers of the `energy_cgw` module notes (run with --ignored --nocapture).
fn compare_table() {
    use footfall_planner::energy::{Regression, ThesisTable};
    let t = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let tt = t.transposed();
    for target in [0.3, 0.5, 0.7] {
        let w = walker(target);
        let (er, zr) = t.domain(1.0);
        let s = sample_cgw_curve(&w, er, zr, 9, 9);
        let stat = |r: &Regression| {
            let errs: Vec<f64> = s
                .iter()
                .map(|p| (r.eval(p[0], p[1]) - p[2]).abs())
                .collect();
            let max = errs.iter().cloned().fold(0.0, f64::max);
            let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
            (max, rms)
        };
        let fit = Regression::fit(&s, 5).unwrap();
        let mu = footfall_planner::energy_cgw::cgw_curve_of_capture(&w, t.mu_e, t.mu_dz).unwrap();
        let g = |f: &dyn Fn(f64, f64) -> f64| {
            (
                (f(t.mu_e + 1.0, t.mu_dz) - f(t.mu_e - 1.0, t.mu_dz)) / 2.0,
                (f(t.mu_e, t.mu_dz + 0.01) - f(t.mu_e, t.mu_dz - 0.01)) / 0.02,
            )
        };
        println!(
            "target {target}: {} samples; at mu exact {mu:.4} printed {:.4} transposed {:.4}",
            s.len(),
            t.eval(t.mu_e, t.mu_dz),
            tt.eval(t.mu_e, t.mu_dz)
        );
        println!(
            "  printed {:?} transposed {:?} own fit {:?}",
            stat(&t),
            stat(&tt),
            stat(&fit)
        );
        println!(
            "  grad exact {:?} printed {:?} transposed {:?}",
            g(&|e, z| cgw_curve_of_capture(&w, e, z).unwrap()),
            g(&|e, z| t.eval(e, z)),
            g(&|e, z| tt.eval(e, z))
        );
        println!(
            "  range dx {:.3}..{:.3}",
            s.iter().map(|p| p[2]).fold(9.0, f64::min),
            s.iter().map(|p| p[2]).fold(0.0, f64::max)
        );
        println!(
            "  fit mu {:.2} {:.2} {:.4} {:.4} c00 {:.4} c01(E) {:.4} c10(dz) {:.4}",
            fit.mu_e, fit.sigma_e, fit.mu_dz, fit.sigma_dz, fit.c[0][0], fit.c[0][1], fit.c[1][0]
        );
    }
}

/// Fig 6.2's rigid walker: its centre of mass, computed here from Table 3.2's masses placed by
/// hand (hip at l along the stance leg, the stance knee at l_calf, the swing knee l_thigh down
/// the swing leg from the hip), against [`rigid_com`] and [`apex_potential`].
#[test]
fn the_rigid_walkers_centre_of_mass_and_apex_potential() {
    let w = walker(0.5);
    let p = w.params;
    let l = p.leg_length();
    for theta2 in [std::f64::consts::PI, 3.6, 2.8] {
        // stance leg vertical: e(0) = (0, 1); the swing leg's direction φ2 = θ2
        let hip = [0.0, l];
        let knee1 = [0.0, p.l_calf];
        let knee2 = [
            hip[0] - p.l_thigh * theta2.sin(),
            hip[1] + p.l_thigh * theta2.cos(),
        ];
        let m = p.m_hip + 2.0 * p.m_leg;
        let com = [
            (p.m_hip * hip[0] + p.m_leg * (knee1[0] + knee2[0])) / m,
            (p.m_hip * hip[1] + p.m_leg * (knee1[1] + knee2[1])) / m,
        ];
        let (mass, r) = rigid_com(&w, theta2);
        assert!((mass - m).abs() < 1e-12);
        assert!((r - com[0].hypot(com[1])).abs() < 1e-12, "{r} vs {com:?}");
        let u = apex_potential(&w, theta2);
        assert!((u - m * footfall_model::GRAVITY * r).abs() < 1e-9);
    }
    // the reduced model's leg changes with the configuration (Fig 6.2: "variable length legs")
    assert!((rigid_com(&w, std::f64::consts::PI).1 - rigid_com(&w, 3.6).1).abs() > 1e-3);
}

/// E_[n-1] read as total energy: the pre-impact state's 𝒯 + 𝒰 (from the stance foot) is E_[n-1];
/// below 𝒰⁻ there is no such state.
#[test]
fn total_energy_reading_of_e_prev() {
    let w = walker(0.5);
    let (dx, dz) = (0.6, -0.1);
    let u = pre_impact_potential(&w, dx, dz).unwrap();
    for e in [u + 5.0, u + 40.0] {
        let (walker, x) = pre_impact_section_as(&w, EnergyDatum::Total, e, dx, dz).unwrap();
        let mut q = FullState::<f64>::zeros(2);
        walker.unproject(&x, &mut q).unwrap();
        let total = total_energy_from_foot(&walker, &q);
        assert!((total - e).abs() < 1e-9, "{total} vs {e}");
        let (_, xk) = pre_impact_section_as(&w, EnergyDatum::Kinetic, e - u, dx, dz).unwrap();
        assert!((xk[2] - x[2]).abs() < 1e-12);
    }
    assert!(pre_impact_section_as(&w, EnergyDatum::Total, u - 1.0, dx, dz).is_err());
}

/// Fig 6.2's test at the post-impact state: the margin is E⁺ - 𝒰_apex(θ2_d) with E⁺ the total
/// energy after the model's impact map, and the curve it defines is where that margin changes
/// sign.
#[test]
fn the_reduced_model_at_the_post_impact_state() {
    let w = walker(0.5);
    let reading = CaptureReading {
        energy: EnergyDatum::Kinetic,
        test: CaptureTest::ComPostImpact,
    };
    let (e, dz) = (60.8, -0.15);
    let (walker_on_step, x) = pre_impact_section(&w, e, 0.8, dz).unwrap();
    let mut qm = FullState::<f64>::zeros(2);
    walker_on_step.unproject(&x, &mut qm).unwrap();
    let mut qp = FullState::<f64>::zeros(2);
    walker_on_step.impact(&qm, &[0.0; 6], &mut qp);
    let ch = w.chain();
    let e_plus = ch.kinetic_energy([0.0; 2], &qp.phi[..2], &qp.dphi[..2])
        + ch.potential_energy([0.0; 2], &qp.phi[..2]);
    let th2_d = w.policy_u().unwrap().theta2_target(w.params.leg_length());
    let want = e_plus - apex_potential(&w, th2_d);
    let got = com_capture_margin(&w, reading, e, 0.8, dz).unwrap();
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    let dx = cgw_curve_of_capture_as(&w, reading, e, dz).unwrap();
    let m = |dx: f64| com_capture_margin(&w, reading, e, dx, dz).unwrap();
    assert!(m(dx - 1e-3) > 0.0 && m(dx + 1e-3) < 0.0, "{dx}");
    // it leaves out policy U's work in the swing: not the stance-angle curve
    let exact = cgw_curve_of_capture(&w, e, dz).unwrap();
    assert!((dx - exact).abs() > 0.02, "{dx} vs {exact}");
}

/// Fig 6.2's test once the leg is at its nominal step length is exact (the rigid walker's energy
/// is conserved from then on), so it finds the stance-angle curve, under either
/// hip law. Near the curve one side at least is decided by the rigid walker's energy (a finite
/// margin); a walker that passes the vertical, or stops, before its leg is at the target is
/// decided by that, as the stance angle decides it.
#[test]
fn the_reduced_model_once_rigid_is_the_stance_angle_test() {
    let t = Regression::thesis_table(ThesisTable::C3CgwCapture);
    let (er, zr) = t.domain(1.0);
    for law in [HipLaw::ComputedTorque, HipLaw::Thesis62] {
        let p = PolicyU {
            law,
            ..default_policy(0.5)
        };
        let w = CompassGait::thesis(Terrain::flat())
            .unwrap()
            .with_policy_u(p);
        for e in [er.0, er.1] {
            for dz in [zr.0, zr.1] {
                let rigid = CaptureReading {
                    energy: EnergyDatum::Kinetic,
                    test: CaptureTest::ComRigid,
                };
                let a = cgw_curve_of_capture_as(&w, rigid, e, dz).unwrap();
                let b = cgw_curve_of_capture_as(&w, CaptureReading::ORIGINAL, e, dz).unwrap();
                assert!((a - b).abs() < 1e-3, "{law:?} at ({e}, {dz}): {a} vs {b}");
            }
        }
        let rigid = CaptureReading {
            energy: EnergyDatum::Kinetic,
            test: CaptureTest::ComRigid,
        };
        let a = cgw_curve_of_capture_as(&w, rigid, t.mu_e, t.mu_dz).unwrap();
        let m = |dx: f64| com_capture_margin(&w, rigid, t.mu_e, dx, t.mu_dz).unwrap();
        let (short, long) = (m(a - 0.01), m(a + 0.01));
        // 1 cm short it walks on, 1 cm long it falls back, and on one side at least the rigid
        // walker's energy decided it (±∞: it passed the vertical or stopped before it was rigid)
        assert!(
            short > 0.0 && long < 0.0 && (short.is_finite() || long.is_finite()),
            "{law:?}: {short} / {long}"
        );
    }
}

/// Table C.3 under every reading, on a small grid: the kinetic readings have a curve everywhere,
/// the total-energy ones almost nowhere, and no reading brings the table (either way) within
/// 0.25 m rms of its curve. The 9 × 9 numbers of the module notes: `cargo run --release -p
/// footfall-planner --example table_c3`.
#[test]
fn no_reading_reproduces_table_c3() {
    use footfall_planner::curves::cgw::{table_c3_readings, table_c3_total_energy_reach};
    use footfall_planner::curves::serial_map;
    let rows = table_c3_readings(default_policy(0.5), 3, &serial_map, &|_| {}).unwrap();
    assert_eq!(rows.len(), 10);
    for r in &rows {
        match r.reading.energy {
            EnergyDatum::Kinetic => assert_eq!(r.points_with_root, 9, "{r:?}"),
            EnergyDatum::Total => assert!(r.points_with_root <= 2, "{r:?}"),
        }
        if r.points_with_root > 0 {
            assert!(r.printed_rms_m > 0.25 && r.transposed_rms_m > 0.25, "{r:?}");
        }
    }
    // under the total reading the table's own points are mostly not states of the walker
    for (ok, of, _) in table_c3_total_energy_reach(3).unwrap() {
        assert!(of > 0 && 2 * ok < of, "{ok} of {of}");
    }
}
