//! The 5-link controller's closed-form Jacobians ∂Q/∂φ, ∂Q/∂φ̇, ∂Q/∂u against central
//! differences and against the dual numbers they replace, and the map's A, B with them against
//! A, B recorded with the dual numbers.

mod common;

use footfall_model::ad::{DualMany, MANY};
use footfall_model::poincare::{step, trajectory, JacobianMethod, Settings, StepData};
use footfall_model::{AnyWalker, FullState, ModelKind, Walker};
use nalgebra_dual::{Const, U1};

/// A point of the law: (t, φ, φ̇, u).
type Point = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// Points along the gait's swing and off it.
fn points(w: &AnyWalker, x: &[f64], u: &[f64]) -> Vec<Point> {
    let mut traj: Vec<(f64, FullState<f64>)> = Vec::new();
    trajectory(w, x, u, &Settings::default().tol, &mut |t, q, _| {
        traj.push((t, *q))
    })
    .unwrap();
    let mut out = Vec::new();
    let us = [
        u.to_vec(),
        u.iter()
            .zip([2.0, -3.0, 0.5, 0.2, 0.01, -0.01])
            .map(|(a, b)| a + b)
            .collect::<Vec<_>>(),
    ];
    for (i, (t, q)) in traj.iter().enumerate().step_by(7) {
        let mut phi = q.phi[..5].to_vec();
        let mut dphi = q.dphi[..5].to_vec();
        if i % 2 == 1 {
            // off the gait: every term of the law excited
            for (j, (p, v)) in phi.iter_mut().zip(dphi.iter_mut()).enumerate() {
                *p += 0.05 * (j as f64 - 2.0);
                *v -= 0.3 * (j as f64 - 1.5);
            }
        }
        out.push((*t, phi, dphi, us[i % 2].clone()));
    }
    // after the knee bend's end (t past the swing time: s clamped)
    let last = traj.last().unwrap();
    out.push((
        1.0,
        last.1.phi[..5].to_vec(),
        last.1.dphi[..5].to_vec(),
        u.to_vec(),
    ));
    out
}

/// (∂Q/∂φ, ∂Q/∂φ̇, ∂Q/∂u) by dual numbers, as the map computed them before the closed form.
fn by_duals(w: &AnyWalker, t: f64, phi: &[f64], dphi: &[f64], u: &[f64]) -> [Vec<f64>; 3] {
    let (k, nu) = (5, u.len());
    assert!(2 * k + nu <= MANY);
    let pd: Vec<DualMany> = (0..k)
        .map(|i| DualMany::from(phi[i]).derivative(i))
        .collect();
    let vd: Vec<DualMany> = (0..k)
        .map(|i| DualMany::from(dphi[i]).derivative(k + i))
        .collect();
    let ud: Vec<DualMany> = (0..nu)
        .map(|j| DualMany::from(u[j]).derivative(2 * k + j))
        .collect();
    let mut out = vec![DualMany::from(0.0); k];
    w.control_force(t, &pd, &vd, &ud, &mut out);
    let (mut jp, mut jv, mut ju) = (vec![0.0; k * k], vec![0.0; k * k], vec![0.0; k * nu]);
    for b in 0..k {
        let d = out[b].eps.unwrap_generic(Const::<MANY>, U1);
        for i in 0..k {
            jp[b * k + i] = d[i];
            jv[b * k + i] = d[k + i];
        }
        for j in 0..nu {
            ju[b * nu + j] = d[2 * k + j];
        }
    }
    [jp, jv, ju]
}

fn closed_form(w: &AnyWalker, t: f64, phi: &[f64], dphi: &[f64], u: &[f64]) -> [Vec<f64>; 3] {
    let (k, nu) = (5, u.len());
    let (mut jp, mut jv, mut ju) = (vec![0.0; k * k], vec![0.0; k * k], vec![0.0; k * nu]);
    assert!(
        w.control_force_jacobian(t, phi, dphi, u, &mut jp, &mut jv, &mut ju),
        "the 5-link has a closed form"
    );
    [jp, jv, ju]
}

fn force(w: &AnyWalker, t: f64, phi: &[f64], dphi: &[f64], u: &[f64]) -> Vec<f64> {
    let mut q = vec![0.0; 5];
    w.control_force(t, phi, dphi, u, &mut q);
    q
}

#[test]
fn closed_form_matches_central_differences_and_dual_numbers() {
    let (w, g) = common::gait(ModelKind::FiveLink);
    closed_form_matches(&w, &g, 1e-6, 1e-7);
}

/// With the actuators' smooth envelopes in the law (the thesis robot's X5-4 hips and X8-3
/// knees): the chain rule through the envelope, against differences and dual numbers.
#[test]
fn closed_form_on_the_thesis_actuators_matches_central_differences_and_dual_numbers() {
    let spec = footfall_model::actuator::FiveLinkSpec {
        actuators: footfall_model::actuator::ActuatorChoice::Thesis,
        inertia: footfall_model::actuator::InertiaReading::Bars,
    };
    let (w, g) = footfall_model::gait::starting_gait_of(
        ModelKind::FiveLink,
        0.0,
        &Settings::default(),
        &spec,
    )
    .expect("a gait");
    // the envelope's rounded corners (0.1 N m wide) curve the law sharply: central differences
    // need a smaller step there (at 1e-6 their truncation error is 5e-6)
    closed_form_matches(&w, &g, 1e-7, 1e-6);
}

/// The closed form against dual numbers (to rounding) and central differences of step `h`
/// (within `fd_tol`, relative).
fn closed_form_matches(w: &AnyWalker, g: &footfall_model::gait::Gait, h: f64, fd_tol: f64) {
    let w = w.clone();
    let pts = points(&w, &g.x, &g.u);
    assert!(pts.len() > 10);
    let (mut worst_dual, mut worst_fd): (f64, f64) = (0.0, 0.0);
    let mut largest: f64 = 0.0;
    for (t, phi, dphi, u) in &pts {
        let cf = closed_form(&w, *t, phi, dphi, u);
        let du = by_duals(&w, *t, phi, dphi, u);
        for (a, b) in cf.iter().flatten().zip(du.iter().flatten()) {
            worst_dual = worst_dual.max((a - b).abs() / b.abs().max(1.0));
            largest = largest.max(a.abs());
        }
        // central differences in every input
        let inputs = [phi.clone(), dphi.clone(), u.clone()];
        for (which, jac) in cf.iter().enumerate() {
            let n_in = inputs[which].len();
            for j in 0..n_in {
                let (mut p, mut m) = (inputs.clone(), inputs.clone());
                p[which][j] += h;
                m[which][j] -= h;
                let fp = force(&w, *t, &p[0], &p[1], &p[2]);
                let fm = force(&w, *t, &m[0], &m[1], &m[2]);
                for b in 0..5 {
                    let fd = (fp[b] - fm[b]) / (2.0 * h);
                    let e = (jac[b * n_in + j] - fd).abs() / fd.abs().max(1.0);
                    worst_fd = worst_fd.max(e);
                }
            }
        }
    }
    eprintln!("closed form vs duals {worst_dual:e}, vs central differences {worst_fd:e}");
    assert!(
        worst_dual < 1e-13,
        "closed form vs dual numbers {worst_dual:e}"
    );
    assert!(
        worst_fd < fd_tol,
        "closed form vs central differences {worst_fd:e}"
    );
    assert!(largest > 10.0, "degenerate Jacobians");
}

/// A, B (row-major, A then B) at the gait and two perturbed cases, default settings.
fn map_jacobians() -> Vec<Vec<f64>> {
    let (w, g) = common::gait(ModelKind::FiveLink);
    let s = Settings::default();
    let mut d = StepData::new(&w);
    let mut out = Vec::new();
    for (i, du) in [
        [0.0; 6],
        [2.0, -3.0, 0.5, 0.2, 0.01, -0.01],
        [-5.0, 5.0, -1.0, 0.5, -0.02, 0.005],
    ]
    .iter()
    .enumerate()
    {
        let mut x = g.x.clone();
        x[2] *= 1.0 + 0.02 * i as f64;
        let u: Vec<f64> = g.u.iter().zip(du).map(|(a, b)| a + b).collect();
        step(&w, &mut d, &x, &u, Some(JacobianMethod::Analytic), &s).unwrap();
        let mut v = Vec::new();
        for r in 0..d.a.nrows() {
            v.extend(d.a.row(r).iter());
            v.extend(d.b.row(r).iter());
        }
        out.push(v);
    }
    out
}

/// [A | B] row by row at the three cases of `map_jacobians`, computed with the controller's
/// Jacobians by dual numbers (at 2c85730, before the closed form).
const AB_BY_DUALS: &str = include_str!("fixtures/five-link-ab-duals.txt");

#[test]
fn map_jacobians_with_the_closed_form_match_those_by_dual_numbers() {
    // The state trajectory and the integrator's steps do not depend on the force Jacobians
    // (the error control is on the state), so A, B differ by the rounding of ∂Q only:
    // measured 2.6e-15 relative.
    let now = map_jacobians();
    let before: Vec<Vec<f64>> = AB_BY_DUALS
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(now.len(), before.len());
    let mut worst: f64 = 0.0;
    for (a, b) in now.iter().zip(&before) {
        assert_eq!(a.len(), 160);
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs() / y.abs().max(1.0));
        }
    }
    eprintln!("[A | B] closed form vs dual numbers: {worst:e}");
    assert!(
        worst < 1e-10,
        "[A | B] closed form vs dual numbers: {worst:e}"
    );
}

/// The joint torques τ of a generalized force Q (absolute coordinates): Q_b = τ_b − τ_{b+1}.
fn joint_torques(q: &[f64]) -> Vec<f64> {
    let mut tau = vec![0.0; q.len()];
    footfall_model::Chain::joint_torques_of(q, &mut tau);
    tau
}

/// The knees' position loops are the knee torques of the control law (their defining equation,
/// τᵢ = −(kp (θᵢ − angle) + kd θ̇ᵢ)), their rates are the references' time derivatives, and
/// the models without position loops list none.
#[test]
fn the_knees_position_loops_are_the_laws_knee_torques() {
    let (w, g) = common::gait(ModelKind::FiveLink);
    let (mut checked, mut moving) = (0, 0);
    for (t, phi, dphi, u) in points(&w, &g.x, &g.u) {
        let loops = w.position_loops(t, &u);
        let joints: Vec<usize> = (0..loops.len()).filter(|&i| loops[i].is_some()).collect();
        assert_eq!(joints, [1, 4], "the knees, and only they");
        let tau = joint_torques(&force(&w, t, &phi, &dphi, &u));
        for i in joints {
            let l = loops[i].unwrap();
            let (th, dth) = (phi[i] - phi[i - 1], dphi[i] - dphi[i - 1]);
            let law = -(l.kp * (th - l.angle) + l.kd * dth);
            assert!(
                (tau[i] - law).abs() <= 1e-9 * (1.0 + law.abs()),
                "joint {i} at t = {t}: the law gives {} N·m, the loop {law}",
                tau[i]
            );
            let h = 1e-6;
            let fd = (w.position_loops(t + h, &u)[i].unwrap().angle
                - w.position_loops(t - h, &u)[i].unwrap().angle)
                / (2.0 * h);
            assert!(
                (l.rate - fd).abs() <= 1e-4 * (1.0 + fd.abs()),
                "joint {i} at t = {t}: rate {} against central differences {fd}",
                l.rate
            );
            moving += usize::from(l.rate.abs() > 0.1);
            checked += 1;
        }
    }
    assert!(
        checked >= 10 && moving >= 3,
        "{checked} loops, {moving} moving"
    );
    for kind in [ModelKind::Nip, ModelKind::Cgw] {
        let (w, g) = common::gait(kind);
        assert!(w.position_loops(0.1, &g.u).iter().all(Option::is_none));
    }
}
