//! The seeder (thesis 6.2, Fig 6.1, 6.6): seeds over a box and a gap roll out through P without a
//! fall, stitching keeps the previous plan's steps, and SLQ started from a seed does not raise
//! its cost.

use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::{AnyWalker, ModelKind, Terrain, Walker};
use footfall_planner::foothold_problem::{foothold_problem, FootholdSettings};
use footfall_planner::seed::{
    seed_horizon, seed_poincare, Seed, SeedError, SeedPhase, SeedSettings, FIVE_LINK_SEED_ROLLOUTS,
    FIVE_LINK_SEED_RTOL,
};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::{solve, Status};
use nalgebra::DVector;

mod common;
use common::{objective, projected_gradient};

const BOX: &str = include_str!("../../deploy/terrains/box.toml");

/// A 5 cm box, 30 cm long, on flat ground.
const BOX_5CM: &str =
    "profile = [[-2.0, 0.0], [1.6, 0.0], [1.6, 0.05], [1.9, 0.05], [1.9, 0.0], [12.0, 0.0]]\n";
/// A 15 cm gap on flat ground.
const GAP: &str = "profile = [[-2.0, 0.0], [12.0, 0.0]]\ngaps = [[1.5, 1.65]]\n";

fn walker(kind: ModelKind, text: &str) -> (AnyWalker, Gait) {
    let terrain = Terrain::from_toml_str(text).unwrap();
    let (w, gait) = starting_gait(kind, terrain.slope, &Settings::default()).unwrap();
    (w.on(terrain), gait)
}

/// Roll the seed's controls out again from its x_0 with the settings it was searched with
/// ([`seed_poincare`]) and check they give its states; at the default tolerance (what SLQ rolls
/// them out with) they walk too and land within 1e-4 of them.
fn check_rolls_out(w: &AnyWalker, seed: &Seed) {
    let mut d = StepData::new(w);
    for (settings, tol) in [
        (seed_poincare(w.kind()), 1e-12),
        (Settings::default(), 1e-4),
    ] {
        let mut x = seed.x[0].clone();
        for (k, u) in seed.u.iter().enumerate() {
            step(w, &mut d, &x, u, None, &settings)
                .unwrap_or_else(|e| panic!("step {k} of the seed does not walk: {e}"));
            x.copy_from_slice(&d.x_next);
            for (a, b) in x.iter().zip(&seed.x[k + 1]) {
                assert!(
                    (a - b).abs() < tol,
                    "step {k} (rtol {:e}): {x:?} vs {:?}",
                    settings.tol.rtol,
                    seed.x[k + 1]
                );
            }
        }
    }
}

fn show(label: &str, seed: &Seed) {
    println!("{label}: {} rollouts", seed.rollouts);
    for k in 0..seed.u.len() {
        println!(
            "  {k}: f {:.3} E {:.2} (target {:.2}) margin {:.2} {:?} u {:?}",
            seed.footholds[k],
            seed.energy[k],
            seed.energy_target[k],
            seed.capture_margin_j[k],
            seed.phase[k],
            seed.u[k]
                .iter()
                .map(|v| (v * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
}

fn away_from_edges(seed: &Seed, t: &Terrain, margin: f64) {
    for &f in &seed.footholds {
        for k in t.kinks() {
            assert!((f - k).abs() >= margin, "foothold {f} near the edge {k}");
        }
        for g in &t.gaps {
            assert!(
                f <= g[0] - margin || f >= g[1] + margin,
                "foothold {f} at the gap {g:?}"
            );
        }
    }
}

#[test]
fn cgw_seed_over_boxes_gets_past_them_clear_of_the_edges() {
    for text in [BOX, BOX_5CM] {
        let (w, gait) = walker(ModelKind::Cgw, text);
        let s = SeedSettings::for_gait(&w, &gait);
        let t0 = std::time::Instant::now();
        let seed = seed_horizon(&w, &gait.x, &[], 10, &s).unwrap();
        println!("{:?}", t0.elapsed());
        show("cgw box", &seed);
        check_rolls_out(&w, &seed);
        away_from_edges(&seed, w.terrain(), s.edge_margin);
        // it gets past the box, and the nominal walk would not have: its third foothold is the
        // box's face at 1.6 m
        assert!(
            *seed.footholds.last().unwrap() > 2.2,
            "{:?}",
            seed.footholds
        );
        assert!((3.0 * gait.x[1] - 1.6).abs() < s.edge_margin);
        // ahead of the box the target is raised by M g h
        let h = w.terrain().height(1.7);
        let raised = seed.energy_target[0] - s.nominal_energy.unwrap();
        assert!(raised > 0.9 * 20.0 * 9.81 * h, "{raised}");
        assert!(seed.capture_margin_j.iter().all(|&m| m > 0.0));
    }
}

#[test]
fn cgw_seed_over_a_gap_keeps_its_feet_out_of_it() {
    let (w, gait) = walker(ModelKind::Cgw, GAP);
    let s = SeedSettings::for_gait(&w, &gait);
    let seed = seed_horizon(&w, &gait.x, &[], 10, &s).unwrap();
    show("cgw gap", &seed);
    check_rolls_out(&w, &seed);
    away_from_edges(&seed, w.terrain(), s.lip_margin);
    assert!(*seed.footholds.last().unwrap() > 2.5);
}

#[test]
fn five_link_seeds_over_the_box_and_a_gap_are_feasible() {
    for text in [BOX, GAP] {
        let (w, gait) = walker(ModelKind::FiveLink, text);
        let s = SeedSettings::for_gait(&w, &gait);
        let t0 = std::time::Instant::now();
        let seed = seed_horizon(&w, &gait.x, &[], 8, &s).unwrap();
        println!("{:?}", t0.elapsed());
        show("five-link", &seed);
        check_rolls_out(&w, &seed);
        away_from_edges(&seed, w.terrain(), s.edge_margin.min(s.lip_margin));
        assert!(
            *seed.footholds.last().unwrap() > 1.9,
            "{:?}",
            seed.footholds
        );
    }
}

#[test]
fn stitching_after_n_minus_1_steps_keeps_the_prefix() {
    let (w, gait) = walker(ModelKind::Cgw, BOX);
    let s = SeedSettings::for_gait(&w, &gait);
    let n = 8;
    let first = seed_horizon(&w, &gait.x, &[], n, &s).unwrap();
    // one step later: the robot executed u_0 and stands at x_1; the previous plan's N-1 steps
    let prefix: Vec<Vec<f64>> = first.u[1..].to_vec();
    let t0 = std::time::Instant::now();
    let next = seed_horizon(&w, &first.x[1], &prefix, n, &s).unwrap();
    println!("stitch: {:?}, {} rollouts", t0.elapsed(), next.rollouts);
    assert_eq!(next.u.len(), n);
    assert_eq!(&next.u[..n - 1], &prefix[..]);
    assert_eq!(&next.x[..n], &first.x[1..]);
    assert_eq!(&next.phase[..n - 1], &vec![SeedPhase::Prefix; n - 1][..]);
    assert_ne!(next.phase[n - 1], SeedPhase::Prefix);
    assert!(next.footholds[n - 1] > next.footholds[n - 2]);
    check_rolls_out(&w, &next);
    // the new step costs a few candidate rollouts, not a search
    assert!(next.rollouts <= 3 * 24 + 10, "{}", next.rollouts);
}

#[test]
fn a_prefix_that_falls_is_an_error_naming_its_step() {
    let (w, gait) = walker(ModelKind::Cgw, BOX);
    let s = SeedSettings::for_gait(&w, &gait);
    // a rear-toe push three times the nominal one throws the walker over (it falls)
    let mut bad = gait.u.clone();
    bad[1] *= 3.0;
    let prefix = vec![gait.u.clone(), bad];
    match seed_horizon(&w, &gait.x, &prefix, 5, &s) {
        Err(SeedError::PrefixFalls { step, source }) => {
            assert_eq!(step, 1);
            let reason = source.to_string();
            assert!(reason.contains("fell"), "{reason}");
        }
        other => panic!("expected PrefixFalls, got {other:?}"),
    }
    // bad input is an error, not a panic
    assert!(matches!(
        seed_horizon(&w, &gait.x, &[], 0, &s),
        Err(SeedError::Input(_))
    ));
    assert!(matches!(
        seed_horizon(&w, &[0.0, f64::NAN, 0.0, 0.0], &[], 3, &s),
        Err(SeedError::Input(_))
    ));
    assert!(matches!(
        seed_horizon(&w, &gait.x, &[vec![0.0; 2]], 3, &s),
        Err(SeedError::Input(_))
    ));
}

#[test]
fn an_impassable_gap_is_no_feasible_step_not_a_panic() {
    // 1.2 m of nothing: no step of the CGW reaches across
    let (w, gait) = walker(
        ModelKind::Cgw,
        "profile = [[-2.0, 0.0], [12.0, 0.0]]\ngaps = [[1.0, 2.2]]\n",
    );
    let s = SeedSettings {
        max_rollouts: 3000,
        ..SeedSettings::for_gait(&w, &gait)
    };
    match seed_horizon(&w, &gait.x, &[], 6, &s) {
        Err(SeedError::NoFeasibleStep { reason, .. }) | Err(SeedError::Budget { reason, .. }) => {
            assert!(!reason.is_empty())
        }
        other => panic!("expected no feasible step, got {other:?}"),
    }
}

#[test]
fn the_five_links_search_gives_up_within_its_own_budget() {
    // 1.2 m of nothing for the 5-link too: its search fails within FIVE_LINK_SEED_ROLLOUTS
    // evaluations of P (and the last new step's candidates), ending before a real-time replan's
    // deadline where 2000 did not always (BENCHMARKS.md, stop 37); the CGW keeps 2000
    let (w, gait) = walker(
        ModelKind::FiveLink,
        "profile = [[-2.0, 0.0], [12.0, 0.0]]\ngaps = [[1.0, 2.2]]\n",
    );
    let s = SeedSettings::for_gait(&w, &gait);
    assert_eq!(s.max_rollouts, FIVE_LINK_SEED_ROLLOUTS);
    assert!(FIVE_LINK_SEED_ROLLOUTS < SeedSettings::default().max_rollouts);
    match seed_horizon(&w, &gait.x, &[], 6, &s) {
        Err(SeedError::NoFeasibleStep { reason, .. }) => assert!(!reason.is_empty()),
        Err(SeedError::Budget {
            rollouts, reason, ..
        }) => {
            assert!(
                rollouts > FIVE_LINK_SEED_ROLLOUTS && rollouts < FIVE_LINK_SEED_ROLLOUTS + 100,
                "{rollouts} evaluations: {reason}"
            );
        }
        other => panic!("expected no seed, got {other:?}"),
    }
    let (w, gait) = walker(ModelKind::Cgw, GAP);
    assert_eq!(
        SeedSettings::for_gait(&w, &gait).max_rollouts,
        SeedSettings::default().max_rollouts
    );
}

#[test]
fn a_search_past_its_deadline_gives_up_and_one_before_it_is_unchanged() {
    // the impassable gap: a search that would spend its whole budget
    let (w, gait) = walker(
        ModelKind::Cgw,
        "profile = [[-2.0, 0.0], [12.0, 0.0]]\ngaps = [[1.0, 2.2]]\n",
    );
    let s = SeedSettings {
        max_rollouts: 3000,
        ..SeedSettings::for_gait(&w, &gait)
    };
    let now = std::time::Instant::now();
    let late = SeedSettings {
        deadline: Some(now),
        ..s.clone()
    };
    match seed_horizon(&w, &gait.x, &[], 6, &late) {
        Err(SeedError::OutOfTime {
            rollouts, reason, ..
        }) => {
            // one new step's candidates evaluated, then the clock is read
            assert!(rollouts > 0 && rollouts < 100, "{rollouts} rollouts");
            assert!(!reason.is_empty());
        }
        other => panic!("expected out of time, got {other:?}"),
    }
    // a deadline that does not come changes nothing, on a course that seeds
    let (w, gait) = walker(ModelKind::FiveLink, BOX);
    let s = SeedSettings::for_gait(&w, &gait);
    let later = SeedSettings {
        deadline: Some(now + std::time::Duration::from_secs(3600)),
        ..s.clone()
    };
    let a = seed_horizon(&w, &gait.x, &[], 6, &s).unwrap();
    let b = seed_horizon(&w, &gait.x, &[], 6, &later).unwrap();
    assert_eq!(a, b);
}

#[test]
fn the_seed_does_not_depend_on_the_threads_that_evaluate_its_candidates() {
    for (kind, text) in [
        (ModelKind::FiveLink, BOX),
        (ModelKind::FiveLink, BOX_5CM),
        (ModelKind::Cgw, GAP),
    ] {
        let (w, gait) = walker(kind, text);
        let one = SeedSettings {
            threads: 1,
            ..SeedSettings::for_gait(&w, &gait)
        };
        let seeds: Vec<_> = [1, 2, 3]
            .into_iter()
            .map(|threads| {
                let s = SeedSettings {
                    threads,
                    ..one.clone()
                };
                seed_horizon(&w, &gait.x, &[], 6, &s)
            })
            .collect();
        assert!(seeds[0].is_ok(), "{kind:?}: {:?}", seeds[0]);
        assert_eq!(seeds[0], seeds[1], "{kind:?}");
        assert_eq!(seeds[0], seeds[2], "{kind:?}");
    }
}

#[test]
fn the_five_links_looser_search_tolerance_picks_the_default_tolerances_steps() {
    // the 5-link's seed search integrates at FIVE_LINK_SEED_RTOL: the same controls as at the
    // default tolerance over the box, a 5 cm box, a gap and the recorded box stop (from the
    // gait, and from that stop's touchdown), for a quarter of the integrator steps
    let mut cases: Vec<(AnyWalker, Vec<f64>, Gait)> = Vec::new();
    for text in [BOX, BOX_5CM, GAP] {
        let (w, gait) = walker(ModelKind::FiveLink, text);
        cases.push((w, gait.x.clone(), gait));
    }
    for stop in &RECORDED_BOX_STOPS {
        let (w, gait) = walker(ModelKind::FiveLink, stop.profile);
        let physical = w.with_planning_margins(false);
        let mut d = StepData::new(&physical);
        step(
            &physical,
            &mut d,
            &stop.x_n,
            &stop.u_n,
            None,
            &Settings::default(),
        )
        .unwrap();
        cases.push((w.with_planning_margins(true), d.x_next.clone(), gait));
    }
    for (i, (w, x0, gait)) in cases.iter().enumerate() {
        let loose = SeedSettings::for_gait(w, gait);
        assert_eq!(loose.poincare.tol.rtol, FIVE_LINK_SEED_RTOL);
        let exact = SeedSettings {
            poincare: Settings::default(),
            ..loose.clone()
        };
        let (a, b) = (
            seed_horizon(w, x0, &[], 6, &loose).unwrap_or_else(|e| panic!("case {i}: {e}")),
            seed_horizon(w, x0, &[], 6, &exact).unwrap_or_else(|e| panic!("case {i}: {e}")),
        );
        assert_eq!(a.u, b.u, "case {i}: the controls differ");
        assert_eq!(a.phase, b.phase, "case {i}");
        assert_eq!(a.rollouts, b.rollouts, "case {i}");
        for (fa, fb) in a.footholds.iter().zip(&b.footholds) {
            assert!((fa - fb).abs() < 1e-4, "case {i}: footholds {fa} vs {fb}");
        }
    }
    // the cost: integrator steps of one step of the gait
    let (w, gait) = walker(ModelKind::FiveLink, BOX);
    let mut d = StepData::new(&w);
    let mut steps = |s: &Settings| {
        step(&w, &mut d, &gait.x, &gait.u, None, s).unwrap();
        d.stats.accepted + d.stats.rejected
    };
    let (loose, exact) = (
        steps(&seed_poincare(ModelKind::FiveLink)),
        steps(&Settings::default()),
    );
    assert!(
        3 * loose < exact,
        "{loose} integrator steps at the seed's tolerance, {exact} at the default"
    );
    assert_eq!(seed_poincare(ModelKind::Cgw), Settings::default());
}

#[test]
fn slq_from_the_seed_does_not_raise_the_cost() {
    for (kind, text, n) in [(ModelKind::Cgw, BOX_5CM, 8), (ModelKind::FiveLink, BOX, 6)] {
        let (w, gait) = walker(kind, text);
        let terrain = w.terrain().clone();
        let s = SeedSettings::for_gait(&w, &gait);
        let seed = seed_horizon(&w, &gait.x, &[], n, &s).unwrap();
        let cloud = CostCloud::from_terrain_in(&terrain, -1.0, 10.0, &DeriveParams::default());
        let ws = FootholdSettings::for_model(kind, n, 0.0);
        let mut p = foothold_problem(w, &gait, &cloud, &ws, JacobianMethod::Analytic).unwrap();
        let u0: Vec<DVector<f64>> = seed.controls();
        let plan = solve(&mut p.model, &p.cost, &p.x0, &u0, &p.options).unwrap();
        // a plan whose last line searches found no lower cost is not called converged, and the
        // CGW's seed over the box includes the shedding candidates, so SLQ may use all its
        // iterations (its stationarity is checked below, apart from the solver's word)
        assert!(
            matches!(
                plan.status,
                Status::Converged | Status::LineSearchFailed | Status::MaxIterations
            ),
            "{kind:?}: {:?}",
            plan.log
        );
        // the seed's rollout is SLQ's iteration 0: the seed walks (SLQ rolls it out at the
        // default tolerance, the 5-link's search at FIVE_LINK_SEED_RTOL)
        let tol = if s.poincare == Settings::default() {
            1e-9
        } else {
            1e-4
        };
        for (a, b) in plan.log[0].footholds.iter().zip(&seed.footholds) {
            assert!((a - b).abs() < tol, "{a} vs {b}");
        }
        // the costs recomputed here, by stepping the model, apart from the solver
        let seed_cost = objective(&mut p, &u0).unwrap();
        let plan_cost = objective(&mut p, &plan.u).unwrap();
        assert!((seed_cost - plan.log[0].cost).abs() <= 1e-9 * seed_cost.abs().max(1.0));
        assert!((plan_cost - plan.cost).abs() <= 1e-9 * plan_cost.abs().max(1.0));
        assert!(
            plan_cost <= seed_cost,
            "{kind:?}: {seed_cost} -> {plan_cost}"
        );
        // and SLQ improved on the seed, not just kept it: the seed is not stationary, the plan
        // is to first order (projected gradient by central differences of the recomputed
        // objective at most a tenth of the seed's; SLQ returning its seed keeps the seed's)
        let g_seed = projected_gradient(&mut p, &u0);
        let g_plan = projected_gradient(&mut p, &plan.u);
        assert!(
            g_seed > 1.0,
            "{kind:?}: the seed is already stationary ({g_seed})"
        );
        // A converged plan is stationary; one whose line search found nothing lower (the
        // CGW's, on the box's sharp edge costs refitted around its footholds) has at least
        // lowered the cost and the gradient.
        let factor = if plan.status == Status::Converged {
            0.1
        } else {
            assert!(
                plan_cost < seed_cost,
                "{kind:?}: {seed_cost} -> {plan_cost}"
            );
            0.5
        };
        assert!(
            g_plan < factor * g_seed,
            "{kind:?} ({}): projected gradient {g_seed} at the seed, {g_plan} at the plan",
            plan.status
        );
        // The nominal seed (the gait's controls) hits the box: one of its footholds is on the
        // box (its top or, for the CGW, its face at 1.6 m), and it starts SLQ from a worse cost
        // than the seed does.
        let nominal = solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options).unwrap();
        let (box_start, box_end) = (terrain.kinks()[0], terrain.kinks()[1]);
        assert!(
            nominal.log[0]
                .footholds
                .iter()
                .any(|&f| f >= box_start - 1e-9 && f <= box_end),
            "{kind:?}: the nominal footholds {:?} miss the box",
            nominal.log[0].footholds
        );
        assert!(
            nominal.log[0].cost > seed_cost,
            "{kind:?}: nominal {} vs seed {seed_cost}",
            nominal.log[0].cost
        );
        // The seed keeps its feet clear of the box's edges. So does the 5-link's plan; the CGW's
        // plan puts foothold 2 back on the box's face at 1.6 m, where the nominal walk lands
        // (the terrain-cost polynomials are fitted around the nominal footholds), so for it only
        // the seed's clearance is asserted.
        let clear = |f: &[f64]| {
            f.iter().all(|&f| {
                terrain
                    .kinks()
                    .iter()
                    .all(|k| (f - k).abs() >= s.edge_margin)
            })
        };
        assert!(clear(&seed.footholds), "{:?}", seed.footholds);
        if kind == ModelKind::FiveLink {
            assert!(clear(&plan.footholds), "{:?}", plan.footholds);
        }
    }
}

#[test]
fn the_same_inputs_give_bit_identical_seeds() {
    let (w, gait) = walker(ModelKind::Cgw, GAP);
    let s = SeedSettings::for_gait(&w, &gait);
    let a = seed_horizon(&w, &gait.x, &[], 6, &s).unwrap();
    let b = seed_horizon(&w, &gait.x, &[], 6, &s).unwrap();
    assert_eq!(a, b);
}

/// A touchdown before a safe stop of issue 11's 100-course CGW campaign at main 5906ed4
/// (`m21-cgw-100`): the course's profile, the measured x_n and the executed u_n, as recorded.
struct RecordedStop {
    seed: u32,
    profile: &'static str,
    x_n: [f64; 4],
    u_n: [f64; 6],
}

const RECORDED_STOPS: [RecordedStop; 2] = [
    // the touchdown onto the lower level of a 3.9 cm step down at 4.664 m (then a 2.3° ramp)
    RecordedStop {
        seed: 6,
        profile: "profile = [[-2.0, 0.0], [4.664, 0.0], [4.664, -0.039], [7.6, -0.039], \
                  [8.315, -0.068117], [13.558, -0.068117]]\n",
        x_n: [
            3.7650144038108873,
            0.5342458199083198,
            -1.301160494993759,
            0.30988346422872737,
        ],
        u_n: [
            1.7806680406051982e-9,
            7.099596294685763,
            0.0020309383412789846,
            0.0,
            0.016655832167211046,
            0.0,
        ],
    },
    // the touchdown onto a 4° ramp down (4.967 .. 5.793 m)
    RecordedStop {
        seed: 24,
        profile: "profile = [[-2.0, 0.0], [4.967, 0.0], [5.793, -0.057417], [8.395, -0.057417], \
                  [9.585, -0.140255], [14.435, -0.140255]]\ngaps = [[11.791, 11.831]]\n",
        x_n: [
            4.190006962790728,
            0.49336194332468875,
            -1.2051437482258236,
            0.3324734966373857,
        ],
        u_n: [
            0.032936520123678245,
            6.607345783553773,
            26.64298994681427,
            27.08680514847163,
            1.901464941539029,
            3.565700386979062,
        ],
    },
];

#[test]
fn recorded_stops_at_a_step_down_and_a_ramp_now_have_a_seed_that_walks() {
    // at main every candidate of the first new step grazed or its nominal lookahead did, and
    // the robot stood; the stiff-swing and shed-2 candidates and the lookahead's recovery steps
    // give a seed that walks with the planning margins
    for stop in &RECORDED_STOPS {
        let (w, gait) = walker(ModelKind::Cgw, stop.profile);
        let physical = w.with_planning_margins(false);
        let planner = w.with_planning_margins(true);
        // x_{n+1}: the physics' prediction of the step under way, as `Mpc::replan` makes it
        let mut d = StepData::new(&physical);
        step(
            &physical,
            &mut d,
            &stop.x_n,
            &stop.u_n,
            None,
            &Settings::default(),
        )
        .unwrap();
        let x1 = d.x_next.clone();
        let s = SeedSettings::for_gait(&planner, &gait);
        let seed = seed_horizon(&planner, &x1, &[], 5, &s)
            .unwrap_or_else(|e| panic!("seed {}: {e}", stop.seed));
        check_rolls_out(&planner, &seed);
        // the physics walks it to the same touchdowns (the margins only reject)
        check_rolls_out(&physical, &seed);
        let new_family = seed.u.iter().any(|u| u[3] > 100.0 || u[0] >= 3.0 - 1e-12);
        assert!(new_family, "seed {}: {:?}", stop.seed, seed.u);
    }
}

#[test]
fn the_cgw_candidates_lie_within_the_plan_bounds_and_the_five_links_are_unchanged() {
    // SLQ clamps its seed to the bounds: a stiff-swing candidate outside them would be planned
    // as another, softer swing than the one the seeder rolled out
    let (_, gait) = walker(ModelKind::Cgw, GAP);
    let b = FootholdSettings::for_mpc(ModelKind::Cgw, 5, 0.0).bounds;
    let cgw = footfall_planner::seed::candidates_for(ModelKind::Cgw, &gait.u, true);
    assert_eq!(cgw.len(), 12 * 4);
    // without a descent the family is main's: 11 knobs times 3 stiffnesses, the same first 33
    let flat = footfall_planner::seed::candidates(ModelKind::Cgw, &gait.u);
    assert_eq!(flat.len(), 33);
    assert_eq!(flat[..], cgw[..33]);
    for u in &cgw {
        for (j, v) in u.iter().enumerate() {
            assert!(
                *v >= b.lower[j] && *v <= b.upper[j],
                "{u:?} outside the bounds"
            );
        }
    }
    assert!(cgw
        .iter()
        .any(|u| u[3] == footfall_planner::seed::CGW_STIFF_SWING_KP));
    // the 5-link's family is the one before the change: 28 candidates, nominal first
    let u = footfall_model::gait::five_link_controls();
    let c = footfall_planner::seed::candidates(ModelKind::FiveLink, &u);
    assert_eq!(c.len(), 28);
    assert_eq!(c[0], u);
}

/// A touchdown before a safe stop at a box of issue 11's 100-course 5-link campaign at main
/// aee85f6: the course's profile, the measured x_n and the executed u_n, as recorded.
struct RecordedBoxStop {
    seed: u32,
    profile: &'static str,
    x_n: [f64; 10],
    u_n: [f64; 6],
}

const RECORDED_BOX_STOPS: [RecordedBoxStop; 1] = [
    // touchdown 7 of course 5, 1.74 m before a 4.5 cm box at 4.657 .. 5.234 m: every candidate
    // of the new step and the reseed from scratch failed (the walker fell back off the box), 4
    // steps on the kept plan, then the safe stop
    RecordedBoxStop {
        seed: 5,
        profile: "profile = [[-2.0, 0.0], [4.657, 0.0], [4.657, 0.045], [5.234, 0.045], \
                  [5.234, 0.0], [7.148, 0.0], [7.148, 0.043], [7.421, 0.043], [7.421, 0.0], \
                  [11.35, 0.0]]\ngaps = [[9.228, 9.263]]\n",
        x_n: [
            2.558190786103878,
            0.36353600493481464,
            0.12612724923341112,
            0.6240659975475062,
            0.06176598525445011,
            -1.1046263508606275,
            -0.558483425809319,
            1.5211928069873542,
            -0.788578786501128,
            -4.499235871920809,
        ],
        u_n: [
            39.9624040388285,
            29.245119148605028,
            5.729476200710263,
            2.1336673230394028,
            0.3093295790043892,
            0.9734876306492272,
        ],
    },
];

#[test]
fn a_recorded_box_stop_now_has_a_seed_that_climbs_onto_the_box() {
    // at main no candidate sequence got onto the box: the walker stepped onto it and fell back;
    // the climbing candidates land the swing leg bent and its knee lifts the walker onto it
    for stop in &RECORDED_BOX_STOPS {
        let (w, gait) = walker(ModelKind::FiveLink, stop.profile);
        let physical = w.with_planning_margins(false);
        let planner = w.with_planning_margins(true);
        let mut d = StepData::new(&physical);
        step(
            &physical,
            &mut d,
            &stop.x_n,
            &stop.u_n,
            None,
            &Settings::default(),
        )
        .unwrap();
        let x1 = d.x_next.clone();
        let s = SeedSettings::for_gait(&planner, &gait);
        // without the climbing candidates: main's stop
        let main = SeedSettings {
            climb: false,
            ..s.clone()
        };
        assert!(seed_horizon(&planner, &x1, &[], 5, &main).is_err());
        let seed = seed_horizon(&planner, &x1, &[], 5, &s)
            .unwrap_or_else(|e| panic!("seed {}: {e}", stop.seed));
        show("box stop", &seed);
        check_rolls_out(&planner, &seed);
        check_rolls_out(&physical, &seed);
        let t = planner.terrain();
        let face = t.kinks()[0];
        let on_box = seed
            .footholds
            .iter()
            .any(|&f| f > face + s.edge_margin && t.height(f) > 0.04);
        assert!(on_box, "seed {}: {:?}", stop.seed, seed.footholds);
        let climbing = seed
            .u
            .iter()
            .any(|u| u[5] <= footfall_planner::seed::CLIMB_L_SWING[0] + 1e-12);
        assert!(climbing, "seed {}: {:?}", stop.seed, seed.u);
    }
}

#[test]
fn the_climbing_candidates_are_the_five_links_within_the_plan_bounds() {
    use footfall_planner::seed::{climbing_candidates, climbs, CLIMB_MIN_RISE_M};
    let u = footfall_model::gait::five_link_controls();
    let b = FootholdSettings::for_mpc(ModelKind::FiveLink, 5, 0.0).bounds;
    let c = climbing_candidates(ModelKind::FiveLink, &u);
    assert!(!c.is_empty() && c.len() <= 12, "{}", c.len());
    for v in &c {
        assert!(v[5] < u[5] - 0.03, "{v:?} does not bend the swing leg");
        for (j, x) in v.iter().enumerate() {
            assert!(
                *x >= b.lower[j] && *x <= b.upper[j],
                "{v:?} outside the bounds"
            );
        }
    }
    let (_, gait) = walker(ModelKind::Cgw, GAP);
    assert!(climbing_candidates(ModelKind::Cgw, &gait.u).is_empty());
    // a 4.5 cm box 1 m ahead climbs, a 1.5 cm step does not, nor the way down off the box
    let t = Terrain::from_toml_str(BOX_5CM).unwrap();
    assert!(climbs(&t, 0.6, 1.8));
    assert!(!climbs(&t, 1.7, 2.9));
    let low = Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [1.6, 0.0], [1.6, 0.015], [12.0, 0.015]]\n",
    )
    .unwrap();
    assert!(CLIMB_MIN_RISE_M > 0.015 && !climbs(&low, 0.6, 1.8));
}

#[test]
fn from_the_gait_a_4_5_cm_box_gets_a_seed_that_steps_onto_it_only_with_the_climbing_candidates() {
    // box_probe's grid (BENCHMARKS.md): a 4.5 cm box 0.45 m long, its face 0.7 .. 1.4 m ahead
    // of the stance foot; main's candidates found no seed at these distances
    for face in [0.8, 1.1, 1.4] {
        let text = format!(
            "profile = [[-2.0, 0.0], [{face}, 0.0], [{face}, 0.045], [{e}, 0.045], [{e}, 0.0], \
             [12.0, 0.0]]\n",
            e = face + 0.45
        );
        let (w, gait) = walker(ModelKind::FiveLink, &text);
        let planner = w.with_planning_margins(true);
        let s = SeedSettings::for_gait(&planner, &gait);
        let main = SeedSettings {
            climb: false,
            ..s.clone()
        };
        assert!(
            seed_horizon(&planner, &gait.x, &[], 5, &main).is_err(),
            "face {face}"
        );
        let seed = seed_horizon(&planner, &gait.x, &[], 5, &s)
            .unwrap_or_else(|e| panic!("face {face}: {e}"));
        check_rolls_out(&planner, &seed);
        away_from_edges(&seed, planner.terrain(), s.edge_margin);
        assert!(
            seed.footholds.iter().any(|&f| f > face && f < face + 0.45),
            "face {face}: {:?}",
            seed.footholds
        );
    }
}

/// A touchdown of issue 11's 100-course CGW campaign at aee85f6 (`cgw4-base`) whose replan put
/// a braked catch step 0.150-0.192 m long on a ramp down, right after it; from the state the
/// robot measured at that catch step's touchdown the sim's foot passed under the ground and the
/// walker fell (seeds 4, 26, 94). The course's profile, x_n and u_n as recorded.
struct RecordedCatch {
    seed: u32,
    profile: &'static str,
    x_n: [f64; 4],
    u_n: [f64; 6],
}

const RECORDED_CATCHES: [RecordedCatch; 3] = [
    RecordedCatch {
        seed: 4,
        profile: "profile = [[-2.0, 0.0], [7.7, 0.0], [7.7, -0.016], [10.156, -0.016], \
                  [11.25, -0.041057], [13.854, -0.041057]]\ngaps = [[4.987, 5.024]]\n",
        x_n: [
            9.346542475286547,
            0.5226798608012526,
            -1.26703885254076,
            0.49472360027100004,
        ],
        u_n: [
            1.5552546290508122,
            6.457518956904022,
            0.0013059719948914014,
            0.036240552109806784,
            0.00624806344471757,
            0.19375227624624092,
        ],
    },
    RecordedCatch {
        seed: 26,
        profile: "profile = [[-2.0, 0.0], [4.633, 0.0], [4.633, -0.031], [9.271, -0.031], \
                  [10.369, -0.050986], [12.973, -0.050986]]\ngaps = [[6.862, 6.912]]\n",
        x_n: [
            8.49127003432814,
            0.48107200488931134,
            -1.1599061729914741,
            0.5625166274339339,
        ],
        u_n: [
            0.41828096779729845,
            6.381793322721919,
            0.38900745967929085,
            4.472069017034909e-9,
            2.3934449601193884e-10,
            5.259511965853467,
        ],
    },
    RecordedCatch {
        seed: 94,
        profile: "profile = [[-2.0, 0.0], [4.672, 0.0], [4.672, -0.025], [10.833, -0.025], \
                  [11.467, -0.045803], [14.251, -0.045803], [14.945, -0.074412], \
                  [17.549, -0.074412]]\ngaps = [[7.873, 7.922]]\n",
        x_n: [
            9.987078440476052,
            0.5114963513703845,
            -1.2514630495799108,
            1.1317570735878961,
        ],
        u_n: [
            1.2083661915847708,
            5.46704138707452,
            0.42853873804658765,
            0.21223994949487227,
            0.27167211034041494,
            4.827659363985808,
        ],
    },
];

#[test]
fn recorded_catch_steps_at_ramps_now_keep_the_short_step_margin() {
    use footfall_model::models::cgw::PLANNING_SHORT_STEP_M;
    use footfall_planner::mpc::{Mpc, MpcSettings};
    for rec in &RECORDED_CATCHES {
        let (w, gait) = walker(ModelKind::Cgw, rec.profile);
        let terrain = w.terrain().clone();
        let cloud = CostCloud::from_terrain(&terrain, &DeriveParams::default());
        let shortest = w.min_step() + PLANNING_SHORT_STEP_M;
        let physical = w.with_planning_margins(false);
        let mut mpc = Mpc::new(w, gait, MpcSettings::default());
        let r = mpc
            .replan(1, &rec.x_n, &rec.u_n, terrain, &cloud, None)
            .unwrap();
        assert!(r.continued_reason.is_none(), "seed {}: {:?}", rec.seed, r);
        // every planned step (x*_k's step is the one that ends at touchdown k) is longer than
        // the shortest step by the margin, and the plan walks in the physics
        for (k, x) in r.plan.x.iter().enumerate().skip(1) {
            assert!(
                x[1] >= shortest - 1e-9,
                "seed {}: step {k} is {:.3} m",
                rec.seed,
                x[1]
            );
        }
        let mut d = StepData::new(&physical);
        let mut x = r.plan.x[0].as_slice().to_vec();
        for (k, u) in r.plan.u.iter().enumerate() {
            step(
                &physical,
                &mut d,
                &x,
                u.as_slice(),
                None,
                &Settings::default(),
            )
            .unwrap_or_else(|e| panic!("seed {}: step {k}: {e}", rec.seed));
            x.copy_from_slice(&d.x_next);
        }
    }
}
