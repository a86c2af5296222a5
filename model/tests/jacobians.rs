//! One generic derivative test over every model (STYLE.md, Crocoddyl's test_actions): analytic
//! A = ∂P/∂x and B = ∂P/∂u against central differences at several states and controls.

mod common;

use footfall_model::actuator::{ActuatorChoice, FiveLinkSpec, InertiaReading};
use footfall_model::gait::{starting_gait_of, Gait};
use footfall_model::poincare::Settings;
use footfall_model::poincare::{max_rel_error, step, JacobianMethod, StepData};
use footfall_model::{AnyWalker, ModelKind, Walker};

/// Perturb the gait's state and controls in a few directions, keeping x_stance at its value.
fn cases(x: &[f64], u: &[f64], kind: ModelKind) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut out = vec![(x.to_vec(), u.to_vec())];
    let du: Vec<Vec<f64>> = match kind {
        // impulses and hip gains about the nominal gait
        ModelKind::Cgw => vec![
            vec![0.2, 0.3, 2.0, 1.0, 0.5, 0.2],
            vec![0.0, 1.0, 0.0, 5.0, 0.0, 1.0],
        ],
        ModelKind::Nip => vec![vec![0.02], vec![-0.03]],
        ModelKind::FiveLink => vec![
            vec![2.0, -3.0, 0.5, 0.2, 0.01, -0.01],
            vec![-5.0, 5.0, -1.0, 0.5, -0.02, 0.005],
        ],
    };
    for (i, d) in du.iter().enumerate() {
        let xs: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(j, v)| {
                if j == 0 {
                    v + 0.1 * i as f64
                } else {
                    v * (1.0 + 0.02 * (i as f64 + 1.0) * if j % 2 == 0 { 1.0 } else { -1.0 })
                }
            })
            .collect();
        let us: Vec<f64> = u.iter().zip(d).map(|(a, b)| a + b).collect();
        out.push((xs, us));
    }
    out
}

fn check(kind: ModelKind) {
    let (w, gait) = common::gait(kind);
    check_walker(kind, &w, &gait, &common::tight());
}

fn check_walker(kind: ModelKind, w: &AnyWalker, gait: &Gait, s: &Settings) {
    let w = w.clone();
    let s = *s;
    let mut d = StepData::new(&w);
    for (x, u) in cases(&gait.x, &gait.u, kind) {
        step(&w, &mut d, &x, &u, Some(JacobianMethod::Analytic), &s).unwrap();
        let (a, b) = (d.a.clone(), d.b.clone());
        step(&w, &mut d, &x, &u, Some(JacobianMethod::Central), &s).unwrap();
        let (ea, eb) = (max_rel_error(&a, &d.a), max_rel_error(&b, &d.b));
        assert!(
            ea <= 1e-6,
            "{kind:?} A error {ea:.2e} at x={x:?} u={u:?}\nanalytic {a}\ncentral {}",
            d.a
        );
        assert!(
            eb <= 1e-6,
            "{kind:?} B error {eb:.2e} at x={x:?} u={u:?}\nanalytic {b}\ncentral {}",
            d.b
        );
        // the derivatives are not trivially zero
        assert!(
            a.amax() > 1e-3 && (kind == ModelKind::Nip || b.amax() > 1e-6),
            "{kind:?}: degenerate A or B"
        );
    }
}

#[test]
fn analytic_jacobians_match_central_differences_cgw() {
    check(ModelKind::Cgw);
}

#[test]
fn analytic_jacobians_match_central_differences_nip() {
    check(ModelKind::Nip);
}

#[test]
fn analytic_jacobians_match_central_differences_five_link() {
    check(ModelKind::FiveLink);
}

#[test]
fn gains_act_about_the_cgw_reference() {
    // B's gain columns vanish on the nominal gait (θ̄ = 0) and do not off it.
    let (w, gait) = common::gait(ModelKind::Cgw);
    let mut d = StepData::new(&w);
    let s = common::tight();
    step(
        &w,
        &mut d,
        &gait.x,
        &gait.u,
        Some(JacobianMethod::Analytic),
        &s,
    )
    .unwrap();
    let on = d.b.columns(2, 4).amax();
    let mut x = gait.x.clone();
    x[2] *= 1.05;
    step(&w, &mut d, &x, &gait.u, Some(JacobianMethod::Analytic), &s).unwrap();
    let off = d.b.columns(2, 4).amax();
    assert!(on < 1e-6, "gain columns on the nominal gait: {on:e}");
    assert!(off > 1e-4, "gain columns off the nominal gait: {off:e}");
    assert_eq!(w.nu(), 6);
}

#[test]
fn cgw_without_a_reference_is_passive_and_its_jacobians_still_match() {
    // no nominal gait installed: the gains have nothing to act about and must not act
    let w = footfall_model::AnyWalker::new(
        ModelKind::Cgw,
        footfall_model::Terrain::sloped(common::SLOPE_3DEG),
    )
    .unwrap();
    let (_, gait) = common::gait(ModelKind::Cgw);
    let u = [0.1, 0.2, 3.0, 2.0, 1.0, 0.5];
    let s = common::tight();
    let mut d = StepData::new(&w);
    step(&w, &mut d, &gait.x, &u, Some(JacobianMethod::Analytic), &s).unwrap();
    let (a, b) = (d.a.clone(), d.b.clone());
    assert!(
        b.columns(2, 4).amax() == 0.0,
        "gains act without a reference"
    );
    step(&w, &mut d, &gait.x, &u, Some(JacobianMethod::Central), &s).unwrap();
    assert!(max_rel_error(&a, &d.a) < 1e-6 && max_rel_error(&b, &d.b) < 1e-6);
}

/// The 5-link on the thesis robot's actuators (the smooth speed-torque envelope inside the step
/// model) with its inertias read as bars: its gait saturates the knees, so the envelope's
/// derivatives are in A and B.
#[test]
fn analytic_jacobians_match_central_differences_five_link_on_its_actuators() {
    let spec = FiveLinkSpec {
        actuators: ActuatorChoice::Thesis,
        inertia: InertiaReading::Bars,
    };
    let (w, gait) =
        starting_gait_of(ModelKind::FiveLink, 0.0, &Settings::default(), &spec).expect("a gait");
    // the envelope's rounded corners curve P sharply where a knee saturates: central
    // differences need a smaller step than the other models' 1e-5 (truncation 3.6e-6 there)
    let s = Settings {
        fd_step: 3e-6,
        ..common::tight()
    };
    check_walker(ModelKind::FiveLink, &w, &gait, &s);
}
