//! The planning walkers check their swing foot's path over gaps between integration points and
//! keep it a margin above the lips (issue 11), the 5-link and the CGW alike
//! ([`footfall_model::models::swing_path_in_gap`]): the 5-link's nominal swing skims the ground
//! for its first 20 cm at about 8 mm, the straight-legged CGW's passes within millimetres of it
//! over ±0.12 m of its stance foot, and the check at the points alone with no margin let plans
//! through whose foot, in the sim, dipped into gaps. The physics is unchanged.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::{step, trajectory, Settings, StepData};
use footfall_model::terrain::Terrain;
use footfall_model::{AnyWalker, Fall, FullState, ModelError, ModelKind, Walker};

const MODELS: [ModelKind; 2] = [ModelKind::FiveLink, ModelKind::Cgw];

/// The nominal step's accepted integration points on flat ground: (t, q, foot).
fn swing_points(w: &AnyWalker, x: &[f64], u: &[f64]) -> Vec<(f64, FullState<f64>, [f64; 2])> {
    let s = Settings::default();
    let mut out = Vec::new();
    trajectory(w, x, u, &s.tol, &mut |t, q, _| {
        let foot = w.chain().end_effector(q.base, &q.phi[..q.n]);
        out.push((t, *q, foot));
    })
    .unwrap();
    out
}

/// Two consecutive accepted points whose foot positions are more than 4 mm apart and between
/// which the foot stays low (within 2 cm of the ground).
fn straddle(points: &[(f64, FullState<f64>, [f64; 2])]) -> usize {
    (0..points.len() - 1)
        .find(|&i| {
            let (a, b) = (points[i].2, points[i + 1].2);
            b[0] - a[0] > 0.004 && a[1] < 0.02 && b[1] < 0.02
        })
        .expect("the nominal swing covers 4 mm between two accepted points while low")
}

const SIDE: f64 = 0.0005;

/// Flat ground with a `lip` m high plinth (its sides 0.5 mm wide) whose top holds the gap
/// [g0, g1]: the ground under both accepted points stays flat while the lips stand above the
/// skimming foot.
fn plinth_gap(g0: f64, g1: f64, lip: f64) -> Terrain {
    let profile = vec![
        [-2.0, 0.0],
        [g0 - SIDE, 0.0],
        [g0, lip],
        [g1, lip],
        [g1 + SIDE, 0.0],
        [10.0, 0.0],
    ];
    Terrain::new("plinth gap", profile, vec![[g0, g1]], 0.0).unwrap()
}

#[test]
fn the_swing_path_over_a_gap_between_two_integration_points_is_a_fall_when_planning() {
    for kind in MODELS {
        let (w, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
        let points = swing_points(&w, &gait.x, &gait.u);
        let i = straddle(&points);
        let (a, b) = (points[i].2, points[i + 1].2);
        // a gap over the middle half of that stretch, its lips 1 cm above the foot's lower end
        let (mid, half) = (0.5 * (a[0] + b[0]), 0.25 * (b[0] - a[0]));
        let (g0, g1) = (mid - half, mid + half);
        assert!(g0 - SIDE > a[0] && g1 + SIDE < b[0]);
        let lip = a[1].min(b[1]) + 0.01;
        let terrain = plinth_gap(g0, g1, lip);
        let physical = w.on(terrain.clone());
        let planning = physical.with_planning_margins(true);
        assert!(physical.gap_clearance().is_none() && planning.gap_clearance().is_some());
        let (t0, q0, _) = points[i];
        let (t1, q1, _) = points[i + 1];
        // the point check sees solid ground under both points
        assert!(planning.fall(t0, &q0).is_none(), "{kind:?}");
        assert!(planning.fall(t1, &q1).is_none(), "{kind:?}");
        // the path check finds the foot in the gap, where the physics leaves it to its ticks
        match planning.fall_between(t0, &q0, t1, &q1) {
            Some(Fall::FootInGap { x }) => assert!(g0 < x && x < g1, "{kind:?}: x {x}"),
            other => panic!("{kind:?}: expected the foot in the gap, got {other:?}"),
        }
        assert!(physical.fall_between(t0, &q0, t1, &q1).is_none());
        // the whole step: the planning walker calls it a fall in that gap
        let s = Settings::default();
        let mut d = StepData::new(&planning);
        match step(&planning, &mut d, &gait.x, &gait.u, None, &s) {
            Err(ModelError::Fell(Fall::FootInGap { x })) => {
                assert!(g0 < x && x < g1, "{kind:?}: x {x}")
            }
            other => panic!("{kind:?}: expected a fall into the gap, got {other:?}"),
        }
    }
}

#[test]
fn the_path_check_leaves_a_foot_clear_of_the_gap_alone() {
    for kind in MODELS {
        let (w, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
        let margin = w.with_planning_margins(true).gap_clearance().unwrap();
        let points = swing_points(&w, &gait.x, &gait.u);
        let i = straddle(&points);
        let (a, b) = (points[i].2, points[i + 1].2);
        let (mid, half) = (0.5 * (a[0] + b[0]), 0.25 * (b[0] - a[0]));
        let (g0, g1) = (mid - half, mid + half);
        let low = a[1].min(b[1]);
        // lips just below the margin under the foot: clear; just above: a fall
        let s = Settings::default();
        let clear = plinth_gap(g0, g1, low - margin - 0.003);
        let physical = w.on(clear);
        let planning = physical.with_planning_margins(true);
        let mut d = StepData::new(&planning);
        step(&planning, &mut d, &gait.x, &gait.u, None, &s).unwrap();
        let mut nominal = StepData::new(&physical);
        step(&physical, &mut nominal, &gait.x, &gait.u, None, &s).unwrap();
        assert_eq!(
            d.x_next, nominal.x_next,
            "{kind:?}: the check does not change the step"
        );
        let (t0, q0, _) = points[i];
        let (t1, q1, _) = points[i + 1];
        let high = w
            .on(plinth_gap(g0, g1, low - margin + 0.003))
            .with_planning_margins(true);
        assert!(
            matches!(
                high.fall_between(t0, &q0, t1, &q1),
                Some(Fall::FootInGap { .. })
            ),
            "{kind:?}"
        );
    }
}
