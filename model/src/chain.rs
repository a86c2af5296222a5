//! Planar open-chain dynamics from DH parameters and mass properties (thesis 3.1.1, (3.4),
//! (3.5), 7.3.2 and the angular momentum of (3.8)).
//!
//! A chain of S links is pinned at its base (the stance foot). Link `i` rotates by the joint
//! angle θ_i relative to link `i-1` (θ_1 relative to the world vertical) and reaches a_i further.
//! Its centre of mass lies l_ci along the link from its proximal joint. As in the thesis, the
//! direction of a link with absolute angle φ is e(φ) = [-sin φ, cos φ]: φ = 0 points straight
//! up, positive φ leans back (towards -x).
//!
//! Internally the dynamics are written in absolute link angles φ_a = θ_1 + ... + θ_a, where they
//! take a closed form that holds for any number of links:
//!
//! ```text
//! M_abs(φ)_bc = μ_bc cos(φ_b - φ_c),    μ_bc = Σ_a m_a w_ab w_ac + δ_bc j_b
//! h_b(φ, φ̇)  = Σ_c μ_bc sin(φ_b - φ_c) φ̇_c² - g ν_b sin φ_b,   ν_b = Σ_a m_a w_ab
//! M_abs φ̈ + h = Q_abs
//! ```
//!
//! with w_ab = a_b for b < a, l_ca for b = a, 0 otherwise. With φ = T Θ (T lower triangular of
//! ones) the joint-space quantities of (3.4) are M = Tᵀ M_abs T, g = Tᵀ ∂U/∂φ, and C from the
//! Christoffel symbols. Trailing massless links (the NIP's swing leg) carry no inertia: they are
//! kinematic, placed by the model, and excluded from the integrated dynamics.

use crate::ad::{c, Num};
pub use crate::linalg::{cholesky_in_place, cholesky_solve, cholesky_solve_rows};
use crate::{ModelError, MAX_LINKS};
use nalgebra::{DMatrix, DVector};

/// One row of a DH table with the link's mass properties (thesis Tables 3.1-3.3, 7.2).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DhLink {
    /// Link length a_i, m.
    pub a: f64,
    /// Link twist α_i; must be 0 for a planar chain.
    pub alpha: f64,
    /// Link offset d_i; must be 0 for a planar chain.
    pub d: f64,
    /// Mass m_i, kg.
    pub mass: f64,
    /// Distance of the centre of mass from the proximal joint along the link, l_ci, m.
    pub lc: f64,
    /// Moment of inertia about the centre of mass, j_i, kg m².
    pub inertia: f64,
    /// Viscous friction of the joint at the link's proximal end (a diagonal entry of F_v),
    /// N m s/rad. The ankle (joint 1) is a free pin; its entry must be 0.
    pub friction: f64,
}

impl DhLink {
    /// A planar link without friction.
    pub fn new(a: f64, mass: f64, lc: f64, inertia: f64) -> Self {
        DhLink {
            a,
            alpha: 0.0,
            d: 0.0,
            mass,
            lc,
            inertia,
            friction: 0.0,
        }
    }
}

/// A planar serial chain pinned at its base. Immutable; see [`ChainData`] for scratch.
#[derive(Debug, Clone)]
pub struct Chain {
    links: Vec<DhLink>,
    g: f64,
    /// μ_bc, row-major S×S.
    mu: Vec<f64>,
    /// ν_b.
    nu: Vec<f64>,
    total_mass: f64,
    dynamic_dof: usize,
}

/// Scratch buffers for [`Chain::forward_dynamics`] and [`Chain::acceleration_jacobian`].
#[derive(Debug, Clone)]
pub struct ChainData {
    /// Cholesky factor of M_abs (lower, row-major), valid after `forward_dynamics`.
    chol: Vec<f64>,
    rhs: Vec<f64>,
    sin_d: Vec<f64>,
    cos_d: Vec<f64>,
    sin_phi: Vec<f64>,
    cos_phi: Vec<f64>,
}

#[inline]
fn dir<T: Num>(phi: T) -> [T; 2] {
    [-phi.sin(), phi.cos()]
}

#[inline]
fn ddir<T: Num>(phi: T) -> [T; 2] {
    [-phi.cos(), -phi.sin()]
}

/// The 2-D cross product r × v (out of the x-z plane, counter-clockwise positive).
#[inline]
pub fn cross<T: Num>(r: [T; 2], v: [T; 2]) -> T {
    r[0] * v[1] - r[1] * v[0]
}

impl Chain {
    /// Build a chain from its DH table. Rejects non-planar rows, negative or non-finite masses,
    /// lengths and inertias, friction on the free ankle, and more than [`MAX_LINKS`] links.
    pub fn new(links: Vec<DhLink>, g: f64) -> Result<Chain, ModelError> {
        if links.is_empty() || links.len() > MAX_LINKS {
            return Err(ModelError::BadDh {
                link: links.len(),
                reason: format!("a chain needs 1 to {MAX_LINKS} links, got {}", links.len()),
            });
        }
        if !g.is_finite() || g < 0.0 {
            return Err(ModelError::BadDh {
                link: 0,
                reason: format!("gravity {g} is not >= 0"),
            });
        }
        for (i, l) in links.iter().enumerate() {
            let bad = |reason: String| ModelError::BadDh {
                link: i + 1,
                reason,
            };
            for (name, v) in [
                ("a", l.a),
                ("alpha", l.alpha),
                ("d", l.d),
                ("mass", l.mass),
                ("lc", l.lc),
                ("inertia", l.inertia),
                ("friction", l.friction),
            ] {
                if !v.is_finite() {
                    return Err(bad(format!("{name} = {v} is not finite")));
                }
            }
            if l.alpha != 0.0 || l.d != 0.0 {
                return Err(bad(format!(
                    "alpha = {} and d = {} must be 0 for a planar chain",
                    l.alpha, l.d
                )));
            }
            if l.a < 0.0 || l.mass < 0.0 || l.inertia < 0.0 || l.friction < 0.0 {
                return Err(bad("a, mass, inertia and friction must be >= 0".into()));
            }
            if l.lc < 0.0 || (l.a > 0.0 && l.lc > l.a) {
                return Err(bad(format!(
                    "lc = {} must lie on the link (0..={})",
                    l.lc, l.a
                )));
            }
        }
        if links[0].friction != 0.0 {
            return Err(ModelError::BadDh {
                link: 1,
                reason: "the stance ankle is an unactuated free pin: its friction must be 0".into(),
            });
        }
        let s = links.len();
        let w = |a: usize, b: usize| -> f64 {
            if b < a {
                links[b].a
            } else if b == a {
                links[a].lc
            } else {
                0.0
            }
        };
        let mut mu = vec![0.0; s * s];
        let mut nu = vec![0.0; s];
        for b in 0..s {
            for cc in 0..s {
                let mut v: f64 = (0..s).map(|a| links[a].mass * w(a, b) * w(a, cc)).sum();
                if b == cc {
                    v += links[b].inertia;
                }
                mu[b * s + cc] = v;
            }
            nu[b] = (0..s).map(|a| links[a].mass * w(a, b)).sum();
        }
        let total_mass = links.iter().map(|l| l.mass).sum();
        let mut dynamic_dof = s;
        while dynamic_dof > 0
            && links[dynamic_dof - 1].mass == 0.0
            && links[dynamic_dof - 1].inertia == 0.0
        {
            dynamic_dof -= 1;
        }
        if dynamic_dof == 0 {
            return Err(ModelError::BadDh {
                link: 1,
                reason: "the chain has no mass".into(),
            });
        }
        for b in 0..dynamic_dof {
            if mu[b * s + b] <= 0.0 {
                return Err(ModelError::BadDh {
                    link: b + 1,
                    reason: "link carries no inertia but links beyond it do (singular M)".into(),
                });
            }
        }
        Ok(Chain {
            links,
            g,
            mu,
            nu,
            total_mass,
            dynamic_dof,
        })
    }

    /// Number of links S.
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// Number of leading links with inertia: the integrated degrees of freedom.
    pub fn dynamic_dof(&self) -> usize {
        self.dynamic_dof
    }

    pub fn links(&self) -> &[DhLink] {
        &self.links
    }

    pub fn gravity(&self) -> f64 {
        self.g
    }

    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Allocate the scratch buffers of this chain once.
    pub fn create_data(&self) -> ChainData {
        let k = self.dynamic_dof;
        ChainData {
            chol: vec![0.0; k * k],
            rhs: vec![0.0; k],
            sin_d: vec![0.0; k * k],
            cos_d: vec![0.0; k * k],
            sin_phi: vec![0.0; k],
            cos_phi: vec![0.0; k],
        }
    }

    #[inline]
    fn mu(&self, b: usize, cc: usize) -> f64 {
        self.mu[b * self.links.len() + cc]
    }

    #[inline]
    fn w(&self, a: usize, b: usize) -> f64 {
        if b < a {
            self.links[b].a
        } else if b == a {
            self.links[a].lc
        } else {
            0.0
        }
    }

    // ---------------------------------------------------------------- kinematics (generic)

    /// Position of joint `k` (0 = base, S = the distal end of the last link, the swing foot).
    pub fn joint<T: Num>(&self, base: [T; 2], phi: &[T], k: usize) -> [T; 2] {
        let mut p = base;
        for b in 0..k {
            let e = dir(phi[b]);
            p[0] += e[0] * self.links[b].a;
            p[1] += e[1] * self.links[b].a;
        }
        p
    }

    /// The distal end of the last link (the swing foot).
    pub fn end_effector<T: Num>(&self, base: [T; 2], phi: &[T]) -> [T; 2] {
        self.joint(base, phi, self.links.len())
    }

    /// Velocity of the distal end of the last link, with the base pinned.
    pub fn end_effector_velocity<T: Num>(&self, phi: &[T], dphi: &[T]) -> [T; 2] {
        let mut v = [c::<T>(0.0); 2];
        for b in 0..self.links.len() {
            let e = ddir(phi[b]);
            v[0] += e[0] * dphi[b] * self.links[b].a;
            v[1] += e[1] * dphi[b] * self.links[b].a;
        }
        v
    }

    /// Centre of mass of link `a` (0-based).
    pub fn com<T: Num>(&self, base: [T; 2], phi: &[T], a: usize) -> [T; 2] {
        let mut p = base;
        for b in 0..=a {
            let e = dir(phi[b]);
            p[0] += e[0] * self.w(a, b);
            p[1] += e[1] * self.w(a, b);
        }
        p
    }

    /// Velocity of the centre of mass of link `a`, for a base moving at `base_vel`.
    pub fn com_velocity<T: Num>(
        &self,
        base_vel: [T; 2],
        phi: &[T],
        dphi: &[T],
        a: usize,
    ) -> [T; 2] {
        let mut v = base_vel;
        for b in 0..=a {
            let e = ddir(phi[b]);
            v[0] += e[0] * dphi[b] * self.w(a, b);
            v[1] += e[1] * dphi[b] * self.w(a, b);
        }
        v
    }

    /// Kinetic energy 𝒯 for a base moving at `base_vel` (zero when pinned).
    pub fn kinetic_energy<T: Num>(&self, base_vel: [T; 2], phi: &[T], dphi: &[T]) -> T {
        let mut t = c::<T>(0.0);
        for (a, l) in self.links.iter().enumerate() {
            let v = self.com_velocity(base_vel, phi, dphi, a);
            t += (v[0] * v[0] + v[1] * v[1]) * (0.5 * l.mass)
                + dphi[a] * dphi[a] * (0.5 * l.inertia);
        }
        t
    }

    /// Potential energy 𝒰 = g Σ m_a z_a (zero at z = 0).
    pub fn potential_energy<T: Num>(&self, base: [T; 2], phi: &[T]) -> T {
        let mut u = c::<T>(0.0);
        for (a, l) in self.links.iter().enumerate() {
            u += self.com(base, phi, a)[1] * (self.g * l.mass);
        }
        u
    }

    /// Angular momentum about `point` (3.8): Σ (r_a - p) × m_a v_a + j_a φ̇_a, for a base at
    /// `base` moving at `base_vel`.
    pub fn angular_momentum<T: Num>(
        &self,
        base: [T; 2],
        base_vel: [T; 2],
        phi: &[T],
        dphi: &[T],
        point: [T; 2],
    ) -> T {
        let mut l = c::<T>(0.0);
        for (a, link) in self.links.iter().enumerate() {
            let r = self.com(base, phi, a);
            let v = self.com_velocity(base_vel, phi, dphi, a);
            l += cross([r[0] - point[0], r[1] - point[1]], v) * link.mass + dphi[a] * link.inertia;
        }
        l
    }

    /// Mass matrix of the chain with a free base, in coordinates [φ_1..φ_S, x_base, z_base]
    /// (row-major, (S+2)², written to `out`). Used by the impact map.
    pub fn floating_mass_matrix<T: Num>(&self, phi: &[T], out: &mut [T]) {
        let s = self.links.len();
        let n = s + 2;
        for b in 0..s {
            for cc in 0..s {
                out[b * n + cc] = (phi[b] - phi[cc]).cos() * self.mu(b, cc);
            }
            let e = ddir(phi[b]);
            for k in 0..2 {
                out[b * n + s + k] = e[k] * self.nu[b];
                out[(s + k) * n + b] = e[k] * self.nu[b];
            }
        }
        for k in 0..2 {
            for l in 0..2 {
                out[(s + k) * n + s + l] = c(if k == l { self.total_mass } else { 0.0 });
            }
        }
    }

    // ---------------------------------------------------------------- joint space (user-facing)

    /// Absolute link angles φ from joint angles Θ.
    pub fn absolute_angles(theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .scan(0.0, |acc, t| {
                *acc += t;
                Some(*acc)
            })
            .collect()
    }

    /// Joint angles Θ from absolute link angles φ.
    pub fn joint_angles(phi: &[f64]) -> Vec<f64> {
        (0..phi.len())
            .map(|i| if i == 0 { phi[0] } else { phi[i] - phi[i - 1] })
            .collect()
    }

    /// T: φ = T Θ.
    fn t_matrix(&self) -> DMatrix<f64> {
        let s = self.links.len();
        DMatrix::from_fn(s, s, |i, j| if j <= i { 1.0 } else { 0.0 })
    }

    fn abs_mass(&self, phi: &[f64]) -> DMatrix<f64> {
        let s = self.links.len();
        DMatrix::from_fn(s, s, |b, cc| self.mu(b, cc) * (phi[b] - phi[cc]).cos())
    }

    /// The joint-space inertia matrix M(Θ) of (3.4).
    pub fn mass_matrix(&self, theta: &[f64]) -> DMatrix<f64> {
        let t = self.t_matrix();
        t.transpose() * self.abs_mass(&Self::absolute_angles(theta)) * t
    }

    /// The Coriolis matrix C(Θ, Θ̇) of (3.4), from the Christoffel symbols of M.
    pub fn coriolis_matrix(&self, theta: &[f64], dtheta: &[f64]) -> DMatrix<f64> {
        let s = self.links.len();
        let phi = Self::absolute_angles(theta);
        let dphi = Self::absolute_angles(dtheta);
        // ∂M_abs_bc/∂φ_k = -μ_bc sin(φ_b - φ_c) (δ_bk - δ_ck)
        let dm = |b: usize, cc: usize, k: usize| -> f64 {
            let d = (b == k) as i32 as f64 - (cc == k) as i32 as f64;
            -self.mu(b, cc) * (phi[b] - phi[cc]).sin() * d
        };
        let mut cabs = DMatrix::zeros(s, s);
        for b in 0..s {
            for cc in 0..s {
                cabs[(b, cc)] = (0..s)
                    .map(|k| 0.5 * (dm(b, cc, k) + dm(b, k, cc) - dm(cc, k, b)) * dphi[k])
                    .sum();
            }
        }
        let t = self.t_matrix();
        t.transpose() * cabs * t
    }

    /// The gravity vector g(Θ) = ∂𝒰/∂Θ of (3.4).
    pub fn gravity_vector(&self, theta: &[f64]) -> DVector<f64> {
        let s = self.links.len();
        let phi = Self::absolute_angles(theta);
        let gabs = DVector::from_fn(s, |b, _| -self.g * self.nu[b] * phi[b].sin());
        self.t_matrix().transpose() * gabs
    }

    /// The viscous friction matrix F_v of 7.3.2 (diagonal, joint space).
    pub fn friction_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_iterator(
            self.links.len(),
            self.links.iter().map(|l| l.friction),
        ))
    }

    // ---------------------------------------------------------------- fast dynamics

    /// Generalized forces in absolute coordinates from joint torques: Q_b = τ_b - τ_{b+1}
    /// (Q_abs = T⁻ᵀ τ). Adds to `q`.
    pub fn add_joint_torques<T: Num>(tau: &[T], q: &mut [T]) {
        let k = q.len();
        for b in 0..k {
            q[b] += tau[b];
            if b + 1 < tau.len() {
                q[b] -= tau[b + 1];
            }
        }
    }

    /// Joint torques from generalized forces in absolute coordinates, the inverse of
    /// [`Chain::add_joint_torques`]: τ_{k-1} = Q_{k-1}, τ_b = Q_b + τ_{b+1}. Writes `q.len()`
    /// entries of `tau`.
    pub fn joint_torques_of(q: &[f64], tau: &mut [f64]) {
        let k = q.len();
        tau[..k].copy_from_slice(q);
        for b in (0..k.saturating_sub(1)).rev() {
            tau[b] += tau[b + 1];
        }
    }

    /// Joint friction torques -F_v Θ̇ as absolute generalized forces, added to `q`.
    fn add_friction(&self, dphi: &[f64], q: &mut [f64]) {
        let k = self.dynamic_dof;
        for i in 1..k {
            let f = self.links[i].friction;
            if f != 0.0 {
                let tau = -f * (dphi[i] - dphi[i - 1]);
                q[i] += tau;
                q[i - 1] -= tau;
            }
        }
    }

    /// φ̈ of the dynamic links under absolute generalized forces `q_force` (friction is added
    /// here). Factorizes M_abs into `data` for [`Chain::acceleration_jacobian`].
    pub fn forward_dynamics(
        &self,
        data: &mut ChainData,
        phi: &[f64],
        dphi: &[f64],
        q_force: &[f64],
        ddphi: &mut [f64],
    ) {
        let k = self.dynamic_dof;
        for b in 0..k {
            let (sp, cp) = phi[b].sin_cos();
            data.sin_phi[b] = sp;
            data.cos_phi[b] = cp;
        }
        // sin(φ_b - φ_c) is odd and cos even in (b, c): one pair per b < c. Two links have one
        // pair: its own sin_cos. More links have k(k-1)/2 pairs: from the k sin_cos of the
        // angles by the difference formulas (within a few 1e-16 of the direct sin_cos).
        for b in 0..k {
            data.sin_d[b * k + b] = 0.0;
            data.cos_d[b * k + b] = 1.0;
            for cc in b + 1..k {
                let (s, co) = if k <= 2 {
                    (phi[b] - phi[cc]).sin_cos()
                } else {
                    let (sb, cb) = (data.sin_phi[b], data.cos_phi[b]);
                    let (sc, ccs) = (data.sin_phi[cc], data.cos_phi[cc]);
                    (sb * ccs - cb * sc, cb * ccs + sb * sc)
                };
                data.sin_d[b * k + cc] = s;
                data.cos_d[b * k + cc] = co;
                data.sin_d[cc * k + b] = -s;
                data.cos_d[cc * k + b] = co;
            }
        }
        for b in 0..k {
            let mut h = -self.g * self.nu[b] * data.sin_phi[b];
            for cc in 0..k {
                h += self.mu(b, cc) * data.sin_d[b * k + cc] * dphi[cc] * dphi[cc];
                data.chol[b * k + cc] = self.mu(b, cc) * data.cos_d[b * k + cc];
            }
            data.rhs[b] = q_force[b] - h;
        }
        self.add_friction(dphi, &mut data.rhs);
        cholesky_in_place(&mut data.chol, k);
        ddphi[..k].copy_from_slice(&data.rhs);
        cholesky_solve(&data.chol, k, &mut ddphi[..k]);
    }

    /// Solve M_abs x = b in place with the factor of the last `forward_dynamics` call.
    pub fn solve_mass(&self, data: &ChainData, b: &mut [f64]) {
        cholesky_solve(&data.chol, self.dynamic_dof, b);
    }

    /// Jacobians of φ̈ with respect to φ and φ̇ (row-major k×k), given the Jacobians of the
    /// applied generalized forces `dq_dphi`, `dq_ddphi` (row-major k×k). Must follow
    /// `forward_dynamics` at the same point, whose φ̈ is passed in.
    ///
    /// M ∂φ̈/∂φ_k = ∂Q/∂φ_k - ∂h/∂φ_k - (∂M/∂φ_k) φ̈, and M ∂φ̈/∂φ̇ = ∂Q/∂φ̇ - ∂h/∂φ̇.
    #[allow(clippy::too_many_arguments)]
    pub fn acceleration_jacobian(
        &self,
        data: &ChainData,
        dphi: &[f64],
        ddphi: &[f64],
        dq_dphi: &[f64],
        dq_ddphi: &[f64],
        j_phi: &mut [f64],
        j_dphi: &mut [f64],
    ) {
        let k = self.dynamic_dof;
        let (sd, cd) = (&data.sin_d, &data.cos_d);
        // Right-hand sides, column by column (column kk = derivative w.r.t. φ_kk).
        for b in 0..k {
            // Σ_c μ_bc cos(φ_b-φ_c) φ̇_c² and Σ_c μ_bc sin(φ_b-φ_c) φ̈_c, used on the diagonal.
            let mut sum_cos = 0.0;
            let mut sum_sin = 0.0;
            for cc in 0..k {
                sum_cos += self.mu(b, cc) * cd[b * k + cc] * dphi[cc] * dphi[cc];
                sum_sin += self.mu(b, cc) * sd[b * k + cc] * ddphi[cc];
            }
            for kk in 0..k {
                let mut dh = -self.mu(b, kk) * cd[b * k + kk] * dphi[kk] * dphi[kk];
                let mut dm_dd = self.mu(b, kk) * sd[b * k + kk] * ddphi[kk];
                if b == kk {
                    dh += sum_cos - self.g * self.nu[b] * data.cos_phi[b];
                    dm_dd -= sum_sin;
                }
                j_phi[b * k + kk] = dq_dphi[b * k + kk] - dh - dm_dd;
                let dh_dv = 2.0 * self.mu(b, kk) * sd[b * k + kk] * dphi[kk];
                j_dphi[b * k + kk] = dq_ddphi[b * k + kk] - dh_dv;
            }
        }
        // Friction is linear in φ̇.
        for i in 1..k {
            let f = self.links[i].friction;
            if f != 0.0 {
                // τ = -f (φ̇_i - φ̇_{i-1}); Q_i += τ, Q_{i-1} -= τ
                j_dphi[i * k + i] -= f;
                j_dphi[i * k + i - 1] += f;
                j_dphi[(i - 1) * k + i] += f;
                j_dphi[(i - 1) * k + i - 1] -= f;
            }
        }
        // Solve M X = RHS for every column.
        cholesky_solve_rows(&data.chol, k, &mut j_phi[..k * k], k);
        cholesky_solve_rows(&data.chol, k, &mut j_dphi[..k * k], k);
    }

    /// Solve M_abs X = B in place for the columns of the row-major k × `cols` matrix `b`, with
    /// the factor of the last `forward_dynamics` call (each column as [`Chain::solve_mass`]).
    pub fn solve_mass_rows(&self, data: &ChainData, b: &mut [f64], cols: usize) {
        cholesky_solve_rows(&data.chol, self.dynamic_dof, b, cols);
    }
}

/// Solve the dense system A x = b (row-major n×n, generic scalar) by Gaussian elimination with
/// partial pivoting, in place; `b` becomes x. Returns false if A is singular.
pub fn solve_dense<T: Num>(a: &mut [T], b: &mut [T], n: usize) -> bool {
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if a[r * n + col].value().abs() > a[piv * n + col].value().abs() {
                piv = r;
            }
        }
        if a[piv * n + col].value().abs() < 1e-300 {
            return false;
        }
        if piv != col {
            for k in 0..n {
                a.swap(col * n + k, piv * n + k);
            }
            b.swap(col, piv);
        }
        let d = a[col * n + col];
        for r in col + 1..n {
            let f = a[r * n + col] / d;
            for k in col..n {
                let v = a[col * n + k];
                a[r * n + k] -= f * v;
            }
            let v = b[col];
            b[r] -= f * v;
        }
    }
    for r in (0..n).rev() {
        let mut s = b[r];
        for k in r + 1..n {
            s -= a[r * n + k] * b[k];
        }
        b[r] = s / a[r * n + r];
    }
    true
}
