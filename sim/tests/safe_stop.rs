//! The 5-link's safe stop on the simulated robot: with the planner gone, the controller takes
//! the capture step and the walker stands instead of falling, from the gait and from states
//! around it (a push before the stop), with sensor noise.

use footfall_controller::{ControllerConfig, StepSource};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::ModelKind;
use footfall_sim::{Advance, SensorNoise, SimRobot, World};

/// How a walk without a planner from touchdown `gone_at` on ended.
#[derive(Debug)]
enum Ending {
    Stood { captures: usize },
    Fell(String),
    WalksOn,
}

/// The 5-link from its gait, a hip push of `push` N s at 0.2 s, the planner gone from
/// touchdown `gone_at` on (1: never there), under the controller configuration `cfg`.
fn walk(cfg: &ControllerConfig, gone_at: u64, push: f64, seed: u64) -> Ending {
    let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let world = World::new(walker, &gait.x, &gait.u).unwrap();
    let mut r = SimRobot::new(world, cfg.clone(), &gait.u, SensorNoise::default(), seed)
        .with_pushes(&[[0.2, push]]);
    r.controller_mut().set_planner_alive(gone_at > 1);
    let mut captures = 0;
    let mut touchdowns = 0;
    for _ in 0..20_000 {
        match r.tick(1e-3, |_| Ok::<(), ()>(())).unwrap() {
            Advance::Ran => {}
            Advance::Touchdown { .. } => {
                touchdowns += 1;
                if touchdowns == gone_at {
                    r.controller_mut().set_planner_alive(false);
                }
                if r.touchdown().unwrap().source == StepSource::CaptureStep {
                    captures += 1;
                }
                if captures > 4 {
                    return Ending::WalksOn;
                }
            }
            Advance::Stood { .. } => return Ending::Stood { captures },
            Advance::Fell(f) => return Ending::Fell(f.to_string()),
        }
    }
    Ending::WalksOn
}

#[test]
fn the_five_links_capture_step_stands_it_up_from_around_the_gait() {
    let cfg = ControllerConfig::default();
    let mut failed = Vec::new();
    for gone_at in [1, 2, 4, 7] {
        for push in [-3.0, -1.5, 0.0, 1.5, 3.0] {
            match walk(&cfg, gone_at, push, gone_at * 10 + 1) {
                Ending::Stood { captures } if (1..=3).contains(&captures) => {}
                other => failed.push(format!("gone at {gone_at}, push {push:+}: {other:?}")),
            }
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

#[test]
fn the_short_stiff_capture_step_it_replaced_falls_from_the_gait() {
    // the earlier defaults: a 0.1 m step under stiff hip gains, the same step after it
    let mut cfg = ControllerConfig::default();
    cfg.capture.five_link_step = 0.1;
    cfg.capture.five_link_kp3 = 40.0;
    cfg.capture.five_link_kp4 = 60.0;
    cfg.capture.five_link_catch_step = 0.1;
    match walk(&cfg, 1, 0.0, 11) {
        Ending::Fell(reason) => assert!(reason.contains("hip"), "{reason}"),
        other => panic!("the old capture step should fall from the gait: {other:?}"),
    }
}
