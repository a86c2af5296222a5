//! The extended Kalman filter on the swing-phase state s = [φ, φ̇] of the dynamic links (thesis
//! 1.1, 7.3.1: the robot's state estimate from joint encoders and the IMU).
//!
//! - Prediction: the model's forward dynamics under the generalized force the robot holds
//!   between ticks (zero-order hold), integrated by RK4; the covariance goes through the
//!   transition Jacobian F = I + A h + (A h)²/2 with A = ∂f/∂s from
//!   [`Chain::acceleration_jacobian`] (the held force does not depend on the state within a tick),
//!   plus white angular-acceleration noise.
//! - Update: the encoders measure the joint angles θ_i = φ_i - φ_{i-1} (i ≥ 1; the ankle is a free
//!   pin, so θ_0 is used only if configured), the IMU the absolute angle and rate of link 0. The
//!   measurement is linear in s; angle innovations are wrapped to (-π, π].
//! - Gyro bias: with [`ControllerConfig::gyro_bias_std`] positive the state is augmented by the
//!   gyro's rate bias b (the IMU rate measures φ̇_0 + b), constant up to a slow random walk. The
//!   dynamics and the impact do not touch b, so its covariance is kept as blocks: P_ss (the
//!   2k × 2k above), P_sb (2k) and P_bb, and F acts on P_sb alone. Without it the filter is the
//!   one without the bias to the bit.
//! - Impact: the estimate goes through the model's impact map and relabelling, its covariance
//!   through the map's Jacobian (dual numbers), plus a little rate noise for the impact model.
//! - Odometry: the stance foot's position chained kinematically from touchdown to touchdown,
//!   in x and z, without the terrain: at each impact the new stance foot is the old one plus
//!   the swing foot's offset from the leg kinematics of the estimated pre-impact angles
//!   ([`Estimator::odometry_foot`]). The control estimate's base keeps x from the same chain but
//!   takes z from the terrain at that x (the section state needs no height; the odometry is
//!   what a robot knows of where it is, and what its camera's pose is estimated from).
//!
//! Matrices are small (2k ≤ 10) row-major arrays allocated once; a tick allocates nothing.

use footfall_model::ad::{jacobian, wrap, MAX_AD};
use footfall_model::chain::{cholesky_in_place, cholesky_solve_rows, ChainData};
use footfall_model::models::{FullState, Walker};
use footfall_model::{AnyWalker, MAX_LINKS};
use num_dual::Dual64;

use crate::{ControllerConfig, Measurement};

/// Which entries of a [`Measurement`] the filter uses, in the order of its measurement vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Row {
    /// encoders[i]: θ_i = φ_i - φ_{i-1} (θ_0 = φ_0).
    Encoder(usize),
    ImuAngle,
    ImuRate,
}

/// The filter's state, covariance and scratch. Create once with [`Estimator::new`].
#[derive(Debug, Clone)]
pub struct Estimator {
    /// Number of dynamic links k; the state has 2k entries.
    k: usize,
    /// The estimate as a full state (base = the stance foot).
    q: FullState<f64>,
    /// Covariance of [φ, φ̇], row-major 2k × 2k.
    p: Vec<f64>,
    rows: Vec<Row>,
    /// Measurement noise variances, one per row.
    r: Vec<f64>,
    /// Whether the gyro bias is a state; its estimate, rad/s, its cross-covariance with
    /// [φ, φ̇] and its variance, and its random walk's variance rate.
    bias_on: bool,
    bias: f64,
    p_sb: Vec<f64>,
    p_bb: f64,
    bias_walk_var: f64,
    /// Scratch of the bias: (P Hᵀ)_b (m), the gain's bias row (m), F P_sb (2k).
    pht_b: Vec<f64>,
    gain_b: Vec<f64>,
    tmp_b: Vec<f64>,
    /// The odometry's stance foot (x, z), m: chained through the impacts without the terrain.
    odom_foot: [f64; 2],
    accel_var: f64,
    impact_rate_var: f64,
    max_substep: f64,
    // scratch
    chain: ChainData,
    zeros_kk: Vec<f64>,
    j_phi: Vec<f64>,
    j_dphi: Vec<f64>,
    ddphi: Vec<f64>,
    a: Vec<f64>,
    f: Vec<f64>,
    tmp: Vec<f64>,
    /// Fᵀ, so that both products of F P Fᵀ run along rows.
    ft: Vec<f64>,
    pht: Vec<f64>,
    /// (P Hᵀ)ᵀ (m × n), for the covariance update along rows.
    hp: Vec<f64>,
    s: Vec<f64>,
    /// Kᵀ (m × n).
    gain: Vec<f64>,
    innov: Vec<f64>,
    stage: [Vec<f64>; 5],
}

impl Estimator {
    /// A filter for `walker` starting at `q` with the configured initial uncertainty.
    pub fn new(walker: &AnyWalker, cfg: &ControllerConfig, q: &FullState<f64>) -> Estimator {
        let chain = walker.chain();
        let k = chain.dynamic_dof();
        let n = 2 * k;
        let mut rows = Vec::with_capacity(k + 2);
        let mut r = Vec::with_capacity(k + 2);
        let first = if cfg.ankle_encoder { 0 } else { 1 };
        for i in first..k {
            rows.push(Row::Encoder(i));
            r.push(cfg.encoder_std.powi(2));
        }
        rows.push(Row::ImuAngle);
        r.push(cfg.imu_angle_std.powi(2));
        rows.push(Row::ImuRate);
        r.push(cfg.imu_rate_std.powi(2));
        let m = rows.len();
        let mut est = Estimator {
            k,
            q: *q,
            p: vec![0.0; n * n],
            rows,
            r,
            bias_on: cfg.gyro_bias_std > 0.0 || cfg.gyro_bias_walk > 0.0,
            bias: 0.0,
            p_sb: vec![0.0; n],
            p_bb: cfg.gyro_bias_std.powi(2),
            bias_walk_var: cfg.gyro_bias_walk.powi(2),
            pht_b: vec![0.0; m],
            gain_b: vec![0.0; m],
            tmp_b: vec![0.0; n],
            odom_foot: q.base,
            accel_var: cfg.accel_noise.powi(2),
            impact_rate_var: cfg.impact_rate_std.powi(2),
            max_substep: cfg.max_substep,
            chain: chain.create_data(),
            zeros_kk: vec![0.0; k * k],
            j_phi: vec![0.0; k * k],
            j_dphi: vec![0.0; k * k],
            ddphi: vec![0.0; k],
            a: vec![0.0; n * n],
            f: vec![0.0; n * n],
            tmp: vec![0.0; n * n],
            ft: vec![0.0; n * n],
            pht: vec![0.0; n * m],
            hp: vec![0.0; m * n],
            s: vec![0.0; m * m],
            gain: vec![0.0; n * m],
            innov: vec![0.0; m],
            stage: std::array::from_fn(|_| vec![0.0; n]),
        };
        est.reset(q, cfg.initial_angle_std, cfg.initial_rate_std);
        est
    }

    /// Restart at `q` with a diagonal covariance; the odometry restarts at `q`'s stance foot.
    /// The gyro bias, a property of the sensor, keeps its estimate and variance (uncorrelated
    /// with the new state).
    pub fn reset(&mut self, q: &FullState<f64>, angle_std: f64, rate_std: f64) {
        self.q = *q;
        self.odom_foot = q.base;
        let n = 2 * self.k;
        self.p_sb.iter_mut().for_each(|v| *v = 0.0);
        self.p.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            let sd = if i < self.k { angle_std } else { rate_std };
            self.p[i * n + i] = sd * sd;
        }
    }

    /// Number of dynamic links k.
    pub fn dynamic_links(&self) -> usize {
        self.k
    }

    /// The estimate (base = the stance foot).
    pub fn state(&self) -> &FullState<f64> {
        &self.q
    }

    /// Covariance of [φ, φ̇] (row-major 2k × 2k).
    pub fn covariance(&self) -> &[f64] {
        &self.p
    }

    /// The gyro bias estimate, rad/s (0 without the bias state).
    pub fn gyro_bias(&self) -> f64 {
        self.bias
    }

    /// The variance of the gyro bias estimate, (rad/s)².
    pub fn gyro_bias_variance(&self) -> f64 {
        self.p_bb
    }

    /// The odometry's stance foot (x, z), m: the start's stance foot, then at every impact the
    /// previous one plus the swing foot's offset from the estimated pre-impact angles (see the
    /// module docs). Its x is the control estimate's `base[0]`; its z never reads the terrain.
    pub fn odometry_foot(&self) -> [f64; 2] {
        self.odom_foot
    }

    /// The estimate with the odometry's stance foot as its base (the robot's belief of its
    /// whole pose, for [`footfall_model::camera::mount_pose`]).
    pub fn odometry_state(&self) -> FullState<f64> {
        let mut q = self.q;
        q.base = self.odom_foot;
        q
    }

    /// The continuous-time Jacobian A = ∂f/∂s (row-major 2k × 2k) of f(s) = [φ̇, φ̈(φ, φ̇, Q)] at
    /// the current estimate, for a held generalized force `force`.
    pub fn dynamics_jacobian(&mut self, walker: &AnyWalker, force: &[f64]) -> &[f64] {
        let (phi, dphi) = (self.q.phi, self.q.dphi);
        self.fill_a(walker, &phi[..self.k], &dphi[..self.k], force);
        &self.a
    }

    /// A at (φ, φ̇), into `self.a` (and φ̈ into `self.ddphi`).
    fn fill_a(&mut self, walker: &AnyWalker, phi: &[f64], dphi: &[f64], force: &[f64]) {
        let k = self.k;
        let n = 2 * k;
        self.fill_blocks(walker, phi, dphi, force);
        self.a.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..k {
            self.a[i * n + k + i] = 1.0;
            for j in 0..k {
                self.a[(k + i) * n + j] = self.j_phi[i * k + j];
                self.a[(k + i) * n + k + j] = self.j_dphi[i * k + j];
            }
        }
    }

    /// φ̈ into `self.ddphi` and the blocks ∂φ̈/∂φ, ∂φ̈/∂φ̇ of A = [[0, I], [J_φ, J_φ̇]] into
    /// `self.j_phi`, `self.j_dphi`.
    fn fill_blocks(&mut self, walker: &AnyWalker, phi: &[f64], dphi: &[f64], force: &[f64]) {
        let k = self.k;
        let chain = walker.chain();
        chain.forward_dynamics(&mut self.chain, phi, dphi, &force[..k], &mut self.ddphi);
        chain.acceleration_jacobian(
            &self.chain,
            dphi,
            &self.ddphi,
            &self.zeros_kk,
            &self.zeros_kk,
            &mut self.j_phi,
            &mut self.j_dphi,
        );
    }

    /// The discrete transition Jacobian F = I + A h + (A h)²/2 of one RK4 step of length `h`
    /// from the current estimate (row-major 2k × 2k), without moving the estimate.
    pub fn transition_jacobian(&mut self, walker: &AnyWalker, force: &[f64], h: f64) -> &[f64] {
        let (phi, dphi) = (self.q.phi, self.q.dphi);
        self.fill_blocks(walker, &phi[..self.k], &dphi[..self.k], force);
        self.fill_f(h);
        &self.f
    }

    /// F = I + A h + (A h)²/2 from the blocks of A (after `fill_blocks`). With A h =
    /// [[0, h I], [P, V]], P = J_φ h, V = J_φ̇ h:
    ///
    /// ```text
    /// (A h)² = [[h P, h V], [V P, P h + V²]]
    /// ```
    ///
    /// The products and sums are those of the dense (A h)(A h) with its zero and identity terms
    /// left out, in the same order, so F is the same to the bit as the dense product's.
    fn fill_f(&mut self, h: f64) {
        let k = self.k;
        let n = 2 * k;
        // P and V in place of J_φ, J_φ̇ (as the dense code scaled A by h)
        for v in self.j_phi.iter_mut().chain(self.j_dphi.iter_mut()) {
            *v *= h;
        }
        let (p, v) = (&self.j_phi, &self.j_dphi);
        let f = &mut self.f;
        for i in 0..k {
            for j in 0..k {
                // top left: 0 + (h P)/2; top right: h δ_ij + (h V)/2
                f[i * n + j] = 0.5 * (h * p[i * k + j]);
                let ah = if i == j { h } else { 0.0 };
                f[i * n + k + j] = ah + 0.5 * (h * v[i * k + j]);
                // bottom left: P + (V P)/2; bottom right: V + (P h + V V)/2
                let mut vp = 0.0;
                let mut pv = p[i * k + j] * h;
                for m in 0..k {
                    vp += v[i * k + m] * p[m * k + j];
                    pv += v[i * k + m] * v[m * k + j];
                }
                f[(k + i) * n + j] = p[i * k + j] + 0.5 * vp;
                f[(k + i) * n + k + j] = v[i * k + j] + 0.5 * pv;
            }
        }
        for i in 0..n {
            f[i * n + i] += 1.0;
        }
    }

    /// One RK4 step of the swing dynamics under a held force: s ← s + h Φ(s).
    pub fn rk4_step(&mut self, walker: &AnyWalker, force: &[f64], h: f64) {
        let k = self.k;
        let chain = walker.chain();
        let (phi, dphi) = (self.q.phi, self.q.dphi);
        chain.forward_dynamics(
            &mut self.chain,
            &phi[..k],
            &dphi[..k],
            &force[..k],
            &mut self.ddphi,
        );
        self.rk4_from_first_stage(walker, force, h);
    }

    /// The RK4 step with its first stage's φ̈ at the current estimate already in `self.ddphi`
    /// (the forward dynamics of `fill_blocks` at the same state and force).
    fn rk4_from_first_stage(&mut self, walker: &AnyWalker, force: &[f64], h: f64) {
        let k = self.k;
        let n = 2 * k;
        let chain = walker.chain();
        let [s0, k1, k2, k3, y] = &mut self.stage;
        s0[..k].copy_from_slice(&self.q.phi[..k]);
        s0[k..].copy_from_slice(&self.q.dphi[..k]);
        let eval = |y: &[f64], out: &mut [f64], data: &mut ChainData| {
            out[..k].copy_from_slice(&y[k..]);
            chain.forward_dynamics(data, &y[..k], &y[k..], &force[..k], &mut out[k..]);
        };
        k1[..k].copy_from_slice(&s0[k..]);
        k1[k..].copy_from_slice(&self.ddphi[..k]);
        for i in 0..n {
            y[i] = s0[i] + 0.5 * h * k1[i];
        }
        eval(y, k2, &mut self.chain);
        for i in 0..n {
            y[i] = s0[i] + 0.5 * h * k2[i];
        }
        eval(y, k3, &mut self.chain);
        for i in 0..n {
            y[i] = s0[i] + h * k3[i];
            // accumulate k1 + 2 k2 + 2 k3 in k1
            k1[i] += 2.0 * (k2[i] + k3[i]);
        }
        eval(y, k2, &mut self.chain);
        for i in 0..n {
            s0[i] += h / 6.0 * (k1[i] + k2[i]);
        }
        self.q.phi[..k].copy_from_slice(&s0[..k]);
        self.q.dphi[..k].copy_from_slice(&s0[k..]);
    }

    /// Propagate the estimate and covariance over `dt` under the held force.
    pub fn predict(&mut self, walker: &AnyWalker, force: &[f64], dt: f64) {
        if dt <= 0.0 || !dt.is_finite() {
            return;
        }
        // bound the work after a long gap (a paused robot): at most 200 substeps
        let steps = ((dt / self.max_substep).ceil() as usize).clamp(1, 200);
        let h = dt / steps as f64;
        let n = 2 * self.k;
        let k = self.k;
        for _ in 0..steps {
            let (phi, dphi) = (self.q.phi, self.q.dphi);
            self.fill_blocks(walker, &phi[..k], &dphi[..k], force);
            self.rk4_from_first_stage(walker, force, h);
            self.fill_f(h);
            // P ← F P Fᵀ + Q_d
            matmul(&self.f, &self.p, &mut self.tmp, n, n, n);
            transpose(&self.f, &mut self.ft, n);
            matmul(&self.tmp, &self.ft, &mut self.p, n, n, n);
            if self.bias_on {
                self.propagate_bias_cross();
                self.p_bb += self.bias_walk_var * h;
            }
            let qa = self.accel_var;
            for i in 0..k {
                self.p[i * n + i] += qa * h * h * h / 3.0;
                self.p[i * n + k + i] += qa * h * h / 2.0;
                self.p[(k + i) * n + i] += qa * h * h / 2.0;
                self.p[(k + i) * n + k + i] += qa * h;
            }
        }
        symmetrize(&mut self.p, n);
    }

    /// Measurement update with the encoders and the IMU. A measurement with missing or
    /// non-finite entries is not used; returns whether the update happened.
    pub fn update(&mut self, m: &Measurement) -> bool {
        let k = self.k;
        let n = 2 * k;
        let nm = self.rows.len();
        if m.encoders.len() < k {
            return false;
        }
        // innovations y = z - H s (angles wrapped)
        for (r, row) in self.rows.iter().enumerate() {
            let (z, pred) = match *row {
                Row::Encoder(0) => (m.encoders[0], self.q.phi[0]),
                Row::Encoder(i) => (m.encoders[i], self.q.phi[i] - self.q.phi[i - 1]),
                Row::ImuAngle => (m.imu_angle, self.q.phi[0]),
                Row::ImuRate => (m.imu_rate, self.q.dphi[0] + self.bias),
            };
            if !z.is_finite() {
                return false;
            }
            self.innov[r] = match row {
                Row::ImuRate => z - pred,
                _ => wrap(z - pred),
            };
        }
        // P Hᵀ (n × m): column r of P Hᵀ is P h_rᵀ with h_r sparse
        for (r, row) in self.rows.iter().enumerate() {
            for i in 0..n {
                self.pht[i * nm + r] = match *row {
                    Row::Encoder(0) | Row::ImuAngle => self.p[i * n],
                    Row::Encoder(j) => self.p[i * n + j] - self.p[i * n + j - 1],
                    Row::ImuRate => self.p[i * n + k],
                };
            }
        }
        if self.bias_on {
            // the bias column: P_sb enters the IMU rate's column of P Hᵀ, and (P Hᵀ)_b = P_bs Hᵀ
            for (r, row) in self.rows.iter().enumerate() {
                let sb = &self.p_sb;
                self.pht_b[r] = match *row {
                    Row::Encoder(0) | Row::ImuAngle => sb[0],
                    Row::Encoder(j) => sb[j] - sb[j - 1],
                    Row::ImuRate => sb[k] + self.p_bb,
                };
                if *row == Row::ImuRate {
                    for i in 0..n {
                        self.pht[i * nm + r] += sb[i];
                    }
                }
            }
        }
        // S = H P Hᵀ + R
        for (r, row) in self.rows.iter().enumerate() {
            for c in 0..nm {
                let v = match *row {
                    Row::Encoder(0) | Row::ImuAngle => self.pht[c],
                    Row::Encoder(j) => self.pht[j * nm + c] - self.pht[(j - 1) * nm + c],
                    Row::ImuRate if self.bias_on => self.pht[k * nm + c] + self.pht_b[c],
                    Row::ImuRate => self.pht[k * nm + c],
                };
                self.s[r * nm + c] = v;
            }
            self.s[r * nm + r] += self.r[r];
        }
        symmetrize(&mut self.s, nm);
        cholesky_in_place(&mut self.s, nm);
        // K = P Hᵀ S⁻¹ as Kᵀ = S⁻¹ (P Hᵀ)ᵀ (m × n, in `gain`), all columns in one solve
        transpose_rect(&self.pht, &mut self.hp, n, nm);
        self.gain.copy_from_slice(&self.hp);
        cholesky_solve_rows(&self.s, nm, &mut self.gain, n);
        if self.bias_on {
            self.gain_b.copy_from_slice(&self.pht_b);
            cholesky_solve_rows(&self.s, nm, &mut self.gain_b, 1);
            // b ← b + K_b y; P_sb ← P_sb - K_s (P Hᵀ)_bᵀ; P_bb ← P_bb - K_b (P Hᵀ)_bᵀ
            let mut db = 0.0;
            let mut dbb = 0.0;
            for r in 0..nm {
                db += self.gain_b[r] * self.innov[r];
                dbb += self.gain_b[r] * self.pht_b[r];
            }
            for i in 0..n {
                let mut d = 0.0;
                for r in 0..nm {
                    d += self.gain[r * n + i] * self.pht_b[r];
                }
                self.p_sb[i] -= d;
            }
            self.bias += db;
            self.p_bb = (self.p_bb - dbb).max(0.0);
        }
        // s ← s + K y
        for i in 0..n {
            let mut d = 0.0;
            for r in 0..nm {
                d += self.gain[r * n + i] * self.innov[r];
            }
            if i < k {
                self.q.phi[i] += d;
            } else {
                self.q.dphi[i - k] += d;
            }
        }
        // P ← P - K (P Hᵀ)ᵀ, row i of K (P Hᵀ)ᵀ accumulated along (P Hᵀ)ᵀ's rows
        let kp = &mut self.tmp[..n];
        for i in 0..n {
            kp.iter_mut().for_each(|v| *v = 0.0);
            for r in 0..nm {
                let g = self.gain[r * n + i];
                for (v, h) in kp.iter_mut().zip(&self.hp[r * n..(r + 1) * n]) {
                    *v += g * h;
                }
            }
            for (p, v) in self.p[i * n..(i + 1) * n].iter_mut().zip(kp.iter()) {
                *p -= v;
            }
        }
        symmetrize(&mut self.p, n);
        true
    }

    /// Map the estimate through the impact map M(q⁻, u) and the relabelling (the new stance foot
    /// becomes the base, at the terrain's height), its covariance through ∂M/∂[φ, φ̇]; chain the
    /// odometry's stance foot to the swing foot of the pre-impact estimate.
    pub fn impact(&mut self, walker: &AnyWalker, u: &[f64]) {
        let k = self.k;
        let n = 2 * k;
        let q = self.q;
        // every model's impact puts the new stance foot at the old chain's distal end
        self.odom_foot = walker.chain().end_effector(self.odom_foot, &q.phi[..q.n]);
        let mut s = [0.0; 2 * MAX_LINKS];
        s[..k].copy_from_slice(&q.phi[..k]);
        s[k..n].copy_from_slice(&q.dphi[..k]);
        let mut ud = [Dual64::from(0.0); MAX_AD];
        for (d, v) in ud.iter_mut().zip(u) {
            *d = Dual64::from(*v);
        }
        let nu = u.len();
        let mut value = [0.0; 2 * MAX_LINKS];
        jacobian(
            &s[..n],
            n,
            |v, o| {
                let mut qd = q.cast::<Dual64>();
                qd.phi[..k].copy_from_slice(&v[..k]);
                qd.dphi[..k].copy_from_slice(&v[k..]);
                let mut out = FullState::<Dual64>::zeros(q.n);
                walker.impact(&qd, &ud[..nu], &mut out);
                o[..k].copy_from_slice(&out.phi[..k]);
                o[k..].copy_from_slice(&out.dphi[..k]);
            },
            &mut value,
            &mut self.f,
        );
        let mut out = FullState::zeros(q.n);
        walker.impact(&q, u, &mut out);
        out.base[1] = walker.terrain().height(out.base[0]);
        self.q = out;
        matmul(&self.f, &self.p, &mut self.tmp, n, n, n);
        transpose(&self.f, &mut self.ft, n);
        matmul(&self.tmp, &self.ft, &mut self.p, n, n, n);
        if self.bias_on {
            self.propagate_bias_cross();
        }
        for i in k..n {
            self.p[i * n + i] += self.impact_rate_var;
        }
        symmetrize(&mut self.p, n);
    }
}

impl Estimator {
    /// P_sb ← F P_sb with the transition (or impact) Jacobian in `self.f`: the bias is
    /// untouched by both, so its cross-covariance moves with the state.
    fn propagate_bias_cross(&mut self) {
        let n = 2 * self.k;
        matmul(&self.f, &self.p_sb, &mut self.tmp_b, n, n, 1);
        self.p_sb.copy_from_slice(&self.tmp_b);
    }
}

/// c = a b (row-major; a is r × m, b is m × cols). Each entry sums its products in the order
/// of l, as a dot product would; the loops run along rows of b so that they vectorize, and the
/// square sizes of the models (4, 10) have their own copy with the size known at compile time.
fn matmul(a: &[f64], b: &[f64], c: &mut [f64], r: usize, m: usize, cols: usize) {
    match (r, m, cols) {
        (4, 4, 4) => matmul_impl(a, b, c, 4, 4, 4),
        (10, 10, 10) => matmul_impl(a, b, c, 10, 10, 10),
        _ => matmul_impl(a, b, c, r, m, cols),
    }
}

#[inline(always)]
fn matmul_impl(a: &[f64], b: &[f64], c: &mut [f64], r: usize, m: usize, cols: usize) {
    let (a, b, c) = (&a[..r * m], &b[..m * cols], &mut c[..r * cols]);
    for i in 0..r {
        let ci = &mut c[i * cols..(i + 1) * cols];
        ci.iter_mut().for_each(|v| *v = 0.0);
        for l in 0..m {
            let ail = a[i * m + l];
            for (cv, bv) in ci.iter_mut().zip(&b[l * cols..(l + 1) * cols]) {
                *cv += ail * bv;
            }
        }
    }
}

/// t = aᵀ for a square n × n a.
fn transpose(a: &[f64], t: &mut [f64], n: usize) {
    transpose_rect(a, t, n, n);
}

/// t = aᵀ for an r × c a (t is c × r).
fn transpose_rect(a: &[f64], t: &mut [f64], r: usize, c: usize) {
    for i in 0..r {
        for j in 0..c {
            t[j * r + i] = a[i * c + j];
        }
    }
}

fn symmetrize(p: &mut [f64], n: usize) {
    for i in 0..n {
        for j in i + 1..n {
            let v = 0.5 * (p[i * n + j] + p[j * n + i]);
            p[i * n + j] = v;
            p[j * n + i] = v;
        }
    }
}
