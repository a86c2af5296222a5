//! The robot's odometry: with perfect sensors and no odometry error the controller's estimate
//! of the camera pose (odometry stance foot + filter angles through the shared mount geometry)
//! is the true one, over a walk that steps onto a box and down again.

mod common;

use footfall_controller::ControllerConfig;
use footfall_model::terrain::Terrain;
use footfall_sim::{camera_pose, Advance, SensorNoise, SimRobot, World};

/// Walk `steps` touchdowns of the nominal gait; returns the largest |estimated − true| camera
/// position and pitch seen at any tick, and the true stance feet.
fn walk(robot: &mut SimRobot, steps: u64) -> (f64, f64, Vec<[f64; 2]>) {
    let (mut worst_pos, mut worst_pitch) = (0.0f64, 0.0f64);
    let mut feet = Vec::new();
    for _ in 0..20_000 {
        let out = robot
            .tick(1e-3, |r| {
                let est = r.controller().sensor_pose_estimate();
                let truth = camera_pose(r.world());
                worst_pos = worst_pos.max((est.x - truth.x).hypot(est.z - truth.z));
                worst_pitch = worst_pitch.max((est.pitch_rad - truth.pitch_rad).abs());
                Ok::<(), ()>(())
            })
            .expect("tick");
        match out {
            Advance::Ran => {}
            Advance::Touchdown { .. } => {
                robot.touchdown().expect("impact");
                let foot = robot.world().stance_foot();
                let odom = robot.controller().odometry_foot();
                assert!(
                    (odom[0] - foot[0]).abs() < 1e-9 && (odom[1] - foot[1]).abs() < 1e-9,
                    "touchdown {}: odometry foot {odom:?}, true {foot:?}",
                    feet.len() + 1
                );
                feet.push(foot);
                if feet.len() as u64 >= steps {
                    break;
                }
            }
            other => panic!("the walk ended after {} steps: {other:?}", feet.len()),
        }
    }
    (worst_pos, worst_pitch, feet)
}

#[test]
fn with_perfect_sensors_the_estimated_camera_pose_is_the_true_one() {
    let (w, gait) = common::five_link();
    let terrain = Terrain::new(
        "box",
        vec![
            [-2.0, 0.0],
            [1.2, 0.0],
            [1.2, 0.01],
            [2.0, 0.01],
            [2.0, 0.0],
            [12.0, 0.0],
        ],
        vec![],
        0.0,
    )
    .expect("terrain");
    let w = w.on(terrain);
    let world = World::new(w, &gait.x, &gait.u).expect("world");
    let cfg = ControllerConfig::default();
    let mut robot = SimRobot::new(world, cfg, &gait.u, SensorNoise::zero(), 3);
    let (pos, pitch, feet) = walk(&mut robot, 8);
    eprintln!("feet {feet:?}, worst position error {pos:e} m, pitch {pitch:e} rad");
    assert!(
        feet.iter().any(|f| f[1] > 0.005),
        "no step onto the box: {feet:?}"
    );
    assert!(
        feet.last().is_some_and(|f| f[1].abs() < 1e-9),
        "not down again: {feet:?}"
    );
    assert!(pos < 1e-9, "camera position error {pos:e} m");
    assert!(pitch < 1e-9, "camera pitch error {pitch:e} rad");
}

#[test]
fn with_perfect_sensors_the_cgws_estimated_camera_pose_is_the_true_one_down_a_slope() {
    // the odometry's z follows the slope down without reading the terrain
    let (w, gait) = common::cgw_slope();
    let world = World::new(w, &gait.x, &gait.u).expect("world");
    let mut robot = SimRobot::new(
        world,
        ControllerConfig::default(),
        &gait.u,
        SensorNoise::zero(),
        3,
    );
    let (pos, pitch, feet) = walk(&mut robot, 6);
    eprintln!("feet {feet:?}, worst position error {pos:e} m, pitch {pitch:e} rad");
    assert!(
        feet.last().is_some_and(|f| f[1] < -0.1),
        "not down the slope: {feet:?}"
    );
    assert!(pos < 1e-9, "camera position error {pos:e} m");
    assert!(pitch < 1e-9, "camera pitch error {pitch:e} rad");
}
