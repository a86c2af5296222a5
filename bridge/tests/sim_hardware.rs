//! The bridge's loop over the simulated robot walks the very walk the sim's own loop
//! (`SimRobot`) walks: same touchdowns, same world state, same estimate, bit for bit (with the
//! realistic odometry errors on both: the same slips and biases).

use std::sync::atomic::AtomicBool;

use footfall_bridge::control_loop::{run, Ending, LoopOptions};
use footfall_bridge::sim_hardware::SimHardware;
use footfall_controller::{Controller, ControllerConfig};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::ModelKind;
use footfall_sim::{Advance, OdometryErrorConfig, SensorNoise, SimRobot, World};

const DT: f64 = 1e-3;
const STEPS: u64 = 6;
const SEED: u64 = 11;

#[test]
fn the_bridge_loop_over_the_simulated_robot_walks_the_sims_walk_bit_for_bit() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        let (walker, gait) = starting_gait(kind, 0.0, &Settings::default()).unwrap();
        let world = World::new(walker.clone(), &gait.x, &gait.u).unwrap();

        // The sim's own loop.
        let mut robot = SimRobot::new(
            world.clone(),
            ControllerConfig::default(),
            &gait.u,
            SensorNoise::default(),
            SEED,
        )
        .with_odometry_error(OdometryErrorConfig::realistic());
        let mut touchdown_times = Vec::new();
        while robot.controller().step_index() < STEPS {
            if let Advance::Touchdown { t } = robot.tick(DT, |_| Ok::<(), ()>(())).unwrap() {
                touchdown_times.push(t);
                robot.touchdown().unwrap();
            }
        }

        // The bridge's loop over the same world.
        let mut ctl = Controller::new(
            walker,
            ControllerConfig::default(),
            world.state(),
            gait.u.clone(),
        );
        let mut hw = SimHardware::new(world, SensorNoise::default(), SEED, DT)
            .with_odometry_error(OdometryErrorConfig::realistic());
        let options = LoopOptions {
            until_step: Some(STEPS),
            paced: false,
            ..LoopOptions::default()
        };
        let s = run(&mut hw, &mut ctl, &options, &AtomicBool::new(false));

        assert_eq!(s.ending, Ending::Steps, "{kind:?}: {s:?}");
        assert_eq!(s.touchdowns, STEPS, "{kind:?}");
        assert_eq!(
            hw.world().step_index(),
            robot.world().step_index(),
            "{kind:?}"
        );
        assert_eq!(
            hw.world().time(),
            robot.world().time(),
            "{kind:?}: touchdown times {touchdown_times:?}"
        );
        assert_eq!(
            hw.world().state(),
            robot.world().state(),
            "{kind:?}: the true state"
        );
        assert_eq!(
            ctl.estimate(),
            robot.controller().estimate(),
            "{kind:?}: the estimate"
        );
        let (odom, truth) = (ctl.odometry_foot()[0], hw.world().stance_foot()[0]);
        assert!(odom - truth > 0.01, "{kind:?}: no slip: {odom} vs {truth}");
        assert_eq!(
            ctl.controls(),
            robot.controller().controls(),
            "{kind:?}: the step's controls"
        );
    }
}

#[test]
fn a_fall_of_the_simulated_walker_ends_the_loop_naming_the_fall() {
    // The CGW started at a fifth of its gait's rates cannot carry its hip over the stance foot:
    // it falls back (or stands) before its third touchdown.
    let (walker, mut gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let n = gait.x.len() / 2;
    for v in &mut gait.x[n..] {
        *v *= 0.2;
    }
    let world = World::new(walker.clone(), &gait.x, &gait.u).unwrap();
    let mut ctl = Controller::new(
        walker,
        ControllerConfig::default(),
        world.state(),
        gait.u.clone(),
    );
    let mut hw = SimHardware::new(world, SensorNoise::zero(), 1, DT);
    let options = LoopOptions {
        until_step: Some(3),
        paced: false,
        ..LoopOptions::default()
    };
    let s = run(&mut hw, &mut ctl, &options, &AtomicBool::new(false));
    assert_eq!(s.ending, Ending::RobotEnded, "{s:?}");
    assert!(
        s.reason.contains("fell") || s.reason.contains("stands"),
        "{}",
        s.reason
    );
}
