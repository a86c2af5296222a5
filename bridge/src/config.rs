//! The bridge's configuration file (JSON5; an unknown key is an error naming the key): which
//! HEBI modules are which joints, each joint's sign, offset, gear and limits, where the IMU and
//! the foot contacts are, the loop rate and the command lifetime.
//!
//! ```json5
//! {
//!   family: "footfall",
//!   joints: {
//!     left_hip:   { module: "left_hip",   actuator: "X5-4", position_limits_rad: [-1.2, 1.2] },
//!     left_knee:  { module: "left_knee",  actuator: "X8-3", position_limits_rad: [-0.3, 1.8], gear: 1 },
//!     right_hip:  { module: "right_hip",  actuator: "X5-4", sign: -1, position_limits_rad: [-1.2, 1.2] },
//!     right_knee: { module: "right_knee", actuator: "X8-3", sign: -1, position_limits_rad: [-0.3, 1.8], effort_limit_nm: 6 },
//!   },
//!   imu: { module: "left_hip", axis: "y", sign: 1 },
//!   contacts: { left: { module: "left_knee", bank: "b", pin: 1 }, right: { module: "right_knee", bank: "b", pin: 1 } },
//!   knee_control: "position",   // the modules' position loops on the controller's knee references
//! }
//! ```

use footfall_model::actuator::FiveLinkActuators;
use serde::{Deserialize, Serialize};

use crate::five_link::Leg;
use crate::joints::{one, JointConfig};

/// The bundled configuration of the thesis' robot (`bridge/config/thesis-robot.json5`), the
/// default of `footfall bridge --config`.
pub const THESIS_ROBOT: &str = include_str!("../config/thesis-robot.json5");

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read the bridge configuration {path}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("the bridge configuration {path} does not parse: {message}")]
    Parse { path: String, message: String },
    #[error("the bridge configuration {path}: {message}")]
    Invalid { path: String, message: String },
}

/// The four actuated joints of the 5-link robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joints {
    pub left_hip: JointConfig,
    pub left_knee: JointConfig,
    pub right_hip: JointConfig,
    pub right_knee: JointConfig,
}

impl Joints {
    /// The joints in the group's module order: left hip, left knee, right hip, right knee.
    pub fn in_order(&self) -> [(&'static str, &JointConfig); 4] {
        [
            ("left_hip", &self.left_hip),
            ("left_knee", &self.left_knee),
            ("right_hip", &self.right_hip),
            ("right_knee", &self.right_knee),
        ]
    }
}

/// Which module's IMU measures the torso, and how its frame maps to the model's pitch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// A module mounted on the torso (a hip actuator's housing).
    pub module: String,
    /// The module axis normal to the sagittal plane.
    pub axis: Axis,
    /// +1 or -1: whether a positive rotation about `axis` is the model's positive (leaning back).
    #[serde(default = "one")]
    pub sign: f64,
}

impl ImuConfig {
    /// The torso's absolute angle (model convention) and rate from the module's orientation
    /// (w, x, y, z) and gyro: the rotation about `axis` read off the rotation matrix, so a tilt
    /// about another axis does not leak into it for small out-of-plane angles.
    pub fn torso(&self, orientation: [f32; 4], gyro: [f32; 3]) -> (f64, f64) {
        let [w, x, y, z] = orientation.map(f64::from);
        // Rotation matrix entries of a unit quaternion.
        let r00 = 1.0 - 2.0 * (y * y + z * z);
        let r02 = 2.0 * (x * z + w * y);
        let r10 = 2.0 * (x * y + w * z);
        let r11 = 1.0 - 2.0 * (x * x + z * z);
        let r21 = 2.0 * (y * z + w * x);
        let (angle, rate) = match self.axis {
            Axis::X => (r21.atan2(r11), gyro[0]),
            Axis::Y => (r02.atan2(r00), gyro[1]),
            Axis::Z => (r10.atan2(r00), gyro[2]),
        };
        (self.sign * angle, self.sign * f64::from(rate))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

/// A foot contact switch on a module's IO bank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPin {
    pub module: String,
    /// IO bank `a` to `f`.
    pub bank: char,
    /// Pin number in the bank, from 1.
    pub pin: u32,
    /// The switch reads this value (0 or 1) when the foot is on the ground.
    #[serde(default = "one_u8")]
    pub closed: u8,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contacts {
    pub left: ContactPin,
    pub right: ContactPin,
}

fn one_u8() -> u8 {
    1
}
fn default_loop_hz() -> f64 {
    1000.0
}
fn default_lifetime_ms() -> u32 {
    50
}
fn default_lookup_timeout_ms() -> u32 {
    3000
}
fn default_lost_feedback_periods() -> u32 {
    3
}
fn default_stance() -> Leg {
    Leg::Left
}

/// The bridge configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    /// The HEBI family of every module.
    pub family: String,
    pub joints: Joints,
    pub imu: ImuConfig,
    pub contacts: Contacts,
    /// The control loop's rate, Hz (default 1000).
    #[serde(default = "default_loop_hz")]
    pub loop_hz: f64,
    /// How long the modules act on a command before stopping on their own, ms (default 50;
    /// never off, so the modules stop if the bridge dies).
    #[serde(default = "default_lifetime_ms")]
    pub command_lifetime_ms: u32,
    /// How long to look for the modules at start, ms (default 3000).
    #[serde(default = "default_lookup_timeout_ms")]
    pub lookup_timeout_ms: u32,
    /// No feedback for this many loop periods stops the robot safely (default 3).
    #[serde(default = "default_lost_feedback_periods")]
    pub lost_feedback_periods: u32,
    /// The leg in stance at start (default left).
    #[serde(default = "default_stance")]
    pub initial_stance: Leg,
    /// How the knees are commanded (default `position`, the thesis' way).
    #[serde(default)]
    pub knee_control: KneeControl,
    /// A joint read or estimated further than this outside its position limits ends the walk
    /// (a wrong sign or offset, a broken encoder, a diverged estimate), rad (default 0.25).
    #[serde(default = "default_range_margin")]
    pub range_margin_rad: f64,
    /// A joint rate read or estimated above this ends the walk, rad/s (default 40).
    #[serde(default = "default_max_joint_rate")]
    pub max_joint_rate_rad_s: f64,
}

fn default_range_margin() -> f64 {
    0.25
}
fn default_max_joint_rate() -> f64 {
    40.0
}

/// How the bridge commands the knees.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KneeControl {
    /// The modules' own position loops track the controller's knee references (angle and rate;
    /// [`footfall_controller::Controller::position_loops`]), as the thesis runs its knees
    /// (7.3.1): the modules close the loop at their own rate, with the position gains set on
    /// the modules (HEBI Scope or a gains file), not by the bridge.
    #[default]
    Position,
    /// The bridge closes the knee loops itself and commands their efforts, like the hips'.
    Effort,
}

impl BridgeConfig {
    /// Parses and checks a configuration; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<BridgeConfig, ConfigError> {
        let config: BridgeConfig = json5::from_str(text).map_err(|e| ConfigError::Parse {
            path: path.into(),
            message: e.to_string(),
        })?;
        config.check().map_err(|message| ConfigError::Invalid {
            path: path.into(),
            message,
        })?;
        Ok(config)
    }

    /// Reads, parses and checks the configuration file `path`.
    pub fn load(path: &std::path::Path) -> Result<BridgeConfig, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: name.clone(),
            source,
        })?;
        BridgeConfig::parse(&text, &name)
    }

    /// Why the joint angles `angle` and rates `rate` (group order, joint convention) are no
    /// state the robot can be in, naming the first joint out of its range; `what` says whose
    /// they are ("read", "estimated").
    pub fn out_of_range(&self, what: &str, angle: &[f64; 4], rate: &[f64; 4]) -> Option<String> {
        let margin = self.range_margin_rad;
        for (i, (name, joint)) in self.joints.in_order().into_iter().enumerate() {
            let [lo, hi] = joint.position_limits_rad;
            if !(lo - margin..=hi + margin).contains(&angle[i]) {
                return Some(format!(
                    "{name} {what} at {:.3} rad, more than {margin} rad outside its limits [{lo}, {hi}]",
                    angle[i]
                ));
            }
            if rate[i].abs() > self.max_joint_rate_rad_s {
                return Some(format!(
                    "{name} {what} turning at {:.1} rad/s, faster than max_joint_rate_rad_s {}",
                    rate[i], self.max_joint_rate_rad_s
                ));
            }
        }
        None
    }

    /// The 5-link's actuators as the joints name them: both hips one module, both knees one
    /// (`None` where a joint names none); an error names the joints that differ.
    pub fn five_link_actuators(&self) -> Result<Option<FiveLinkActuators>, String> {
        let j = &self.joints;
        let pair = |a: &JointConfig, b: &JointConfig, what: &str| match (a.actuator, b.actuator) {
            (Some(x), Some(y)) if x == y => Ok(Some(x)),
            (None, None) => Ok(None),
            (x, y) => Err(format!(
                "the {what}s name different actuators ({} and {}): footfall's model has one module \
                 type at both {what}s",
                x.map_or("none".into(), |a| a.to_string()),
                y.map_or("none".into(), |a| a.to_string())
            )),
        };
        let hip = pair(&j.left_hip, &j.right_hip, "hip")?;
        let knee = pair(&j.left_knee, &j.right_knee, "knee")?;
        Ok(match (hip, knee) {
            (Some(hip), Some(knee)) => Some(FiveLinkActuators { hip, knee }),
            _ => None,
        })
    }

    /// The module names in the group's order (see [`Joints::in_order`]).
    pub fn module_names(&self) -> Vec<&str> {
        self.joints
            .in_order()
            .iter()
            .map(|(_, j)| j.module.as_str())
            .collect()
    }

    fn check(&self) -> Result<(), String> {
        for (name, joint) in self.joints.in_order() {
            joint.check(name)?;
        }
        let names = self.module_names();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(format!("module {n:?} is named for two joints"));
            }
        }
        let known = |what: &str, m: &str| {
            if names.contains(&m) {
                Ok(())
            } else {
                Err(format!(
                    "{what} names module {m:?}, which is none of the joints' ({})",
                    names.join(", ")
                ))
            }
        };
        known("imu", &self.imu.module)?;
        if self.imu.sign != 1.0 && self.imu.sign != -1.0 {
            return Err(format!("imu.sign must be 1 or -1, not {}", self.imu.sign));
        }
        for (leg, pin) in [
            ("left", &self.contacts.left),
            ("right", &self.contacts.right),
        ] {
            known(&format!("contacts.{leg}"), &pin.module)?;
            if !('a'..='f').contains(&pin.bank) || pin.pin == 0 || pin.closed > 1 {
                return Err(format!(
                    "contacts.{leg}: bank must be a-f, pin 1 or more and closed 0 or 1 (got bank {:?}, pin {}, closed {})",
                    pin.bank, pin.pin, pin.closed
                ));
            }
        }
        if !(self.loop_hz.is_finite() && self.loop_hz > 0.0 && self.loop_hz <= 10_000.0) {
            return Err(format!(
                "loop_hz must be in (0, 10000], not {}",
                self.loop_hz
            ));
        }
        if !(1..=5000).contains(&self.command_lifetime_ms) {
            return Err(format!(
                "command_lifetime_ms must be 1-5000 (it is never off), not {}",
                self.command_lifetime_ms
            ));
        }
        if self.lost_feedback_periods == 0 {
            return Err("lost_feedback_periods must be at least 1".into());
        }
        if !(self.range_margin_rad.is_finite() && self.range_margin_rad >= 0.0) {
            return Err(format!(
                "range_margin_rad must be 0 or more, not {}",
                self.range_margin_rad
            ));
        }
        if !(self.max_joint_rate_rad_s.is_finite() && self.max_joint_rate_rad_s > 0.0) {
            return Err(format!(
                "max_joint_rate_rad_s must be positive, not {}",
                self.max_joint_rate_rad_s
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"{
      family: "footfall",
      joints: {
        left_hip:   { module: "left_hip",   position_limits_rad: [-1.2, 1.2], effort_limit_nm: 7 },
        left_knee:  { module: "left_knee",  position_limits_rad: [-0.3, 1.8],   effort_limit_nm: 7, actuator: "X8-3", gear: 1 },
        right_hip:  { module: "right_hip",  sign: -1, position_limits_rad: [-1.2, 1.2], effort_limit_nm: 7 },
        right_knee: { module: "right_knee", sign: -1, position_limits_rad: [-0.3, 1.8], effort_limit_nm: 7 },
      },
      imu: { module: "left_hip", axis: "y", sign: 1 },
      contacts: { left: { module: "left_knee", bank: "b", pin: 1 }, right: { module: "right_knee", bank: "b", pin: 1 } },
    }"#;

    #[test]
    fn the_bundled_robot_s_limits_are_the_actuator_table_s() {
        let c = BridgeConfig::parse(THESIS_ROBOT, "thesis-robot.json5").unwrap();
        assert_eq!(c.five_link_actuators(), Ok(Some(FiveLinkActuators::THESIS)));
        for (name, joint) in c.joints.in_order() {
            let a = joint.actuator.expect("every joint names its module");
            let table = a.spec().peak_torque_nm * joint.gear;
            assert_eq!(joint.effort_limit(), table, "{name}: {a}");
        }
        assert_eq!(c.joints.left_knee.effort_limit(), 7.0);
        assert_eq!(c.joints.left_hip.effort_limit(), 7.0);
    }

    #[test]
    fn an_effort_limit_above_the_module_s_peak_is_refused() {
        let text = THESIS_ROBOT.replace(
            r#"actuator: "X8-3", position_limits_rad: [-0.3, 1.8], gear: 1"#,
            r#"actuator: "X8-3", position_limits_rad: [-0.3, 1.8], gear: 1, effort_limit_nm: 20"#,
        );
        assert_ne!(text, THESIS_ROBOT);
        let err = BridgeConfig::parse(&text, "robot.json5")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("left_knee") && err.contains("X8-3") && err.contains("20"),
            "{err}"
        );
        let text = THESIS_ROBOT.replacen(r#"actuator: "X5-4", "#, "", 1);
        let err = BridgeConfig::parse(&text, "robot.json5")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("actuator") && err.contains("left_hip"),
            "{err}"
        );
        let text = THESIS_ROBOT.replacen(r#"actuator: "X5-4", "#, r#"actuator: "X5-9", "#, 1);
        let c = BridgeConfig::parse(&text, "robot.json5").unwrap();
        assert!(c.five_link_actuators().unwrap_err().contains("hips"));
    }

    #[test]
    fn the_documented_example_parses_with_the_safe_defaults() {
        let c = BridgeConfig::parse(EXAMPLE, "example").unwrap();
        assert_eq!(c.command_lifetime_ms, 50);
        assert_eq!(c.loop_hz, 1000.0);
        assert_eq!(c.joints.right_hip.sign, -1.0);
        assert_eq!(c.knee_control, KneeControl::Position, "the thesis' knees");
        let effort = EXAMPLE.replacen("family:", "knee_control: \"effort\", family:", 1);
        let c2 = BridgeConfig::parse(&effort, "effort").unwrap();
        assert_eq!(c2.knee_control, KneeControl::Effort);
        let bad = EXAMPLE.replacen("family:", "knee_control: \"torque\", family:", 1);
        let err = BridgeConfig::parse(&bad, "bad").unwrap_err().to_string();
        assert!(err.contains("torque") && err.contains("position"), "{err}");
        assert_eq!(
            c.module_names(),
            ["left_hip", "left_knee", "right_hip", "right_knee"]
        );
        let doc = include_str!("config.rs");
        assert!(
            doc.contains(&EXAMPLE.lines().nth(3).unwrap()[6..]),
            "the module doc shows this example"
        );
    }

    #[test]
    fn a_joint_out_of_its_range_is_named() {
        let c = BridgeConfig::parse(EXAMPLE, "example").unwrap();
        let rate = [0.0; 4];
        assert_eq!(c.out_of_range("read", &[0.0, 1.0, 0.0, 1.0], &rate), None);
        // the limits widened by the 0.25 rad margin
        assert_eq!(c.out_of_range("read", &[1.4, 1.0, -1.4, 2.0], &rate), None);
        let why = c
            .out_of_range("read", &[0.0, 1.0, 0.0, 2.1], &rate)
            .unwrap();
        assert!(why.contains("right_knee read at 2.100 rad"), "{why}");
        let why = c
            .out_of_range("estimated", &[0.0; 4], &[0.0, -41.0, 0.0, 0.0])
            .unwrap();
        assert!(
            why.contains("left_knee estimated turning at -41.0"),
            "{why}"
        );
        let bad = EXAMPLE.replacen("family:", "range_margin_rad: -1, family:", 1);
        let err = BridgeConfig::parse(&bad, "bad").unwrap_err().to_string();
        assert!(err.contains("range_margin_rad"), "{err}");
    }

    #[test]
    fn the_torso_angle_is_the_rotation_about_the_configured_axis() {
        let quat = |axis: [f64; 3], a: f64| {
            let (s, c) = (a / 2.0).sin_cos();
            [
                c as f32,
                (s * axis[0]) as f32,
                (s * axis[1]) as f32,
                (s * axis[2]) as f32,
            ]
        };
        let mul = |p: [f32; 4], q: [f32; 4]| {
            let [a, b, c, d] = p;
            let [e, f, g, h] = q;
            [
                a * e - b * f - c * g - d * h,
                a * f + b * e + c * h - d * g,
                a * g - b * h + c * e + d * f,
                a * h + b * g - c * f + d * e,
            ]
        };
        for (axis, unit, other) in [
            (Axis::X, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            (Axis::Y, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
            (Axis::Z, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ] {
            for sign in [1.0, -1.0] {
                let imu = ImuConfig {
                    module: "m".into(),
                    axis,
                    sign,
                };
                for a in [-0.6, -0.1, 0.0, 0.35, 1.2] {
                    let (angle, rate) = imu.torso(quat(unit, a), [0.5, 1.5, 2.5]);
                    assert!(
                        (angle - sign * a).abs() < 1e-6,
                        "{axis:?} {sign} {a}: {angle}"
                    );
                    let expect_rate = sign * [0.5, 1.5, 2.5][axis as usize];
                    assert!((rate - expect_rate).abs() < 1e-6);
                    // A 2° tilt out of the plane changes the angle by far less than the tilt.
                    let tilted = mul(quat(unit, a), quat(other, 0.035));
                    let (t, _) = imu.torso(tilted, [0.0; 3]);
                    assert!((t - sign * a).abs() < 2e-3, "{axis:?} {a}: tilted {t}");
                }
            }
        }
    }

    #[test]
    fn an_unknown_key_is_an_error_naming_the_key() {
        let bad = EXAMPLE.replace("family:", "famly:");
        let err = BridgeConfig::parse(&bad, "robot.json5")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("famly") && err.contains("robot.json5"),
            "{err}"
        );
        let bad = EXAMPLE.replace("gear: 1", "gearing: 1");
        let err = BridgeConfig::parse(&bad, "robot.json5")
            .unwrap_err()
            .to_string();
        assert!(err.contains("gearing"), "{err}");
    }

    #[test]
    fn unsafe_or_inconsistent_values_are_refused_with_what_is_wrong() {
        for (from, to, says) in [
            (
                "contacts: {",
                "command_lifetime_ms: 0, contacts: {",
                "never off",
            ),
            (
                "effort_limit_nm: 7 }",
                "effort_limit_nm: -7 }",
                "effort_limit_nm",
            ),
            (
                "sign: -1, position",
                "sign: -2, position",
                "sign must be 1 or -1",
            ),
            (
                "[-0.3, 1.8],   effort",
                "[1.8, -0.3],   effort",
                "min < max",
            ),
            (
                "imu: { module: \"left_hip\"",
                "imu: { module: \"torso\"",
                "none of the joints",
            ),
            (
                "bank: \"b\", pin: 1 }, right",
                "bank: \"q\", pin: 1 }, right",
                "bank must be a-f",
            ),
            (
                "module: \"right_knee\", sign",
                "module: \"left_knee\", sign",
                "two joints",
            ),
        ] {
            let bad = EXAMPLE.replacen(from, to, 1);
            assert_ne!(bad, EXAMPLE, "{from}");
            let err = BridgeConfig::parse(&bad, "c").unwrap_err().to_string();
            assert!(err.contains(says), "{from} -> {err}");
        }
    }
}
