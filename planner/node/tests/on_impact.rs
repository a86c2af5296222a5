//! The planner node's step, without a network: a touchdown (and the map before it) in, a plan out.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{ModelKind, Terrain};
use footfall_msgs::{Clock, Impact, PlanMsg, TerrainMap};
use footfall_planner::seed::capture_energy;
use footfall_planner_node::{PlannerConfig, PlannerNode};

fn touchdown_at_nominal() -> (Impact, f64) {
    let (_, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let step = gait.x[1];
    (
        Impact {
            step: 0,
            model: "cgw".into(),
            x: gait.x.clone(),
            u: gait.u.clone(),
            ..Default::default()
        },
        step,
    )
}

#[test]
fn a_touchdown_on_flat_ground_gives_a_plan_of_the_horizon_that_walks_forward() {
    let cfg = PlannerConfig::default();
    let mut planner = PlannerNode::new(cfg.clone()).unwrap();
    let (impact, step) = touchdown_at_nominal();
    let cycle = planner.on_impact(&impact, None, None, Vec::new());
    let plan = cycle.plan.expect("a plan");
    assert_eq!(plan.footholds.len(), cfg.steps);
    assert_eq!(plan.based_on_impact, 0);
    assert_eq!(cycle.status.step, 0);
    assert!(!cycle.status.deadline_missed && cycle.status.deadline_s == 0.0);
    assert_eq!(cycle.status.status, plan.status);
    // on flat ground with nothing to avoid the footholds stay near the nominal gait's, one
    // nominal step apart (within 20 % of a step)
    for w in plan.footholds.windows(2) {
        assert!(
            ((w[1] - w[0]) - step).abs() < 0.2 * step,
            "footholds {:?}, nominal step {step}",
            plan.footholds
        );
    }
    // the step is a deterministic function of its inputs
    let mut again = PlannerNode::new(cfg).unwrap();
    let other = again
        .on_impact(&impact, None, None, Vec::new())
        .plan
        .unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&plan.footholds), bits(&other.footholds));
    assert_eq!(bits(&plan.u), bits(&other.u));
    assert_eq!(bits(&plan.k), bits(&other.k));
    assert_eq!(bits(&plan.capture_energy), bits(&other.capture_energy));

    // the curve of capture at each planned touchdown, under its step's controls, as the
    // planner library computes it from the message's own x*_i and u*_i; the first plan's
    // touchdown under way was placed by no plan, every later one by the energy method, left
    // of its curve of capture
    let (walker, _) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let walker = walker.with_planning_margins(false).on(Terrain::flat());
    let (nx, nu) = (plan.nx as usize, plan.nu as usize);
    assert_eq!(plan.placement.len(), cfg_steps());
    assert_eq!(plan.placement[0], PlanMsg::PLACED_UNKNOWN);
    for i in 0..plan.footholds.len() {
        let x = &plan.x[i * nx..(i + 1) * nx];
        let u = &plan.u[i * nu..(i + 1) * nu];
        let want = capture_energy(&walker, x, u).unwrap();
        assert_eq!(plan.capture_energy[i].to_bits(), want.to_bits(), "step {i}");
        if i > 0 {
            assert!(plan.placement[i] >= PlanMsg::PLACED_ACCUMULATE, "step {i}");
            assert!(plan.capture_energy[i] < plan.energy[i], "step {i}");
        }
    }
}

fn cfg_steps() -> usize {
    PlannerConfig::default().steps
}

#[test]
fn a_mapped_gap_under_a_nominal_foothold_moves_the_foothold_out_of_it() {
    let cfg = PlannerConfig::default();
    let mut planner = PlannerNode::new(cfg.clone()).unwrap();
    let (impact, step) = touchdown_at_nominal();
    let flat = planner
        .on_impact(&impact, None, None, Vec::new())
        .plan
        .unwrap();
    // a 10 cm gap centred on the second planned foothold over flat ground
    let mut planner = PlannerNode::new(cfg.clone()).unwrap();
    let c = flat.footholds[1];
    let gap = [c - 0.05, c + 0.05];
    let map = TerrainMap {
        profile_x: vec![-2.0, 12.0],
        profile_z: vec![0.0, 0.0],
        gaps: gap.to_vec(),
        ..Default::default()
    };
    let cycle = planner.on_impact(&impact, Some(&map), None, Vec::new());
    let plan = cycle.plan.expect("a plan");
    for f in &plan.footholds {
        assert!(
            *f < gap[0] - 0.02 || *f > gap[1] + 0.02,
            "foothold {f} within 2 cm of the gap {gap:?}: {:?} (nominal step {step})",
            plan.footholds
        );
    }
}

#[test]
fn realtime_has_a_deadline_of_its_fraction_of_the_step_under_way() {
    let cfg = PlannerConfig {
        clock: Clock::Realtime,
        ..PlannerConfig::default()
    };
    let mut planner = PlannerNode::new(cfg.clone()).unwrap();
    let now = std::time::Instant::now();
    // the start, touchdown 0, has none: the robot waits for its first plan
    assert!(planner.deadline(0, now).is_none());
    let d = planner.deadline(1, now).expect("a deadline in real time");
    // resolved with the step under way's predicted duration
    let t_c = 0.6;
    let at = d.resolve(t_c).duration_since(now).as_secs_f64();
    assert!((at - cfg.deadline_fraction * t_c).abs() < 1e-6, "{at}");
    // from the nominal touchdown the step under way takes the nominal period
    let (mut impact, _) = touchdown_at_nominal();
    impact.step = 1;
    let cycle = planner.on_impact(&impact, None, None, Vec::new());
    let want = cfg.deadline_fraction * planner.period_s();
    assert!(
        (cycle.status.deadline_s - want).abs() < 0.02 * want,
        "deadline {} s, want {want} s",
        cycle.status.deadline_s
    );
    // a touchdown the step under way cannot be predicted from (as when it falls: the robot is
    // stopping) fails before a deadline is set, and misses none
    let mut falling = impact.clone();
    falling.step = 2;
    falling.x[3] = f64::NAN;
    let cycle = planner.on_impact(&falling, None, None, Vec::new());
    assert_eq!(cycle.status.status, "failed", "{:?}", cycle.status.warnings);
    assert!(!cycle.status.deadline_missed);
    let mut lockstep = PlannerNode::new(PlannerConfig::default()).unwrap();
    assert!(lockstep.deadline(1, now).is_none());
    let cycle = lockstep.on_impact(&impact, None, None, Vec::new());
    assert_eq!(cycle.status.deadline_s, 0.0);
    assert!(!cycle.status.deadline_missed);
}

#[test]
fn bad_models_are_clear_errors() {
    for (model, want) in [("nip", "cgw or five-link"), ("hexapod", "hexapod")] {
        let e = PlannerNode::new(PlannerConfig {
            model: model.into(),
            ..PlannerConfig::default()
        })
        .err()
        .unwrap_or_else(|| panic!("{model} accepted"));
        assert!(e.to_string().contains(want), "{model}: {e}");
    }
}

#[test]
fn the_example_config_holds_the_defaults() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../deploy/config/planner.json5"
    );
    let mut example: PlannerConfig = footfall_msgs::config::load(std::path::Path::new(path))
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    // the example connects to a robot; everything else is the default
    example.net = Default::default();
    assert_eq!(example, PlannerConfig::default());
}

#[test]
fn when_nothing_walks_the_planner_sends_a_stop_with_its_reason_not_a_falling_seed() {
    let cfg = PlannerConfig::default();
    let mut planner = PlannerNode::new(cfg).unwrap();
    let (impact, step) = touchdown_at_nominal();
    // a gap of three steps right after the next touchdown: no step from there walks
    let c = impact.x[0] + impact.x[1] + step;
    let map = TerrainMap {
        profile_x: vec![-2.0, 12.0],
        profile_z: vec![0.0, 0.0],
        gaps: vec![c - 0.5 * step, c + 3.0 * step],
        ..Default::default()
    };
    let cycle = planner.on_impact(&impact, Some(&map), None, Vec::new());
    let plan = cycle.plan.expect("a stop message");
    assert_eq!(plan.steps(), 0, "a plan of {} steps went out", plan.steps());
    assert_eq!(plan.status, "stop");
    assert_eq!(plan.first_step, 1);
    assert!(
        plan.continued_reason.contains("stop"),
        "reason: {}",
        plan.continued_reason
    );
    assert_eq!(cycle.status.continued_reason, plan.continued_reason);
    // `failed` when even the next touchdown cannot be predicted, `stop` when no plan walks
    assert!(
        ["stop", "failed"].contains(&cycle.status.status.as_str()),
        "status {}",
        cycle.status.status
    );
    // the message is valid on the wire
    footfall_msgs::decode::<footfall_msgs::PlanMsg>(&footfall_msgs::encode(&plan)).unwrap();
}

/// Issue 14: the robot's touchdown is in its odometry frame, the map in SLAM's. A robot whose
/// odometry is 7 cm behind the map's frame (the map says so: pose − odom) gets the plan it
/// would get in the map's frame, moved back by 7 cm: the plan avoids the gap where the map has
/// it, not where the odometry would put it.
#[test]
fn a_plan_is_made_in_the_maps_frame_and_sent_in_the_robots() {
    let cfg = PlannerConfig::default();
    let (impact, _) = touchdown_at_nominal();
    let flat = PlannerNode::new(cfg.clone())
        .unwrap()
        .on_impact(&impact, None, None, Vec::new())
        .plan
        .unwrap();
    let c = flat.footholds[1];
    let map = TerrainMap {
        profile_x: vec![-2.0, 12.0],
        profile_z: vec![0.0, 0.0],
        gaps: vec![c - 0.05, c + 0.05],
        ..Default::default()
    };
    let in_map = PlannerNode::new(cfg.clone())
        .unwrap()
        .on_impact(&impact, Some(&map), None, Vec::new())
        .plan
        .unwrap();
    let shift = 0.07;
    let shifted_map = TerrainMap {
        pose_x: 1.0 + shift,
        odom_x: 1.0,
        ..map.clone()
    };
    let mut behind = impact.clone();
    behind.x[0] -= shift;
    let plan = PlannerNode::new(cfg)
        .unwrap()
        .on_impact(&behind, Some(&shifted_map), None, Vec::new())
        .plan
        .unwrap();
    assert_eq!(plan.footholds.len(), in_map.footholds.len());
    let nx = plan.nx as usize;
    for (i, (f, g)) in plan.footholds.iter().zip(&in_map.footholds).enumerate() {
        assert!(
            (f + shift - g).abs() < 1e-9,
            "foothold {i}: {f} + {shift} vs {g}"
        );
        let (x, y) = (plan.x[i * nx], in_map.x[i * nx]);
        assert!(
            (x + shift - y).abs() < 1e-9,
            "x*_{i}[0]: {x} + {shift} vs {y}"
        );
        // the rest of the state is relative: the same
        assert!((plan.x[i * nx + 1] - in_map.x[i * nx + 1]).abs() < 1e-9);
    }
    // in the map's frame its footholds keep clear of the gap
    for f in &plan.footholds {
        let m = f + shift;
        assert!(
            m < c - 0.07 || m > c + 0.07,
            "foothold {m} (map frame) at the gap around {c}"
        );
    }
}
