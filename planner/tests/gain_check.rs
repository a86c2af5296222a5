//! The first step's feedback gains are checked at touchdowns off the prediction
//! (`mpc::first_step_gain_check`): where the linear feedback law makes the walker fall and
//! smaller gains do not, the planner scales K_0 down before it sends the plan.

use footfall_model::feedback::{feedback_law, FEEDBACK_LIMIT_FRACTION};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::{ModelKind, Terrain, Walker};
use footfall_planner::foothold_problem::FootholdSettings;
use footfall_planner::mpc::{first_step_gain_check, gain_check_deltas, Mpc, MpcSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};

/// Generated CGW course 66 (`footfall course --model cgw --seed 66`) past its second step down.
fn course_66() -> Terrain {
    Terrain::new(
        "cgw course 66",
        vec![
            [-2.0, 0.0],
            [4.777, 0.0],
            [4.777, -0.013],
            [10.068, -0.013],
            [10.068, -0.026],
            [15.82, -0.026],
        ],
        vec![[7.091, 7.148], [13.135, 13.216]],
        0.0,
    )
    .unwrap()
}

// Recorded in the real-time campaign (`footfall campaign --model cgw --courses 100 --realtime`,
// seed 66): the plan made at touchdown 23 for touchdown 24 (x*_0, u*_0, K_0 row-major) and the
// touchdown the robot measured, 4.7 mm short and 0.049 rad/s fast of x*_0.
const X_STAR: [f64; 4] = [
    13.345376748312766,
    0.4883078803605798,
    -1.1978714430460229,
    1.0240443677955806,
];
const U_STAR: [f64; 6] = [
    0.5515176698211561,
    6.327952849348941,
    13.535575799778323,
    13.517268380869083,
    1.425721383704648,
    1.3862905428449603,
];
const K: [f64; 24] = [
    46.051386341948195,
    233.64491263044312,
    37.35355214078365,
    -2.707316252425618,
    -36.877736290699666,
    -181.21500759661382,
    -28.331750590038027,
    2.0190932464981692,
    8.330224389387194,
    44.78290715669097,
    7.433296466893034,
    -0.5534451774603858,
    1.484073868539256,
    7.941267766240513,
    1.314333605699677,
    -0.09766216989989433,
    19.9851764147765,
    107.45525084387296,
    17.837599885093727,
    -1.328180540699875,
    -0.21744440224456812,
    -1.540381682065295,
    -0.2937738652883629,
    0.02384325963078681,
];
const X_MEASURED: [f64; 4] = [
    13.345376748312766,
    0.4835844154081972,
    -1.193773725570259,
    1.0729150805992913,
];

/// The controls the robot executes at `x` with the gains scaled by `scale`.
fn executed(x: &[f64], scale: f64) -> Vec<f64> {
    let bounds = FootholdSettings::for_mpc(ModelKind::Cgw, 1, 0.0).bounds;
    let k: Vec<f64> = K.iter().map(|v| scale * v).collect();
    let mut u = vec![0.0; 6];
    feedback_law(
        &U_STAR,
        &k,
        x,
        &X_STAR,
        bounds.lower.as_slice(),
        bounds.upper.as_slice(),
        FEEDBACK_LIMIT_FRACTION,
        &mut u,
    );
    u
}

#[test]
fn recorded_gains_that_made_the_cgw_fall_are_scaled_down_until_the_touchdown_it_had_walks() {
    let (walker, _) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let w = walker.with_planning_margins(false).on(course_66());
    let mut data = StepData::new(&w);
    let s = Settings::default();
    // what happened: the full feedback law falls, the plan's own controls walk
    let full = executed(&X_MEASURED, 1.0);
    let fell = step(&w, &mut data, &X_MEASURED, &full, None, &s).unwrap_err();
    assert!(fell.to_string().contains("hip went below"), "{fell}");
    step(&w, &mut data, &X_MEASURED, &U_STAR, None, &s).expect("the plan's own controls walk");
    // the check, which sees only the plan, finds the gains that fall and scales them down
    let bounds = FootholdSettings::for_mpc(ModelKind::Cgw, 1, 0.0).bounds;
    let deltas = gain_check_deltas(ModelKind::Cgw).unwrap();
    let check = first_step_gain_check(&w, &mut data, &X_STAR, &U_STAR, &K, &bounds, deltas);
    eprintln!("{check:?}");
    assert!(check.falls_at_full_gain > 0, "{check:?}");
    assert!(check.scale < 1.0, "{check:?}");
    assert!(check.falls < check.falls_at_full_gain, "{check:?}");
    assert_eq!(check.trials, 8);
    assert!(check.first_fall.is_some());
    // and at the chosen scale the touchdown the robot measured walks
    let scaled = executed(&X_MEASURED, check.scale);
    step(&w, &mut data, &X_MEASURED, &scaled, None, &s)
        .unwrap_or_else(|e| panic!("at scale {} the measured touchdown falls: {e}", check.scale));
}

#[test]
fn on_flat_ground_the_check_leaves_the_plan_as_it_was() {
    let (walker, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let terrain = Terrain::new("flat", vec![[-2.0, 0.0], [20.0, 0.0]], vec![], 0.0).unwrap();
    let cloud = CostCloud::from_terrain(&terrain, &DeriveParams::default());
    let plan = |gain_check: bool| {
        let settings = MpcSettings {
            gain_check,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(walker.clone(), gait.clone(), settings);
        mpc.replan(0, &gait.x, &gait.u, terrain.clone(), &cloud, None)
            .unwrap()
    };
    let (on, off) = (plan(true), plan(false));
    let check = on
        .timing
        .gain_check
        .as_ref()
        .expect("the CGW's gains are checked");
    assert_eq!(
        (check.scale, check.falls_at_full_gain),
        (1.0, 0),
        "{check:?}"
    );
    assert!(off.timing.gain_check.is_none());
    assert_eq!(on.plan.k_fb, off.plan.k_fb);
    assert_eq!(on.plan.u, off.plan.u);
    assert!(on.warnings.iter().all(|w| !w.contains("feedback gains")));
}

#[test]
fn the_five_link_gains_are_not_checked() {
    assert!(gain_check_deltas(ModelKind::FiveLink).is_none());
    let walker_nx = starting_gait(ModelKind::Cgw, 0.0, &Settings::default())
        .unwrap()
        .0
        .nx();
    assert_eq!(gain_check_deltas(ModelKind::Cgw).unwrap().len(), walker_nx);
}
