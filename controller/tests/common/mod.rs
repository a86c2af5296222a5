//! Shared fixtures: the walkers at their starting gaits, and a ground-truth simulation of the
//! robot (fine RK4, exact impacts) with noisy sensors that drives a controller at 1 kHz.
#![allow(dead_code)]

use footfall_controller::{Controller, ControllerConfig, Measurement, Touchdown};
use footfall_model::chain::ChainData;
use footfall_model::gait::{starting_gait, Gait};
use footfall_model::models::{FullState, Walker};
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::{AnyWalker, ModelKind};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const SLOPE_3DEG: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// (walker, gait): the passive CGW on 3°, the 5-link on flat ground.
pub fn gait(kind: ModelKind) -> (AnyWalker, Gait) {
    let slope = match kind {
        ModelKind::FiveLink => 0.0,
        _ => SLOPE_3DEG,
    };
    starting_gait(kind, slope, &Settings::default()).expect("starting gait")
}

/// The post-impact state of the gait (impact 0 of a walk).
pub fn q_plus(w: &AnyWalker, g: &Gait) -> FullState<f64> {
    let mut d = StepData::new(w);
    step(w, &mut d, &g.x, &g.u, None, &Settings::default()).expect("gait step");
    d.q_plus
}

/// A measurement that agrees exactly with a state (no noise).
pub fn exact_measurement(q: &FullState<f64>, t: f64, contact: [bool; 2]) -> Measurement {
    let k = q.n;
    let mut enc = vec![q.phi[0]; k];
    for (e, w) in enc[1..].iter_mut().zip(q.phi[..k].windows(2)) {
        *e = w[1] - w[0];
    }
    Measurement {
        t,
        encoders: enc,
        imu_angle: q.phi[0],
        imu_rate: q.dphi[0],
        contact,
    }
}

/// Sensor noise of the simulated robot.
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    pub encoder: f64,
    pub imu_angle: f64,
    pub imu_rate: f64,
    /// A constant bias of the IMU's rate, rad/s.
    pub imu_rate_bias: f64,
}

impl Noise {
    pub fn of(cfg: &ControllerConfig) -> Noise {
        Noise {
            encoder: cfg.encoder_std,
            imu_angle: cfg.imu_angle_std,
            imu_rate: cfg.imu_rate_std,
            imu_rate_bias: 0.0,
        }
    }
}

/// One tick's record of a simulated walk.
#[derive(Debug, Clone)]
pub struct Sample {
    pub t: f64,
    pub truth: FullState<f64>,
    pub estimate: FullState<f64>,
}

/// What a simulated walk produced.
#[derive(Debug, Clone, Default)]
pub struct Walk {
    pub samples: Vec<Sample>,
    /// (controller's touchdown, true pre-impact section state)
    pub touchdowns: Vec<(Touchdown, Vec<f64>)>,
}

/// The true robot: integrates the model under the held force with RK4 substeps.
pub struct Truth {
    pub w: AnyWalker,
    pub q: FullState<f64>,
    data: ChainData,
}

impl Truth {
    pub fn new(w: &AnyWalker, q: FullState<f64>) -> Truth {
        Truth {
            data: w.chain().create_data(),
            w: w.clone(),
            q,
        }
    }

    fn deriv(&mut self, y: &[f64], force: &[f64], out: &mut [f64]) {
        let k = y.len() / 2;
        out[..k].copy_from_slice(&y[k..]);
        let chain = self.w.chain();
        chain.forward_dynamics(&mut self.data, &y[..k], &y[k..], force, &mut out[k..]);
    }

    pub fn rk4(&mut self, force: &[f64], h: f64) {
        let k = self.q.n;
        let n = 2 * k;
        let mut s = [0.0; 16];
        s[..k].copy_from_slice(&self.q.phi[..k]);
        s[k..n].copy_from_slice(&self.q.dphi[..k]);
        let (mut k1, mut k2, mut k3, mut k4, mut y) =
            ([0.0; 16], [0.0; 16], [0.0; 16], [0.0; 16], [0.0; 16]);
        self.deriv(&s[..n], force, &mut k1[..n]);
        for i in 0..n {
            y[i] = s[i] + 0.5 * h * k1[i];
        }
        self.deriv(&y[..n], force, &mut k2[..n]);
        for i in 0..n {
            y[i] = s[i] + 0.5 * h * k2[i];
        }
        self.deriv(&y[..n], force, &mut k3[..n]);
        for i in 0..n {
            y[i] = s[i] + h * k3[i];
        }
        self.deriv(&y[..n], force, &mut k4[..n]);
        for i in 0..n {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        self.q.phi[..k].copy_from_slice(&s[..k]);
        self.q.dphi[..k].copy_from_slice(&s[k..n]);
    }

    /// Whether the swing foot is on the ground ahead (a touchdown that counts).
    pub fn touching(&self, u: &[f64]) -> bool {
        self.w.guard(&self.q, u) <= 0.0 && self.w.counts(&self.q, u)
    }
}

/// Walk the controller on the true robot for `duration` s at `rate_hz`, starting the truth at
/// `q0` (the controller may have been started elsewhere). Returns every tick and touchdown.
pub fn simulate(
    ctrl: &mut Controller,
    q0: FullState<f64>,
    duration: f64,
    rate_hz: f64,
    noise: Noise,
    seed: u64,
) -> Walk {
    simulate_with(ctrl, q0, duration, rate_hz, noise, seed, &mut |_| {})
}

/// [`simulate`], calling `after_tick` with the controller after every tick.
pub fn simulate_with(
    ctrl: &mut Controller,
    q0: FullState<f64>,
    duration: f64,
    rate_hz: f64,
    noise: Noise,
    seed: u64,
    after_tick: &mut dyn FnMut(&Controller),
) -> Walk {
    let w = ctrl.walker().clone();
    let mut truth = Truth::new(&w, q0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n_enc = Normal::new(0.0, noise.encoder).unwrap();
    let n_ia = Normal::new(0.0, noise.imu_angle).unwrap();
    let n_ir = Normal::new(0.0, noise.imu_rate).unwrap();
    let measure = |q: &FullState<f64>, t: f64, rng: &mut ChaCha8Rng| {
        let mut m = exact_measurement(q, t, [true, false]);
        for e in m.encoders.iter_mut() {
            *e += n_enc.sample(rng);
        }
        m.imu_angle += n_ia.sample(rng);
        m.imu_rate += n_ir.sample(rng) + noise.imu_rate_bias;
        m
    };
    let dt = 1.0 / rate_hz;
    let sub = 10;
    let h = dt / sub as f64;
    let k = truth.q.n;
    let mut force = vec![0.0; k];
    let mut u = ctrl.controls().to_vec();
    let mut walk = Walk::default();
    let mut t = ctrl.config().start_time;
    let ticks = (duration * rate_hz).round() as usize;
    for _ in 0..ticks {
        let m = measure(&truth.q, t, &mut rng);
        ctrl.tick(&m, &mut force);
        after_tick(ctrl);
        walk.samples.push(Sample {
            t,
            truth: truth.q,
            estimate: *ctrl.estimate(),
        });
        for s in 0..sub {
            truth.rk4(&force, h);
            let ts = t + (s + 1) as f64 * h;
            if truth.touching(&u) {
                let m = measure(&truth.q, ts, &mut rng);
                let mut x_true = vec![0.0; w.nx()];
                w.project(&truth.q, &u, &mut x_true);
                let td = ctrl.touchdown(&m);
                let mut q_next = truth.q;
                w.impact(&truth.q, &td.u, &mut q_next);
                truth.q = q_next;
                u.copy_from_slice(&td.u);
                force.copy_from_slice(&td.force);
                walk.touchdowns.push((td, x_true));
            }
        }
        t += dt;
    }
    walk
}
