//! The report of a solved plan, and the setup `footfall plan` makes (`PlanSetup::new`).

use footfall_model::poincare::JacobianMethod;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::plan_report::{plan_report, seed_energies, PlanSetup};
use footfall_planner::{solve, SlqOptions};

const BAND: &str = include_str!("../../deploy/terrains/cgw-cost-band.toml");
const BOX: &str = include_str!("../../deploy/terrains/box.toml");

fn setup(kind: ModelKind, text: &str, steps: usize) -> PlanSetup {
    let terrain = Terrain::from_toml_str(text).unwrap();
    PlanSetup::new(kind, terrain, steps, 0.0, JacobianMethod::Analytic).unwrap()
}

#[test]
fn seed_energies_are_the_iteration_zero_rollout() {
    let mut s = setup(ModelKind::Cgw, BAND, 4);
    let e0 = seed_energies(&mut s.problem);
    let p = &mut s.problem;
    let opts = SlqOptions {
        max_iterations: 0,
        ..p.options.clone()
    };
    let plan0 = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &opts).unwrap();
    assert_eq!(e0, plan0.energy);
    let plan = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).unwrap();
    let r = plan_report(&s, &plan, e0, "band");
    assert_eq!(r.status, "converged");
    assert_eq!(r.status_reason, None);
    assert_eq!(r.footholds_x.len(), 4);
    assert_eq!(r.energy_deviation_j.len(), 4);
    assert_eq!(r.iteration_footholds.len(), r.iterations + 1);
    assert_eq!(r.iteration_log.len(), r.iterations + 1);
}

#[test]
fn tiny_edge_tails_do_not_break_the_fits() {
    // 10 five-link steps over the box: nominal footholds 3.26 m and 3.62 m see only the
    // ~1e-12 tails of the box's edge cost; the setup (whose fits used to fail here) succeeds,
    // on a cloud that has such tails
    let s = setup(ModelKind::FiveLink, BOX, 10);
    assert!(s.cloud.points.iter().any(|p| p[1] > 0.0 && p[1] < 1e-9));
    assert_eq!(s.problem.cost.terrain.len(), 10);
}
