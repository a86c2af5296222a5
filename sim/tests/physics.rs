//! Physics invariants and agreement with the model's Poincaré map.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{cgw_slope, five_link, max_abs_diff, run_until_event};
use footfall_model::chain::solve_dense;
use footfall_model::gait::starting_gait;
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::{AnyWalker, FullState, ModelKind, Walker};
use footfall_sim::{Advance, World};

#[test]
fn energy_is_conserved_over_a_passive_swing() {
    let (walker, gait) = cgw_slope();
    assert!(walker.chain().links().iter().all(|l| l.friction == 0.0));
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    let e0 = world.energy();
    let mut worst: f64 = 0.0;
    let mut ticks = 0;
    let t = loop {
        ticks += 1;
        assert!(ticks < 5000, "no touchdown");
        match world.advance(1e-3, &[0.0, 0.0]) {
            Advance::Ran => worst = worst.max(((world.energy() - e0) / e0).abs()),
            Advance::Touchdown { t } => break t,
            other => panic!("{other:?}"),
        }
    };
    worst = worst.max(((world.energy() - e0) / e0).abs());
    println!("passive CGW swing of {t:.4} s: relative energy drift {worst:.2e}");
    assert!(t > 0.3, "a whole swing, not a scuff: t = {t}");
    assert!(worst <= 1e-9, "relative energy drift {worst:e}");
}

/// Touchdown section state after one step under the held controller at tick `dt`, and the
/// touchdown time.
fn zoh_step(walker: &AnyWalker, x0: &[f64], u: &[f64], dt: f64) -> (Vec<f64>, f64) {
    let mut world = World::new(walker.clone(), x0, u).unwrap();
    match run_until_event(&mut world, u, dt, (5.0 / dt) as usize) {
        Advance::Touchdown { t } => (world.section_state(u), t),
        other => panic!("dt = {dt}: {other:?}"),
    }
}

fn zoh_converges(walker: &AnyWalker, x0: &[f64], u: &[f64], tol_1ms: f64) {
    let settings = Settings::default();
    let mut data = StepData::new(walker);
    let out = step(walker, &mut data, x0, u, None, &settings).unwrap();
    let mut errors = vec![];
    for dt in [1e-3, 1e-4] {
        let (x, t) = zoh_step(walker, x0, u, dt);
        let e = max_abs_diff(&x, &data.x_next);
        println!(
            "{}: dt = {dt:e}: |x - P(x0, u)| = {e:.3e}, |t - t_c| = {:.3e}",
            walker.kind().name(),
            (t - out.t_c).abs()
        );
        errors.push(e);
    }
    assert!(errors[0] < tol_1ms, "1 ms: {}", errors[0]);
    // first order in dt: ten times finer is several times closer
    assert!(
        errors[1] < 0.3 * errors[0],
        "0.1 ms ({:e}) not much closer than 1 ms ({:e})",
        errors[1],
        errors[0]
    );
}

#[test]
fn zoh_step_of_the_cgw_converges_to_the_poincare_map() {
    let (walker, gait) = cgw_slope();
    // off the gait, with the hip PD about the nominal swing acting
    let mut x0 = gait.x.clone();
    x0[2] *= 1.03;
    x0[3] *= 0.97;
    let u = [0.0, 0.0, 5.0, 30.0, 0.5, 3.0];
    zoh_converges(&walker, &x0, &u, 1e-2);
}

#[test]
fn zoh_step_of_the_five_link_converges_to_the_poincare_map() {
    let (walker, gait) = five_link();
    zoh_converges(&walker, &gait.x, &gait.u, 5e-2);
}

#[test]
fn exact_event_timing_is_independent_of_the_tick() {
    // with zero force the hold is exact: every tick length gives the same touchdown
    let (walker, gait) = cgw_slope();
    let settings = Settings::default();
    let mut data = StepData::new(&walker);
    let out = step(&walker, &mut data, &gait.x, &gait.u, None, &settings).unwrap();
    for dt in [1e-3, 7.3e-4, 1e-2] {
        let (x, t) = zoh_step(&walker, &gait.x, &gait.u, dt);
        assert!(
            (t - out.t_c).abs() < 1e-9,
            "dt {dt}: t {t} vs t_c {}",
            out.t_c
        );
        assert!(max_abs_diff(&x, &data.x_next) < 1e-8, "dt {dt}");
    }
}

#[test]
fn a_nip_step_matches_the_poincare_map() {
    // one dynamic link, a kinematic swing leg and a guard that depends on u
    let settings = Settings::default();
    let (walker, gait) = starting_gait(ModelKind::Nip, 0.0524, &settings).unwrap();
    assert_eq!(walker.chain().dynamic_dof(), 1);
    let mut data = StepData::new(&walker);
    let out = step(&walker, &mut data, &gait.x, &gait.u, None, &settings).unwrap();
    let (x, t) = zoh_step(&walker, &gait.x, &gait.u, 1e-3);
    assert!((t - out.t_c).abs() < 1e-9, "t {t} vs {}", out.t_c);
    assert!(
        max_abs_diff(&x, &data.x_next) < 1e-8,
        "{x:?} vs {:?}",
        data.x_next
    );
}

#[test]
fn ten_passive_cgw_steps_walk() {
    let (walker, gait) = cgw_slope();
    let mut world = World::new(walker, &gait.x, &gait.u).unwrap();
    for n in 0..10 {
        match run_until_event(&mut world, &gait.u, 1e-3, 5000) {
            Advance::Touchdown { .. } => {}
            other => panic!("step {n}: {other:?}"),
        }
        let x = world.section_state(&gait.u);
        assert!(
            max_abs_diff(&x[1..], &gait.x[1..]) < 1e-6,
            "step {n}: {x:?} vs {:?}",
            gait.x
        );
        world.apply_impact(&gait.u).unwrap();
    }
    assert_eq!(world.step_index(), 10);
    // touchdown 0 already put the stance foot one step ahead
    let walked = world.stance_foot()[0];
    assert!(
        (walked - 11.0 * gait.x[1]).abs() < 1e-5,
        "walked {walked} m"
    );
    assert!((world.time() - 10.0 * gait.period_s).abs() < 1e-6);
}

fn momentum_through_impact(walker: AnyWalker, x0: &[f64], u: &[f64], u_impact: &[f64]) {
    let name = walker.kind().name();
    let mut world = World::new(walker, x0, u).unwrap();
    match run_until_event(&mut world, u, 1e-3, 5000) {
        Advance::Touchdown { .. } => {}
        other => panic!("{other:?}"),
    }
    let foot = world.swing_foot();
    let before = world.angular_momentum_about(foot);
    world.apply_impact(u_impact).unwrap();
    assert_eq!(world.stance_foot(), foot);
    let after = world.angular_momentum_about(world.stance_foot());
    println!("{name}: L about the new foot {before:.9} -> {after:.9}");
    assert!(
        (after - before).abs() < 1e-10 * before.abs().max(1.0),
        "{name}: {before} -> {after}"
    );
    assert!(before.abs() > 1e-2, "{name}: a moving walker");
}

#[test]
fn angular_momentum_about_the_new_foot_is_conserved_through_impact() {
    let (walker, gait) = cgw_slope();
    let zero = walker.passive_control();
    momentum_through_impact(walker, &gait.x, &gait.u, &zero);
    let (walker, gait) = five_link();
    momentum_through_impact(walker, &gait.x, &gait.u, &gait.u);
}

/// Linear momentum Σ m v of the whole body (pinned base).
fn linear_momentum(w: &AnyWalker, q: &FullState<f64>) -> [f64; 2] {
    let ch = w.chain();
    let mut p = [0.0; 2];
    for (a, l) in ch.links().iter().enumerate() {
        let v = ch.com_velocity([0.0; 2], &q.phi[..q.n], &q.dphi[..q.n], a);
        p[0] += l.mass * v[0];
        p[1] += l.mass * v[1];
    }
    p
}

fn push_check(walker: AnyWalker, x0: &[f64], u: &[f64]) {
    let name = walker.kind().name();
    let mut world = World::new(walker, x0, u).unwrap();
    for _ in 0..150 {
        let mut f = vec![0.0; world.walker().chain().dynamic_dof()];
        common::controller_force(&world, u, &mut f);
        assert_eq!(world.advance(1e-3, &f), Advance::Ran);
    }
    let p = 4.0;
    let q0 = *world.state();
    let foot = world.stance_foot();
    let hip = world.hip();
    let l0 = world.angular_momentum_about(foot);
    let m0 = linear_momentum(world.walker(), &q0);
    world.push(p);
    let q1 = *world.state();
    let l1 = world.angular_momentum_about(foot);
    let m1 = linear_momentum(world.walker(), &q1);
    // the ground's reaction at the foot has no moment about it: ΔL = r_hip × p
    let expected_dl = -(hip[1] - foot[1]) * p;
    assert!(
        ((l1 - l0) - expected_dl).abs() < 1e-10,
        "{name}: ΔL {} vs {expected_dl}",
        l1 - l0
    );
    // Newton for the free body with the foot held: M_e Δv = J_hipᵀ p + J_footᵀ λ, J_foot Δv = 0
    let w = world.walker();
    let ch = w.chain();
    let n = q0.n;
    assert_eq!(n, ch.dynamic_dof(), "{name}: no kinematic links");
    let m = n + 4;
    let mut me = vec![0.0; (n + 2) * (n + 2)];
    ch.floating_mass_matrix(&q0.phi[..n], &mut me);
    let mut a = vec![0.0; m * m];
    let mut b = vec![0.0; m];
    for i in 0..n + 2 {
        for j in 0..n + 2 {
            a[i * m + j] = me[i * (n + 2) + j];
        }
    }
    for k in 0..2 {
        // -J_footᵀ λ on the left, J_foot Δv = 0 below
        a[(n + k) * m + n + 2 + k] = -1.0;
        a[(n + 2 + k) * m + n + k] = 1.0;
    }
    for bb in 0..w.hip_joint() {
        b[bb] = -ch.links()[bb].a * q0.phi[bb].cos() * p;
    }
    b[n] = p;
    assert!(solve_dense(&mut a, &mut b, m));
    for i in 0..n {
        let d = q1.dphi[i] - q0.dphi[i];
        assert!((d - b[i]).abs() < 1e-10, "{name}: Δφ̇_{i} {d} vs {}", b[i]);
    }
    let lambda = [b[n + 2], b[n + 3]];
    let dpx = m1[0] - m0[0];
    let dpz = m1[1] - m0[1];
    println!(
        "{name}: push {p} N s at the hip: ΔP = [{dpx:.6}, {dpz:.6}], ground impulse λ = [{:.6}, {:.6}]",
        lambda[0], lambda[1]
    );
    assert!((dpx - (p + lambda[0])).abs() < 1e-9, "{name}: ΔPx {dpx}");
    assert!((dpz - lambda[1]).abs() < 1e-9, "{name}: ΔPz {dpz}");
    assert!(dpx > 0.0, "{name}: a forward push speeds the body forward");
}

#[test]
fn a_push_changes_the_momentum_by_the_impulse_and_the_ground_reaction() {
    let (walker, gait) = cgw_slope();
    push_check(walker, &gait.x, &gait.u);
    let (walker, gait) = five_link();
    push_check(walker, &gait.x, &gait.u);
}

fn bits(world: &World) -> Vec<u64> {
    let q = world.state();
    q.phi[..q.n]
        .iter()
        .chain(&q.dphi[..q.n])
        .chain(&q.base)
        .chain(std::iter::once(&world.time()))
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn the_same_inputs_give_bit_identical_states() {
    let (walker, gait) = five_link();
    let run = || {
        let mut world = World::new(walker.clone(), &gait.x, &gait.u).unwrap();
        let mut trace = vec![];
        for n in 0..3 {
            if n == 1 {
                world.push(0.5);
            }
            match run_until_event(&mut world, &gait.u, 1e-3, 5000) {
                Advance::Touchdown { .. } => {}
                other => panic!("{other:?}"),
            }
            trace.push(bits(&world));
            world.apply_impact(&gait.u).unwrap();
        }
        trace.push(bits(&world));
        trace
    };
    let a = run();
    let b = run();
    assert_eq!(a, b);
}

/// The flat-ground CGW gait slowed to 60 % of its pre-impact rates, with front-toe impulse `u_i1`
/// at touchdown 0, passive afterwards.
fn slow_cgw_with_front_toe_impulse(u_i1: f64) -> (World, Advance) {
    let (walker, gait) = starting_gait(ModelKind::Cgw, 0.0, &Settings::default()).unwrap();
    let mut u = walker.passive_control();
    u[0] = u_i1;
    let mut x = gait.x.clone();
    x[2] *= 0.6;
    x[3] *= 0.6;
    let mut world = World::new(walker, &x, &u).unwrap();
    let out = run_until_event(&mut world, &u, 1e-3, 5000);
    (world, out)
}

#[test]
fn a_strong_front_toe_impulse_makes_the_cgw_fall_back_and_stand() {
    // without the impulse the slow walker gets over its stance leg, swings its leg through and
    // then topples backwards with the swing leg up: a fall
    let (_, out) = slow_cgw_with_front_toe_impulse(0.0);
    assert!(matches!(out, Advance::Fell(_)), "{out:?}");
    // a hard push on the front toe takes the energy it needed to vault: the trailing foot comes
    // straight back down behind it
    let (mut world, out) = slow_cgw_with_front_toe_impulse(16.0);
    let Advance::Stood { t } = out else {
        panic!("expected Stood, got {out:?}");
    };
    assert!(world.is_standing());
    assert!(t > 0.0 && t < 0.2, "it falls back at once: t = {t}");
    // both feet down, the swing foot a step behind the stance foot, the hip between them
    let (foot, stance, hip) = (world.swing_foot(), world.stance_foot(), world.hip());
    assert!(foot[0] < stance[0] - 0.3, "{foot:?} {stance:?}");
    assert!(foot[1].abs() < 1e-9);
    assert!(foot[0] < hip[0] && hip[0] < stance[0]);
    // it stays standing, and takes no impact
    assert_eq!(world.advance(1e-3, &[0.0, 0.0]), Advance::Stood { t });
    assert!(world
        .apply_impact(&[16.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        .is_err());
}
