//! A Dormand–Prince 5(4) stepper on stack buffers for the simulated robot's swing phase.
//!
//! The model crate's [`footfall_model::integrate::Dopri`] runs a whole swing to its touchdown;
//! the simulator instead advances by one control tick at a time under a force held constant
//! (zero-order hold), so it needs a stepper that stops at an arbitrary time, keeps its step size
//! from one tick to the next and allocates nothing. The tableau, the error estimate, the dense
//! output and the two-stage event location (Illinois on the dense output, then Newton on exact
//! Runge–Kutta steps from the start of the step) are those of the model's integrator, so an event
//! found here is located the same way as in `poincare::step`.
//!
//! With the force held, the right-hand side does not depend on time: the vector field is
//! `y = [φ, φ̇] ↦ [φ̇, φ̈(φ, φ̇, Q)]` of the chain's dynamic links.

use footfall_model::chain::{Chain, ChainData};
use footfall_model::MAX_LINKS;

/// Longest integrated vector: [φ, φ̇] of the dynamic links.
pub(crate) const DIM: usize = 2 * MAX_LINKS;

// The stage times c_i are not needed: the held-force system is autonomous.
use footfall_model::integrate::tableau::*;

/// The swing dynamics under a held generalized force: φ̈ from the chain's forward dynamics
/// (joint friction included there).
pub(crate) struct Dynamics<'a> {
    pub chain: &'a Chain,
    pub data: &'a mut ChainData,
    /// Absolute generalized forces on the dynamic links (length `k`).
    pub force: &'a [f64],
    /// Number of dynamic links.
    pub k: usize,
}

impl Dynamics<'_> {
    #[inline]
    pub fn eval(&mut self, y: &[f64], dy: &mut [f64]) {
        let k = self.k;
        let (phi, dphi) = y.split_at(k);
        dy[..k].copy_from_slice(&dphi[..k]);
        self.chain
            .forward_dynamics(self.data, phi, &dphi[..k], self.force, &mut dy[k..2 * k]);
    }
}

/// Stepper scratch: the stages of the last step, its start and its 5th-order end point.
#[derive(Debug, Clone)]
pub(crate) struct Stepper {
    /// Stages; `k[0]` is f at the start of the step, `k[6]` f at its end (FSAL).
    pub k: [[f64; DIM]; 7],
    pub y_start: [f64; DIM],
    pub y_new: [f64; DIM],
    tmp: [f64; DIM],
    pub dense: [f64; DIM],
    /// Right-hand-side evaluations since construction.
    pub rhs_evals: u64,
}

impl Stepper {
    pub fn new() -> Self {
        Stepper {
            k: [[0.0; DIM]; 7],
            y_start: [0.0; DIM],
            y_new: [0.0; DIM],
            tmp: [0.0; DIM],
            dense: [0.0; DIM],
            rhs_evals: 0,
        }
    }

    /// k[0] = f(y_start).
    pub fn start(&mut self, sys: &mut Dynamics<'_>, n: usize) {
        let [k1, ..] = &mut self.k;
        sys.eval(&self.y_start[..n], &mut k1[..n]);
        self.rhs_evals += 1;
    }

    /// One step of size `h` from `y_start` (with `k[0]` set). Writes `y_new` and the stages
    /// (k[6] = f(y_new)); returns the RMS error norm scaled by `atol + rtol |y|`.
    pub fn step(&mut self, sys: &mut Dynamics<'_>, n: usize, h: f64, rtol: f64, atol: f64) -> f64 {
        let y0 = &self.y_start;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let tmp = &mut self.tmp;
        for i in 0..n {
            tmp[i] = y0[i] + h * A21 * k1[i];
        }
        sys.eval(&tmp[..n], &mut k2[..n]);
        for i in 0..n {
            tmp[i] = y0[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.eval(&tmp[..n], &mut k3[..n]);
        for i in 0..n {
            tmp[i] = y0[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.eval(&tmp[..n], &mut k4[..n]);
        for i in 0..n {
            tmp[i] = y0[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.eval(&tmp[..n], &mut k5[..n]);
        for i in 0..n {
            tmp[i] =
                y0[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        sys.eval(&tmp[..n], &mut k6[..n]);
        let y_new = &mut self.y_new;
        for i in 0..n {
            y_new[i] =
                y0[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        sys.eval(&y_new[..n], &mut k7[..n]);
        self.rhs_evals += 6;
        let mut err = 0.0;
        for i in 0..n {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = atol + rtol * y0[i].abs().max(y_new[i].abs());
            err += (e / sc) * (e / sc);
        }
        (err / n as f64).sqrt()
    }

    /// Accept the last step: its end becomes the next start (k[0] ← k[6]).
    pub fn accept(&mut self, n: usize) {
        self.y_start[..n].copy_from_slice(&self.y_new[..n]);
        let (head, tail) = self.k.split_at_mut(6);
        head[0][..n].copy_from_slice(&tail[0][..n]);
    }

    /// Dense output at θ ∈ [0, 1] of the last step of size `h`, into `dense`.
    pub fn interpolate(&mut self, n: usize, h: f64, theta: f64) {
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        for i in 0..n {
            let y0 = self.y_start[i];
            let r2 = self.y_new[i] - y0;
            let r3 = h * k1[i] - r2;
            let r4 = r2 - h * k7[i] - r3;
            let r5 =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            let th1 = 1.0 - theta;
            self.dense[i] = y0 + theta * (r2 + th1 * (r3 + theta * (r4 + th1 * r5)));
        }
    }
}
