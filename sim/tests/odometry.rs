//! The robot's odometry: with perfect sensors and no odometry error the controller's estimate
//! of the camera pose (odometry stance foot + filter angles through the shared mount geometry)
//! is the true one, over a walk that steps onto a box and down again; with the odometry errors
//! of the simulated robot (foot slip, encoder and gyro bias) it is not, by what they say.

mod common;

use footfall_controller::ControllerConfig;
use footfall_model::terrain::Terrain;
use footfall_sim::{
    camera_pose, measure, Advance, OdometryError, OdometryErrorConfig, SensorNoise, SimRobot, World,
};
use rand::SeedableRng;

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

#[test]
fn slips_the_robot_is_not_told_of_make_its_odometry_overestimate_the_distance() {
    let (w, gait) = common::five_link();
    let world = World::new(w, &gait.x, &gait.u).expect("world");
    let slip_only = OdometryErrorConfig {
        slip_mean_fraction: -0.02,
        ..OdometryErrorConfig::default()
    };
    let mut robot = SimRobot::new(
        world,
        ControllerConfig::default(),
        &gait.u,
        SensorNoise::zero(),
        3,
    )
    .with_odometry_error(slip_only);
    let x0 = robot.world().stance_foot()[0];
    let (mut steps, mut slips) = (0, 0.0);
    while steps < 8 {
        if let Advance::Touchdown { .. } = robot.tick(1e-3, |_| Ok::<(), ()>(())).expect("tick") {
            let step = footfall_sim::step_length(robot.world());
            robot.touchdown().expect("impact");
            slips += -0.02 * step;
            steps += 1;
            let foot = robot.world().stance_foot();
            assert_eq!(foot[1], 0.0, "the slipped foot is on the ground");
        }
        assert!(robot.world().time() < 20.0, "no 8 steps");
    }
    let truth = robot.world().stance_foot()[0];
    let odom = robot.controller().odometry_foot()[0];
    let walked = truth - x0;
    eprintln!(
        "walked {walked:.3} m, odometry {:.3} m, slips {slips:.4} m",
        odom - x0
    );
    // the odometry misses exactly the slips (its own chain is exact with perfect sensors)
    assert!(
        ((truth - odom) - slips).abs() < 1e-6,
        "{truth} - {odom} vs {slips}"
    );
    let drift = (odom - truth) / walked;
    assert!(
        (drift - 0.02).abs() < 0.002,
        "drift {drift} of the distance"
    );
}

#[test]
fn a_slip_across_a_gap_is_not_applied() {
    let (w, gait) = common::five_link();
    // the first touchdown lands at 0.725 m; a gap 5 cm behind it
    let terrain = Terrain::new(
        "gap behind",
        vec![[-2.0, 0.0], [12.0, 0.0]],
        vec![[0.6, 0.65]],
        0.0,
    )
    .expect("terrain");
    let world = World::new(w.on(terrain), &gait.x, &gait.u).expect("world");
    let run = |slip: f64| {
        let mut world = world.clone();
        let out = common::run_until_event(&mut world, &gait.u, 1e-3, 5000);
        assert!(matches!(out, Advance::Touchdown { .. }), "{out:?}");
        let foot = world.swing_foot();
        assert!((foot[0] - 0.725).abs() < 0.01, "landed at {foot:?}");
        let applied = world.apply_impact_slipping(&gait.u, slip).expect("impact");
        (applied, world.stance_foot(), foot)
    };
    let (applied, foot, landed) = run(-0.01);
    assert_eq!(applied, -0.01);
    assert_eq!(foot, [landed[0] - 0.01, 0.0]);
    let (applied, foot, landed) = run(-0.1);
    assert_eq!(applied, 0.0, "a slip into the gap");
    assert_eq!(foot, landed);
}

#[test]
fn encoder_and_gyro_biases_are_constant_offsets_of_the_readings() {
    let (w, gait) = common::five_link();
    let world = World::new(w, &gait.x, &gait.u).expect("world");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let exact = measure(&world, &SensorNoise::zero(), &mut rng);
    let cfg = OdometryErrorConfig::realistic();
    let err = OdometryError::new(cfg, exact.encoders.len(), 9);
    let mut biased = exact.clone();
    err.bias(&mut biased);
    let bias: Vec<f64> = biased
        .encoders
        .iter()
        .zip(&exact.encoders)
        .map(|(b, e)| b - e)
        .collect();
    assert!(
        bias.iter().all(|b| b.abs() > 1e-7 && b.abs() < 5e-3),
        "{bias:?}"
    );
    assert!((biased.imu_rate - exact.imu_rate - 0.005).abs() < 1e-12);
    assert_eq!(biased.imu_angle, exact.imu_angle);
    // the same biases every reading; another seed draws others
    let mut again = exact.clone();
    err.bias(&mut again);
    assert_eq!(again, biased);
    let mut other = exact.clone();
    OdometryError::new(cfg, exact.encoders.len(), 10).bias(&mut other);
    assert_ne!(other.encoders, biased.encoders);
    // no odometry error adds nothing
    let mut same = exact.clone();
    OdometryError::new(OdometryErrorConfig::default(), exact.encoders.len(), 9).bias(&mut same);
    assert_eq!(same, exact);
}
