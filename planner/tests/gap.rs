//! Gap crossing by energy management with the NIP (Fig 7.4), on the real model.

use footfall_model::models::InvertedPendulum;
use footfall_model::Terrain;
use footfall_planner::energy::curve_of_capture;
use footfall_planner::gap::{cross_gap, nominal_step, GapSettings, Phase};

fn walker(gap: [f64; 2]) -> InvertedPendulum {
    let text = format!(
        "profile = [[-5.0, 0.0], [30.0, 0.0]]\nslope = {}\ngaps = [[{}, {}]]\n",
        3f64.to_radians(),
        gap[0],
        gap[1]
    );
    InvertedPendulum::thesis(Terrain::from_toml_str(&text).unwrap()).unwrap()
}

#[test]
fn the_walker_accumulates_energy_crosses_and_returns_to_nominal() {
    let w = walker([6.0, 6.8]);
    let s = GapSettings::default();
    let r = cross_gap(&w, 0.0, &s).unwrap();
    assert!(r.crossed && !r.fell, "{:?}", r.reason);
    let n = r.crossing_step.unwrap();
    // the crossing lands beyond the far lip, after short steps that gained energy
    let landing = r.steps[n - 1];
    assert!(landing.foothold_x > 6.8);
    let accumulated: Vec<_> = r
        .steps
        .iter()
        .filter(|s| s.phase == Phase::Accumulate)
        .collect();
    assert!(accumulated.len() >= 2);
    for w2 in accumulated.windows(2) {
        assert!(
            w2[1].energy_j > w2[0].energy_j,
            "energy must grow while accumulating"
        );
    }
    // at the nominal energy the far lip is out of reach from the last foothold before the gap
    let before = r.steps[n - 2];
    let need = 6.8 + s.lip_margin - before.foothold_x;
    let dz = -need * 3f64.to_radians().tan();
    let reach_nominal = curve_of_capture(&w, s.nominal_energy, dz).unwrap();
    assert!(
        need > reach_nominal,
        "the gap is crossable at nominal energy: {need} <= {reach_nominal}"
    );
    // the crossing loses energy and the walk ends near the nominal energy
    assert!(r.energy_lost_j.unwrap() > 0.0);
    let last = r.steps.last().unwrap();
    assert!(
        (last.energy_j - s.nominal_energy).abs() < 0.5,
        "ends at {} J",
        last.energy_j
    );
}

#[test]
fn a_gap_too_wide_is_reported_not_walked_into() {
    let w = walker([6.0, 7.6]);
    let r = cross_gap(&w, 0.0, &GapSettings::default()).unwrap();
    assert!(!r.crossed, "{:#?}", r);
    assert!(!r.fell, "the rule must stop before the gap, not fall in");
    assert!(
        r.reason
            .as_deref()
            .unwrap_or("")
            .contains("curve of capture"),
        "{:?}",
        r.reason
    );
}

#[test]
fn the_nominal_step_is_steady() {
    let w = InvertedPendulum::thesis(Terrain::sloped(3f64.to_radians())).unwrap();
    let step = nominal_step(&w, 10.5).unwrap();
    let dz = -step * 3f64.to_radians().tan();
    let e = footfall_planner::energy::post_impact_energy(&w, 10.5, step, dz).unwrap();
    assert!((e - 10.5).abs() < 1e-9);
}

#[test]
fn the_report_of_the_default_gap() {
    use footfall_planner::gap::{gap_report, gap_terrain, DEFAULT_ENERGY, DEFAULT_GAP, START_X};
    let slope = 3f64.to_radians();
    let w = InvertedPendulum::thesis(gap_terrain(slope, DEFAULT_GAP).unwrap()).unwrap();
    let nominal = nominal_step(&w, DEFAULT_ENERGY).unwrap();
    let s = GapSettings {
        nominal_energy: DEFAULT_ENERGY,
        ..Default::default()
    };
    let walk = cross_gap(&w, START_X, &s).unwrap();
    let r = gap_report(&w, slope, DEFAULT_ENERGY, nominal, s, walk);
    let c = &r.crossing;
    assert!(c.crossed && !c.fell, "{:?}", c.reason);
    assert!(r.accumulate_steps >= 2);
    assert!(c.steps.last().unwrap().capture_dx.is_none());
    assert_eq!(c.steps[0].step_m, c.steps[0].foothold_x - START_X);
    assert_eq!(c.steps[0].phase.name(), "nominal");
    assert_eq!(r.mgl_j, w.mgl());
    assert!(
        r.outcome().starts_with("crossed the gap at step"),
        "{}",
        r.outcome()
    );
    // the walk's keys sit beside the report's own
    let v = serde_json::to_value(&r).unwrap();
    for key in [
        "steps",
        "crossed",
        "crossing_step",
        "gap",
        "nominal_step_m",
        "thesis",
    ] {
        assert!(v.get(key).is_some(), "{key} missing in {v}");
    }
    assert_eq!(v["steps"][0]["phase"], "nominal");
}

#[test]
fn walk_gap_checks_its_inputs_and_walks_the_default_gap() {
    use footfall_planner::gap::{walk_gap, GapError, DEFAULT_ENERGY, DEFAULT_GAP};
    let slope = 3f64.to_radians();
    let r = walk_gap(slope, DEFAULT_GAP, DEFAULT_ENERGY).unwrap();
    assert!(r.crossing.crossed, "{}", r.outcome());
    for (gap, energy, slope) in [
        ([3.0, 2.0], DEFAULT_ENERGY, slope),
        ([-1.0, 0.5], DEFAULT_ENERGY, slope),
        ([3.0, 31.0], DEFAULT_ENERGY, slope),
        (DEFAULT_GAP, 9.0, slope),
        (DEFAULT_GAP, f64::NAN, slope),
        (DEFAULT_GAP, DEFAULT_ENERGY, 0.0),
        ([0.3, 0.6], DEFAULT_ENERGY, slope),
    ] {
        let e = walk_gap(slope, gap, energy).unwrap_err();
        let want = match e {
            GapError::Order(..) => gap[0] >= gap[1],
            GapError::Outside(..) => gap[0] <= 0.0 || gap[1] >= 30.0,
            GapError::Energy { mgl, .. } => mgl == 10.0 && (energy.is_nan() || energy <= 10.0),
            GapError::Nominal { .. } => slope == 0.0,
            GapError::FirstTouchdown { first, .. } => first > 0.3,
            _ => false,
        };
        assert!(want, "{gap:?} at {energy} J on {slope}: {e}");
    }
    let e = walk_gap(slope, [0.3, 0.6], DEFAULT_ENERGY).unwrap_err();
    assert!(e.to_string().contains("first touchdown"), "{e}");
}

/// Fig 7.4's four numbers (7 accumulating steps, the crossing at step 9, ≈ 4.5 J lost crossing,
/// 10.05 J after) from `footfall gap --thesis`'s walk, within ±1 step and ±0.5 J (issue 17).
#[test]
fn the_thesis_gap_reproduces_fig_7_4() {
    use footfall_planner::gap::{walk_thesis_gap, GapCase, THESIS};
    let r = walk_thesis_gap().unwrap();
    let c = &r.crossing;
    assert!(c.crossed && !c.fell, "{}", r.outcome());
    assert_eq!(r.case, GapCase::Thesis);
    let steps = |got: usize, want: usize| got.abs_diff(want) <= 1;
    assert!(
        steps(r.accumulate_steps, THESIS.accumulate_steps),
        "{} accumulating steps",
        r.accumulate_steps
    );
    let n = c.crossing_step.unwrap();
    assert!(steps(n, THESIS.crossing_step), "crossing at step {n}");
    let (lost, after) = (c.energy_lost_j.unwrap(), c.energy_after_j.unwrap());
    assert!((lost - THESIS.energy_lost_j).abs() <= 0.5, "{lost} J lost");
    assert!(
        (after - THESIS.energy_after_j).abs() <= 0.5,
        "{after} J after"
    );
    // the energy came from the descent: the default 3° case, on the same rule, gains far less
    let before = c.steps[n - 1].energy_j;
    assert!((before - 14.5).abs() <= 0.5, "{before} J before crossing");
    let default = footfall_planner::gap::walk_gap(
        3f64.to_radians(),
        footfall_planner::gap::DEFAULT_GAP,
        footfall_planner::gap::DEFAULT_ENERGY,
    )
    .unwrap();
    let k = default.crossing.crossing_step.unwrap();
    assert!(default.crossing.steps[k - 1].energy_j < before - 2.0);
    assert_eq!(default.case, GapCase::Given);
}
