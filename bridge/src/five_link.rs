//! The 5-link robot's joints and IMU ↔ the model's coordinates: the one documented place where
//! the hardware's left/right hips and knees become the model's stance/swing chain (thesis 3.2.3,
//! 7.3.1), and the controller's generalized forces become joint efforts.
//!
//! **Joint convention (hardware side, per leg, independent of which leg is in stance)**: with
//! the torso's direction from the hip up and each link's direction along the leg *downwards*
//! (hip to knee, knee to foot), the hip angle is the thigh's direction minus the torso's minus π
//! (0: the thigh straight down under an upright torso) and the knee angle the shank's minus the
//! thigh's; directions are absolute angles in the model's sense (positive counterclockwise,
//! leaning back). A joint's sign, offset and gear turn the actuator's angle into this
//! convention ([`crate::joints`]).
//!
//! **The model's chain** starts at the stance foot and points *up* the stance leg: φ0 stance
//! shank (foot to knee), φ1 stance thigh (knee to hip), φ2 torso, then down the swing leg: φ3
//! swing thigh, φ4 swing shank; relative coordinates θ0 = φ0 and θi = φi − φi−1. So
//! θ1 = −knee_stance, θ2 = −hip_stance, θ3 = hip_swing + π, θ4 = knee_swing. The IMU measures
//! the torso (φ2, φ̇2); the stance shank's absolute angle, which the controller's EKF takes as
//! its IMU input, is φ0 = φ2 − θ1 − θ2. The controller's generalized forces Q are in the
//! absolute coordinates φ (Q_b = τ_b − τ_{b+1} for the joint torques τi acting on θi, so
//! τ4 = Q4 and τi = Qi + τi+1); the joint efforts are knee_stance −τ1, hip_stance −τ2,
//! hip_swing τ3, knee_swing τ4 (the power Σ Qi φ̇i = Σ τi θ̇i is the same on both sides); τ0,
//! at the unactuated ankle, has no actuator. A position loop on θi (the knees', see
//! [`footfall_model::PositionLoop`]) maps the same way: the stance knee's reference is −θ1's,
//! the swing knee's θ4's.

use footfall_controller::Measurement;
use footfall_model::{FullState, PositionLoops};
use serde::{Deserialize, Serialize};

use crate::joints::JointReading;

/// A leg of the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Leg {
    Left,
    Right,
}

impl Leg {
    /// The other leg: the stance leg after a touchdown.
    pub fn other(self) -> Leg {
        match self {
            Leg::Left => Leg::Right,
            Leg::Right => Leg::Left,
        }
    }
}

/// One leg's joints, in the joint convention.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegReading {
    pub hip: JointReading,
    pub knee: JointReading,
}

/// What the robot's sensors give at one tick, in the joint convention.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyReading {
    /// Robot clock, s.
    pub t: f64,
    pub left: LegReading,
    pub right: LegReading,
    /// The torso's absolute angle (model convention) and rate, from the IMU.
    pub torso_angle: f64,
    pub torso_rate: f64,
    /// Foot contact switches.
    pub left_contact: bool,
    pub right_contact: bool,
}

/// Joint efforts, N·m, in the joint convention.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegEfforts {
    pub hip: f64,
    pub knee: f64,
}

impl BodyReading {
    fn legs(&self, stance: Leg) -> (&LegReading, &LegReading) {
        match stance {
            Leg::Left => (&self.left, &self.right),
            Leg::Right => (&self.right, &self.left),
        }
    }

    /// The first non-finite value, named, if any.
    pub fn non_finite(&self) -> Option<&'static str> {
        let joints = [
            ("left hip", &self.left.hip),
            ("left knee", &self.left.knee),
            ("right hip", &self.right.hip),
            ("right knee", &self.right.knee),
        ];
        for (name, j) in joints {
            if !(j.position.is_finite() && j.velocity.is_finite() && j.effort.is_finite()) {
                return Some(name);
            }
        }
        if !(self.torso_angle.is_finite() && self.torso_rate.is_finite()) {
            return Some("torso angle or rate");
        }
        (!self.t.is_finite()).then_some("time")
    }

    /// The controller's measurement with `stance` as the stance leg, written into `m` (no
    /// allocation once `m.encoders` has 5 entries).
    pub fn measurement_into(&self, stance: Leg, m: &mut Measurement) {
        let (st, sw) = self.legs(stance);
        let theta = [
            0.0,
            -st.knee.position,
            -st.hip.position,
            sw.hip.position + std::f64::consts::PI,
            sw.knee.position,
        ];
        let phi0 = self.torso_angle - theta[1] - theta[2];
        let dphi0 = self.torso_rate + st.knee.velocity + st.hip.velocity;
        m.t = self.t;
        m.encoders.clear();
        m.encoders.push(phi0);
        m.encoders.extend_from_slice(&theta[1..]);
        m.imu_angle = phi0;
        m.imu_rate = dphi0;
        let (c_st, c_sw) = match stance {
            Leg::Left => (self.left_contact, self.right_contact),
            Leg::Right => (self.right_contact, self.left_contact),
        };
        m.contact = [c_st, c_sw];
    }
}

/// The joint efforts `(left, right)` for the controller's generalized forces `force` (absolute
/// coordinates φ0..φ4, as [`footfall_controller::Controller::tick`] writes them) with `stance`
/// as the stance leg.
pub fn leg_efforts(stance: Leg, force: &[f64; 5]) -> (LegEfforts, LegEfforts) {
    let mut tau = [0.0; 5];
    footfall_model::Chain::joint_torques_of(force, &mut tau);
    let st = LegEfforts {
        hip: -tau[2],
        knee: -tau[1],
    };
    let sw = LegEfforts {
        hip: tau[3],
        knee: tau[4],
    };
    by_leg(stance, st, sw)
}

/// The joint angles and rates (left hip, left knee, right hip, right knee; joint convention) of
/// the 5-link state `q` (absolute angles) with `stance` as the stance leg.
pub fn joints_of(q: &FullState<f64>, stance: Leg) -> ([f64; 4], [f64; 4]) {
    let of = |p: &[f64], offset: f64| {
        let st = [p[1] - p[2], p[0] - p[1]];
        let sw = [p[3] - p[2] - offset, p[4] - p[3]];
        let (l, r) = by_leg(stance, st, sw);
        [l[0], l[1], r[0], r[1]]
    };
    (of(&q.phi, std::f64::consts::PI), of(&q.dphi, 0.0))
}

/// A joint's position reference in the joint convention: angle, rad, and rate, rad/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointTarget {
    pub angle: f64,
    pub rate: f64,
}

/// One leg's position references, where the controller runs the joint as a position loop.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegTargets {
    pub hip: Option<JointTarget>,
    pub knee: Option<JointTarget>,
}

/// The position references `(left, right)` of the controller's position loops (on the chain's
/// relative angles θ1..θ4) with `stance` as the stance leg, in the joint convention.
pub fn leg_targets(stance: Leg, loops: &PositionLoops) -> (LegTargets, LegTargets) {
    // joint = sign · θ + offset
    let target = |i: usize, sign: f64, offset: f64| {
        loops[i].map(|l| JointTarget {
            angle: sign * l.angle + offset,
            rate: sign * l.rate,
        })
    };
    let st = LegTargets {
        hip: target(2, -1.0, 0.0),
        knee: target(1, -1.0, 0.0),
    };
    let sw = LegTargets {
        hip: target(3, 1.0, -std::f64::consts::PI),
        knee: target(4, 1.0, 0.0),
    };
    by_leg(stance, st, sw)
}

/// `(left, right)` from `(stance, swing)`.
fn by_leg<T>(stance: Leg, st: T, sw: T) -> (T, T) {
    match stance {
        Leg::Left => (st, sw),
        Leg::Right => (sw, st),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(phi: [f64; 5], dphi: [f64; 5], stance: Leg) -> BodyReading {
        // The joint convention from the chain's absolute angles (the stance leg's point up).
        let j = |p: f64, v: f64| JointReading {
            position: p,
            velocity: v,
            effort: 0.0,
        };
        let st = LegReading {
            hip: j(phi[1] - phi[2], dphi[1] - dphi[2]),
            knee: j(phi[0] - phi[1], dphi[0] - dphi[1]),
        };
        let sw = LegReading {
            hip: j(phi[3] - phi[2] - std::f64::consts::PI, dphi[3] - dphi[2]),
            knee: j(phi[4] - phi[3], dphi[4] - dphi[3]),
        };
        let (left, right) = match stance {
            Leg::Left => (st, sw),
            Leg::Right => (sw, st),
        };
        BodyReading {
            t: 1.25,
            left,
            right,
            torso_angle: phi[2],
            torso_rate: dphi[2],
            left_contact: stance == Leg::Left,
            right_contact: stance == Leg::Right,
        }
    }

    #[test]
    fn the_measurement_is_the_chains_relative_angles_whichever_leg_stands() {
        let phi = [0.21, 0.35, -0.12, 2.74, 3.04];
        let dphi = [-1.1, -0.7, 0.3, 2.0, 1.4];
        for stance in [Leg::Left, Leg::Right] {
            let mut m = Measurement {
                t: 0.0,
                encoders: Vec::new(),
                imu_angle: 0.0,
                imu_rate: 0.0,
                contact: [false; 2],
            };
            reading(phi, dphi, stance).measurement_into(stance, &mut m);
            let expect: Vec<f64> = (0..5)
                .map(|i| if i == 0 { phi[0] } else { phi[i] - phi[i - 1] })
                .collect();
            for (i, (got, want)) in m.encoders.iter().zip(&expect).enumerate() {
                assert!((got - want).abs() < 1e-12, "{stance:?} θ{i}: {m:?}");
            }
            assert!((m.imu_angle - phi[0]).abs() < 1e-12);
            assert!((m.imu_rate - dphi[0]).abs() < 1e-12);
            assert_eq!(m.contact, [true, false], "{stance:?}");
        }
    }

    #[test]
    fn joint_efforts_deliver_the_power_of_the_generalized_forces() {
        let phi = [0.21, 0.35, -0.12, 2.74, 3.04];
        let dphi = [-1.1, -0.7, 0.3, 2.0, 1.4];
        // joint torques on θ0..θ4 (none at the free ankle), as the controller's law makes
        // them, and its absolute-coordinate forces Q from them
        let tau = [0.0, 3.0, -7.5, 4.25, -1.5];
        let mut force = [0.0; 5];
        footfall_model::Chain::add_joint_torques(&tau, &mut force);
        for stance in [Leg::Left, Leg::Right] {
            let r = reading(phi, dphi, stance);
            let generalized: f64 = (0..5).map(|i| force[i] * dphi[i]).sum();
            let (l, rt) = leg_efforts(stance, &force);
            let joints = l.hip * r.left.hip.velocity
                + l.knee * r.left.knee.velocity
                + rt.hip * r.right.hip.velocity
                + rt.knee * r.right.knee.velocity;
            assert!(
                (joints - generalized).abs() < 1e-12,
                "{stance:?}: {joints} vs {generalized}"
            );
            let (st, sw) = if stance == Leg::Left {
                (l, rt)
            } else {
                (rt, l)
            };
            let want = [-tau[2], -tau[1], tau[3], tau[4]];
            let got = [st.hip, st.knee, sw.hip, sw.knee];
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 1e-12, "{stance:?}: {got:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn position_targets_are_the_loops_angles_in_the_joint_convention() {
        let phi = [0.21, 0.35, -0.12, 2.74, 3.04];
        let mut loops = [None; footfall_model::MAX_LINKS];
        for i in 1..5 {
            loops[i] = Some(footfall_model::PositionLoop {
                angle: phi[i] - phi[i - 1],
                rate: 0.5 * i as f64,
                kp: 1.0,
                kd: 0.1,
            });
        }
        for stance in [Leg::Left, Leg::Right] {
            // a robot at the loops' angles reads them back as its joints
            let r = reading(phi, [0.0; 5], stance);
            let (l, rt) = leg_targets(stance, &loops);
            let pairs = [
                (l.hip, r.left.hip),
                (l.knee, r.left.knee),
                (rt.hip, r.right.hip),
                (rt.knee, r.right.knee),
            ];
            for (target, joint) in pairs {
                let target = target.expect("every joint has a loop here");
                assert!(
                    (target.angle - joint.position).abs() < 1e-12,
                    "{stance:?}: {target:?} vs {joint:?}"
                );
            }
            let (st, sw) = if stance == Leg::Left {
                (l, rt)
            } else {
                (rt, l)
            };
            let rates = [st.knee, st.hip, sw.hip, sw.knee].map(|t| t.unwrap().rate);
            assert_eq!(rates, [-0.5, -1.0, 1.5, 2.0], "{stance:?}");
        }
        let none = [None; footfall_model::MAX_LINKS];
        assert_eq!(leg_targets(Leg::Left, &none), Default::default());
    }
}
