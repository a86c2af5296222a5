//! The planning margins (issue 11): a planner's walker calls a step that crawls over the
//! stance foot a stall (CGW and 5-link) and a CGW touchdown that barely reaches the ground a
//! graze; the physics is unchanged.

use footfall_model::gait::starting_gait;
use footfall_model::models::cgw::{PLANNING_MIN_DESCENT_M_S, PLANNING_MIN_HIP_SPEED_M_S};
use footfall_model::models::five_link::{
    PLANNING_MIN_HIP_SPEED_M_S as FIVE_LINK_MIN_HIP_SPEED_M_S,
    PLANNING_SHORT_STEP_M as FIVE_LINK_SHORT_STEP_M,
};
use footfall_model::models::joint_motion;
use footfall_model::poincare::{step, trajectory, Settings, StepData};
use footfall_model::{AnyWalker, Fall, ModelError, ModelKind, Terrain, Walker};

/// The planner's CGW on flat ground (the campaign's planner: slope 0).
fn flat_cgw() -> (AnyWalker, Vec<f64>, Vec<f64>) {
    let (w, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    (w, gait.x, gait.u)
}

/// The slowest forward hip speed over a physical step, whether it walked, and whether the swing
/// foot skimmed under the ground ahead of the shortest step, coming down slower than the
/// margin or rising, before it touched down.
fn slowest_hip(w: &AnyWalker, x: &[f64], u: &[f64]) -> (f64, bool, bool) {
    let s = Settings::default();
    let mut v_min = f64::INFINITY;
    let mut skims = false;
    let r = trajectory(w, x, u, &s.tol, &mut |_, q, _| {
        v_min = v_min.min(-q.phi[0].cos() * q.dphi[0]);
        let foot = w.chain().end_effector(q.base, &q.phi[..q.n]);
        let below = w.terrain().clearance(foot[0], foot[1]) < -1e-9;
        let slow = match w {
            AnyWalker::Cgw(c) => c.foot_descent(q) < PLANNING_MIN_DESCENT_M_S,
            _ => unreachable!(),
        };
        skims |= below && slow && foot[0] - q.base[0] >= w.min_step();
    });
    (v_min, r.is_ok(), skims)
}

#[test]
fn margins_leave_the_nominal_step_alone() {
    let (w, x, u) = flat_cgw();
    let m = w.with_planning_margins(true);
    let s = Settings::default();
    let (mut a, mut b) = (StepData::new(&w), StepData::new(&m));
    step(&w, &mut a, &x, &u, None, &s).unwrap();
    step(&m, &mut b, &x, &u, None, &s).unwrap();
    assert_eq!(a.x_next, b.x_next);
    assert_eq!(a.t_c, b.t_c);
    // and the nominal step keeps its distance from both margins
    let (v, ok, skims) = slowest_hip(&w, &x, &u);
    assert!(!skims);
    assert!(
        ok && v > 2.0 * PLANNING_MIN_HIP_SPEED_M_S,
        "slowest hip {v}"
    );
}

#[test]
fn a_braked_step_is_a_stall_exactly_when_its_hip_crawls() {
    let (w, x, u) = flat_cgw();
    let m = w.with_planning_margins(true);
    let s = Settings::default();
    let mut stalls = 0;
    for i in 0..30 {
        // brake with the front toe, push less with the rear
        let mut ub = u.clone();
        ub[0] = 0.1 * i as f64;
        ub[1] = u[1] * (1.0 - 0.02 * i as f64);
        let (v_min, walks, _) = slowest_hip(&w, &x, &ub);
        let mut d = StepData::new(&m);
        match step(&m, &mut d, &x, &ub, None, &s) {
            Err(ModelError::Fell(Fall::Stalled { speed, .. })) => {
                assert!(speed < PLANNING_MIN_HIP_SPEED_M_S, "{speed}");
                assert!(v_min < PLANNING_MIN_HIP_SPEED_M_S, "i {i}: {v_min}");
                stalls += 1;
            }
            Err(ModelError::Fell(f)) => assert!(!walks || matches!(f, Fall::Grazing { .. })),
            Err(e) => panic!("i {i}: {e}"),
            Ok(_) => {
                assert!(walks);
                assert!(v_min >= PLANNING_MIN_HIP_SPEED_M_S, "i {i}: {v_min}");
                let descent = match &m {
                    AnyWalker::Cgw(c) => c.foot_descent(&d.q_end),
                    _ => unreachable!(),
                };
                assert!(descent >= PLANNING_MIN_DESCENT_M_S, "i {i}: {descent}");
            }
        }
    }
    assert!(stalls > 0, "no brake made the hip crawl");
}

#[test]
fn a_recorded_step_that_crept_over_its_stance_foot_is_a_stall() {
    // issue 11's campaign, seed 2, touchdown 7 (flat ground under it): it walked in the
    // planner's model, a 0.155 m step after the hip crept over the stance foot, and fell in the sim
    let (w, _, _) = flat_cgw();
    let m = w.with_planning_margins(true);
    let s = Settings::default();
    let x = [0.0, 0.7094, -1.6387, 0.6210];
    let u = [0.1406, 6.7449, 0.0019, 4.4596, 0.0016, 5.8153];
    let mut d = StepData::new(&w);
    step(&w, &mut d, &x, &u, None, &s).unwrap();
    let (v_min, _, _) = slowest_hip(&w, &x, &u);
    assert!(v_min < PLANNING_MIN_HIP_SPEED_M_S, "slowest hip {v_min}");
    let mut dm = StepData::new(&m);
    let e = step(&m, &mut dm, &x, &u, None, &s).unwrap_err();
    assert!(matches!(e, ModelError::Fell(Fall::Stalled { .. })), "{e}");
}

#[test]
fn a_touchdown_is_a_graze_exactly_when_the_foot_comes_down_slowly() {
    let (w, x, u) = flat_cgw();
    let m = w.with_planning_margins(true);
    let s = Settings::default();
    let (mut grazes, mut clean) = (0, 0);
    for i in 0..41 {
        // pushes from 6 to 10 N s with the rear toe
        let mut up = u.clone();
        up[1] = 6.0 + 0.1 * i as f64;
        let mut d = StepData::new(&w);
        if step(&w, &mut d, &x, &up, None, &s).is_err() {
            continue;
        }
        let descent = match &w {
            AnyWalker::Cgw(c) => c.foot_descent(&d.q_end),
            _ => unreachable!(),
        };
        let (v_min, _, skims) = slowest_hip(&w, &x, &up);
        let mut dm = StepData::new(&m);
        let r = step(&m, &mut dm, &x, &up, None, &s);
        let clean_touchdown = descent >= PLANNING_MIN_DESCENT_M_S && !skims;
        if clean_touchdown && v_min >= PLANNING_MIN_HIP_SPEED_M_S {
            r.unwrap();
            assert_eq!(dm.x_next, d.x_next);
            clean += 1;
        } else if v_min >= PLANNING_MIN_HIP_SPEED_M_S {
            // the physical touchdown is a graze or follows a skim under the ground ahead: the
            // planner's walker does not count it
            // (a skim that ends within the margin of the shortest step is a short step)
            let e = r.unwrap_err();
            assert!(
                matches!(
                    e,
                    ModelError::Fell(Fall::Grazing { .. } | Fall::ShortStep { .. })
                ),
                "{e}"
            );
            grazes += 1;
        }
    }
    assert!(clean > 0 && grazes > 0, "clean {clean}, grazes {grazes}");
}

#[test]
fn the_foot_approach_is_the_rate_the_clearance_closes_against_finite_differences() {
    // -d(clearance)/dt along the state's own velocity, by central differences of the
    // configuration, against `foot_approach`; on level ground it is the descent, on a 4° ramp
    // down it is less for a foot moving forward
    let (w, x, _) = flat_cgw();
    let ramp = Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [0.2, 0.0], [1.2, -0.0699268], [5.0, -0.0699268]]\n",
    )
    .unwrap();
    let mut checked = 0;
    for (terrain, flat) in [(w.terrain().clone(), true), (ramp, false)] {
        let wt = w.on(terrain);
        let AnyWalker::Cgw(c) = &wt else {
            unreachable!()
        };
        let mut q = footfall_model::FullState::<f64>::zeros(2);
        wt.unproject(&x, &mut q).unwrap();
        for k in 0..5 {
            // the swing leg rotated back by up to 0.2 rad and both legs' rates scaled, so the
            // foot is over the ramp at several places and speeds
            let mut s = q;
            s.phi[1] -= 0.05 * k as f64;
            s.dphi[0] *= 1.0 + 0.1 * k as f64;
            s.dphi[1] *= 1.0 - 0.1 * k as f64;
            let clearance = |eps: f64| {
                let phi = [s.phi[0] + eps * s.dphi[0], s.phi[1] + eps * s.dphi[1]];
                let foot = wt.chain().end_effector(s.base, &phi);
                wt.terrain().clearance(foot[0], foot[1])
            };
            let h = 1e-6;
            let fd = -(clearance(h) - clearance(-h)) / (2.0 * h);
            let approach = c.foot_approach(&s);
            assert!((fd - approach).abs() < 1e-6, "k {k}: fd {fd} vs {approach}");
            let descent = c.foot_descent(&s);
            let foot = wt.chain().end_effector(s.base, &s.phi[..2]);
            if flat {
                assert_eq!(approach, descent);
            } else if (0.25..1.15).contains(&foot[0]) {
                assert!(approach < descent, "k {k}: {approach} vs {descent}");
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 10);
}

#[test]
fn a_touchdown_within_the_short_step_margin_is_a_fall_when_planning() {
    // issue 11, seed 4 of the campaign at aee85f6: the touchdown onto a 1.3° ramp down whose
    // planned braked step (soft gains, a strong front-toe brake) was a 0.150 m catch step that
    // the sim's foot passed under. Brakes about it: where the physics lands a step shorter than
    // the shortest step plus the margin, the planning walker calls it a short step; where it
    // lands a longer one the planning walker lands it too. The stall margin is set to 0 so that
    // only the touchdown margins act.
    use footfall_model::models::cgw::PLANNING_SHORT_STEP_M;
    let terrain = Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [7.7, 0.0], [7.7, -0.016], [10.156, -0.016], \
         [11.25, -0.041057], [13.854, -0.041057]]\n",
    )
    .unwrap();
    let (w, _, _) = flat_cgw();
    let w = w.on(terrain);
    let AnyWalker::Cgw(c) = &w else {
        unreachable!()
    };
    let planning = AnyWalker::Cgw(c.clone().with_min_hip_speed(Some(0.0)));
    let shortest = w.min_step() + PLANNING_SHORT_STEP_M;
    let s = Settings::default();
    let x = [9.8692, 0.4985, -1.2768, -0.2259];
    let (mut short, mut long) = (0, 0);
    for i in 0..41 {
        let u = [2.0 + 0.04 * i as f64, 3.2524, 0.5122, 0.1855, 3.585, 0.0];
        let mut d = StepData::new(&w);
        if step(&w, &mut d, &x, &u, None, &s).is_err() {
            continue;
        }
        let landed = d.x_next[1];
        let mut dm = StepData::new(&planning);
        let r = step(&planning, &mut dm, &x, &u, None, &s);
        if landed < shortest {
            // a fall: the short step itself, or, when the foot swings back out of the margin
            // before the next integration point, the hip over the uncounted contact
            let e = r.unwrap_err();
            assert!(
                matches!(e, ModelError::Fell(_)),
                "i {i}: a {landed:.3} m step: {e}"
            );
            short += matches!(e, ModelError::Fell(Fall::ShortStep { .. })) as usize;
        } else if r.is_ok() {
            assert_eq!(dm.x_next, d.x_next);
            long += 1;
        }
    }
    assert!(short > 0 && long > 0, "short {short}, long {long}");
}

/// The generated 5-link course of seed 5 (issue 11's campaign) as far as its second box.
fn five_link_box_course() -> Terrain {
    Terrain::from_toml_str(
        "name = \"five-link course, seed 5, to its second box\"\n\
         profile = [[-2.0, 0.0], [4.657, 0.0], [4.657, 0.045], [5.234, 0.045], [5.234, 0.0],\n\
                    [7.148, 0.0], [7.148, 0.043], [7.421, 0.043], [7.421, 0.0], [11.35, 0.0]]\n",
    )
    .unwrap()
}

/// The 5-link planner's walker: its stall and short-step margins are on.
fn five_link_with_margins(w: &AnyWalker) -> AnyWalker {
    let m = w.with_planning_margins(true);
    match &m {
        AnyWalker::FiveLink(f) => assert_eq!(f.min_hip_speed, Some(FIVE_LINK_MIN_HIP_SPEED_M_S)),
        _ => unreachable!(),
    }
    m
}

/// The slowest forward hip speed over a 5-link step in the physics, and whether it walked.
fn slowest_five_link_hip(w: &AnyWalker, x: &[f64], u: &[f64]) -> (f64, bool) {
    let s = Settings::default();
    let mut v_min = f64::INFINITY;
    let r = trajectory(w, x, u, &s.tol, &mut |_, q, _| {
        let (_, v) = joint_motion(w.chain(), q, w.hip_joint());
        v_min = v_min.min(v[0]);
    });
    (v_min, r.is_ok())
}

#[test]
fn the_five_link_stall_margin_leaves_its_gait_alone() {
    let (w, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let m = five_link_with_margins(&w);
    let s = Settings::default();
    let (mut a, mut b) = (StepData::new(&w), StepData::new(&m));
    step(&w, &mut a, &gait.x, &gait.u, None, &s).unwrap();
    step(&m, &mut b, &gait.x, &gait.u, None, &s).unwrap();
    assert_eq!(a.x_next, b.x_next);
    assert_eq!(a.t_c, b.t_c);
    let (v, ok) = slowest_five_link_hip(&w, &gait.x, &gait.u);
    assert!(
        ok && v > 2.0 * FIVE_LINK_MIN_HIP_SPEED_M_S,
        "slowest hip {v}"
    );
    // the physical walker and the kept steps' check have no stall margin
    assert!(matches!(
        w.with_gap_clearance_only(0.01),
        AnyWalker::FiveLink(ref f) if f.min_hip_speed.is_none()
    ));
}

#[test]
fn a_recorded_five_link_step_that_crept_onto_a_box_is_a_stall() {
    // issue 11's 5-link campaign, lockstep seed 5, touchdown 19 (measured x, executed u): the
    // step onto the 4.3 cm box walked in the planner's model and took the sim 1.25 s, its hip
    // going backwards; the walker was left too slow for any plan, and stood
    let (w, _) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let w = w.on(five_link_box_course());
    let m = five_link_with_margins(&w);
    let s = Settings::default();
    let x = [
        6.887696091639321,
        0.431731432212513,
        0.12533561833900242,
        0.8201437394465936,
        0.04640559221795609,
        -1.029801624838045,
        -0.6347974271016106,
        1.5589953659459108,
        -1.2277312298210135,
        -4.465794309396388,
    ];
    let u = [
        40.17679562865522,
        37.1713540259309,
        4.574976027873604,
        0.4908204038228023,
        0.37060117640221424,
        0.9774005066461485,
    ];
    let (v_min, walks) = slowest_five_link_hip(&w, &x, &u);
    assert!(walks, "the physics completes the step");
    assert!(v_min < FIVE_LINK_MIN_HIP_SPEED_M_S, "slowest hip {v_min}");
    let mut d = StepData::new(&m);
    let e = step(&m, &mut d, &x, &u, None, &s).unwrap_err();
    match e {
        ModelError::Fell(Fall::Stalled { speed, .. }) => {
            assert!(speed < FIVE_LINK_MIN_HIP_SPEED_M_S, "{speed}")
        }
        e => panic!("not a stall: {e}"),
    }
}

#[test]
fn a_five_link_touchdown_within_the_short_step_margin_is_a_fall_when_planning() {
    // issue 11's 5-link campaign (stall margin alone), lockstep seed 3, the plan from touchdown
    // 12 for touchdown 13 (its x*, u*): over the mapped 3.9 cm box (heights within a millimetre
    // of the truth) a 0.072 m step, a scuff just past the shortest step that the sim's foot
    // missed by a hair and swung on to a 0.46 m step and a fall. A millimetre of box height
    // decides between the two; the planner's walker takes neither short step.
    let (w, _) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let s = Settings::default();
    let x = [
        4.531056337582489,
        0.3697615789889399,
        0.1157293562483569,
        0.8458816062579175,
        0.03969403187733731,
        -1.0858612037122226,
        -0.4142596355301633,
        1.5020236929258073,
        -0.8330074893167426,
        -4.682107366260322,
    ];
    let u = [
        28.892348077684154,
        39.14048990674602,
        2.1657007582420107,
        0.9489633051645286,
        0.2018696441756287,
        0.9899999999983357,
    ];
    let short = w.min_step() + FIVE_LINK_SHORT_STEP_M;
    let (mut short_in_physics, mut long_in_physics, mut short_steps) = (0, 0, 0);
    for i in 0..=16 {
        let h = 0.038 + 0.000_25 * i as f64;
        let course = format!(
            "name = \"five-link course, seed 3, to its step down\"\n\
             profile = [[-2.0, 0.0], [4.75, 0.0], [4.75, {h}], [5.135, {h}],\n\
                        [5.135, 0.0], [6.847, 0.0], [6.847, -0.01], [8.0, -0.01]]\n"
        );
        let w = w.on(Terrain::from_toml_str(&course).unwrap());
        let m = five_link_with_margins(&w);
        let mut d = StepData::new(&w);
        if step(&w, &mut d, &x, &u, None, &s).is_ok() {
            if d.x_next[1] < short {
                short_in_physics += 1;
            } else {
                long_in_physics += 1;
            }
        }
        let mut dm = StepData::new(&m);
        match step(&m, &mut dm, &x, &u, None, &s) {
            Err(ModelError::Fell(Fall::ShortStep { step, .. })) => {
                assert!(step >= w.min_step() && step < short, "box {h}: {step}");
                short_steps += 1;
            }
            Err(_) => {}
            Ok(_) => assert!(dm.x_next[1] >= short, "box {h}: step {}", dm.x_next[1]),
        }
    }
    assert!(
        short_in_physics > 0 && long_in_physics > 0,
        "the physics' steps: {short_in_physics} short, {long_in_physics} long"
    );
    assert!(short_steps >= short_in_physics, "{short_steps} short steps");
}

/// Issue 11's held-out 5-link course 116 (seed 116) to the end of its box.
fn seed_116_course() -> Terrain {
    Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [4.793, 0.0], [4.793, 0.024], [6.708, 0.024], [6.708, 0.058],\n\
                    [7.193, 0.058], [7.193, 0.024], [11.3, 0.024]]\n",
    )
    .unwrap()
}

#[test]
fn a_recorded_five_link_step_that_caught_a_box_corner_is_a_stall() {
    // seed 116, lockstep, touchdown 17 (measured x, executed u), planned without the margins
    // onto the 3.4 cm box 6.6 cm past its face: the sim's swing foot caught the corner at
    // 6.708 m, 2.5 mm under the top, and the walker, left on the face, fell two steps later.
    // In the model the foot skims the corner and walks on over the box; the hip crawls first.
    let x = [
        6.063255287650272,
        0.4357560158662661,
        0.13443191542772318,
        0.5882015742504834,
        0.05221435512521533,
        -1.6540576556093738,
        -0.0846517439688268,
        2.222390146385215,
        -1.004118655729136,
        -5.751545671074757,
    ];
    let u = [
        40.79559686630719,
        28.0572115101144,
        6.561797299152687,
        2.667140098259506,
        0.25504732541288955,
        0.9274649734953642,
    ];
    let (w, _) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let w = w.on(seed_116_course());
    let s = Settings::default();
    let mut lowest = f64::INFINITY;
    trajectory(&w, &x, &u, &s.tol, &mut |_, q, _| {
        let foot = w.chain().end_effector(q.base, &q.phi[..q.n]);
        if (foot[0] - 6.708).abs() <= 0.02 {
            lowest = lowest.min(foot[1] - 0.058);
        }
    })
    .unwrap();
    assert!(lowest.abs() < 2e-3, "lowest near the corner {lowest}");
    let mut d = StepData::new(&w);
    step(&w, &mut d, &x, &u, None, &s).unwrap();
    assert!(d.x_next[0] + d.x_next[1] > 6.9, "{:?}", d.x_next);
    let m = five_link_with_margins(&w);
    let mut d = StepData::new(&m);
    match step(&m, &mut d, &x, &u, None, &s) {
        Err(ModelError::Fell(Fall::Stalled { speed, t })) => {
            assert!(
                speed < FIVE_LINK_MIN_HIP_SPEED_M_S && t > 0.3,
                "{speed} at {t}"
            )
        }
        other => panic!("expected a stall, got {other:?}"),
    }
}

/// A CGW touchdown within the face margin of a step down's edge is a fall for the planner's
/// walker (the map places an edge to within a cell; real-time course 1 of stop 29 fell after a
/// touchdown planned at the mapped edge came down on the lower level) and a touchdown for the
/// physics; the same step with the edge a margin away walks for both.
#[test]
fn a_touchdown_at_a_step_edge_is_a_fall_for_the_planner() {
    use footfall_model::models::cgw::PLANNING_FACE_MARGIN_M;
    let (w, x, u) = flat_cgw();
    let s = Settings::default();
    let mut data = StepData::new(&w);
    step(&w, &mut data, &x, &u, None, &s).unwrap();
    let foothold = data.x_next[0] + data.x_next[1];
    let stepped = |edge: f64| {
        Terrain::new(
            "a step down",
            vec![[-2.0, 0.0], [edge, 0.0], [edge, -0.02], [20.0, -0.02]],
            vec![],
            0.0,
        )
        .unwrap()
    };
    for (edge, at_face) in [
        (foothold + 0.01, true),
        (foothold - 0.01, true),
        (foothold + 0.6 * PLANNING_FACE_MARGIN_M, true),
        (foothold + 0.05, false),
        (foothold - 0.06, false),
    ] {
        let t = stepped(edge);
        let physics = w.on(t.clone());
        let planner = physics.with_planning_margins(true);
        let mut d = StepData::new(&physics);
        assert!(
            step(&physics, &mut d, &x, &u, None, &s).is_ok(),
            "edge {edge}"
        );
        let r = step(&planner, &mut d, &x, &u, None, &s);
        match r {
            Err(ModelError::Fell(Fall::AtFace { face, .. })) => {
                assert!(at_face, "edge {edge} (foothold {foothold})");
                assert_eq!(face, edge);
            }
            Ok(_) => assert!(!at_face, "edge {edge} (foothold {foothold}) walks"),
            Err(e) => panic!("edge {edge} (foothold {foothold}): {e}"),
        }
    }
}
