//! The planner plans over gaps widened by a margin (`MpcSettings::gap_margin_m`), but the
//! stance foot and the touchdown under way are where they are: a foot that landed within the
//! margin of a lip left every replan without a state to plan from ("foothold x lies in the gap"),
//! and the robot walked on its stale plan into the next gap (issue 11, CGW seed 67 with the
//! planning margins of `cgw4`).

use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{FullState, ModelKind, Terrain, Walker};
use footfall_planner::mpc::{clear_of, widen_gaps};

fn course() -> Terrain {
    Terrain::new(
        "two gaps",
        vec![[-2.0, 0.0], [10.0, 0.0]],
        vec![[1.0, 1.1], [3.0, 3.05]],
        0.0,
    )
    .unwrap()
}

fn assert_gaps(got: &[[f64; 2]], want: &[[f64; 2]]) {
    assert_eq!(got.len(), want.len(), "{got:?} against {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g[0] - w[0]).abs() < 1e-12 && (g[1] - w[1]).abs() < 1e-12,
            "{got:?} against {want:?}"
        );
    }
}

#[test]
fn the_widening_stops_short_of_the_committed_feet() {
    let t = course();
    let wide = widen_gaps(t.clone(), 0.05);
    assert_gaps(&wide.gaps, &[[0.95, 1.15], [2.95, 3.1]]);
    // a stance foot 2 cm past the far lip and a touchdown 3 cm before the next near lip
    let c = clear_of(wide.clone(), &t.gaps, &[1.12, 2.97]);
    assert_gaps(&c.gaps, &[[0.95, 1.12], [2.97, 3.1]]);
    // points clear of the widening, or in a true gap, change nothing
    assert_eq!(
        clear_of(wide.clone(), &t.gaps, &[0.5, 1.05, 2.0]).gaps,
        wide.gaps
    );
    // the walker can stand there again: D⁻¹ of a touchdown from 1.12 m
    let (w, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let x = [1.12, gait.x[1], gait.x[2], gait.x[3]];
    let mut q = FullState::<f64>::zeros(2);
    assert!(w.on(wide).unproject(&x, &mut q).is_err());
    w.on(c).unproject(&x, &mut q).unwrap();
}
