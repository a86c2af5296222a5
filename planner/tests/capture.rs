//! The curve of capture as an SLQ state constraint (8.2) on the NIP.

use footfall_model::gait::starting_gait;
use footfall_model::models::InvertedPendulum;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{AnyWalker, FullState, ModelKind, Terrain};
use footfall_planner::capture::CaptureConstraint;
use footfall_planner::energy::{curve_of_capture, pre_impact_state};
use footfall_planner::foothold_problem::{foothold_problem, FootholdSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::{solve, solve_constrained, SectionConstraint};
use nalgebra::DVector;

const SLOPE: f64 = 0.05235987755982989;

fn nip() -> InvertedPendulum {
    InvertedPendulum::thesis(Terrain::sloped(SLOPE)).unwrap()
}

/// The section state touching down `dx` ahead at pre-impact local energy `e`.
fn section(w: &InvertedPendulum, e: f64, dx: f64) -> DVector<f64> {
    let q: FullState<f64> = pre_impact_state(w, e, dx, -dx * SLOPE.tan()).unwrap();
    DVector::from_vec(vec![0.0, dx, q.dphi[0]])
}

#[test]
fn the_constraint_vanishes_on_the_curve_of_capture() {
    let w = nip();
    let c = CaptureConstraint {
        nip: w.clone(),
        margin: 0.0,
    };
    for e in [10.5, 12.0, 14.0] {
        // the curve from energy.rs (root finding on E⁺ = mgl), the constraint from the duals
        let dz_of = |dx: f64| -dx * SLOPE.tan();
        let mut dx = 0.8;
        for _ in 0..50 {
            dx = curve_of_capture(&w, e, dz_of(dx)).unwrap();
        }
        let (g, _) = c.eval(1, &section(&w, e, dx)).unwrap();
        assert!(g.abs() < 1e-8, "E = {e}: g = {g} on the curve");
        let (short, _) = c.eval(1, &section(&w, e, dx - 0.01)).unwrap();
        let (long, _) = c.eval(1, &section(&w, e, dx + 0.01)).unwrap();
        assert!(
            short < 0.0 && long > 0.0,
            "walk on before the curve, fall back beyond it"
        );
    }
}

#[test]
fn the_constraint_gradient_matches_finite_differences() {
    let w = nip();
    let c = CaptureConstraint {
        nip: w.clone(),
        margin: 0.3,
    };
    let x = section(&w, 11.0, 0.6);
    let (_, grad) = c.eval(1, &x).unwrap();
    let h = 1e-6;
    for j in 0..3 {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += h;
        xm[j] -= h;
        let fd = (c.eval(1, &xp).unwrap().0 - c.eval(1, &xm).unwrap().0) / (2.0 * h);
        assert!(
            (fd - grad[j]).abs() < 1e-6 * fd.abs().max(1.0),
            "∂g/∂x{j}: {} vs {fd}",
            grad[j]
        );
    }
    assert!(grad[1].abs() > 1e-3, "a longer step must cost energy");
}

#[test]
fn slq_keeps_every_step_left_of_the_curve_of_capture() {
    // a cost bump across the nominal footholds 2-4 pulls the plan to long steps
    let (w, gait) = starting_gait(ModelKind::Nip, SLOPE, &Settings::default()).unwrap();
    let mut cost =
        String::from("profile = [[-5.0, 0.0], [30.0, 0.0]]\nslope = 0.05235987755982989\ncost = [");
    for i in 0..=600 {
        let x = -1.0 + i as f64 * 0.01;
        let v = (-((x - 1.35) / 0.25f64).powi(2)).exp();
        cost.push_str(&format!("[{x:.2}, {:.6}],", if v < 1e-6 { 0.0 } else { v }));
    }
    cost.push_str("]\n");
    let terrain = Terrain::from_toml_str(&cost).unwrap();
    let AnyWalker::Nip(nip) = w.on(terrain.clone()) else {
        unreachable!()
    };
    let cloud = CostCloud::from_terrain_in(&terrain, -1.0, 5.0, &DeriveParams::default());
    let mut s = FootholdSettings::for_model(ModelKind::Nip, 6, 0.0);
    s.weights.terrain = 50.0;
    let setup = || {
        foothold_problem(
            AnyWalker::Nip(nip.clone()),
            &gait,
            &cloud,
            &s,
            JacobianMethod::Analytic,
        )
        .unwrap()
    };
    let capture = CaptureConstraint {
        nip: nip.clone(),
        margin: 0.8,
    };
    let energies = |xs: &[DVector<f64>]| -> Vec<f64> {
        xs.iter()
            .skip(1)
            .map(|x| capture.post_impact_energy(x).unwrap())
            .collect()
    };
    let mut p = setup();
    let free = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).unwrap();
    let mut p = setup();
    let held = solve_constrained(
        &mut p.model,
        &p.cost,
        &p.x0,
        &p.seed,
        &p.options,
        &[&capture],
    )
    .unwrap();
    let (ef, eh) = (energies(&free.x), energies(&held.x));
    let floor = nip.mgl() + 0.8;
    assert!(
        ef.iter().any(|&e| e < floor),
        "the free plan must come closer to capture: {ef:?}"
    );
    for (n, e) in eh.iter().enumerate() {
        assert!(
            *e >= floor - 1e-6,
            "step {}: E⁺ = {e} J below {floor} J",
            n + 1
        );
    }
    assert!(held.cost >= free.cost - 1e-9);
}
