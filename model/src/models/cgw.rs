//! The compass gait walker (thesis 3.2.2, Table 3.2, Fig 7.1): a hip mass and a point mass at
//! each knee, two straight legs, a free pin at the stance foot, a hip torque and two toe
//! impulses per step.
//!
//! Section coordinates (pre-impact, on the guard): x = [x_stance, step, θ̇1, θ̇2], with `step`
//! the horizontal distance from the stance foot to the touching foot. With both feet on the
//! terrain and both legs straight, the hip is the upper intersection of two circles of leg
//! length around the feet, so x rebuilds the full state exactly: D⁻¹(D(q)) = q on the section.
//! The foothold that the terrain cost acts on is x_stance + step.
//!
//! Controls (4.3), Fig 7.1: u = [u_I1, u_I2, kp1, kp2, kd1, kd2]. u_I1 (N s) pushes the front toe
//! towards the hip just before touchdown (t_c⁻), removing energy; u_I2 pushes the rear toe
//! towards the hip just after touchdown (t_c⁺), adding energy. The hip torque is
//! τ = -(kp1 θ̄1 + kp2 θ̄2 + kd1 θ̄̇1 + kd2 θ̄̇2), with θ̄ = θ - θ_ref(t) the deviation from the
//! nominal gait installed by [`CompassGait::with_reference`]. Zero gains and impulses give the
//! passive walker.
//!
//! Policy U (thesis 6.1.1, (6.1), (6.2)), installed by [`CompassGait::with_policy_u`], replaces
//! that PD: the inter-leg angle θ2 = φ2 - φ1 is to follow θ̈2_d = -K_p2 (θ2 - θ2_d) - K_d2 θ̇2
//! (6.1), with θ2_d the inter-leg angle of a step of `step_target` on level ground. By default
//! ([`HipLaw::ComputedTorque`]) the hip torque is the computed torque that makes θ̈2 = θ̈2_d
//! *exactly* under the full 2-link dynamics (inertial coupling, Coriolis/centrifugal and gravity
//! terms); [`HipLaw::Thesis62`] is (6.2) as the thesis prints it, which tracks θ̈2_d only
//! approximately. The gains in u (kp1 .. kd2) are then unused; the toe impulses u_I1, u_I2 still
//! act.

use std::sync::Arc;

use super::reference::Reference;
use super::{distal_impulse, plastic_touchdown, push_direction, FullState, ModelKind, Walker};
use crate::ad::{c, wrap, Num};
use crate::chain::{Chain, DhLink};
use crate::terrain::Terrain;
use crate::{Fall, ModelError, GRAVITY};

/// Physical parameters of the compass gait walker.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CgwParams {
    /// Point mass at each knee, kg.
    pub m_leg: f64,
    /// Point mass at the hip, kg.
    pub m_hip: f64,
    /// Hip to knee, m.
    pub l_thigh: f64,
    /// Knee to foot, m.
    pub l_calf: f64,
}

impl CgwParams {
    /// Fig 7.1: m = 5 kg, M = 10 kg, l_thigh = l_calf = 0.5 m.
    pub const THESIS: CgwParams = CgwParams {
        m_leg: 5.0,
        m_hip: 10.0,
        l_thigh: 0.5,
        l_calf: 0.5,
    };

    pub fn leg_length(&self) -> f64 {
        self.l_thigh + self.l_calf
    }

    /// The DH table of Table 3.2 (stance leg carries the hip mass).
    pub fn dh(&self) -> Vec<DhLink> {
        let (m, mh, lt, lcf) = (self.m_leg, self.m_hip, self.l_thigh, self.l_calf);
        let l = lt + lcf;
        // Table 3.2 prints l_c1 = (l_calf m1 + l_thigh m_H)/(m1 + m_H); its own j_1 entry places
        // the hip mass at l_calf + l_thigh, as the physics does, so that is used here.
        let lc1 = (lcf * m + l * mh) / (m + mh);
        let j1 = (l - lc1).powi(2) * mh + (lc1 - lcf).powi(2) * m;
        vec![DhLink::new(l, m + mh, lc1, j1), DhLink::new(l, m, lt, 0.0)]
    }
}

/// The compass gait walker on a terrain.
#[derive(Debug, Clone)]
pub struct CompassGait {
    pub params: CgwParams,
    chain: Chain,
    terrain: Terrain,
    reference: Option<Arc<Reference>>,
    policy_u: Option<PolicyU>,
    min_hip_speed: Option<f64>,
    gap_clearance: Option<f64>,
}

/// The hip's forward speed below which a planner's walker calls a step a stall, m/s
/// ([`CompassGait::with_min_hip_speed`]). The nominal gait's hip never goes slower than about
/// 0.45 m/s and the planned steps that walk in the sim stay above about 0.25 m/s; the steps that
/// fell in the sim with fresh plans (issue 11, seeds 2 and 7 of the 100-course campaign) crept
/// over the stance foot at 0.04-0.07 m/s, where a millimetre of estimate or a 1 ms control tick
/// decides whether the swing foot ever lands.
pub const PLANNING_MIN_HIP_SPEED_M_S: f64 = 0.15;

/// The swing foot's downward speed at touchdown below which a planner's walker calls the
/// contact a graze, m/s (set with the stall margin). Touchdowns of the walks that crossed come
/// down at 0.4-0.7 m/s; the planned touchdowns that the sim missed (the foot landed elsewhere,
/// in a gap, or not at all) came down at 0.03-0.11 m/s.
pub const PLANNING_MIN_DESCENT_M_S: f64 = 0.2;

/// How far above a gap's lips a planner's walker keeps its swing foot along its whole path, m
/// ([`CompassGait::with_gap_clearance`], [`crate::models::swing_path_in_gap`]). The
/// straight-legged swing passes its lowest, within millimetres of the ground, over about ±0.12 m
/// of the stance foot, so where a gap lies there the planned swing cleared its lips by a
/// millimetre or two and the sim's dropped in (issue 11, seeds 3 and 21 of the 100-course
/// campaign at aee85f6, with fresh plans).
pub const PLANNING_GAP_CLEARANCE_M: f64 = 0.003;

/// How much longer than the shortest step that counts ([`Walker::min_step`], 0.15 m) a
/// planner's walker wants its touchdowns, m (set with the stall margin): a swing foot that meets
/// the ground, or is under it, less than this beyond the shortest step is a fall
/// ([`Fall::ShortStep`]). Right at the shortest step a millimetre of ground or of estimate
/// decides whether the physics counts the contact or lets the foot pass under the ground and the
/// walker fall over it. Issue 11's campaign at aee85f6 lost four walks that way, with fresh
/// plans, at ramps and a step down (seeds 4, 26, 45, 94): braked plans whose hip crept over the
/// stance foot at the stall margin and whose swing foot swung back to a 0.150-0.192 m catch
/// step; from the state measured at that touchdown the sim's foot passed under the ground at
/// 0.12-0.14 m and the hip hit the ground.
pub const PLANNING_SHORT_STEP_M: f64 = 0.05;

/// How far from a vertical face (a step's edge) of the planned-on terrain a planner's walker
/// keeps its touchdowns, m (set with the stall margin; [`Fall::AtFace`]). The map places a face
/// to within a cell (2 cm): real-time CGW course 1 (stop 29) planned every touchdown near a 2.3 cm
/// step down at the mapped edge, 10.38 m, 9 mm past the true one; the robot's foot came down on
/// the lower level, 0.75 off the prediction, and the walker fell two steps later.
pub const PLANNING_FACE_MARGIN_M: f64 = 0.025;

/// Policy U of thesis (6.1), (6.2): a PD on the inter-leg angle, θ̈2_d (6.1), turned into a hip
/// torque by [`HipLaw`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PolicyU {
    /// K_p2, 1/s².
    pub kp2: f64,
    /// K_d2, 1/s.
    pub kd2: f64,
    /// The target step length x_step^d on level ground, m (0 < x_step^d < 2 l).
    pub step_target: f64,
    /// How θ̈2_d becomes a torque.
    pub law: HipLaw,
}

/// How policy U turns θ̈2_d (6.1) into the hip torque τ2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HipLaw {
    /// The exact computed torque: the τ under which the full 2-link dynamics give θ̈2 = θ̈2_d
    /// (inertial coupling, Coriolis/centrifugal and gravity terms, joint friction).
    #[default]
    ComputedTorque,
    /// (6.2) as the thesis prints it, in its coordinates (θ1 = φ1 the stance angle, θ2 = φ2 - φ1
    /// the inter-leg angle of Table 3.2's DH chain, m = m_leg):
    /// τ2 = m l_thigh² θ̈2_d + m (l_calf + l_thigh) l_thigh sin(θ1 - θ2) θ̇1 θ̇2 + m l_calf g sin θ2.
    /// It is not the second row of (3.22)-(3.24): it leaves out the stance leg's inertial coupling
    /// M21 θ̈1, its velocity term has sin(θ1 - θ2) θ̇1 θ̇2 where the row has sin θ2 θ̇1 θ̇2, and
    /// its gravity term is m l_calf g sin θ2 where the row's is -m l_thigh g sin(θ1 + θ2); so θ2
    /// follows θ̈2_d only approximately.
    Thesis62,
}

impl PolicyU {
    /// θ2_d: the inter-leg angle θ2 = φ2 - φ1 of two straight legs of length `leg` straddling a
    /// level step of `step_target` with the swing foot ahead, π + 2 asin(x_step^d / 2l) (the
    /// continuous branch the swing phase moves on, from π - 2α⁺ after impact).
    pub fn theta2_target(&self, leg: f64) -> f64 {
        std::f64::consts::PI + 2.0 * (self.step_target / (2.0 * leg)).clamp(-1.0, 1.0).asin()
    }

    /// θ̈2_d (6.1) at an inter-leg angle and rate.
    pub fn desired_acceleration<T: Num>(&self, leg: f64, theta2: T, dtheta2: T) -> T {
        -(wrap(theta2 - c::<T>(self.theta2_target(leg))) * self.kp2) - dtheta2 * self.kd2
    }
}

const STATE: &[&str] = &["x_stance", "step", "dtheta1", "dtheta2"];
const CONTROL: &[&str] = &["u_i1", "u_i2", "kp1", "kp2", "kd1", "kd2"];

impl CompassGait {
    pub fn new(params: CgwParams, terrain: Terrain) -> Result<Self, ModelError> {
        let chain = Chain::new(params.dh(), GRAVITY)?;
        Ok(CompassGait {
            params,
            chain,
            terrain,
            reference: None,
            policy_u: None,
            min_hip_speed: None,
            gap_clearance: None,
        })
    }

    /// The walker of Fig 7.1.
    pub fn thesis(terrain: Terrain) -> Result<Self, ModelError> {
        Self::new(CgwParams::THESIS, terrain)
    }

    /// The nominal gait the hip PD acts about.
    pub fn with_reference(mut self, reference: Reference) -> Self {
        self.reference = Some(Arc::new(reference));
        self
    }

    /// Swing the leg by policy U (6.1), (6.2) instead of the reference PD; the gains in u are
    /// then unused (the impulses still act).
    pub fn with_policy_u(mut self, policy: PolicyU) -> Self {
        self.policy_u = Some(policy);
        self
    }

    /// A planner's walker: a swing whose hip moves forward slower than `speed` (m/s) anywhere is
    /// a fall ([`Fall::Stalled`]), so is a touchdown that comes down slower than
    /// [`PLANNING_MIN_DESCENT_M_S`] ([`Fall::Grazing`]) or within [`PLANNING_SHORT_STEP_M`] of
    /// the shortest step ([`Fall::ShortStep`]), so plans keep a margin from the steps that barely
    /// make it over the stance foot, barely reach the ground or barely count. The physics (the
    /// sim) has no such margins; `None` removes them.
    pub fn with_min_hip_speed(mut self, speed: Option<f64>) -> Self {
        self.min_hip_speed = speed;
        self
    }

    /// A planner's walker: the swing foot must stay `clearance` m above a gap's lips along its
    /// whole path, between the integration points too ([`Walker::fall_between`]); `None` is the
    /// physics (a foot below a lip over a gap at a point).
    pub fn with_gap_clearance(mut self, clearance: Option<f64>) -> Self {
        self.gap_clearance = clearance;
        self
    }

    pub fn min_hip_speed(&self) -> Option<f64> {
        self.min_hip_speed
    }

    /// The swing foot's downward speed (m/s, positive down) with the stance foot pinned: both
    /// links are a leg long and point along e(φ) = (-sin φ, cos φ).
    pub fn foot_descent(&self, q: &FullState<f64>) -> f64 {
        let l = self.params.leg_length();
        l * (q.phi[0].sin() * q.dphi[0] + q.phi[1].sin() * q.dphi[1])
    }

    /// How fast the swing foot closes on the ground under it (m/s, positive closing): its
    /// downward speed plus the ground's fall along its forward speed, -d(clearance)/dt with the
    /// stance foot pinned. The descent on level ground; on a ramp down the ground falls away
    /// from the foot, so the same descent approaches it slower (at 4° and the foot's 1.5-2 m/s
    /// forward, by 0.1-0.14 m/s).
    pub fn foot_approach(&self, q: &FullState<f64>) -> f64 {
        let l = self.params.leg_length();
        let foot = self.chain.end_effector(q.base, &q.phi[..2]);
        let vx = -l * (q.phi[0].cos() * q.dphi[0] + q.phi[1].cos() * q.dphi[1]);
        self.foot_descent(q) + self.terrain.dzdx(foot[0]) * vx
    }

    pub fn policy_u(&self) -> Option<&PolicyU> {
        self.policy_u.as_ref()
    }

    /// The hip torque τ of policy U at a state (absolute angles and rates): the solution of
    /// M_abs φ̈ + h = [-τ, τ] with φ̈2 - φ̈1 = θ̈2_d, where M_abs,bc = μ_bc cos(φb - φc) and
    /// h_b = -g ν_b sin φb + Σ_c μ_bc sin(φb - φc) φ̇c² (plus joint friction, if any) are the
    /// chain's own absolute-coordinate dynamics. Zero without policy U.
    pub fn policy_u_torque<T: Num>(&self, phi: &[T], dphi: &[T]) -> T {
        let Some(p) = &self.policy_u else {
            return c(0.0);
        };
        if p.law == HipLaw::Thesis62 {
            return self.thesis_62_torque(p, phi, dphi);
        }
        let links = self.chain.links();
        // μ_bc and ν_b of the chain (as in Chain::new)
        let wgt = |a: usize, b: usize| -> f64 {
            if b < a {
                links[b].a
            } else if b == a {
                links[a].lc
            } else {
                0.0
            }
        };
        let mu = |b: usize, cc: usize| -> f64 {
            let v: f64 = (0..2).map(|a| links[a].mass * wgt(a, b) * wgt(a, cc)).sum();
            v + if b == cc { links[b].inertia } else { 0.0 }
        };
        let nu = |b: usize| -> f64 { (0..2).map(|a| links[a].mass * wgt(a, b)).sum() };
        let g = self.chain.gravity();
        let (s12, c12) = ((phi[0] - phi[1]).sin(), (phi[0] - phi[1]).cos());
        let m11 = c::<T>(mu(0, 0));
        let m22 = c::<T>(mu(1, 1));
        let m12 = c12 * mu(0, 1);
        // joint friction torque -f θ̇2 acts like the motor's: Q += [-τ_f, τ_f]
        let tau_f = -(dphi[1] - dphi[0]) * links[1].friction;
        let h1 = -(phi[0].sin() * (g * nu(0))) + s12 * mu(0, 1) * dphi[1] * dphi[1] + tau_f;
        let h2 = -(phi[1].sin() * (g * nu(1))) - s12 * mu(0, 1) * dphi[0] * dphi[0] - tau_f;
        let leg = self.params.leg_length();
        let a = p.desired_acceleration(leg, phi[1] - phi[0], dphi[1] - dphi[0]);
        // sum of both rows eliminates τ: (M11 + M12) φ̈1 + (M12 + M22)(φ̈1 + a) + h1 + h2 = 0
        let dd1 = -((m12 + m22) * a + h1 + h2) / (m11 + m12 * 2.0 + m22);
        m12 * dd1 + m22 * (dd1 + a) + h2
    }

    /// (6.2) as printed ([`HipLaw::Thesis62`]), with θ1 = φ1, θ2 = φ2 - φ1.
    fn thesis_62_torque<T: Num>(&self, p: &PolicyU, phi: &[T], dphi: &[T]) -> T {
        let CgwParams {
            m_leg: m,
            l_thigh: lt,
            l_calf: lc,
            ..
        } = self.params;
        let g = self.chain.gravity();
        let (th1, th2) = (phi[0], phi[1] - phi[0]);
        let (dth1, dth2) = (dphi[0], dphi[1] - dphi[0]);
        let a = p.desired_acceleration(lt + lc, th2, dth2);
        a * (m * lt * lt)
            + (th1 - th2).sin() * dth1 * dth2 * (m * (lc + lt) * lt)
            + th2.sin() * (m * lc * g)
    }

    pub fn reference(&self) -> Option<&Reference> {
        self.reference.as_deref()
    }

    /// The same walker on another terrain.
    pub fn on(&self, terrain: Terrain) -> Self {
        CompassGait {
            terrain,
            ..self.clone()
        }
    }
}

impl Walker for CompassGait {
    fn kind(&self) -> ModelKind {
        ModelKind::Cgw
    }
    fn chain(&self) -> &Chain {
        &self.chain
    }
    fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATE
    }
    fn control_names(&self) -> &'static [&'static str] {
        CONTROL
    }
    fn hip_joint(&self) -> usize {
        1
    }
    fn min_step(&self) -> f64 {
        0.15 * self.params.leg_length()
    }

    /// With planning margins, a touchdown must be [`PLANNING_SHORT_STEP_M`] longer than the
    /// shortest step and close on the ground at [`PLANNING_MIN_DESCENT_M_S`] or faster
    /// ([`CompassGait::foot_approach`]: the descent on level ground), [`PLANNING_FACE_MARGIN_M`]
    /// or further from a vertical face; another contact does not count, and [`Walker::fall`]
    /// then reports the short step, the face or the graze.
    fn counts(&self, q: &FullState<f64>, _u: &[f64]) -> bool {
        let p = self.chain.end_effector(q.base, &q.phi[..2]);
        let ahead = p[0] - q.base[0];
        if ahead < self.min_step() {
            return false;
        }
        self.min_hip_speed.is_none()
            || (ahead >= self.min_step() + PLANNING_SHORT_STEP_M
                && self.foot_approach(q) >= PLANNING_MIN_DESCENT_M_S
                && self
                    .terrain
                    .face_within(p[0], PLANNING_FACE_MARGIN_M)
                    .is_none())
    }

    fn gap_clearance(&self) -> Option<f64> {
        self.gap_clearance
    }

    fn fall(&self, t: f64, q: &FullState<f64>) -> Option<Fall> {
        super::physical_fall(self, t, q).or_else(|| {
            let v_min = self.min_hip_speed?;
            // the hip at a leg's length from the pinned stance foot along e(φ1) = (-sin, cos)
            let speed = -self.params.leg_length() * q.phi[0].cos() * q.dphi[0];
            if speed < v_min {
                return Some(Fall::Stalled { t, speed });
            }
            let foot = self.chain.end_effector(q.base, &q.phi[..2]);
            let ahead = foot[0] - q.base[0];
            if super::clearance(&self.terrain, foot) >= 0.0 || ahead < self.min_step() {
                return None;
            }
            // below the ground ahead of the shortest step, not a touchdown: within the margin
            // of the shortest step, a short step; further, coming down slowly or rising, a
            // graze (a scuff that goes on down fast is left to the physics)
            if ahead < self.min_step() + PLANNING_SHORT_STEP_M {
                return Some(Fall::ShortStep {
                    x: foot[0],
                    step: ahead,
                });
            }
            if let Some(face) = self.terrain.face_within(foot[0], PLANNING_FACE_MARGIN_M) {
                return Some(Fall::AtFace { x: foot[0], face });
            }
            let descent = self.foot_approach(q);
            (descent < PLANNING_MIN_DESCENT_M_S).then_some(Fall::Grazing {
                x: foot[0],
                descent,
            })
        })
    }

    fn unproject<T: Num>(&self, x: &[T], q: &mut FullState<T>) -> Result<(), ModelError> {
        super::straight_legs(&self.terrain, x, self.params.leg_length(), q)?;
        q.dphi[0] = x[2];
        q.dphi[1] = x[2] + x[3];
        Ok(())
    }

    fn project<T: Num>(&self, q: &FullState<T>, _u: &[T], x: &mut [T]) {
        let foot = self.chain.end_effector(q.base, &q.phi[..2]);
        x[0] = q.base[0];
        x[1] = foot[0] - q.base[0];
        x[2] = q.dphi[0];
        x[3] = q.dphi[1] - q.dphi[0];
    }

    fn impact<T: Num>(&self, q: &FullState<T>, u: &[T], out: &mut FullState<T>) {
        let ch = &self.chain;
        let mut pre = *q;
        // front-toe impulse at t_c⁻, old stance foot still pinned
        let hip = ch.joint(pre.base, &pre.phi[..2], 1);
        let foot = ch.end_effector(pre.base, &pre.phi[..2]);
        let d = push_direction(foot, hip);
        let (phi, dphi) = (pre.phi, &mut pre.dphi);
        distal_impulse(ch, &phi[..2], &mut dphi[..2], [d[0] * u[0], d[1] * u[0]]);
        // plastic touchdown, then relabel: the old swing leg becomes the stance leg
        let mut w = [c::<T>(0.0); 2];
        plastic_touchdown(ch, &pre, &mut w);
        *out = FullState::zeros(2);
        out.base = foot;
        out.phi[0] = wrap(pre.phi[1] + c::<T>(std::f64::consts::PI));
        out.phi[1] = out.phi[0] + wrap(pre.phi[0] + c::<T>(std::f64::consts::PI) - out.phi[0]);
        out.dphi[0] = w[1];
        out.dphi[1] = w[0];
        // rear-toe impulse at t_c⁺, new stance foot pinned
        let hip = ch.joint(out.base, &out.phi[..2], 1);
        let rear = ch.end_effector(out.base, &out.phi[..2]);
        let d = push_direction(rear, hip);
        let phi = out.phi;
        distal_impulse(
            ch,
            &phi[..2],
            &mut out.dphi[..2],
            [d[0] * u[1], d[1] * u[1]],
        );
    }

    fn control_force<T: Num>(&self, t: f64, phi: &[T], dphi: &[T], u: &[T], out: &mut [T]) {
        if self.policy_u.is_some() {
            let tau = self.policy_u_torque(phi, dphi);
            out[0] = -tau;
            out[1] = tau;
            return;
        }
        // Without a nominal gait there is nothing to act about: the walker is passive.
        let Some(r) = &self.reference else {
            out[0] = c(0.0);
            out[1] = c(0.0);
            return;
        };
        let th = [phi[0], phi[1] - phi[0]];
        let dth = [dphi[0], dphi[1] - dphi[0]];
        let (mut pr, mut vr) = ([0.0; 2], [0.0; 2]);
        r.eval(t, &mut pr, &mut vr);
        let tau = -(u[2] * (th[0] - c::<T>(pr[0]))
            + u[3] * (th[1] - c::<T>(pr[1]))
            + u[4] * (dth[0] - c::<T>(vr[0]))
            + u[5] * (dth[1] - c::<T>(vr[1])));
        // τ acts at joint 2: Q = T⁻ᵀ [0, τ] = [-τ, τ]
        out[0] = -tau;
        out[1] = tau;
    }

    fn control_force_jacobian(
        &self,
        t: f64,
        phi: &[f64],
        dphi: &[f64],
        u: &[f64],
        dq_dphi: &mut [f64],
        dq_ddphi: &mut [f64],
        dq_du: &mut [f64],
    ) -> bool {
        // policy U: its Jacobians come from dual numbers
        if self.policy_u.is_some() {
            return false;
        }
        dq_dphi
            .iter_mut()
            .chain(dq_ddphi.iter_mut())
            .chain(dq_du.iter_mut())
            .for_each(|v| *v = 0.0);
        let Some(r) = &self.reference else {
            return true;
        };
        let (mut pr, mut vr) = ([0.0; 2], [0.0; 2]);
        r.eval(t, &mut pr, &mut vr);
        let dev = [
            phi[0] - pr[0],
            phi[1] - phi[0] - pr[1],
            dphi[0] - vr[0],
            dphi[1] - dphi[0] - vr[1],
        ];
        // τ = -(kp1 θ̄1 + kp2 θ̄2 + kd1 θ̄̇1 + kd2 θ̄̇2) with θ1 = φ1, θ2 = φ2 - φ1
        let dtau_dphi = [-(u[2] - u[3]), -u[3]];
        let dtau_ddphi = [-(u[4] - u[5]), -u[5]];
        let nu = u.len();
        for (row, sign) in [(0usize, -1.0), (1, 1.0)] {
            for j in 0..2 {
                dq_dphi[row * 2 + j] = sign * dtau_dphi[j];
                dq_ddphi[row * 2 + j] = sign * dtau_ddphi[j];
            }
            for j in 0..4 {
                dq_du[row * nu + 2 + j] = -sign * dev[j];
            }
        }
        true
    }
}
