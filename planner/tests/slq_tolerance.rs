//! The 5-link's SLQ evaluates P at a looser integrator tolerance than the default
//! ([`FIVE_LINK_SLQ_RTOL`], issue 12): its plans take the same iterations as the plans at the
//! default tolerance, with footholds within 1e-6 m (measured: 1e-7) and the cost within 1e-6,
//! for less than half the integrator steps. The CGW keeps the default.

use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::{ModelKind, Terrain, Walker};
use footfall_planner::foothold_problem::{slq_poincare, FIVE_LINK_SLQ_RTOL};
use footfall_planner::plan_report::PlanSetup;
use footfall_planner::{solve, SlqSolution, Status};

const BOX: &str = include_str!("../../deploy/terrains/box.toml");
const COURSE: &str = include_str!("../../deploy/terrains/course.toml");

/// Cold plans seeded with the gait, with SLQ's rollouts at `integrator`: `footfall bench plan
/// --model five-link`'s 10 steps over the box from x = 0.1 m, 6 steps of it, and 10 steps of
/// the example course from x = 4 m (its gap ahead).
fn plans(integrator: Settings) -> Vec<SlqSolution> {
    [(BOX, 10, 0.1), (BOX, 6, 0.1), (COURSE, 10, 4.0)]
        .into_iter()
        .map(|(file, steps, start_x)| {
            let terrain = Terrain::from_toml_str(file).unwrap();
            let mut s = PlanSetup::new(
                ModelKind::FiveLink,
                terrain,
                steps,
                start_x,
                JacobianMethod::Analytic,
            )
            .unwrap();
            // what the problem is set up with
            assert_eq!(s.problem.model.settings, slq_poincare(ModelKind::FiveLink));
            s.problem.model.settings = integrator;
            let p = &mut s.problem;
            solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).unwrap()
        })
        .collect()
}

#[test]
fn the_five_links_slq_tolerance_keeps_the_default_tolerances_plans() {
    assert_eq!(
        slq_poincare(ModelKind::FiveLink).tol.rtol,
        FIVE_LINK_SLQ_RTOL
    );
    assert!(FIVE_LINK_SLQ_RTOL > Settings::default().tol.rtol);
    let loose = plans(slq_poincare(ModelKind::FiveLink));
    let exact = plans(Settings::default());
    for (i, (l, e)) in loose.iter().zip(&exact).enumerate() {
        assert_eq!(e.status, Status::Converged, "case {i}");
        assert_eq!(l.status, e.status, "case {i}");
        let dx = l
            .footholds
            .iter()
            .zip(&e.footholds)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let dj = (l.cost - e.cost) / e.cost.abs();
        let (il, ie) = (l.iterations() as i64, e.iterations() as i64);
        println!(
            "case {i}: {il} iterations against {ie}, footholds within {dx:.2e} m, cost {dj:+.2e}"
        );
        assert_eq!(il, ie, "case {i}: iterations");
        assert!(il > 0, "case {i}: nothing to solve");
        assert!(dx < 1e-6, "case {i}: footholds {dx} m apart");
        assert!(dj.abs() < 1e-6, "case {i}: cost {dj} apart");
    }
    // the cost: integrator steps of one step of the gait
    let terrain = Terrain::from_toml_str(BOX).unwrap();
    let s = PlanSetup::new(
        ModelKind::FiveLink,
        terrain,
        1,
        0.1,
        JacobianMethod::Analytic,
    )
    .unwrap();
    let w = s.problem.model.walker.clone();
    let mut d = StepData::new(&w);
    let mut steps = |st: &Settings| {
        step(&w, &mut d, &s.gait.x, &s.gait.u, None, st).unwrap();
        d.stats.accepted + d.stats.rejected
    };
    let (loose, exact) = (
        steps(&slq_poincare(ModelKind::FiveLink)),
        steps(&Settings::default()),
    );
    println!("{loose} integrator steps at SLQ's tolerance, {exact} at the default");
    assert!(
        2 * loose < exact,
        "{loose} integrator steps at SLQ's tolerance, {exact} at the default"
    );
    assert_eq!(w.kind(), ModelKind::FiveLink);
}

#[test]
fn the_cgw_and_the_nip_plan_at_the_default_tolerance() {
    assert_eq!(slq_poincare(ModelKind::Cgw), Settings::default());
    assert_eq!(slq_poincare(ModelKind::Nip), Settings::default());
}
