//! The reports `footfall gait` and `footfall step` print (moved from `deploy`).

use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::report::{gait_report, step_report, Source};
use footfall_model::ModelKind;

#[test]
fn cgw_gait_on_three_degrees() {
    let slope = 3f64.to_radians();
    let settings = Settings::default();
    let (w, gait) = starting_gait(ModelKind::Cgw, slope, &settings).unwrap();
    let r = gait_report(ModelKind::Cgw, slope, &w, &gait, &settings).unwrap();
    assert_eq!(r.section.len(), 4);
    assert_eq!(r.absolute_angles_rad.len(), 2);
    assert!(r.stable);
    assert!(
        r.step_length_m > 0.3 && r.step_length_m < 0.8,
        "{}",
        r.step_length_m
    );
    // at touchdown the stance leg leans forward (negative) and the swing leg points from the
    // hip down and forward: between -180° and -90°
    let (stance, swing) = (r.absolute_angles_rad[0], r.absolute_angles_rad[1]);
    assert!(
        stance < 0.0 && swing > -std::f64::consts::PI && swing < -std::f64::consts::FRAC_PI_2,
        "{:?}",
        r.absolute_angles_rad
    );
    // on a slope the legs straddle the hip: stance leaning forward, swing leaning back
    assert!(
        r.leg_angles_rad[0] < 0.0 && r.leg_angles_rad[1] > 0.0,
        "{:?}",
        r.leg_angles_rad
    );
    assert_eq!(r.eigenvalues.len(), 3);
}

#[test]
fn steps_from_the_starting_gait() {
    let slope = 3f64.to_radians();
    let settings = Settings::default();
    let (w, g) = starting_gait(ModelKind::Cgw, slope, &settings).unwrap();
    let sources = [Source::StartingGait; 2];
    let r = step_report(
        ModelKind::Cgw,
        slope,
        &w,
        g.x,
        g.u,
        sources,
        JacobianMethod::Analytic,
        &settings,
    )
    .unwrap();
    assert_eq!(r.state_source, "starting gait");
    assert_eq!(r.a.len(), 4);
    assert!(r.a.iter().all(|row| row.len() == 4));
    assert_eq!(r.b.len(), 4);
    assert!(r.b.iter().all(|row| row.len() == 6));
    // a period-one gait: the next state is the same, one step further
    assert!((r.x_next[0] - r.state[1]).abs() < 1e-8);
    for i in 1..4 {
        assert!(
            (r.x_next[i] - r.state[i]).abs() < 1e-8,
            "{:?} vs {:?}",
            r.x_next,
            r.state
        );
    }
    // passive walker downhill: what the impact takes, the slope gives back
    assert!(r.energy_after_impact_j < r.energy_before_j);
    assert!((r.energy_after_j - r.energy_after_impact_j).abs() < 1e-6 * r.energy_before_j.abs());
}
