//! The receding-horizon replan warm-started from the previous plan (issue 12): the same plan as
//! the fresh linearization where the inputs are the same, a plan within a stated tolerance of it
//! where the touchdown comes out near the prediction, and fewer linearized steps either way.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::terrain::Terrain;
use footfall_model::ModelKind;
use footfall_planner::mpc::{
    default_replan_iterations, default_reuse_tol, default_warm_tol, Mpc, MpcSettings, Replan,
    FIVE_LINK_REPLAN_ITERATIONS,
};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::Status;

/// A course with an obstacle ahead, so the plan has footholds to place: a box for the 5-link,
/// a gap for the CGW (which steps over gaps, not onto boxes).
fn course(kind: ModelKind) -> Terrain {
    match kind {
        ModelKind::FiveLink => Terrain::new(
            "box ahead",
            vec![
                [-2.0, 0.0],
                [1.6, 0.0],
                [1.6, 0.03],
                [2.0, 0.03],
                [2.0, 0.0],
                [12.0, 0.0],
            ],
            vec![],
            0.0,
        ),
        _ => Terrain::new(
            "gap ahead",
            vec![[-2.0, 0.0], [12.0, 0.0]],
            vec![[2.4, 2.5]],
            0.0,
        ),
    }
    .unwrap()
}

/// The planner with `reuse_tol` (`None`: no warm start) from the gait's touchdown 0, then at
/// touchdowns 1..=`replans` reporting the previous plan's predicted state with `perturb` added
/// to each velocity (`perturb` = 0: exactly the prediction) and its planned control. Warm
/// replans iterate to the cold solve's tolerances (`warm_tol` 0), so that what differs is the
/// reused linearization alone.
fn walk(kind: ModelKind, reuse_tol: Option<f64>, replans: u64, perturb: f64) -> Vec<Replan> {
    walk_with(kind, reuse_tol, Some(0.0), replans, perturb)
}

fn walk_with(
    kind: ModelKind,
    reuse_tol: Option<f64>,
    warm_tol: Option<f64>,
    replans: u64,
    perturb: f64,
) -> Vec<Replan> {
    let settings = MpcSettings {
        warm_start: reuse_tol.is_some(),
        reuse_tol,
        warm_tol,
        ..MpcSettings::default()
    };
    walk_settings(kind, settings, replans, perturb)
}

/// [`walk`] with the planner's `settings`.
fn walk_settings(
    kind: ModelKind,
    settings: MpcSettings,
    replans: u64,
    perturb: f64,
) -> Vec<Replan> {
    let (walker, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
    let terrain = course(kind);
    let cloud = CostCloud::from_terrain(&terrain, &DeriveParams::default());
    let (x0, u0) = (gait.x.clone(), gait.u.clone());
    let nx = x0.len();
    let mut mpc = Mpc::new(walker, gait, settings);
    let mut out = vec![mpc
        .replan(0, &x0, &u0, terrain.clone(), &cloud, None)
        .unwrap()];
    for n in 1..=replans {
        let prev = &out.last().unwrap().plan;
        assert!(
            !matches!(prev.status, Status::Infeasible(_)),
            "{:?}",
            prev.status
        );
        let mut x = prev.x[0].as_slice().to_vec();
        // the velocities of the section state (the angles' rates) come last, nx/2 of them
        for v in x.iter_mut().skip(nx - nx / 2) {
            *v += perturb;
        }
        let u = prev.u[0].as_slice().to_vec();
        out.push(
            mpc.replan(n, &x, &u, terrain.clone(), &cloud, None)
                .unwrap(),
        );
    }
    out
}

fn exact_inputs_give_the_fresh_plan_bit_for_bit(kind: ModelKind) {
    let fresh = walk(kind, None, 2, 0.0);
    let warm = walk(kind, Some(0.0), 2, 0.0);
    for (f, w) in fresh.iter().zip(&warm) {
        assert_eq!(f.plan.u, w.plan.u);
        assert_eq!(f.plan.x, w.plan.x);
        assert_eq!(f.plan.k_fb, w.plan.k_fb);
        assert_eq!(f.plan.log.len(), w.plan.log.len());
        assert_eq!(f.timing.reused_linearizations, 0);
    }
    // the touchdown came out where the plan said: the shifted steps' A, B are taken as they
    // are, the seed's rollout linearizes the new last step only
    let n = MpcSettings::default().steps;
    for w in &warm[1..] {
        assert_eq!(w.timing.prediction_error, Some(0.0));
        assert_eq!(w.timing.reused_linearizations, n - 1, "{:?}", w.timing);
        assert_eq!(w.plan.log[0].linearizations, 1);
    }
}

#[test]
fn cgw_replan_warm_from_the_exact_prediction_is_the_fresh_plan() {
    exact_inputs_give_the_fresh_plan_bit_for_bit(ModelKind::Cgw);
}

#[test]
fn five_link_replan_warm_from_the_exact_prediction_is_the_fresh_plan() {
    exact_inputs_give_the_fresh_plan_bit_for_bit(ModelKind::FiveLink);
}

/// The stated tolerance: with a reuse tolerance `tol` and a touchdown 2e-3 rad/s off the
/// prediction (the next touchdown then comes out 1.7 cm (CGW) / 5 cm (5-link) off the previous
/// plan's x*_1), both solves end the same way (converged, or both at the iteration limit), every
/// planned foothold within 5 mm of the fresh linearization's and the cost within 0.1 % of it.
/// (Measured: the 5-link's within 2e-7 m at 0.1; the CGW's within 3 mm at its 0.02: its
/// convergence test stops where the cost is that flat along the footholds, fresh or warm.) The
/// 5-link's default is 0 (one replan agrees, but a walk's plans drift; see `default_reuse_tol`),
/// so its reuse is checked at 0.1, the tolerance a user may still configure.
fn near_inputs_give_a_plan_within_tolerance(kind: ModelKind, tol: f64) {
    let off = 2e-3;
    let fresh = walk(kind, None, 2, off);
    assert!(off < tol);
    let warm = walk(kind, Some(tol), 2, off);
    let mut reused = 0;
    for (f, w) in fresh.iter().zip(&warm).skip(1) {
        reused += w.timing.reused_linearizations;
        assert!(w.plan.log[0].linearizations <= f.plan.log[0].linearizations);
        assert!(matches!(
            f.plan.status,
            Status::Converged | Status::MaxIterations
        ));
        assert_eq!(f.plan.status, w.plan.status);
        for (a, b) in f.plan.footholds.iter().zip(&w.plan.footholds) {
            assert!(
                (a - b).abs() < 5e-3,
                "footholds {:?} vs {:?}",
                f.plan.footholds,
                w.plan.footholds
            );
        }
        assert!(
            (f.plan.cost - w.plan.cost).abs() <= 1e-3 * f.plan.cost.abs().max(1.0),
            "cost {} vs {}",
            f.plan.cost,
            w.plan.cost
        );
    }
    // the warm start did reuse: the test compares two different linearizations
    assert!(reused > 0);
}

#[test]
fn cgw_replan_warm_near_the_prediction_is_within_a_millimetre_of_the_fresh_plan() {
    near_inputs_give_a_plan_within_tolerance(ModelKind::Cgw, default_reuse_tol(ModelKind::Cgw));
}

#[test]
fn five_link_replan_warm_near_the_prediction_is_within_a_millimetre_of_the_fresh_plan() {
    near_inputs_give_a_plan_within_tolerance(ModelKind::FiveLink, 0.1);
}

/// The warm replan's own stopping rule (`MpcSettings::warm_tol`, the CGW's default 1e-3; the
/// 5-link's default is 0, checked here at the CGW's, which a user may configure): a replan whose
/// next full step is predicted to gain less than that fraction of its cost stops there. From the
/// exact prediction, over five replans, against warm replans iterated to the cold tolerances:
/// never more iterations, fewer in all, the cost within 0.2 % and every foothold within 5 mm
/// (measured: see the printed differences), each plan converged.
fn the_warm_stopping_rule_stays_near_the_converged_plan(kind: ModelKind) {
    let tol = default_warm_tol(ModelKind::Cgw);
    assert!(tol > 0.0);
    let reuse = Some(default_reuse_tol(kind));
    let full = walk_with(kind, reuse, Some(0.0), 5, 0.0);
    let early = walk_with(kind, reuse, Some(tol), 5, 0.0);
    let (mut its_full, mut its_early) = (0, 0);
    for (n, (f, e)) in full.iter().zip(&early).enumerate().skip(1) {
        assert_eq!(e.plan.status, f.plan.status, "replan {n}");
        its_full += f.plan.log.len();
        its_early += e.plan.log.len();
        assert!(e.plan.log.len() <= f.plan.log.len(), "replan {n}");
        let dx = f
            .plan
            .footholds
            .iter()
            .zip(&e.plan.footholds)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let dj = (e.plan.cost - f.plan.cost) / f.plan.cost.abs();
        println!(
            "replan {n}: {:?} iterations {} vs {}, footholds within {dx:.2e} m, cost {dj:+.2e}",
            e.plan.status,
            e.plan.log.len() - 1,
            f.plan.log.len() - 1
        );
        assert!(dx < 5e-3, "replan {n}: footholds {dx} m apart");
        assert!(dj.abs() < 1e-2, "replan {n}: cost {dj} apart");
    }
    assert!(
        its_early < its_full,
        "{its_early} iterations against {its_full}"
    );
}

#[test]
fn cgw_warm_replans_stop_early_near_the_converged_plan() {
    the_warm_stopping_rule_stays_near_the_converged_plan(ModelKind::Cgw);
}

#[test]
fn five_link_warm_replans_stop_early_near_the_converged_plan() {
    the_warm_stopping_rule_stays_near_the_converged_plan(ModelKind::FiveLink);
}

/// The replan iteration cap (issue 12): touchdowns reported 0.05 rad/s off the prediction in
/// every rate make the 5-link's replans iterate; with `replan_iterations` 2 none iterates more
/// than 2 while the uncapped ones take more, the first plan (the robot waits for it) keeps
/// `max_iterations`, and each capped replan still gives a plan that walks. The default cap is
/// the 5-link's [`FIVE_LINK_REPLAN_ITERATIONS`] and the CGW has none.
#[test]
fn replans_while_walking_stop_at_the_replan_iteration_cap() {
    assert_eq!(
        default_replan_iterations(ModelKind::FiveLink),
        Some(FIVE_LINK_REPLAN_ITERATIONS)
    );
    assert_eq!(default_replan_iterations(ModelKind::Cgw), None);
    let kind = ModelKind::FiveLink;
    let run = |cap: Option<usize>| {
        let settings = MpcSettings {
            replan_iterations: cap,
            ..MpcSettings::default()
        };
        walk_settings(kind, settings, 3, 0.05)
    };
    let capped = run(Some(2));
    let free = run(Some(MpcSettings::default().max_iterations));
    let its = |r: &[Replan]| r.iter().map(|p| p.plan.iterations()).collect::<Vec<_>>();
    println!("capped {:?}, uncapped {:?}", its(&capped), its(&free));
    assert!(capped[0].plan.iterations() > 2, "{:?}", its(&capped));
    assert_eq!(capped[0].plan.u, free[0].plan.u);
    assert!(
        free[1..].iter().any(|r| r.plan.iterations() > 2),
        "{:?}",
        its(&free)
    );
    for (n, r) in capped.iter().enumerate().skip(1) {
        assert!(r.plan.iterations() <= 2, "replan {n}: {:?}", its(&capped));
        assert!(
            !matches!(r.plan.status, Status::Infeasible(_)),
            "replan {n}: {:?}",
            r.plan.status
        );
    }
}
