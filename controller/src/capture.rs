//! The capture step of the safe stop: once-per-step controls that make the walker shed its
//! energy at the next impact so that it falls back into double support instead of vaulting over
//! the new stance leg (the curve of capture of thesis 5.1, crossed on the stopping side).
//!
//! - CGW: a front-toe impulse u_I1 at t_c⁻ and no rear-toe impulse. The impact map is affine in
//!   u_I1 for a given pre-impact state, so u_I1 is solved in closed form for a forward rate of
//!   the new stance leg that is a fraction of the rate ω_c = √(2 g (1 - cos φ₀⁺) / l) that would
//!   just carry an inverted pendulum of leg length l from its post-impact lean φ₀⁺ over the
//!   vertical, within [0, max impulse]. The swing leg is passive (zero gains). Verified on P in
//!   `tests/capture.rs`: no forward touchdown, the hip never passes over the stance foot.
//! - 5-link: no impulses. The capture step is a long one (0.65 m) under soft hip gains (Kp3 20,
//!   Kp4 15): the impact of a long step takes the most energy (short steps vault over the new
//!   foot, long ones fall back: the 5-link's curve of capture, Fig 6.5). Every swing after it
//!   keeps the trailing leg back (`five_link_catch_step`, 0.3 m behind the stance foot), so that
//!   the walker, falling back, lands on it and stands. The short capture step this replaced
//!   (0.1 m, stiff gains) vaulted the walker over its stance foot and fell from the gait.
//!   Verified on the simulated robot in `sim/tests/safe_stop.rs`.
//! - NIP: its control is the next foothold; a long step takes the most energy out.

use footfall_model::models::{FullState, Walker};
use footfall_model::AnyWalker;

use crate::CaptureConfig;

/// The capture-step controls for the impact at the pre-impact state `q_minus`, given the gait's
/// nominal controls `u_nominal`.
pub fn capture_controls(
    walker: &AnyWalker,
    q_minus: &FullState<f64>,
    u_nominal: &[f64],
    cfg: &CaptureConfig,
) -> Vec<f64> {
    let mut u = u_nominal.to_vec();
    match walker {
        AnyWalker::Cgw(_) => {
            u.iter_mut().for_each(|v| *v = 0.0);
            u[0] = cgw_braking_impulse(walker, q_minus, cfg.cgw_rate_fraction, cfg.cgw_max_impulse);
        }
        AnyWalker::FiveLink(_) => {
            u[0] = cfg.five_link_kp3;
            u[1] = cfg.five_link_kp4;
            u[2] = cfg.five_link_kd3;
            u[3] = cfg.five_link_kd4;
            u[4] = cfg.five_link_step;
        }
        AnyWalker::Nip(w) => {
            u[0] = cfg.nip_step_fraction * 2.0 * w.leg;
        }
    }
    u
}

/// The front-toe impulse u_I1 ∈ [0, max] after which the new stance leg rotates forward at
/// `fraction` ω_c (φ̇₀⁺ = -fraction ω_c, see the module docs), with no rear-toe impulse.
pub fn cgw_braking_impulse(
    walker: &AnyWalker,
    q_minus: &FullState<f64>,
    fraction: f64,
    max: f64,
) -> f64 {
    let nu = walker.nu();
    let mut u = vec![0.0; nu];
    let mut out = FullState::zeros(q_minus.n);
    walker.impact(q_minus, &u, &mut out);
    let a = out.dphi[0];
    let rate = -fraction * cgw_critical_rate(walker, out.phi[0]);
    u[0] = 1.0;
    walker.impact(q_minus, &u, &mut out);
    let b = out.dphi[0] - a;
    if b <= 1e-12 {
        // the impulse cannot brake from here: brake as hard as allowed
        return max;
    }
    ((rate - a) / b).clamp(0.0, max)
}

/// ω_c = √(2 g (1 - cos φ₀) / l): the rate that just carries an inverted pendulum of the leg
/// length from the lean φ₀ over the vertical.
pub fn cgw_critical_rate(walker: &AnyWalker, phi0: f64) -> f64 {
    let chain = walker.chain();
    let l = chain.links()[0].a;
    (2.0 * chain.gravity() * (1.0 - phi0.cos()) / l).sqrt()
}

/// The controls of every swing after the capture step (the walker is in its safe stop and
/// touched down again): the 5-link keeps its trailing leg back (`five_link_catch_step`); the
/// other models repeat the capture step.
pub fn catch_controls(walker: &AnyWalker, cfg: &CaptureConfig, u: &mut [f64]) {
    if let AnyWalker::FiveLink(_) = walker {
        u[4] = cfg.five_link_catch_step;
    }
}
