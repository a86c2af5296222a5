//! Joint space ↔ actuator space: the one place a joint's sign, zero offset and gear are applied,
//! and where commands are clamped to the joint's limits before they are sent.
//!
//! A joint angle `q` (the model's convention) and the actuator's output angle `θ` relate as
//! `θ = sign · gear · q + zero_offset`; velocities scale by `sign · gear`, and torques by
//! `sign / gear` (the gear multiplies the actuator's torque at the joint).

use footfall_model::actuator::Actuator;
use serde::{Deserialize, Serialize};

/// One joint's mapping and limits, as written in the bridge configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    /// The HEBI module's name (its family is the configuration's).
    pub module: String,
    /// +1 or -1: whether the actuator turns with the model's positive angle.
    #[serde(default = "one")]
    pub sign: f64,
    /// Actuator output angle, rad, at the model's zero joint angle.
    #[serde(default)]
    pub zero_offset_rad: f64,
    /// Joint-to-actuator reduction (actuator turns per joint turn), > 0.
    #[serde(default = "one")]
    pub gear: f64,
    /// Joint angle limits, rad (model convention), `[min, max]`.
    pub position_limits_rad: [f64; 2],
    /// The HEBI module driving the joint (`"X5-4"`, `"X8-3"`, ...: the table in
    /// `footfall_model::actuator`): its peak torque is the joint's effort limit unless
    /// `effort_limit_nm` sets a lower one, and the planner and the simulated robot plan and walk
    /// with its speed-torque envelope.
    #[serde(default)]
    pub actuator: Option<Actuator>,
    /// Largest joint torque magnitude, N·m (default: the actuator's peak torque times the gear;
    /// more than that is refused).
    #[serde(default)]
    pub effort_limit_nm: Option<f64>,
}

pub(crate) fn one() -> f64 {
    1.0
}

/// A joint command in the model's convention, before limits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointCommand {
    pub position: Option<f64>,
    pub velocity: Option<f64>,
    pub effort: Option<f64>,
}

/// What a joint command became after the limits: the actuator command and whether anything was
/// clamped.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorCommand {
    pub position: Option<f64>,
    pub velocity: Option<f64>,
    pub effort: Option<f64>,
    /// The position or the effort was outside its limit and was clamped.
    pub clamped: bool,
}

/// A joint's reading in the model's convention.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointReading {
    pub position: f64,
    pub velocity: f64,
    pub effort: f64,
}

impl JointConfig {
    /// The configuration's own consistency: what is wrong, naming the joint.
    pub fn check(&self, joint: &str) -> Result<(), String> {
        let bad = |what: String| Err(format!("joint {joint} ({}): {what}", self.module));
        if self.sign != 1.0 && self.sign != -1.0 {
            return bad(format!("sign must be 1 or -1, not {}", self.sign));
        }
        if !(self.gear.is_finite() && self.gear > 0.0) {
            return bad(format!("gear must be a positive number, not {}", self.gear));
        }
        if !self.zero_offset_rad.is_finite() {
            return bad("zero_offset_rad must be finite".into());
        }
        let [lo, hi] = self.position_limits_rad;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return bad(format!(
                "position_limits_rad must be [min, max] with min < max, not [{lo}, {hi}]"
            ));
        }
        match (self.effort_limit_nm, self.actuator) {
            (None, None) => {
                return bad(
                    "name its actuator (e.g. actuator: \"X5-4\") or give effort_limit_nm".into(),
                )
            }
            (Some(e), _) if !(e.is_finite() && e > 0.0) => {
                return bad(format!("effort_limit_nm must be positive, not {e}"));
            }
            (Some(e), Some(a)) if e > a.spec().peak_torque_nm * self.gear + 1e-9 => {
                return bad(format!(
                    "effort_limit_nm {e} is more than an {a} gives: {} N·m peak at the joint \
                     (gear {})",
                    a.spec().peak_torque_nm * self.gear,
                    self.gear
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// The joint's effort limit, N·m: `effort_limit_nm`, else the actuator's peak torque times
    /// the gear.
    pub fn effort_limit(&self) -> f64 {
        match (self.effort_limit_nm, self.actuator) {
            (Some(e), _) => e,
            (None, Some(a)) => a.spec().peak_torque_nm * self.gear,
            (None, None) => 0.0,
        }
    }

    /// The actuator command for `command`: position clamped to the joint's limits and effort to
    /// its effort limit (in joint space), then mapped to the actuator. A non-finite value is not
    /// sent (the field is left unset) and counts as clamped.
    pub fn to_actuator(&self, command: &JointCommand) -> ActuatorCommand {
        let mut clamped = false;
        let mut limit = |v: Option<f64>, lo: f64, hi: f64| {
            v.and_then(|v| {
                if !v.is_finite() {
                    clamped = true;
                    return None;
                }
                let c = v.clamp(lo, hi);
                clamped |= c != v;
                Some(c)
            })
        };
        let [lo, hi] = self.position_limits_rad;
        let position = limit(command.position, lo, hi);
        let e = self.effort_limit();
        let effort = limit(command.effort, -e, e);
        let velocity = limit(command.velocity, f64::NEG_INFINITY, f64::INFINITY);
        let k = self.sign * self.gear;
        ActuatorCommand {
            position: position.map(|q| k * q + self.zero_offset_rad),
            velocity: velocity.map(|v| k * v),
            effort: effort.map(|t| self.sign * t / self.gear),
            clamped,
        }
    }

    /// The joint's reading from the actuator's output position, velocity and effort.
    pub fn from_actuator(&self, position: f64, velocity: f64, effort: f64) -> JointReading {
        let k = self.sign * self.gear;
        JointReading {
            position: (position - self.zero_offset_rad) / k,
            velocity: velocity / k,
            effort: self.sign * effort * self.gear,
        }
    }
}
