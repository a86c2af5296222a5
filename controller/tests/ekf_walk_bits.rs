//! The EKF's estimate and covariance on closed-loop walks, bit for bit against digests recorded
//! with the dense filter of main 5906ed4 (the 5-link's re-recorded when its forward dynamics
//! changed by rounding, see below) (F = I + A h + (A h)²/2 and P ← F P Fᵀ as full 2k × 2k
//! products, its own RK4 first stage). The faster filter (F from its k × k blocks, the RK4's
//! first stage taken from the Jacobian's forward dynamics, products ordered to vectorize) does
//! the same floating-point operations in the same order, so every tick's estimate and
//! covariance must be identical, through touchdowns and impacts.

mod common;

use footfall_controller::{Controller, ControllerConfig, Estimator};
use footfall_model::models::Walker;
use footfall_model::ModelKind;

/// FNV-1a over the bits of every tick's estimate (φ, φ̇) and covariance.
struct Digest(u64);

impl Digest {
    fn new() -> Digest {
        Digest(0xcbf2_9ce4_8422_2325)
    }
    fn add(&mut self, v: f64) {
        for b in v.to_bits().to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// (digest, ticks, touchdowns, the last estimate's φ_0 bits) of a walk of `duration` s at 1 kHz
/// with the default noise and seed 7, the estimate started off the truth. Every tick also runs
/// a long-gap prediction (3.5 ms, four substeps) on a clone, so the multi-substep path is
/// covered.
fn walk(kind: ModelKind, duration: f64) -> ((u64, usize, usize, u64), Vec<Vec<f64>>) {
    let (w, g) = common::gait(kind);
    let q0 = common::q_plus(&w, &g);
    // the filter without the gyro bias state: bit for bit the one the digests were recorded with
    let cfg = ControllerConfig {
        gyro_bias_std: 0.0,
        gyro_bias_walk: 0.0,
        ..ControllerConfig::default()
    };
    let mut start = q0;
    start.phi[0] += 0.01;
    for i in 0..q0.n {
        start.dphi[i] += 0.1;
    }
    let mut ctrl = Controller::new(w.clone(), cfg.clone(), &start, g.u.clone());
    let noise = common::Noise::of(&cfg);
    let mut d = Digest::new();
    let k = q0.n;
    let mut force = vec![0.0; k];
    let walk = common::simulate_with(
        &mut ctrl,
        q0,
        duration,
        1000.0,
        noise,
        7,
        &mut |c: &Controller| {
            let e = c.estimate();
            for v in e.phi[..k].iter().chain(&e.dphi[..k]) {
                d.add(*v);
            }
            for v in c.covariance() {
                d.add(*v);
            }
            // a long gap from this estimate: several substeps in one prediction
            let mut gap = Estimator::new(&w, &cfg, e);
            w.control_force(
                c.time_in_step(),
                &e.phi[..k],
                &e.dphi[..k],
                c.controls(),
                &mut force,
            );
            gap.predict(&w, &force, 3.5e-3);
            for v in gap.covariance() {
                d.add(*v);
            }
            d.add(gap.state().phi[0]);
            d.add(gap.state().dphi[k - 1]);
        },
    );
    let last = walk.samples.last().unwrap().estimate.phi[0].to_bits();
    // every 100th tick's [t, φ, φ̇] of the estimate
    let samples = walk
        .samples
        .iter()
        .step_by(100)
        .map(|s| {
            let mut v = vec![s.t];
            v.extend_from_slice(&s.estimate.phi[..k]);
            v.extend_from_slice(&s.estimate.dphi[..k]);
            v
        })
        .collect();
    (
        (d.0, walk.samples.len(), walk.touchdowns.len(), last),
        samples,
    )
}

#[test]
fn ekf_estimates_are_bit_identical_to_the_dense_filter_on_walks() {
    // the CGW's recorded at main 5906ed4 (the dense filter); the 5-link's at the commit that
    // took its forward dynamics' pair sines from the difference formulas, after this test had
    // passed with main's digest 11984342618495852885 for the faster filter (the walk against
    // main's: five_link_estimates_stay_within_1e_9_of_main_on_a_walk)
    let recorded = [
        (
            ModelKind::Cgw,
            2.5,
            (
                3474026356668932771u64,
                2500usize,
                3usize,
                4581263394051501280u64,
            ),
        ),
        (
            ModelKind::FiveLink,
            2.0,
            (10356487874008447654, 2000, 4, 4590679254101677987),
        ),
    ];
    let mut bad = Vec::new();
    for (kind, duration, want) in recorded {
        let (got, _) = walk(kind, duration);
        eprintln!("{kind:?}: {got:?}");
        assert!(got.2 >= 3, "{kind:?}: the walk took only {} steps", got.2);
        if got != want {
            bad.push(format!("{kind:?}: got {got:?}, recorded {want:?}"));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The closed-loop 5-link walk's estimate every 100 ticks at main 5906ed4: [t, φ, φ̇].
const FIVE_LINK_WALK: &str = include_str!("fixtures/five-link-walk-5906ed4.txt");

#[test]
fn five_link_estimates_stay_within_1e_9_of_main_on_a_walk() {
    // The 5-link's forward dynamics take the pair sines from the difference formulas (a few
    // 1e-16 from the direct ones): the closed-loop walk (truth, sensors, filter, controller)
    // differs from main's by rounding only. Every sampled estimate within 1e-9 rad, rad/s.
    let (got, samples) = walk(ModelKind::FiveLink, 2.0);
    let recorded: Vec<Vec<f64>> = FIVE_LINK_WALK
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(got.2, 4, "touchdowns");
    assert_eq!(samples.len(), recorded.len());
    let mut worst: f64 = 0.0;
    for (s, r) in samples.iter().zip(&recorded) {
        assert_eq!(s.len(), r.len());
        for (a, b) in s.iter().zip(r) {
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("5-link walk: worst difference from main {worst:e}");
    assert!(worst < 1e-9, "worst difference from main {worst:e}");
}
