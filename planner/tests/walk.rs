//! SLQ on the walkers: the CGW over a high-cost band (Fig 7.2, 7.3) and the 5-link.

use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{AnyWalker, ModelKind, Terrain};
use footfall_planner::foothold_problem::{foothold_problem, FootholdProblem, FootholdSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::{solve, SlqSolution, Status};

mod common;
use common::{objective, projected_gradient};

const BAND: &str = include_str!("../../deploy/terrains/cgw-cost-band.toml");
const BOX: &str = include_str!("../../deploy/terrains/box.toml");

fn problem(
    kind: ModelKind,
    text: &str,
    steps: usize,
    start_x: f64,
) -> (FootholdProblem, Gait, CostCloud) {
    let terrain = Terrain::from_toml_str(text).unwrap();
    let (w, gait): (AnyWalker, Gait) =
        starting_gait(kind, terrain.slope, &Settings::default()).unwrap();
    let w = w.on(terrain.clone());
    let cloud = CostCloud::from_terrain_in(
        &terrain,
        start_x - 1.0,
        start_x + 10.0,
        &DeriveParams::default(),
    );
    let s = FootholdSettings::for_model(kind, steps, start_x);
    (
        foothold_problem(w, &gait, &cloud, &s, JacobianMethod::Analytic).unwrap(),
        gait,
        cloud,
    )
}

fn plan(p: &mut FootholdProblem) -> SlqSolution {
    solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).unwrap()
}

#[test]
fn cgw_footholds_leave_the_high_cost_band_and_the_gait_returns() {
    let (mut p, gait, cloud) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let plan = plan(&mut p);
    assert_eq!(plan.status, Status::Converged, "{:?}", plan.log);
    assert!(plan.iterations() <= 20, "{} iterations", plan.iterations());
    // the nominal walk puts foothold 4 on the band's flank; the plan moves it off
    let before: f64 = p.nominal_footholds.iter().map(|&f| cloud.at(f)).sum();
    let after: f64 = plan.footholds.iter().map(|&f| cloud.at(f)).sum();
    assert!(cloud.at(p.nominal_footholds[3]) > 0.5);
    assert!(
        after < 0.5 * before,
        "terrain cost at the footholds {before} -> {after}"
    );
    // the last step regains the passive gait
    let last = plan.x.last().unwrap();
    for i in 1..4 {
        assert!(
            (last[i] - gait.x[i]).abs() < 0.02 * gait.x[i].abs().max(0.1),
            "x_N[{i}] = {} vs {}",
            last[i],
            gait.x[i]
        );
    }
}

#[test]
fn the_line_search_never_accepts_a_cost_increase() {
    let (mut p, _, _) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let plan = plan(&mut p);
    for w in plan.log.windows(2) {
        assert!(
            w[1].cost < w[0].cost,
            "cost rose from {} to {}",
            w[0].cost,
            w[1].cost
        );
    }
}

#[test]
fn the_same_inputs_give_bit_identical_plans() {
    let (mut p1, _, _) = problem(ModelKind::Cgw, BAND, 6, 0.0);
    let (mut p2, _, _) = problem(ModelKind::Cgw, BAND, 6, 0.0);
    let (a, b) = (plan(&mut p1), plan(&mut p2));
    assert_eq!(a.u, b.u);
    assert_eq!(a.x, b.x);
    assert_eq!(a.k_fb, b.k_fb);
    assert_eq!(a.cost.to_bits(), b.cost.to_bits());
}

#[test]
fn plans_respect_the_control_bounds() {
    let (mut p, _, _) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let plan = plan(&mut p);
    let b = p.options.bounds.clone().unwrap();
    for u in &plan.u {
        for j in 0..u.len() {
            assert!(
                u[j] >= b.lower[j] && u[j] <= b.upper[j],
                "control {j} = {} outside [{}, {}]",
                u[j],
                b.lower[j],
                b.upper[j]
            );
        }
    }
    // the plan is not trivially at the seed: it uses the controls
    assert!(plan.u.iter().any(|u| u.amax() > 0.1));
}

#[test]
fn an_unreachable_terrain_is_infeasible_not_a_panic() {
    // a gap wider than any step right after the start: the seed walks into it
    let text =
        "profile = [[-5.0, 0.0], [30.0, 0.0]]\nslope = 0.05235987755982989\ngaps = [[0.9, 3.5]]\n";
    let terrain = Terrain::from_toml_str(text).unwrap();
    let (w, gait) = starting_gait(ModelKind::Cgw, terrain.slope, &Settings::default()).unwrap();
    let cloud = CostCloud::from_terrain_in(&terrain, -1.0, 10.0, &DeriveParams::default());
    let s = FootholdSettings::for_model(ModelKind::Cgw, 5, 0.0);
    let mut p =
        foothold_problem(w.on(terrain), &gait, &cloud, &s, JacobianMethod::Analytic).unwrap();
    let plan = plan(&mut p);
    match &plan.status {
        Status::Infeasible(reason) => assert!(reason.contains("gap"), "{reason}"),
        s => panic!("expected Infeasible, got {s:?}"),
    }
}

#[test]
fn five_link_plans_over_flat_ground_and_a_box() {
    for (name, text) in [
        ("flat", include_str!("../../deploy/terrains/flat.toml")),
        ("box", BOX),
    ] {
        let (mut p, gait, _) = problem(ModelKind::FiveLink, text, 6, 0.0);
        let plan = plan(&mut p);
        // Over the box the terrain polynomials, refitted around the iterate, curve down at the
        // box's edges; through the 5-link's dynamics that makes H indefinite and μ grows by
        // orders of magnitude, so the solve takes small steps and may end at its iteration cap.
        if name == "flat" {
            assert_eq!(plan.status, Status::Converged, "{name}: {:?}", plan.log);
        } else {
            assert!(
                matches!(plan.status, Status::Converged | Status::MaxIterations),
                "{name}: {:?}",
                plan.log
            );
        }
        // the returned plan is what its controls do: its cost recomputed here by stepping the
        // model agrees with the solver's
        let seed = p.seed.clone();
        let seed_cost = objective(&mut p, &seed).unwrap();
        let plan_cost = objective(&mut p, &plan.u).unwrap();
        assert!(
            (plan_cost - plan.cost).abs() <= 1e-9 * plan.cost.abs().max(1.0),
            "{name}: recomputed {plan_cost} vs {}",
            plan.cost
        );
        assert!(plan_cost <= seed_cost, "{name}: {seed_cost} -> {plan_cost}");
        // On the box it is a plan, not the seed: the seed (the gait's controls) is not stationary
        // there, and the plan is, to first order (the projected gradient, by central differences
        // of the recomputed objective, at most a tenth of the seed's; an SLQ that returns its
        // seed has the seed's). On level ground, whose terrain cost is zero everywhere, the gait
        // is already the optimum of the tracking cost, and the plan stays stationary.
        let (g_seed, g_plan) = (
            projected_gradient(&mut p, &seed),
            projected_gradient(&mut p, &plan.u),
        );
        if name == "flat" {
            assert!(
                g_seed < 1e-4,
                "{name}: the gait is not stationary ({g_seed})"
            );
            assert!(
                g_plan < 1e-4,
                "{name}: the plan left the optimum ({g_plan})"
            );
        } else {
            assert!(
                g_seed > 1e-2,
                "{name}: the seed is already stationary ({g_seed})"
            );
            assert!(
                g_plan < 0.1 * g_seed,
                "{name}: projected gradient {g_seed} at the seed, {g_plan} at the plan"
            );
        }
        // it walks forward, and the heavily weighted last step (q_final 1e3 on the step
        // length) regains the gait's step to 1 %
        assert_eq!(plan.footholds.len(), 6);
        assert!(
            plan.footholds.windows(2).all(|w| w[1] > w[0]),
            "{:?}",
            plan.footholds
        );
        let last = plan.x.last().unwrap();
        assert!(
            (last[1] - gait.x[1]).abs() < 0.01 * gait.x[1],
            "{name}: last step {} vs the gait's {}",
            last[1],
            gait.x[1]
        );
        if name == "flat" {
            // nothing to avoid on level ground: the footholds stay the gait's, to within 1 cm
            for (a, b) in plan.footholds.iter().zip(&p.nominal_footholds) {
                assert!((a - b).abs() < 0.01, "flat: foothold {a} vs nominal {b}");
            }
        } else {
            // Over the box the gait's controls track far worse than on level ground; the plan
            // removes at least 98 % of the seed's cost. (With convex polynomials fixed around
            // the nominal footholds it removed 99.7 %; refitted around the iterate, of any
            // curvature, it stops at a local minimum with 98.9 %.)
            assert!(
                plan_cost < 0.02 * seed_cost,
                "box: cost {seed_cost} -> {plan_cost}"
            );
        }
    }
}

#[test]
fn step_length_limits_hold_as_section_constraints() {
    use footfall_planner::foothold_problem::StepLength;
    let (mut p, _, _) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let free = plan(&mut p);
    let longest = free.x.iter().skip(1).map(|x| x[1]).fold(0.0, f64::max);
    let limit = longest - 0.05;
    let cap = StepLength::AtMost(limit);
    let (mut p, _, _) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let plan = footfall_planner::solve_constrained(
        &mut p.model,
        &p.cost,
        &p.x0,
        &p.seed,
        &p.options,
        &[&cap],
    )
    .unwrap();
    for x in plan.x.iter().skip(1) {
        assert!(x[1] <= limit + 1e-6, "step {} > {limit}", x[1]);
    }
    assert!(plan.cost >= free.cost);
}

#[test]
fn a_warm_start_from_the_shifted_plan_converges_faster() {
    let (mut p, _, _) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let cold = plan(&mut p);
    p.cost.shift(None);
    let x1 = cold.x[1].clone();
    let seed = cold.shifted_controls();
    let warm = solve(&mut p.model, &p.cost, &x1, &seed, &p.options).unwrap();
    assert_eq!(warm.status, Status::Converged);
    assert!(
        warm.iterations() < cold.iterations(),
        "warm {} vs cold {}",
        warm.iterations(),
        cold.iterations()
    );
    // the replanned footholds agree with the tail of the first plan
    for (a, b) in warm
        .footholds
        .iter()
        .zip(cold.footholds.iter().skip(1))
        .take(8)
    {
        assert!((a - b).abs() < 0.02, "{a} vs {b}");
    }
}

#[test]
fn solve_warm_reuses_the_shifted_linearization_exactly() {
    let (mut p, _, _) = problem(ModelKind::Cgw, BAND, 10, 0.0);
    let cold = plan(&mut p);
    assert_eq!(cold.a.len(), 10);
    p.cost.shift(None);
    let plain = solve(
        &mut p.model,
        &p.cost,
        &cold.x[1],
        &cold.shifted_controls(),
        &p.options,
    )
    .unwrap();
    // iterating to the cold tolerances (no `warm_tol`), so that the reuse alone differs
    let exact = footfall_planner::SlqOptions {
        warm_tol: 0.0,
        ..p.options.clone()
    };
    let warm = footfall_planner::solve_warm(&mut p.model, &p.cost, &cold, &exact, &[]).unwrap();
    // The reuse, counted: the seed's rollout linearizes all N = 10 steps cold, and only the
    // new last step warm (the N-1 shifted steps take the previous plan's A, B).
    assert_eq!(cold.log[0].linearizations, 10);
    assert_eq!(plain.log[0].linearizations, 10);
    assert_eq!(warm.log[0].linearizations, 1, "{:?}", warm.log[0]);
    // after the first rollout both solve the same way
    for (a, b) in plain.log.iter().zip(&warm.log).skip(1) {
        assert_eq!(a.linearizations, b.linearizations);
    }
    // reusing A, B of the unchanged steps changes nothing but the time
    assert_eq!(plain.u, warm.u);
    assert_eq!(plain.x, warm.x);
    assert_eq!(plain.k_fb, warm.k_fb);
    assert_eq!(plain.log.len(), warm.log.len());
}
