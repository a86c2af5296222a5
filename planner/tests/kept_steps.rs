//! When no plan walks with the planning margins, the planner keeps the previous plan's steps
//! that still walk in the physics with only the swing foot's clearance over the gaps as mapped
//! (`mpc::physically_walking_steps`), one replan at a time, and otherwise sends its stop (issue
//! 11: the controller now ends its plan at a stop, so a stop that the margins alone cause ends a
//! walk that would have crossed).

use footfall_model::gait::starting_gait;
use footfall_model::poincare::{Settings, StepData};
use footfall_model::{ModelKind, Terrain};
use footfall_planner::foothold_problem::FootholdSettings;
use footfall_planner::mpc::{
    physically_walking_steps, Mpc, MpcSettings, KEPT_STEP_GAP_CLEARANCE_M,
};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};

fn flat() -> Terrain {
    Terrain::new("flat", vec![[-2.0, 0.0], [20.0, 0.0]], vec![], 0.0).unwrap()
}

#[test]
fn the_steps_kept_are_those_that_walk_up_to_the_first_that_does_not() {
    let (walker, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let terrain = flat();
    let cloud = CostCloud::from_terrain(&terrain, &DeriveParams::default());
    let mut mpc = Mpc::new(walker.clone(), gait.clone(), MpcSettings::default());
    let r = mpc
        .replan(0, &gait.x, &gait.u, terrain.clone(), &cloud, None)
        .unwrap();
    let plan = &r.plan;
    let n = plan.u.len();
    assert!(n >= 4, "{n} steps");
    let bounds = FootholdSettings::for_mpc(ModelKind::Cgw, 1, 0.0).bounds;
    let x0 = plan.x[0].as_slice().to_vec();
    let mut data = StepData::new(&walker);
    let check = |t: Terrain, data: &mut StepData| {
        let w = walker
            .on(t)
            .with_gap_clearance_only(KEPT_STEP_GAP_CLEARANCE_M);
        physically_walking_steps(&w, data, &x0, plan, 0, &bounds).0
    };
    // on the ground it was planned on, every step walks, and from a later step the rest
    assert_eq!(check(terrain.clone(), &mut data), n);
    let w = walker.on(terrain.clone());
    assert_eq!(
        physically_walking_steps(&w, &mut data, plan.x[2].as_slice(), plan, 2, &bounds).0,
        n - 2
    );
    // a gap under the third planned foothold: the first two steps walk
    let f = plan.footholds[2];
    let gap = Terrain::new(
        "a gap under foothold 3",
        vec![[-2.0, 0.0], [20.0, 0.0]],
        vec![[f - 0.05, f + 0.05]],
        0.0,
    )
    .unwrap();
    assert_eq!(check(gap.clone(), &mut data), 2);
    let w = walker
        .on(gap)
        .with_gap_clearance_only(KEPT_STEP_GAP_CLEARANCE_M);
    let (_, why) = physically_walking_steps(&w, &mut data, &x0, plan, 0, &bounds);
    assert!(why.as_deref().is_some_and(|e| e.contains("gap")), "{why:?}");
    // a narrow gap the third swing passes low over, 1.5 cm past its stance foot: the physics
    // alone lets it pass, the clearance kept on gaps does not
    let s = plan.footholds[1];
    let low = Terrain::new(
        "a narrow gap at the stance foot",
        vec![[-2.0, 0.0], [20.0, 0.0]],
        vec![[s + 0.15, s + 0.18]],
        0.0,
    )
    .unwrap();
    let bare = walker.on(low.clone()).with_planning_margins(false);
    let physics = physically_walking_steps(&bare, &mut data, &x0, plan, 0, &bounds).0;
    let kept = check(low, &mut data);
    assert!(
        physics > 2,
        "the bare physics passes the narrow gap: {physics} steps"
    );
    assert_eq!(
        kept, 2,
        "{kept} steps kept over a gap the swing passes low over"
    );
}
