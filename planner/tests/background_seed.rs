//! In real time a replan waits for its energy-method seed search at most a share of its
//! deadline (`mpc::SEED_INLINE_SHARE`); a longer search goes on in the background, no second
//! one starts while it runs, and the first replan after it ends takes the found seed's
//! remaining steps as its prefix (issue 12: the 5-link's deadline misses were all the seeder's).

use std::time::{Duration, Instant};

use footfall_model::gait::{starting_gait, Gait};
use footfall_model::poincare::Settings;
use footfall_model::{ModelKind, Terrain};
use footfall_planner::mpc::{Deadline, Mpc, MpcSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};

/// The 5-link's planner with the seed search in the background, the search not cut however
/// slow the machine (only the wait is short), its gait and `terrain`'s cost.
fn background_planner(terrain: &Terrain) -> (Mpc, Gait, CostCloud) {
    let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let mpc = Mpc::new(
        walker,
        gait.clone(),
        MpcSettings {
            seed_time_limit: None,
            seed_in_background: true,
            ..MpcSettings::default()
        },
    );
    (
        mpc,
        gait,
        CostCloud::from_terrain(terrain, &DeriveParams::default()),
    )
}

#[test]
fn a_long_seed_search_goes_on_in_the_background_and_seeds_the_replan_after_it() {
    let terrain = Terrain::new(
        "a box ahead",
        vec![
            [-2.0, 0.0],
            [1.4, 0.0],
            [1.4, 0.04],
            [1.8, 0.04],
            [1.8, 0.0],
            [20.0, 0.0],
        ],
        vec![],
        0.0,
    )
    .unwrap();
    let (mut mpc, gait, cloud) = background_planner(&terrain);
    // a deadline a millisecond away: the wait for the search (0.4 ms) ends long before the
    // search of five new steps (about 150 evaluations of P) can
    let soon = || Deadline::At(Instant::now() + Duration::from_millis(1));
    let r0 = mpc
        .replan(0, &gait.x, &gait.u, terrain.clone(), &cloud, Some(soon()))
        .unwrap();
    assert!(r0.timing.seed_pending, "{:?}", r0.warnings);
    assert_eq!(r0.timing.seed_rollouts, 0);
    assert!(
        r0.warnings
            .iter()
            .any(|w| w.contains("goes on in the background")),
        "{:?}",
        r0.warnings
    );
    assert_eq!(mpc.seed_search_pending(), Some(1));
    // the next replan comes while it runs: no second search
    let x1 = r0.plan.x[0].as_slice().to_vec();
    let r1 = mpc
        .replan(1, &x1, &gait.u, terrain.clone(), &cloud, Some(soon()))
        .unwrap();
    assert!(r1.timing.seed_pending);
    assert!(
        r1.warnings
            .iter()
            .any(|w| w.contains("started at touchdown 1 is still running")),
        "{:?}",
        r1.warnings
    );
    assert_eq!(r1.timing.seed_from_background, None);
    // once it has ended, the replan after it is seeded with its steps
    assert!(mpc.wait_for_seed_search(Duration::from_secs(60)));
    let x2 = r1.plan.x[0].as_slice().to_vec();
    let r2 = mpc
        .replan(2, &x2, &gait.u, terrain.clone(), &cloud, None)
        .unwrap();
    assert_eq!(r2.timing.seed_from_background, Some(1), "{:?}", r2.warnings);
    assert_eq!(mpc.seed_search_pending(), None);
    assert!(!r2.timing.seed_pending);
}

#[test]
fn while_a_search_runs_the_previous_plan_is_kept_and_the_found_steps_join_after_it() {
    let flat = Terrain::new("flat", vec![[-2.0, 0.0], [20.0, 0.0]], vec![], 0.0).unwrap();
    let (mut mpc, gait, cloud) = background_planner(&flat);
    let n = MpcSettings::default().steps;
    // touchdown 0 without a deadline (the robot waits for its first plan)
    let r0 = mpc
        .replan(0, &gait.x, &gait.u, flat.clone(), &cloud, None)
        .unwrap();
    assert_eq!(r0.plan.u.len(), n);
    // touchdown 1: the search for the new last step is left running, so no solve: the robot
    // keeps the previous plan (all of whose steps walk)
    let x1 = r0.plan.x[0].as_slice().to_vec();
    let soon = Deadline::At(Instant::now() + Duration::from_millis(1));
    let r1 = mpc
        .replan(
            1,
            &x1,
            r0.plan.u[0].as_slice(),
            flat.clone(),
            &cloud,
            Some(soon),
        )
        .unwrap();
    assert!(r1.timing.seed_pending, "{:?}", r1.warnings);
    let why = r1.continued_reason.as_deref().unwrap_or_default();
    assert!(why.contains("still being searched"), "{why}");
    assert_eq!((r1.first_step, r1.plan.u.len()), (1, n));
    assert_eq!(r1.plan.u, r0.plan.u);
    assert_eq!(mpc.seed_search_pending(), Some(2));
    // touchdown 2: the search extended that plan's remaining steps by one; the replan takes
    // them and plans the whole horizon again
    assert!(mpc.wait_for_seed_search(Duration::from_secs(60)));
    let x2 = r0.plan.x[1].as_slice().to_vec();
    let r2 = mpc
        .replan(2, &x2, r0.plan.u[1].as_slice(), flat.clone(), &cloud, None)
        .unwrap();
    assert_eq!(r2.timing.seed_from_background, Some(2), "{:?}", r2.warnings);
    assert_eq!((r2.first_step, r2.plan.u.len()), (3, n));
    assert_eq!(r2.stitched_steps, n - 1);
    assert!(!r2.timing.seed_pending);
}
