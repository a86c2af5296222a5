//! The sensors read the true state, with the configured noise.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{cgw_slope, five_link, run_until_event};
use footfall_model::models::clearance;
use footfall_model::Walker;
use footfall_sim::{
    camera_pose, measure, measure_into, Advance, SensorNoise, World, CONTACT_EPS_M,
    FIVE_LINK_CAMERA_HEIGHT_M,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn advance_ticks(world: &mut World, u: &[f64], ticks: usize) {
    let k = world.walker().chain().dynamic_dof();
    let mut f = vec![0.0; k];
    for _ in 0..ticks {
        common::controller_force(world, u, &mut f);
        assert_eq!(world.advance(1e-3, &f), Advance::Ran);
    }
}

#[test]
fn zero_noise_reads_the_true_angles() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for (walker, gait) in [cgw_slope(), five_link()] {
        let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
        advance_ticks(&mut world, &gait.u, 120);
        let m = measure(&world, &SensorNoise::zero(), &mut rng);
        let q = world.state();
        let k = world.walker().chain().dynamic_dof();
        assert_eq!(m.t, world.time());
        assert_eq!(m.encoders.len(), k);
        assert_eq!(m.encoders, q.joint_angles()[..k].to_vec());
        // the encoders rebuild the absolute angles
        let mut phi = 0.0;
        for i in 0..k {
            phi += m.encoders[i];
            assert!((phi - q.phi[i]).abs() < 1e-12);
        }
        assert_eq!(m.imu_angle, q.phi[0]);
        assert_eq!(m.imu_rate, q.dphi[0]);
        let swing = clearance(world.walker().terrain(), world.swing_foot());
        assert_eq!(m.contact, [true, swing <= CONTACT_EPS_M]);
    }
}

#[test]
fn contact_switches_follow_the_swing() {
    let (walker, gait) = cgw_slope();
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let noise = SensorNoise::zero();
    assert_eq!(measure(&world, &noise, &mut rng).contact, [true, true]);
    let mut airborne = 0;
    let k = 2;
    let mut f = vec![0.0; k];
    loop {
        common::controller_force(&world, &gait.u, &mut f);
        let out = world.advance(1e-3, &f);
        let m = measure(&world, &noise, &mut rng);
        let swing = clearance(world.walker().terrain(), world.swing_foot());
        assert_eq!(m.contact, [true, swing <= CONTACT_EPS_M]);
        if !m.contact[1] {
            airborne += 1;
        }
        if let Advance::Touchdown { .. } = out {
            assert_eq!(m.contact, [true, true]);
            break;
        }
    }
    assert!(
        airborne > 100,
        "the swing foot is mostly in the air: {airborne} ticks"
    );
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[test]
fn noise_has_the_configured_statistics() {
    let (walker, gait) = five_link();
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    advance_ticks(&mut world, &gait.u, 100);
    let truth = measure(
        &world,
        &SensorNoise::zero(),
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    let noise = SensorNoise {
        encoder_std_rad: 1e-3,
        imu_angle_std_rad: 5e-3,
        imu_rate_std_rad_s: 2e-2,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 20_000;
    let k = truth.encoders.len();
    let mut enc = vec![vec![]; k];
    let (mut ang, mut rate) = (vec![], vec![]);
    let mut m = truth.clone();
    for _ in 0..n {
        measure_into(&world, &noise, &mut rng, &mut m);
        for i in 0..k {
            enc[i].push(m.encoders[i] - truth.encoders[i]);
        }
        ang.push(m.imu_angle - truth.imu_angle);
        rate.push(m.imu_rate - truth.imu_rate);
        assert_eq!(m.contact, truth.contact);
    }
    let check = |what: &str, v: &[f64], std: f64| {
        let (mean, s) = mean_std(v);
        assert!(
            mean.abs() < 5.0 * std / (n as f64).sqrt(),
            "{what}: mean {mean:e}"
        );
        assert!((s / std - 1.0).abs() < 0.05, "{what}: std {s:e} vs {std:e}");
    };
    for (i, e) in enc.iter().enumerate() {
        check(&format!("encoder {i}"), e, noise.encoder_std_rad);
    }
    check("imu angle", &ang, noise.imu_angle_std_rad);
    check("imu rate", &rate, noise.imu_rate_std_rad_s);
    // channels are independent
    let (m0, s0) = mean_std(&enc[0]);
    let (m1, s1) = mean_std(&enc[1]);
    let cov = enc[0]
        .iter()
        .zip(&enc[1])
        .map(|(a, b)| (a - m0) * (b - m1))
        .sum::<f64>()
        / n as f64;
    assert!((cov / (s0 * s1)).abs() < 0.05);
    // the default is small but not zero
    let d = SensorNoise::default();
    assert!(d.encoder_std_rad > 0.0 && d.imu_angle_std_rad > 0.0 && d.imu_rate_std_rad_s > 0.0);
    assert!(d.encoder_std_rad < 1e-2 && d.imu_angle_std_rad < 1e-2);
}

#[test]
fn the_camera_rides_on_the_hip_or_the_torso() {
    let (walker, gait) = cgw_slope();
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    advance_ticks(&mut world, &gait.u, 50);
    let pose = camera_pose(&world);
    assert_eq!([pose.x, pose.z], world.hip());
    // the CGW's body is the bisector of its legs: near upright while walking
    let angle = -pose.pitch_rad;
    assert!(angle.abs() < 0.5, "{angle}");
    let q = world.state();
    let a = (q.phi[0] - angle).abs();
    let b = (q.phi[1] + std::f64::consts::PI - angle).abs();
    assert!((a - b).abs() < 1e-12 || (a - (2.0 * std::f64::consts::PI - b)).abs() < 1e-12);

    let (walker, gait) = five_link();
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    advance_ticks(&mut world, &gait.u, 50);
    let pose = camera_pose(&world);
    let hip = world.hip();
    let d = [pose.x - hip[0], pose.z - hip[1]];
    assert!(((d[0] * d[0] + d[1] * d[1]).sqrt() - FIVE_LINK_CAMERA_HEIGHT_M).abs() < 1e-12);
    assert!(d[1] > 0.0, "above the hip");
    assert_eq!(pose.pitch_rad, -world.state().phi[2]);
}

#[test]
fn advance_after_touchdown_integrates_nothing() {
    let (walker, gait) = cgw_slope();
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    let Advance::Touchdown { t } = run_until_event(&mut world, &gait.u, 1e-3, 5000) else {
        panic!()
    };
    let q = *world.state();
    assert_eq!(world.advance(1e-3, &[0.0, 0.0]), Advance::Touchdown { t });
    assert_eq!(*world.state(), q);
    assert_eq!(world.time(), t);
    world.apply_impact(&gait.u).unwrap();
    assert!(
        world.apply_impact(&gait.u).is_err(),
        "one impact per touchdown"
    );
    assert_eq!(world.step_index(), 1);
}
