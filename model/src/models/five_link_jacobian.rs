//! The closed-form Jacobians of the 5-link's continuous controller ([`FiveLink`]'s
//! `control_force`): ∂Q/∂φ, ∂Q/∂φ̇, ∂Q/∂u, in place of dual numbers through the law (16
//! directions through asin, acos, atan2 and sin at every right-hand side of the sensitivities).
//!
//! With θ_i = φ_i - φ_{i-1} and the joint torques of the law,
//!
//! ```text
//! τ1 = -(kp θ1 + kd θ̇1)                         (stance knee)
//! τ2 = -(u0 (φ2 - φ_torso,ref) + u2 φ̇2)          (stance hip)
//! τ4 = -(kp (θ4 - κ(u5) - bump(t)) + kd θ̇4)      (swing knee), κ(f) = acos((f² L² - a1² - a2²) / (2 a1 a2))
//! τ3 = -(u1 (ψ - π - asin(u4 / 2L)) + u3 φ̇3)     (swing hip), ψ = φ3 + ω(θ4)
//! ω(θ) = atan2(a5 sin θ, a5 cos θ + a4),  ω'(θ) = (a5² + a4 a5 cos θ) / (a4² + a5² + 2 a4 a5 cos θ)
//! κ'(f) = -L² f / (a1 a2 sin κ)   (κ = 0 and κ' = 0 where the knee is straight)
//! ```
//!
//! and Q_b = τ_b - τ_{b+1} (τ0 = 0, τ5 = 0). `model/tests/five_link_force_jacobian.rs` checks
//! them against central differences and against the dual numbers.

use num_dual::Dual64;

use super::five_link::FiveLink;

impl FiveLink {
    /// ∂Q/∂φ, ∂Q/∂φ̇ (row-major 5×5) and ∂Q/∂u (5×6) of `control_force` at (φ, φ̇, u) (the
    /// law depends on t only through the knee bend, which no input changes).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn force_jacobian_closed_form(
        &self,
        t: f64,
        phi: &[f64],
        dphi: &[f64],
        u: &[f64],
        dq_dphi: &mut [f64],
        dq_ddphi: &mut [f64],
        dq_du: &mut [f64],
    ) {
        const K: usize = 5;
        let nu = u.len();
        let g = &self.gains;
        let a = |i: usize| self.chain.links()[i].a;
        let (kp, kd) = (g.knee_kp, g.knee_kd);
        // joint-torque Jacobians: dt_p[j][i] = ∂τ_j/∂φ_i etc.
        let mut dt_p = [[0.0; K]; K];
        let mut dt_v = [[0.0; K]; K];
        let mut dt_u = [[0.0; 6]; K];
        // τ1
        dt_p[1][1] = -kp;
        dt_p[1][0] = kp;
        dt_v[1][1] = -kd;
        dt_v[1][0] = kd;
        // τ2
        dt_p[2][2] = -u[0];
        dt_v[2][2] = -u[2];
        dt_u[2][0] = -(phi[2] - g.torso_ref);
        dt_u[2][2] = -dphi[2];
        // τ4: the touchdown knee κ(u5)
        let (a1, a2) = (a(0), a(1));
        let l = u[5] * (a1 + a2);
        let cos = (l * l - (a1 * a1 + a2 * a2)) / (2.0 * a1 * a2);
        let dknee = if cos >= 1.0 {
            0.0
        } else {
            // d acos(c)/du5 = -c'/√(1 - c²), c' = 2 l (a1 + a2) / (2 a1 a2)
            -(l * (a1 + a2) / (a1 * a2)) / (1.0 - cos * cos).sqrt()
        };
        dt_p[4][4] = -kp;
        dt_p[4][3] = kp;
        dt_v[4][4] = -kd;
        dt_v[4][3] = kd;
        dt_u[4][5] = kp * dknee;
        // τ3: ψ = φ3 + ω(θ4)
        let (a4, a5) = (a(3), a(4));
        let th4 = phi[4] - phi[3];
        let (s4, c4) = th4.sin_cos();
        let (y, x) = (a5 * s4, a5 * c4 + a4);
        let domega = (a5 * a5 + a4 * a5 * c4) / (a4 * a4 + a5 * a5 + 2.0 * a4 * a5 * c4);
        let psi = phi[3] + y.atan2(x);
        let lst = self.leg_length();
        let arg = u[4] * 0.5 / lst;
        let psi_ref = std::f64::consts::PI + arg.asin();
        dt_p[3][3] = -u[1] * (1.0 - domega);
        dt_p[3][4] = -u[1] * domega;
        dt_v[3][3] = -u[3];
        dt_u[3][1] = -(psi - psi_ref);
        dt_u[3][3] = -dphi[3];
        dt_u[3][4] = u[1] * (0.5 / lst) / (1.0 - arg * arg).sqrt();
        // the actuators' envelopes: τ_j ← S(τ_j, θ̇_j), by the chain rule
        if let Some(act) = &self.actuators {
            let raw = self.law_torques(t, phi, dphi, u);
            for j in 1..K {
                let Some(a) = act.of_joint(j) else { continue };
                let lim = a.limits();
                let rate = dphi[j] - dphi[j - 1];
                let s_tau = lim
                    .smooth_clamp(Dual64::new(raw[j], 1.0), Dual64::from(rate))
                    .eps;
                let s_rate = lim
                    .smooth_clamp(Dual64::from(raw[j]), Dual64::new(rate, 1.0))
                    .eps;
                for i in 0..K {
                    dt_p[j][i] *= s_tau;
                    dt_v[j][i] *= s_tau;
                }
                dt_v[j][j] += s_rate;
                dt_v[j][j - 1] -= s_rate;
                for v in dt_u[j].iter_mut() {
                    *v *= s_tau;
                }
            }
        }
        // Q_b = τ_b - τ_{b+1}
        for b in 0..K {
            for i in 0..K {
                let next = |m: &[[f64; K]; K]| if b + 1 < K { m[b + 1][i] } else { 0.0 };
                dq_dphi[b * K + i] = dt_p[b][i] - next(&dt_p);
                dq_ddphi[b * K + i] = dt_v[b][i] - next(&dt_v);
            }
            for j in 0..nu {
                let next = if b + 1 < K { dt_u[b + 1][j] } else { 0.0 };
                dq_du[b * nu + j] = dt_u[b][j] - next;
            }
        }
    }
}
