//! Plan execution at touchdown: u = u* + K (x - x*) clipped, step lookup, stale plans, the
//! safe stop when the steps run out or the planner is gone, and plans refused with a reason.

mod common;

use footfall_controller::{
    execute_step, Controller, ControllerConfig, ControllerError, ExecutablePlan, Mode, StepPlan,
    StepSource,
};
use footfall_model::models::{FullState, Walker};
use footfall_model::{AnyWalker, ModelKind};

fn cgw() -> (AnyWalker, footfall_model::gait::Gait, Controller) {
    let (w, g) = common::gait(ModelKind::Cgw);
    let q = common::q_plus(&w, &g);
    let c = Controller::new(w.clone(), ControllerConfig::default(), &q, g.u.clone());
    (w, g, c)
}

/// A plan of `len` steps from `first`, each nominal u* = gait u + `offset`, x* = the gait's x, and
/// gain K with K[0][3] = `k03`.
fn plan(
    g: &footfall_model::gait::Gait,
    first: u64,
    len: usize,
    offset: f64,
    k03: f64,
) -> ExecutablePlan {
    let (nx, nu) = (g.x.len(), g.u.len());
    let mut k = vec![0.0; nu * nx];
    k[3] = k03;
    ExecutablePlan {
        first_step: first,
        steps: (0..len)
            .map(|i| StepPlan {
                x: g.x.clone(),
                u: g.u.iter().map(|v| v + offset + 0.01 * i as f64).collect(),
                k: k.clone(),
            })
            .collect(),
        u_min: vec![-1.0; nu],
        u_max: vec![5.0; nu],
    }
}

/// Touch down with a measurement that agrees with the controller's own estimate, moved to the
/// gait's pre-impact state so x_n is known.
fn touch(c: &mut Controller, w: &AnyWalker, x: &[f64], t: f64) -> footfall_controller::Touchdown {
    let mut q = FullState::zeros(2);
    w.unproject(x, &mut q).unwrap();
    let m = common::exact_measurement(&q, t, [true, true]);
    // pull the estimate onto the measured state first (a few exact updates)
    c.tick(&m, &mut [0.0; 2]);
    c.touchdown(&m)
}

#[test]
fn execute_step_is_u_star_plus_k_dx_clipped() {
    let p = ExecutablePlan {
        first_step: 5,
        steps: vec![
            StepPlan {
                x: vec![1.0, 2.0],
                u: vec![0.5, 0.0],
                k: vec![1.0, -2.0, 0.0, 10.0],
            },
            StepPlan {
                x: vec![0.0, 0.0],
                u: vec![0.1, 0.2],
                k: vec![0.0; 4],
            },
        ],
        u_min: vec![0.0, -1.0],
        u_max: vec![1.0, 1.0],
    };
    let mut u = [9.0, 9.0];
    assert!(execute_step(&p, 5, &[1.1, 2.05], f64::INFINITY, &mut u));
    // u0 = 0.5 + 0.1 - 0.1 = 0.5; u1 = 0 + 10 * 0.05 = 0.5
    assert!(
        (u[0] - 0.5).abs() < 1e-12 && (u[1] - 0.5).abs() < 1e-12,
        "{u:?}"
    );
    // clipped on both sides
    assert!(execute_step(&p, 5, &[3.0, 2.5], f64::INFINITY, &mut u));
    assert_eq!(u, [1.0, 1.0]);
    assert!(execute_step(&p, 5, &[-3.0, 1.5], f64::INFINITY, &mut u));
    assert_eq!(u, [0.0, -1.0]);
    // steps[n - first_step]
    assert!(execute_step(&p, 6, &[7.0, 7.0], f64::INFINITY, &mut u));
    assert_eq!(u, [0.1, 0.2]);
    // before and after the plan: nothing, u untouched
    assert!(!execute_step(&p, 4, &[0.0, 0.0], f64::INFINITY, &mut u));
    assert!(!execute_step(&p, 7, &[0.0, 0.0], f64::INFINITY, &mut u));
    assert_eq!(u, [0.1, 0.2]);
}

#[test]
fn nominal_then_plan_then_continued_then_capture_and_stop() {
    let (w, g, mut c) = cgw();
    // no plan ever: the gait's controls
    let td = touch(&mut c, &w, &g.x, 0.5);
    assert_eq!((td.step, td.source), (1, StepSource::Nominal));
    assert_eq!(td.u, g.u);
    assert_eq!(td.force.len(), 2);
    // a plan for steps 2..=3 with feedback on dθ2
    c.set_plan(plan(&g, 2, 2, 0.2, 3.0)).unwrap();
    let mut x = g.x.clone();
    x[3] += 0.05;
    let td = touch(&mut c, &w, &x, 1.0);
    assert_eq!((td.step, td.source), (2, StepSource::Plan));
    // the correction within its trust region (a quarter of the range [-1, 5])
    let r = c.config().feedback_limit * 6.0;
    let expected0 = (g.u[0] + 0.2 + (3.0 * (td.x[3] - g.x[3])).clamp(-r, r)).clamp(-1.0, 5.0);
    assert!(
        (td.u[0] - expected0).abs() < 1e-9,
        "{} vs {expected0}",
        td.u[0]
    );
    assert!((td.u[1] - (g.u[1] + 0.2)).abs() < 1e-12);
    assert_eq!(c.controls(), &td.u[..]);
    // no fresh plan: the next step of the last one
    let td = touch(&mut c, &w, &g.x, 1.5);
    assert_eq!((td.step, td.source), (3, StepSource::ContinuedPlan));
    assert!((td.u[1] - (g.u[1] + 0.21)).abs() < 1e-12);
    assert_eq!(c.mode(), Mode::Walking);
    // the steps ran out: the capture step, then the safe stop
    let td = touch(&mut c, &w, &g.x, 2.0);
    assert_eq!((td.step, td.source), (4, StepSource::CaptureStep));
    assert!(td.u[0] > 0.0 && td.u[1] == 0.0, "{:?}", td.u);
    assert_eq!(c.mode(), Mode::SafeStop);
    // both feet down long enough without a touchdown: standing
    let q = *c.estimate();
    let mut force = [0.0; 2];
    for i in 0..100 {
        let m = common::exact_measurement(&q, 2.0 + 0.001 * (i + 1) as f64, [true, true]);
        c.tick(&m, &mut force);
    }
    assert_eq!(c.mode(), Mode::Stopped);
    assert!(force.iter().all(|f| f.is_finite()));
}

#[test]
fn a_stale_plan_still_covers_later_steps() {
    let (w, g, mut c) = cgw();
    c.set_plan(plan(&g, 1, 4, 0.1, 0.0)).unwrap();
    for n in 1..=3u64 {
        let td = touch(&mut c, &w, &g.x, 0.5 * n as f64);
        let want = if n == 1 {
            StepSource::Plan
        } else {
            StepSource::ContinuedPlan
        };
        assert_eq!((td.step, td.source), (n, want));
        let i = (n - 1) as f64;
        assert!(
            (td.u[1] - (g.u[1] + 0.1 + 0.01 * i)).abs() < 1e-12,
            "step {n}"
        );
    }
    // a newer plan takes over at its first step
    c.set_plan(plan(&g, 4, 3, 0.3, 0.0)).unwrap();
    let td = touch(&mut c, &w, &g.x, 2.0);
    assert_eq!((td.step, td.source), (4, StepSource::Plan));
    assert!((td.u[1] - (g.u[1] + 0.3)).abs() < 1e-12);
}

#[test]
fn the_feedback_correction_stays_within_its_trust_region() {
    // gains of hundreds, as SLQ returns for a near-passive step (CGW course 36): a deviation of
    // 0.02 in x[3] asks for a correction of 8, the trust region allows a quarter of the range
    let (w, g, mut c) = cgw();
    let limit = c.config().feedback_limit;
    assert_eq!(limit, footfall_model::feedback::FEEDBACK_LIMIT_FRACTION);
    c.set_plan(plan(&g, 1, 2, 0.0, 400.0)).unwrap();
    let mut x = g.x.clone();
    x[3] += 0.02;
    let td = touch(&mut c, &w, &x, 0.5);
    assert_eq!(td.source, StepSource::Plan);
    let range = 5.0 - -1.0;
    let asked = 400.0 * (td.x[3] - g.x[3]);
    assert!(asked > limit * range, "the deviation asks for {asked}");
    let want = (g.u[0] + limit * range).clamp(-1.0, 5.0);
    assert!((td.u[0] - want).abs() < 1e-9, "{} vs {want}", td.u[0]);
    // the other controls have no gain: as planned
    assert!((td.u[1] - g.u[1]).abs() < 1e-12);
    // without a trust region the law is the plain one, clipped to the bounds
    let cfg = ControllerConfig {
        feedback_limit: f64::INFINITY,
        ..ControllerConfig::default()
    };
    let q = common::q_plus(&w, &g);
    let mut c = Controller::new(w.clone(), cfg, &q, g.u.clone());
    c.set_plan(plan(&g, 1, 2, 0.0, 400.0)).unwrap();
    let td = touch(&mut c, &w, &x, 0.5);
    let want = (g.u[0] + 400.0 * (td.x[3] - g.x[3])).clamp(-1.0, 5.0);
    assert!((td.u[0] - want).abs() < 1e-9, "{} vs {want}", td.u[0]);
}

#[test]
fn the_planners_stop_drops_the_held_steps_from_its_touchdown_on() {
    let (w, g, mut c) = cgw();
    // no plan held: a stop has nothing to drop (the nominal gait until a plan arrives)
    assert!(!c.stop_at(1));
    c.set_plan(plan(&g, 1, 6, 0.1, 0.0)).unwrap();
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::Plan);
    // the planner found nothing that walks from touchdown 3 on: step 2 of the plan still runs,
    // touchdown 3 takes the capture step although the plan had steps for it
    assert!(c.stop_at(3));
    assert!(
        !c.stop_at(3),
        "a second stop for the same touchdown drops nothing more"
    );
    assert_eq!(c.plan().map(|p| p.steps.len()), Some(2));
    let td = touch(&mut c, &w, &g.x, 1.0);
    assert_eq!((td.step, td.source), (2, StepSource::ContinuedPlan));
    assert!((td.u[1] - (g.u[1] + 0.11)).abs() < 1e-12);
    let td = touch(&mut c, &w, &g.x, 1.5);
    assert_eq!((td.step, td.source), (3, StepSource::CaptureStep));
    assert_eq!(c.mode(), Mode::SafeStop);

    // a stop for a touchdown already passed: the capture step comes at the next one
    let (w, g, mut c) = cgw();
    c.set_plan(plan(&g, 1, 6, 0.1, 0.0)).unwrap();
    touch(&mut c, &w, &g.x, 0.5);
    touch(&mut c, &w, &g.x, 1.0);
    assert!(c.stop_at(2));
    assert_eq!(c.plan().map(|p| p.steps.len()), Some(1));
    assert_eq!(touch(&mut c, &w, &g.x, 1.5).source, StepSource::CaptureStep);

    // a stop older than the plan held (made from a later touchdown) changes nothing, and a
    // plan that arrives after a stop is taken
    let (w, g, mut c) = cgw();
    touch(&mut c, &w, &g.x, 0.5);
    touch(&mut c, &w, &g.x, 1.0);
    c.set_plan(plan(&g, 3, 4, 0.1, 0.0)).unwrap();
    assert!(!c.stop_at(2));
    assert_eq!(c.plan().map(|p| p.steps.len()), Some(4));
    assert!(c.stop_at(3));
    assert_eq!(c.plan().map(|p| p.steps.len()), Some(0));
    c.set_plan(plan(&g, 3, 2, 0.2, 0.0)).unwrap();
    let td = touch(&mut c, &w, &g.x, 1.5);
    assert_eq!((td.step, td.source), (3, StepSource::Plan));
}

#[test]
fn planner_gone_finishes_its_steps_then_stops_and_back_walks_on() {
    let (w, g, mut c) = cgw();
    // the steps land on mapped ground (see without_a_planner_only_steps_onto_mapped_ground_are_walked)
    c.set_ground(ground_map(None));
    c.set_plan(plan(&g, 1, 3, 0.1, 0.0)).unwrap();
    c.set_planner_alive(false);
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::Plan);
    // back before the steps are used up: walks on with a new plan
    c.set_planner_alive(true);
    c.set_plan(plan(&g, 2, 1, 0.1, 0.0)).unwrap();
    assert_eq!(touch(&mut c, &w, &g.x, 1.0).source, StepSource::Plan);
    c.set_planner_alive(false);
    assert_eq!(touch(&mut c, &w, &g.x, 1.5).source, StepSource::CaptureStep);
    assert_eq!(c.mode(), Mode::SafeStop);

    // gone with no plan ever: no nominal walking, the capture step at once
    let (w, g, mut c) = cgw();
    c.set_planner_alive(false);
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::CaptureStep);
}

#[test]
fn bad_plans_are_refused_with_a_reason_and_the_old_plan_kept() {
    let (w, g, mut c) = cgw();
    let good = plan(&g, 1, 2, 0.0, 0.0);
    c.set_plan(good.clone()).unwrap();

    let mut p = good.clone();
    p.steps[1].x.pop();
    let e = c.set_plan(p).unwrap_err();
    assert!(
        matches!(
            e,
            ControllerError::Dimension {
                what: "x",
                step: Some(1),
                got: 3,
                expected: 4
            }
        ),
        "{e}"
    );
    assert_eq!(e.to_string(), "plan x of step 1 has length 3, expected 4");

    let mut p = good.clone();
    p.steps[0].k[5] = f64::NAN;
    let e = c.set_plan(p).unwrap_err();
    assert!(
        matches!(
            e,
            ControllerError::NonFinite {
                what: "k",
                step: 0,
                index: 5,
                ..
            }
        ),
        "{e}"
    );

    let mut p = good.clone();
    p.steps[0].u[2] = f64::INFINITY;
    assert!(matches!(
        c.set_plan(p),
        Err(ControllerError::NonFinite { what: "u", .. })
    ));

    let mut p = good.clone();
    p.u_max.push(1.0);
    assert!(matches!(
        c.set_plan(p),
        Err(ControllerError::Dimension { what: "u_max", .. })
    ));

    let mut p = good.clone();
    p.u_min[1] = 6.0;
    assert!(matches!(
        c.set_plan(p),
        Err(ControllerError::BadBounds { index: 1, .. })
    ));

    let mut p = good.clone();
    p.steps.clear();
    assert_eq!(c.set_plan(p), Err(ControllerError::EmptyPlan));

    let mut p = good.clone();
    p.steps[0].k.push(0.0);
    assert!(matches!(
        c.set_plan(p),
        Err(ControllerError::Dimension { what: "k", .. })
    ));

    // the good plan is still the one executed
    assert_eq!(c.plan(), Some(&good));
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::Plan);
    assert_eq!(
        touch(&mut c, &w, &g.x, 1.0).source,
        StepSource::ContinuedPlan
    );

    // out of date (ends before the next touchdown 3) and out of order
    let e = c.set_plan(plan(&g, 1, 2, 0.0, 0.0)).unwrap_err();
    assert_eq!(e, ControllerError::Expired { last: 2, next: 3 });
    c.set_plan(plan(&g, 3, 2, 0.0, 0.0)).unwrap();
    let e = c.set_plan(plan(&g, 2, 5, 0.0, 0.0)).unwrap_err();
    assert_eq!(e, ControllerError::OutOfOrder { got: 2, current: 3 });
}

#[test]
fn bad_measurements_are_counted_not_used() {
    let (_, _, mut c) = cgw();
    let before = *c.estimate();
    let mut m = common::exact_measurement(&before, 0.001, [true, false]);
    m.imu_rate = f64::NAN;
    let mut force = [0.0; 2];
    c.tick(&m, &mut force);
    m.encoders.truncate(1);
    c.tick(&m, &mut force);
    assert_eq!(c.rejected_measurements(), 2);
    assert!(c.estimate().dphi[0].is_finite() && force.iter().all(|f| f.is_finite()));
}

/// The knees' position loops the 5-link controller reports: the walker's references at the
/// controller's time into the step while walking, the held pose with the hold gains once
/// stopped; and the force of that tick has at those joints exactly the loops' torques.
#[test]
fn position_loops_follow_the_step_then_the_held_pose() {
    let (w, g) = common::gait(ModelKind::FiveLink);
    let q0 = common::q_plus(&w, &g);
    let mut c = Controller::new(w.clone(), ControllerConfig::default(), &q0, g.u.clone());
    let mut force = [0.0; 5];
    let knee_torques = |c: &Controller, force: &[f64; 5]| {
        // joint torques from the absolute-coordinate forces: τ4 = Q4, τi = Qi + τi+1
        let mut tau = [0.0; 5];
        footfall_model::chain::Chain::joint_torques_of(force, &mut tau);
        let q = c.estimate();
        let mut checked = 0;
        for (i, l) in c.position_loops().iter().enumerate() {
            let Some(l) = l else { continue };
            let (th, dth) = (q.phi[i] - q.phi[i - 1], q.dphi[i] - q.dphi[i - 1]);
            let law = -(l.kp * (th - l.angle) + l.kd * dth);
            assert!(
                (tau[i] - law).abs() < 1e-9 * (1.0 + law.abs()),
                "θ{i}: {tau:?} vs {law}"
            );
            checked += 1;
        }
        assert_eq!(checked, 2, "the two knees");
    };
    let m = common::exact_measurement(&q0, 0.12, [true, false]);
    c.tick(&m, &mut force);
    assert_eq!(c.position_loops(), w.position_loops(0.12, &g.u));
    knee_torques(&c, &force);
    // the planner gone at a touchdown: the capture step, then both feet down: stopped
    c.set_planner_alive(false);
    c.touchdown(&m);
    assert_eq!(c.mode(), Mode::SafeStop);
    let q = *c.estimate();
    for i in 0..100 {
        let m = common::exact_measurement(&q, 0.2 + 0.001 * i as f64, [true, true]);
        c.tick(&m, &mut force);
    }
    assert_eq!(c.mode(), Mode::Stopped);
    let cfg = c.config().clone();
    let loops = c.position_loops();
    for i in [1, 4] {
        let l = loops[i].expect("the knees");
        assert_eq!((l.rate, l.kp, l.kd), (0.0, cfg.hold_kp, cfg.hold_kd));
    }
    knee_torques(&c, &force);
}

/// Without a planner, a step of the last plan is walked only if where it lands is mapped ground,
/// as it was when the plan arrived; else the capture step, with the reason.
#[test]
fn without_a_planner_only_steps_onto_mapped_ground_are_walked() {
    let (w, g, _) = cgw();
    // every step of these plans lands at the gait's x_stance + step
    let foothold = g.x[0] + g.x[1];
    let ground = |gap: bool| ground_map(gap.then_some(foothold));
    let walk = |map: Option<footfall_controller::GroundMap>| {
        let (_, _, mut c) = cgw();
        if let Some(m) = map {
            c.set_ground(m);
        }
        c.set_plan(plan(&g, 1, 3, 0.1, 0.0)).unwrap();
        c.set_planner_alive(false);
        let sources: Vec<StepSource> = (1..=3)
            .map(|n| touch(&mut c, &w, &g.x, 0.5 * n as f64).source)
            .collect();
        (sources, c.ground_stop().map(str::to_string))
    };
    // mapped ground: steps 1 and 2 walked; step 3 is the plan's last, where it lands unknown
    let (sources, why) = walk(Some(ground(false)));
    assert_eq!(
        sources,
        [
            StepSource::Plan,
            StepSource::ContinuedPlan,
            StepSource::CaptureStep
        ]
    );
    assert!(why.unwrap().contains("ends at touchdown 3"));
    // a gap where the steps land: the capture step at once
    let (sources, why) = walk(Some(ground(true)));
    assert_eq!(sources[0], StepSource::CaptureStep);
    let why = why.unwrap();
    assert!(
        why.contains("step 1 of the last plan") && why.contains("gap"),
        "{why}"
    );
    // no map at all
    let (sources, why) = walk(None);
    assert_eq!(sources[0], StepSource::CaptureStep);
    assert!(why.unwrap().contains("no terrain map"));
    // the ground moved since the plan arrived: refused too
    let (_, _, mut c) = cgw();
    c.set_ground(ground(false));
    c.set_plan(plan(&g, 1, 3, 0.1, 0.0)).unwrap();
    let mut risen = ground(false);
    risen.heights.iter_mut().for_each(|h| *h = 0.05);
    c.set_ground(risen);
    c.set_planner_alive(false);
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::CaptureStep);
    assert!(c.ground_stop().unwrap().contains("moved by +0.050"));
    // with the planner up, the map changes nothing
    let (_, _, mut c) = cgw();
    c.set_ground(ground(true));
    c.set_plan(plan(&g, 1, 3, 0.1, 0.0)).unwrap();
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::Plan);
    assert_eq!(c.ground_stop(), None);
}

/// With the planner up but silent (no answer to the previous touchdown: a late plan, a paused
/// planner, a link down for less than zenoh's lease), a step of an older plan is checked
/// against the map as without a planner; a plan made from the previous touchdown is not.
#[test]
fn a_silent_planner_walks_old_steps_only_onto_mapped_ground() {
    let (w, g, _) = cgw();
    let foothold = g.x[0] + g.x[1];
    let walk = |gap: bool, answer: bool| {
        let (_, _, mut c) = cgw();
        c.set_ground(ground_map(gap.then_some(foothold)));
        c.set_plan(plan(&g, 1, 3, 0.1, 0.0)).unwrap();
        let first = touch(&mut c, &w, &g.x, 0.5).source;
        if answer {
            // the planner kept its plan when it answered touchdown 1
            c.set_planner_answered(1);
        }
        let second = touch(&mut c, &w, &g.x, 1.0).source;
        (first, second, c.ground_stop().map(str::to_string))
    };
    // answered: the plan's own steps (the first checks nothing, the planner is current)
    assert_eq!(
        walk(true, true),
        (StepSource::Plan, StepSource::ContinuedPlan, None)
    );
    // silent, mapped ground where step 2 lands: walked
    assert_eq!(
        walk(false, false),
        (StepSource::Plan, StepSource::ContinuedPlan, None)
    );
    // silent, a gap there: the capture step, with the reason
    let (first, second, why) = walk(true, false);
    assert_eq!((first, second), (StepSource::Plan, StepSource::CaptureStep));
    let why = why.unwrap();
    assert!(
        why.contains("step 2 of the last plan") && why.contains("gap"),
        "{why}"
    );
    // silent at the plan's last step: where it lands is not known
    let (_, _, mut c) = cgw();
    c.set_ground(ground_map(None));
    c.set_plan(plan(&g, 1, 2, 0.1, 0.0)).unwrap();
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::Plan);
    assert_eq!(touch(&mut c, &w, &g.x, 1.0).source, StepSource::CaptureStep);
    assert!(c.ground_stop().unwrap().contains("ends at touchdown 2"));
    // no map has ever arrived (no perception): a late plan's steps are walked as before
    let (_, _, mut c) = cgw();
    c.set_plan(plan(&g, 1, 2, 0.1, 0.0)).unwrap();
    assert_eq!(touch(&mut c, &w, &g.x, 0.5).source, StepSource::Plan);
    assert_eq!(
        touch(&mut c, &w, &g.x, 1.0).source,
        StepSource::ContinuedPlan
    );
}

/// Mapped flat ground from -1 to 9 m, with a gap cell at `gap`.
fn ground_map(gap: Option<f64>) -> footfall_controller::GroundMap {
    let mut flags = vec![footfall_controller::ground::GROUND; 200];
    if let Some(x) = gap {
        flags[((x + 1.0) / 0.05).round() as usize] = footfall_controller::ground::GAP;
    }
    footfall_controller::GroundMap {
        x0: -1.0,
        dx: 0.05,
        heights: vec![0.0; 200],
        flags,
    }
}
