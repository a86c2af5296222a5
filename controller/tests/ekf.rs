//! The EKF: its Jacobians against finite differences, and its convergence on walks of the model
//! with noisy synthetic sensors (closed loop, through touchdowns and impacts).

mod common;

use footfall_controller::{Controller, ControllerConfig, Estimator, Mode, StepSource};
use footfall_model::models::{FullState, Walker};
use footfall_model::{AnyWalker, ModelKind};

/// A swing state of the gait with a nonzero controller force.
fn swing_state(w: &AnyWalker, kind: ModelKind) -> (FullState<f64>, Vec<f64>) {
    let (_, g) = common::gait(kind);
    let mut q = common::q_plus(w, &g);
    // move off the impact a little so every term of the dynamics is excited
    q.phi[0] -= 0.05;
    for i in 0..q.n {
        q.dphi[i] += 0.1 * (i as f64 + 1.0);
    }
    let k = w.chain().dynamic_dof();
    let mut force = vec![0.0; k];
    w.control_force(0.05, &q.phi[..k], &q.dphi[..k], &g.u, &mut force);
    for (i, f) in force.iter_mut().enumerate() {
        *f += 0.3 * (i as f64 - 0.5); // make sure the held force matters
    }
    (q, force)
}

fn f_of(w: &AnyWalker, s: &[f64], force: &[f64]) -> Vec<f64> {
    let k = s.len() / 2;
    let mut d = w.chain().create_data();
    let mut out = vec![0.0; 2 * k];
    out[..k].copy_from_slice(&s[k..]);
    w.chain()
        .forward_dynamics(&mut d, &s[..k], &s[k..], force, &mut out[k..]);
    out
}

fn flat(q: &FullState<f64>, k: usize) -> Vec<f64> {
    let mut s = q.phi[..k].to_vec();
    s.extend_from_slice(&q.dphi[..k]);
    s
}

fn set(q: &mut FullState<f64>, s: &[f64]) {
    let k = s.len() / 2;
    q.phi[..k].copy_from_slice(&s[..k]);
    q.dphi[..k].copy_from_slice(&s[k..]);
}

#[test]
fn dynamics_jacobian_matches_central_differences() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        let (w, _) = common::gait(kind);
        let (q, force) = swing_state(&w, kind);
        let cfg = ControllerConfig::default();
        let mut est = Estimator::new(&w, &cfg, &q);
        let k = est.dynamic_links();
        let n = 2 * k;
        let a = est.dynamics_jacobian(&w, &force).to_vec();
        let s = flat(&q, k);
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for j in 0..n {
            let (mut sp, mut sm) = (s.clone(), s.clone());
            sp[j] += h;
            sm[j] -= h;
            let (fp, fm) = (f_of(&w, &sp, &force), f_of(&w, &sm, &force));
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                worst = worst.max((a[i * n + j] - fd).abs() / fd.abs().max(1.0));
            }
        }
        assert!(worst < 1e-6, "{kind:?}: A vs central differences {worst:e}");
        // and A is not trivially the kinematic part only
        assert!(
            a[k * n..].iter().any(|v| v.abs() > 1.0),
            "{kind:?}: empty dynamics rows"
        );
    }
}

#[test]
fn transition_jacobian_matches_differences_of_the_rk4_step() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        let (w, _) = common::gait(kind);
        let (q, force) = swing_state(&w, kind);
        let cfg = ControllerConfig::default();
        let mut est = Estimator::new(&w, &cfg, &q);
        let k = est.dynamic_links();
        let n = 2 * k;
        let dt = 1e-3;
        let f = est.transition_jacobian(&w, &force, dt).to_vec();
        let s = flat(&q, k);
        let step = |s: &[f64]| {
            let mut qq = q;
            set(&mut qq, s);
            let mut e = Estimator::new(&w, &cfg, &qq);
            e.rk4_step(&w, &force, dt);
            flat(e.state(), k)
        };
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for j in 0..n {
            let (mut sp, mut sm) = (s.clone(), s.clone());
            sp[j] += h;
            sm[j] -= h;
            let (fp, fm) = (step(&sp), step(&sm));
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                worst = worst.max((f[i * n + j] - fd).abs());
            }
        }
        // F = I + A h + (A h)²/2 leaves out the change of A along the step, O(h²) (≈ 1e-6 A')
        assert!(worst < 1e-4, "{kind:?}: F vs differences of RK4 {worst:e}");
    }
}

/// RMS over the samples after `t_settle` of the angle and rate errors, per link.
fn rms_errors(walk: &common::Walk, k: usize, t_settle: f64) -> (Vec<f64>, Vec<f64>) {
    let mut ea = vec![0.0; k];
    let mut er = vec![0.0; k];
    let mut count = 0.0;
    for s in walk.samples.iter().filter(|s| s.t >= t_settle) {
        for i in 0..k {
            ea[i] += (s.estimate.phi[i] - s.truth.phi[i]).powi(2);
            er[i] += (s.estimate.dphi[i] - s.truth.dphi[i]).powi(2);
        }
        count += 1.0;
    }
    let f = |v: Vec<f64>| {
        v.into_iter()
            .map(|e| (e / count).sqrt())
            .collect::<Vec<_>>()
    };
    (f(ea), f(er))
}

fn converges_on_a_walk(kind: ModelKind, duration: f64, min_steps: usize) {
    let (w, g) = common::gait(kind);
    let q0 = common::q_plus(&w, &g);
    let cfg = ControllerConfig::default();
    // the estimate starts off the truth
    let mut start = q0;
    start.phi[0] += 0.01;
    for i in 0..q0.n {
        start.dphi[i] += 0.1;
    }
    let mut ctrl = Controller::new(w.clone(), cfg.clone(), &start, g.u.clone());
    let noise = common::Noise::of(&cfg);
    let walk = common::simulate(&mut ctrl, q0, duration, 1000.0, noise, 7);
    let k = q0.n;
    assert!(
        walk.touchdowns.len() >= min_steps,
        "{kind:?}: only {} touchdowns",
        walk.touchdowns.len()
    );
    assert_eq!(ctrl.mode(), Mode::Walking);
    // initial error, to show that there was something to converge from
    let first = &walk.samples[0];
    assert!((first.estimate.dphi[1] - first.truth.dphi[1]).abs() > 0.05);
    let (ea, er) = rms_errors(&walk, k, 0.1);
    eprintln!("{kind:?}: rms angle error {ea:?}, rms rate error {er:?}");
    // Well below the noise of the sensors: the angles below the IMU's (the encoders give only
    // relative angles), link 0's rate below the IMU's, and the joint rates, which no sensor
    // measures, far below encoder differences (√2 σ_enc / dt = 1.4 rad/s) and within the IMU's.
    for i in 0..k {
        assert!(
            ea[i] < 0.3 * cfg.imu_angle_std,
            "{kind:?}: angle {i} rms {:e}",
            ea[i]
        );
        let bound = if i == 0 { 0.4 } else { 0.75 } * cfg.imu_rate_std;
        assert!(er[i] < bound, "{kind:?}: rate {i} rms {:e}", er[i]);
    }
    // the measured section states at touchdown agree with the truth
    for (td, x_true) in &walk.touchdowns {
        assert_eq!(td.source, StepSource::Nominal);
        assert_eq!(td.u, g.u);
        let err =
            td.x.iter()
                .zip(x_true)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        assert!(
            err < 0.02,
            "{kind:?}: touchdown {} x error {err:e}",
            td.step
        );
        assert!(
            (td.x[1] - x_true[1]).abs() < 2e-3,
            "{kind:?}: step length error"
        );
    }
    assert_eq!(ctrl.step_index(), walk.touchdowns.len() as u64);
}

#[test]
fn ekf_converges_on_a_cgw_walk() {
    converges_on_a_walk(ModelKind::Cgw, 2.5, 3);
}

#[test]
fn ekf_converges_on_a_five_link_walk() {
    converges_on_a_walk(ModelKind::FiveLink, 2.0, 3);
}

/// Mean of link 0's rate error and the bias estimate's error over the samples after `t_settle`.
fn biased_walk(kind: ModelKind, bias: f64, estimate_bias: bool) -> (f64, f64, f64) {
    let (w, g) = common::gait(kind);
    let q0 = common::q_plus(&w, &g);
    let mut cfg = ControllerConfig::default();
    if !estimate_bias {
        cfg.gyro_bias_std = 0.0;
        cfg.gyro_bias_walk = 0.0;
    }
    let mut ctrl = Controller::new(w.clone(), cfg.clone(), &q0, g.u.clone());
    let mut noise = common::Noise::of(&cfg);
    noise.imu_rate_bias = bias;
    let t_settle = 1.0;
    let (mut n, mut bias_err, mut worst_sigmas) = (0.0, 0.0, 0.0f64);
    let mut tick = 0usize;
    let walk = common::simulate_with(&mut ctrl, q0, 3.0, 1000.0, noise, 11, &mut |c| {
        let (b, var) = c.gyro_bias();
        tick += 1;
        if tick as f64 / 1000.0 >= t_settle {
            n += 1.0;
            bias_err += b - bias;
            if var > 0.0 {
                worst_sigmas = worst_sigmas.max((b - bias).abs() / var.sqrt());
            }
        }
    });
    assert!(
        walk.touchdowns.len() >= 2,
        "{kind:?}: {} touchdowns",
        walk.touchdowns.len()
    );
    eprintln!(
        "{kind:?}: bias {:?} (estimate, variance) at the end",
        ctrl.gyro_bias()
    );
    let late: Vec<_> = walk.samples.iter().filter(|s| s.t >= t_settle).collect();
    let rate_err = late
        .iter()
        .map(|s| s.estimate.dphi[0] - s.truth.dphi[0])
        .sum::<f64>()
        / late.len() as f64;
    (rate_err, bias_err / n, worst_sigmas)
}

/// A MEMS gyro's constant bias (0.005 rad/s, and -0.01) biases the rate estimate of a filter
/// without the bias state by nearly all of it (the IMU rate is the only direct measurement of
/// a rate); with the state the filter learns the bias within a second (the IMU's absolute
/// angle and the model's dynamics make it observable), and the rate estimate is unbiased.
#[test]
fn the_filter_learns_a_gyro_bias_and_its_rates_are_unbiased() {
    for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
        for bias in [0.005, -0.01] {
            let (rate_off, _, _) = biased_walk(kind, bias, false);
            let (rate_on, bias_err, sigmas) = biased_walk(kind, bias, true);
            eprintln!(
                "{kind:?} bias {bias}: mean rate error without the state {rate_off:.2e}, \
                 with it {rate_on:.2e}; mean bias error {bias_err:.2e}, worst {sigmas:.1} σ"
            );
            assert!(
                rate_off.abs() > 0.5 * bias.abs(),
                "{kind:?}: without the state the rate is biased by {rate_off:e}"
            );
            assert!(
                rate_on.abs() < 0.2 * bias.abs(),
                "{kind:?}: with the state the rate is biased by {rate_on:e}"
            );
            assert!(
                bias_err.abs() < 0.2 * bias.abs(),
                "{kind:?}: bias error {bias_err:e}"
            );
            assert!(
                sigmas < 5.0,
                "{kind:?}: the bias estimate {sigmas:.1} σ off"
            );
        }
    }
}
