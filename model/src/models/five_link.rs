//! The 5-link biped of the thesis' robot (3.2.3, Table 7.2, 7.3.2): stance calf and thigh, a
//! torso, swing thigh and calf; a free pin at the stance foot, torque at hips and knees, viscous
//! joint friction F_v.
//!
//! Section coordinates (pre-impact, on the guard), exact: x = [x_stance, step, knee_stance,
//! knee_swing, torso, θ̇1, …, θ̇5]. The knee angles fix both leg lengths, the two feet on the
//! terrain then fix the hip (upper intersection of the leg circles), and with the torso's
//! absolute angle the whole configuration follows, so D⁻¹(D(q)) = q on the section.
//!
//! Controls (7.1), (7.2), Fig 7.11: u = [Kp3, Kp4, Kd3, Kd4, l_step, l_swing].
//! - Stance hip (joint 3, thigh to torso): τ3 = -Kp3 (φ_torso - φ_torso,ref) - Kd3 φ̇_torso, which
//!   holds the torso leaning forward; its reaction drives the stance leg forward and feeds the
//!   energy the impacts take.
//! - Swing hip (joint 4): τ4 = -Kp4 (ψ - ψ_ref) - Kd4 ψ̇ on the swing leg's hip-to-foot angle
//!   ψ, with ψ_ref the angle at which the foot lands `l_step` ahead of the stance foot under a
//!   hip that bisects the feet.
//! - Knees, position-controlled as on the robot (stiff PD): the stance knee straight; the swing
//!   knee bends for foot clearance during the swing and extends to the angle that makes the swing
//!   leg `l_swing` of its full length at touchdown (Fig 7.11).

use super::{
    direction_angle, foothold, hip_from_feet, FullState, ModelKind, PositionLoop, PositionLoops,
    Walker,
};
use crate::actuator::{FiveLinkActuators, FiveLinkSpec, InertiaReading};
use crate::ad::{c, wrap, Num};
use crate::chain::{Chain, DhLink};
use crate::terrain::Terrain;
use crate::{Fall, ModelError, GRAVITY, MAX_LINKS};

/// The fixed parts of the 5-link controller (not optimized once per step).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FiveLinkGains {
    /// Torso lean the stance hip holds (absolute, negative = forward), rad.
    pub torso_ref: f64,
    /// Knee position loop stiffness, N m/rad.
    pub knee_kp: f64,
    /// Knee position loop damping, N m s/rad.
    pub knee_kd: f64,
    /// Extra swing-knee bend at mid-swing for clearance, rad.
    pub knee_bend: f64,
    /// Duration of the swing-knee bend, s.
    pub swing_time: f64,
}

impl FiveLinkGains {
    pub const DEFAULT: FiveLinkGains = FiveLinkGains {
        torso_ref: -0.12,
        knee_kp: 60.0,
        knee_kd: 3.0,
        knee_bend: 0.9,
        swing_time: 0.45,
    };

    /// The knee loops on the thesis robot's X8-3 knees: at 60 N m/rad the stance knee, landing
    /// bent (0.4-0.5 rad at l_swing 0.97-0.98), asks 25-30 N m to straighten and sits at the
    /// module's 7 N m for a fifth of the step; at 15 N m/rad the nominal gait's joints are
    /// within 2 % of their peak torque on 0.9 % of the time (`model/examples/limited_gait_search.rs`).
    pub const ON_THE_THESIS_ACTUATORS: FiveLinkGains = FiveLinkGains {
        knee_kp: 15.0,
        knee_kd: 1.0,
        ..FiveLinkGains::DEFAULT
    };

    /// The gains of a 5-link with `actuators`.
    pub fn for_actuators(actuators: Option<FiveLinkActuators>) -> FiveLinkGains {
        match actuators {
            Some(_) => FiveLinkGains::ON_THE_THESIS_ACTUATORS,
            None => FiveLinkGains::DEFAULT,
        }
    }
}

/// The 5-link biped on a terrain.
#[derive(Debug, Clone)]
pub struct FiveLink {
    pub(crate) chain: Chain,
    pub(crate) terrain: Terrain,
    pub gains: FiveLinkGains,
    /// Viscous friction of the actuated joints, N m s/rad.
    pub friction: f64,
    /// A planner's walker: how far above a gap's lips the swing foot must stay along its whole
    /// path, m ([`FiveLink::with_gap_clearance`]); `None` for the physics.
    pub gap_clearance: Option<f64>,
    /// A planner's walker: the hip's forward speed below which a step is a stall, m/s
    /// ([`FiveLink::with_min_hip_speed`]); `None` for the physics.
    pub min_hip_speed: Option<f64>,
    /// The joints' actuators: the law's torques pass through their speed-torque envelopes
    /// (smoothly, [`crate::actuator::TorqueLimits::smooth_clamp`]); `None` is unlimited.
    pub actuators: Option<FiveLinkActuators>,
}

/// How far above a gap's lips a 5-link planner's walker keeps its swing foot along its path, m.
/// The nominal swing skims the ground at 5-9 mm for its first 15-20 cm (whatever the seeder's
/// controls), where the trailing foot crosses the gap between the feet; with no margin, 9 of 100
/// generated courses fell into 3-7 cm gaps with fresh plans (issue 11, at 5906ed4), 2 with this
/// one. The path between integration points (4-5 mm of foot travel apart there at the default
/// tolerance) is checked too, so the check does not depend on the step size.
pub const PLANNING_GAP_CLEARANCE_M: f64 = 0.004;

/// The hip's forward speed below which a 5-link planner's walker calls a step a stall, m/s
/// ([`FiveLink::with_min_hip_speed`]). The nominal gait's hip never goes slower than about
/// 0.45 m/s, and the steps onto and off boxes of the walks that crossed dip to 0.19-0.3 m/s; the
/// planned steps onto boxes that the sim did not complete (issue 11: lockstep seeds 5, 71, 81
/// stood, the walker falling back into double support or left too slow to plan from) crept
/// over the stance foot, where the sim's hip went backwards (to -0.5 to -0.8 m/s).
pub const PLANNING_MIN_HIP_SPEED_M_S: f64 = 0.15;

/// With the stall margin, a planner's touchdown must be this much longer than the shortest
/// step that counts ([`Walker::min_step`], 0.058 m), m; a contact within it is a fall
/// ([`Fall::ShortStep`]). SLQ found touchdowns there, a scuff of the swing foot just past the
/// shortest step (issue 11, lockstep seeds 3 and 81: planned steps of 0.072 m and 0.058 m on
/// boxes), which the sim's foot then missed by a hair and swung on: 0.46 m and 0.2 m further,
/// the walker falling forward or left too fast to plan from.
pub const PLANNING_SHORT_STEP_M: f64 = 0.04;

/// The stall margin holds from this time into the swing on, s: just after the impact the hip
/// slows for a few hundredths of a second (to 0.15-0.5 m/s in steps that walk on, whatever
/// comes after); the stall is the hip stopping, or turning back, later in the swing (seed 5's
/// at 0.39 s, over the stance foot).
pub const STALL_CHECK_FROM_S: f64 = 0.1;

const STATE: &[&str] = &[
    "x_stance",
    "step",
    "knee_stance",
    "knee_swing",
    "torso",
    "dtheta1",
    "dtheta2",
    "dtheta3",
    "dtheta4",
    "dtheta5",
];
const CONTROL: &[&str] = &["kp3", "kp4", "kd3", "kd4", "l_step", "l_swing"];

/// Table 7.2's links with their inertias read as `reading` says
/// ([`InertiaReading`]), viscous friction `friction` on joints 2-5.
pub fn links(reading: InertiaReading, friction: f64) -> Vec<DhLink> {
    let mut links = table_7_2(friction);
    if reading == InertiaReading::Bars {
        for l in &mut links {
            let length = if l.a > 0.0 { l.a } else { 2.0 * l.lc };
            l.inertia = l.mass * length * length / 12.0;
        }
    }
    links
}

/// Table 7.2 (SI units), with viscous friction `friction` on joints 2-5.
pub fn table_7_2(friction: f64) -> Vec<DhLink> {
    let row = |a, m, lc, j, f| DhLink {
        a,
        alpha: 0.0,
        d: 0.0,
        mass: m,
        lc,
        inertia: j,
        friction: f,
    };
    vec![
        row(0.299, 0.256, 0.157, 0.10, 0.0),
        row(0.279, 0.822, 0.064, 0.22, friction),
        row(0.0, 2.865, 0.085, 0.40, friction),
        row(0.279, 0.822, 0.215, 0.22, friction),
        row(0.299, 0.256, 0.142, 0.10, friction),
    ]
}

impl FiveLink {
    /// Table 7.2 with a small joint friction (0.02 N m s/rad; the thesis gives no value).
    pub fn thesis(terrain: Terrain) -> Result<Self, ModelError> {
        Self::of_spec(&FiveLinkSpec::default(), terrain)
    }

    /// The thesis' 5-link as `spec` builds it: its inertias read as `spec.inertia`, its
    /// actuators `spec.actuators`.
    pub fn of_spec(spec: &FiveLinkSpec, terrain: Terrain) -> Result<Self, ModelError> {
        let friction = 0.02;
        let actuators = spec.actuators.five_link();
        let mut w = Self::from_links(links(spec.inertia, friction), friction, terrain)?
            .with_actuators(actuators);
        w.gains = FiveLinkGains::for_actuators(actuators);
        Ok(w)
    }

    /// The 5-link of `links` (Table 7.2's layout: stance calf, stance thigh, torso, swing
    /// thigh, swing calf) with joint friction `friction` on joints 2-5 and the default gains.
    pub fn from_links(
        links: Vec<DhLink>,
        friction: f64,
        terrain: Terrain,
    ) -> Result<Self, ModelError> {
        Ok(FiveLink {
            chain: Chain::new(links, GRAVITY)?,
            terrain,
            gains: FiveLinkGains::DEFAULT,
            friction,
            gap_clearance: None,
            min_hip_speed: None,
            actuators: None,
        })
    }

    /// This 5-link with the joints' actuators `actuators` (`None`: unlimited).
    pub fn with_actuators(mut self, actuators: Option<FiveLinkActuators>) -> Self {
        self.actuators = actuators;
        self
    }

    /// A planner's walker: the swing foot must stay `clearance` m above a gap's lips along its
    /// whole path, between the integration points too ([`Walker::fall_between`]); `None` is the
    /// physics (a foot below a lip over a gap at a point).
    pub fn with_gap_clearance(mut self, clearance: Option<f64>) -> Self {
        self.gap_clearance = clearance;
        self
    }

    /// A planner's walker: a swing in which the hip's forward speed drops below `speed` m/s
    /// from [`STALL_CHECK_FROM_S`] on is a fall ([`Fall::Stalled`]), and so is a contact within
    /// [`PLANNING_SHORT_STEP_M`] past the shortest step ([`Fall::ShortStep`]); `None` is the
    /// physics. On in [`crate::AnyWalker::with_planning_margins`] (BENCHMARKS.md, stops 26
    /// and 27).
    pub fn with_min_hip_speed(mut self, speed: Option<f64>) -> Self {
        self.min_hip_speed = speed;
        self
    }

    fn a(&self, i: usize) -> f64 {
        self.chain.links()[i].a
    }

    /// Full leg length (knee straight), m.
    pub fn leg_length(&self) -> f64 {
        self.a(0) + self.a(1)
    }

    /// Knee angle that makes a leg `frac` of its full length (knee bending forward, θ ≥ 0).
    /// `frac` must lie in (0.3, 1); at 1 the knee is straight and the map is not differentiable.
    pub fn knee_for_length<T: Num>(&self, frac: T) -> T {
        let (a1, a2) = (self.a(0), self.a(1));
        let l = frac * (a1 + a2);
        let cos = (l * l - c::<T>(a1 * a1 + a2 * a2)) / (2.0 * a1 * a2);
        if cos.value() >= 1.0 {
            return c(0.0);
        }
        cos.acos()
    }

    /// The swing knee's reference θ4 at time `t` after impact for the touchdown leg length
    /// `frac` (u5), and its rate: the knee angle of that length plus a sin² bend of
    /// `knee_bend` over `swing_time` for clearance.
    pub fn swing_knee_reference<T: Num>(&self, t: f64, frac: T) -> (T, f64) {
        let (knee_td, bump, rate) = self.swing_knee_parts(t, frac);
        (knee_td + c::<T>(bump), rate)
    }

    /// [`FiveLink::swing_knee_reference`] in parts: the touchdown knee angle, the bend, the rate
    /// (the control law subtracts the two parts in turn, as it always has).
    fn swing_knee_parts<T: Num>(&self, t: f64, frac: T) -> (T, f64, f64) {
        let g = &self.gains;
        let s = (t / g.swing_time).clamp(0.0, 1.0);
        let pi = std::f64::consts::PI;
        let bump = (pi * s).sin().powi(2) * g.knee_bend;
        let rate = if t > 0.0 && t < g.swing_time {
            g.knee_bend * pi / g.swing_time * (2.0 * pi * s).sin()
        } else {
            0.0
        };
        (self.knee_for_length(frac), bump, rate)
    }

    /// Offset between a leg's first link and its foot-to-hip line, for knee angle θ.
    fn leg_offset<T: Num>(a1: f64, a2: f64, knee: T) -> T {
        (knee.sin() * a2).atan2(knee.cos() * a2 + a1)
    }

    /// The joint torques τ0..τ4 of the control law (τ0 = 0: the stance foot's pin), before the
    /// actuators' limits.
    pub(crate) fn law_torques<T: Num>(&self, t: f64, phi: &[T], dphi: &[T], u: &[T]) -> [T; 5] {
        let g = &self.gains;
        let (a4, a5) = (self.a(3), self.a(4));
        let th = |i: usize| if i == 0 { phi[0] } else { phi[i] - phi[i - 1] };
        let dth = |i: usize| {
            if i == 0 {
                dphi[0]
            } else {
                dphi[i] - dphi[i - 1]
            }
        };
        let mut tau = [c::<T>(0.0); 5];
        // stance knee straight
        tau[1] = -(th(1) * g.knee_kp + dth(1) * g.knee_kd);
        // stance hip holds the torso
        tau[2] = -(u[0] * (phi[2] - c::<T>(g.torso_ref)) + u[2] * dphi[2]);
        // swing knee: bend mid-swing, extend to the touchdown length
        let (knee_td, bump, _) = self.swing_knee_parts(t, u[5]);
        tau[4] = -((th(4) - knee_td - c::<T>(bump)) * g.knee_kp + dth(4) * g.knee_kd);
        // swing hip: the swing leg's hip-to-foot angle ψ towards the touchdown angle
        let psi = phi[3] + Self::leg_offset(a4, a5, th(4));
        let lst = c::<T>(self.leg_length());
        let half = (u[4] * 0.5 / lst).asin();
        let psi_ref = c::<T>(std::f64::consts::PI) + half;
        tau[3] = -(u[1] * (psi - psi_ref) + u[3] * dphi[3]);
        tau
    }

    fn leg_len<T: Num>(a1: f64, a2: f64, knee: T) -> T {
        (knee.cos() * (2.0 * a1 * a2) + (a1 * a1 + a2 * a2)).sqrt()
    }
}

impl Walker for FiveLink {
    fn kind(&self) -> ModelKind {
        ModelKind::FiveLink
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
        2
    }
    fn min_step(&self) -> f64 {
        0.1 * self.leg_length()
    }
    fn passive_control(&self) -> Vec<f64> {
        vec![0.0, 0.0, 0.0, 0.0, 0.3, 0.97]
    }

    fn unproject<T: Num>(&self, x: &[T], q: &mut FullState<T>) -> Result<(), ModelError> {
        if x[1].value() <= 0.0 {
            return Err(ModelError::Infeasible(format!(
                "step {} m is not forward",
                x[1].value()
            )));
        }
        let (a1, a2, a4, a5) = (self.a(0), self.a(1), self.a(3), self.a(4));
        let s0 = foothold(&self.terrain, x[0])?;
        let f = foothold(&self.terrain, x[0] + x[1])?;
        let l1 = Self::leg_len(a1, a2, x[2]);
        let l2 = Self::leg_len(a4, a5, x[3]);
        let hip = hip_from_feet(s0, l1, f, l2).ok_or_else(|| {
            ModelError::Infeasible(format!(
                "step {:.3} m is out of the legs' reach",
                x[1].value()
            ))
        })?;
        q.n = 5;
        q.base = s0;
        let g1 = direction_angle([hip[0] - s0[0], hip[1] - s0[1]]);
        q.phi[0] = g1 - Self::leg_offset(a1, a2, x[2]);
        q.phi[1] = q.phi[0] + x[2];
        q.phi[2] = q.phi[1] + wrap(x[4] - q.phi[1]);
        let g2 = direction_angle([f[0] - hip[0], f[1] - hip[1]]);
        let phi4 = g2 - Self::leg_offset(a4, a5, x[3]);
        q.phi[3] = q.phi[2] + wrap(phi4 - q.phi[2]);
        q.phi[4] = q.phi[3] + x[3];
        let mut acc = c::<T>(0.0);
        for i in 0..5 {
            acc += x[5 + i];
            q.dphi[i] = acc;
        }
        Ok(())
    }

    fn project<T: Num>(&self, q: &FullState<T>, _u: &[T], x: &mut [T]) {
        let foot = self.chain.end_effector(q.base, &q.phi[..5]);
        x[0] = q.base[0];
        x[1] = foot[0] - q.base[0];
        x[2] = wrap(q.phi[1] - q.phi[0]);
        x[3] = wrap(q.phi[4] - q.phi[3]);
        x[4] = wrap(q.phi[2]);
        x[5] = q.dphi[0];
        for i in 1..5 {
            x[5 + i] = q.dphi[i] - q.dphi[i - 1];
        }
    }

    fn impact<T: Num>(&self, q: &FullState<T>, _u: &[T], out: &mut FullState<T>) {
        let pi = c::<T>(std::f64::consts::PI);
        let mut w = [c::<T>(0.0); 5];
        super::plastic_touchdown(&self.chain, q, &mut w);
        *out = FullState::zeros(5);
        out.base = self.chain.end_effector(q.base, &q.phi[..5]);
        // new chain: swing calf, swing thigh (reversed), torso, stance thigh, stance calf (reversed)
        let targets = [
            q.phi[4] + pi,
            q.phi[3] + pi,
            q.phi[2],
            q.phi[1] + pi,
            q.phi[0] + pi,
        ];
        out.phi[0] = wrap(targets[0]);
        for i in 1..5 {
            out.phi[i] = out.phi[i - 1] + wrap(targets[i] - out.phi[i - 1]);
        }
        let rates = [w[4], w[3], w[2], w[1], w[0]];
        out.dphi[..5].copy_from_slice(&rates);
    }

    fn gap_clearance(&self) -> Option<f64> {
        self.gap_clearance
    }

    /// With the planning margins (set with the stall margin), a touchdown must be
    /// [`PLANNING_SHORT_STEP_M`] longer than the shortest step; a contact short of that does
    /// not count, and [`Walker::fall`] then reports the short step.
    fn counts(&self, q: &FullState<f64>, _u: &[f64]) -> bool {
        let p = self.chain.end_effector(q.base, &q.phi[..q.n]);
        let margin = self.min_hip_speed.map_or(0.0, |_| PLANNING_SHORT_STEP_M);
        p[0] - q.base[0] >= self.min_step() + margin
    }

    fn fall(&self, t: f64, q: &FullState<f64>) -> Option<Fall> {
        super::physical_fall(self, t, q).or_else(|| {
            let v_min = self.min_hip_speed?;
            let foot = self.chain.end_effector(q.base, &q.phi[..q.n]);
            let ahead = foot[0] - q.base[0];
            if ahead >= self.min_step()
                && ahead < self.min_step() + PLANNING_SHORT_STEP_M
                && super::clearance(&self.terrain, foot) < 0.0
            {
                return Some(Fall::ShortStep {
                    x: foot[0],
                    step: ahead,
                });
            }
            if t < STALL_CHECK_FROM_S {
                return None;
            }
            let (_, v) = super::joint_motion(&self.chain, q, self.hip_joint());
            (v[0] < v_min).then_some(Fall::Stalled { t, speed: v[0] })
        })
    }

    fn control_force<T: Num>(&self, t: f64, phi: &[T], dphi: &[T], u: &[T], out: &mut [T]) {
        let mut tau = self.law_torques(t, phi, dphi, u);
        if let Some(act) = &self.actuators {
            for (j, tj) in tau.iter_mut().enumerate() {
                if let Some(a) = act.of_joint(j) {
                    *tj = a.limits().smooth_clamp(*tj, dphi[j] - dphi[j - 1]);
                }
            }
        }
        for v in out.iter_mut().take(5) {
            *v = c(0.0);
        }
        Chain::add_joint_torques(&tau, &mut out[..5]);
    }

    /// The knees are position loops (thesis 7.3.1): the stance knee held straight, the swing
    /// knee on [`FiveLink::swing_knee_reference`].
    fn position_loops(&self, t: f64, u: &[f64]) -> PositionLoops {
        let g = &self.gains;
        let (kp, kd) = (g.knee_kp, g.knee_kd);
        let (angle, rate) = self.swing_knee_reference(t, u[5]);
        let mut loops = [None; MAX_LINKS];
        loops[1] = Some(PositionLoop {
            angle: 0.0,
            rate: 0.0,
            kp,
            kd,
        });
        loops[4] = Some(PositionLoop {
            angle,
            rate,
            kp,
            kd,
        });
        loops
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
        // closed form in five_link_jacobian.rs (the knee bend's bump depends on t only)
        self.force_jacobian_closed_form(t, phi, dphi, u, dq_dphi, dq_ddphi, dq_du);
        true
    }
}
