//! Joint actuators: the HEBI X-series modules the thesis' robot is built from (7.3.1: X5-4 at
//! the hips, X8-3 at the knees), their peak torque and top speed, and the speed-torque envelope
//! a joint's torque is limited to.
//!
//! The table is the one place these numbers live: the simulated robot's truth, the planner's
//! model, the controller and the bridge's clamps all read it (the bridge through the actuator
//! its configuration names for each joint).
//!
//! The envelope is linear (the least a DC motor behind a gearbox does): the full peak torque at
//! rest, falling to zero at top speed while the joint turns the way the torque pushes
//! (motoring), the full peak torque while it brakes. Past top speed the drive can only brake.
//! HEBI publishes its speed-torque curves as pictures only, so the linear curve through HEBI's
//! own peak and top speed is what is modelled.

use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::ad::{c, Num};

/// Where the table's numbers come from.
pub const SOURCE: &str = "HEBI's robot description (HebiRobotics/hebi_description, \
urdf/components/actuator.xacro: effort_limit and velocity_limit of each module), read 2026-12-25";

/// A HEBI X-series module.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Actuator {
    #[serde(rename = "X5-1")]
    X5_1,
    #[serde(rename = "X5-4")]
    X5_4,
    #[serde(rename = "X5-9")]
    X5_9,
    #[serde(rename = "X8-3")]
    X8_3,
    #[serde(rename = "X8-9")]
    X8_9,
    #[serde(rename = "X8-16")]
    X8_16,
}

/// One module's line of the table ([`SOURCE`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ActuatorSpec {
    pub name: &'static str,
    /// Peak output torque, N·m (the URDF's effort limit).
    pub peak_torque_nm: f64,
    /// Top output speed, rad/s (the URDF's velocity limit).
    pub top_speed_rad_s: f64,
    /// Module mass, kg.
    pub mass_kg: f64,
}

/// The X-series table, in [`Actuator::ALL`]'s order.
// X8-9's 3.142 rad/s is HEBI's number (30 RPM), not π
#[allow(clippy::approx_constant)]
pub const X_SERIES: [ActuatorSpec; 6] = [
    spec("X5-1", 2.5, 9.425, 0.315),
    spec("X5-4", 7.0, 3.351, 0.335),
    spec("X5-9", 13.0, 1.466, 0.360),
    spec("X8-3", 7.0, 8.796, 0.460),
    spec("X8-9", 20.0, 3.142, 0.480),
    spec("X8-16", 38.0, 1.571, 0.500),
];

const fn spec(name: &'static str, peak: f64, top: f64, mass: f64) -> ActuatorSpec {
    ActuatorSpec {
        name,
        peak_torque_nm: peak,
        top_speed_rad_s: top,
        mass_kg: mass,
    }
}

impl Actuator {
    pub const ALL: [Actuator; 6] = [
        Actuator::X5_1,
        Actuator::X5_4,
        Actuator::X5_9,
        Actuator::X8_3,
        Actuator::X8_9,
        Actuator::X8_16,
    ];

    /// This module's line of [`X_SERIES`].
    pub fn spec(self) -> &'static ActuatorSpec {
        let i = Actuator::ALL.iter().position(|&a| a == self).unwrap_or(0);
        &X_SERIES[i]
    }

    /// HEBI's name, `X5-4`.
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// The module's speed-torque envelope.
    pub fn limits(self) -> TorqueLimits {
        let s = self.spec();
        TorqueLimits {
            peak_torque_nm: s.peak_torque_nm,
            top_speed_rad_s: s.top_speed_rad_s,
        }
    }
}

impl std::fmt::Display for Actuator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Actuator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Actuator::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let names: Vec<_> = Actuator::ALL.iter().map(|a| a.name()).collect();
                format!("unknown actuator {s:?} (known: {})", names.join(", "))
            })
    }
}

/// A joint's linear speed-torque envelope: `peak_torque_nm` at rest, zero motoring torque at
/// `top_speed_rad_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TorqueLimits {
    pub peak_torque_nm: f64,
    pub top_speed_rad_s: f64,
}

/// Width of [`TorqueLimits::smooth_clamp`]'s rounded corners, N·m: the planner's model
/// saturates within about this much of the hard limit.
pub const SMOOTH_WIDTH_NM: f64 = 0.1;

impl TorqueLimits {
    /// The torques the joint can give at joint rate `rate` (rad/s): `[lo, hi]`, with the
    /// motoring side falling linearly from the peak at rest to zero at top speed (and to the
    /// full braking torque past it).
    pub fn bounds(&self, rate: f64) -> (f64, f64) {
        let p = self.peak_torque_nm;
        let s = rate / self.top_speed_rad_s;
        ((-p * (1.0 + s)).clamp(-p, p), (p * (1.0 - s)).clamp(-p, p))
    }

    /// `tau` (N·m) as the joint delivers it at `rate`: clamped to [`TorqueLimits::bounds`]
    /// (a non-finite rate, a diverged estimate's, gets the bounds at rest).
    pub fn clamp(&self, tau: f64, rate: f64) -> f64 {
        let (lo, hi) = self.bounds(if rate.is_finite() { rate } else { 0.0 });
        tau.clamp(lo, hi)
    }

    /// Whether `tau` at `rate` is at the envelope or within `frac` of it (e.g. 0.02), on the
    /// side it pushes.
    pub fn at_limit(&self, tau: f64, rate: f64, frac: f64) -> bool {
        let (lo, hi) = self.bounds(rate);
        let margin = frac * self.peak_torque_nm;
        tau >= hi - margin || tau <= lo + margin
    }

    /// [`TorqueLimits::clamp`] with rounded corners, smooth in `tau` and `rate` (the planner's
    /// model, whose Jacobians need derivatives): a smooth minimum and maximum of width
    /// [`SMOOTH_WIDTH_NM`]; within a few widths of a limit it is the hard clamp's value to
    /// about width²/distance.
    pub fn smooth_clamp<T: Num>(&self, tau: T, rate: T) -> T {
        let p = self.peak_torque_nm;
        let w = SMOOTH_WIDTH_NM;
        let s = rate / self.top_speed_rad_s;
        let hi = smooth_min(smooth_max(-(s - 1.0) * p, c(-p), w), c(p), w);
        let lo = smooth_max(smooth_min(-(s + 1.0) * p, c(p), w), c(-p), w);
        smooth_max(smooth_min(tau, hi, w), lo, w)
    }
}

/// (a + b − √((a − b)² + w²)) / 2, written as min(a, b) − w² / (2 (√(d² + w²) + |d|)) so that a
/// huge argument (a diverging estimate's torque) gives the other one, not cancellation noise.
fn smooth_min<T: Num>(a: T, b: T, w: f64) -> T {
    let d = a - b;
    let ad = if d.value() < 0.0 { -d } else { d };
    let min = if d.value() < 0.0 { a } else { b };
    min - c::<T>(w * w) / (((d * d + w * w).sqrt() + ad) * 2.0)
}

/// (a + b + √((a − b)² + w²)) / 2, the counterpart of [`smooth_min`].
fn smooth_max<T: Num>(a: T, b: T, w: f64) -> T {
    let d = a - b;
    let ad = if d.value() < 0.0 { -d } else { d };
    let max = if d.value() < 0.0 { b } else { a };
    max + c::<T>(w * w) / (((d * d + w * w).sqrt() + ad) * 2.0)
}

/// The 5-link's actuators: one module type at both hips, one at both knees (the legs swap at
/// every impact, so the model's stance and swing joints take turns on each module).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FiveLinkActuators {
    pub hip: Actuator,
    pub knee: Actuator,
}

impl FiveLinkActuators {
    /// The thesis' robot (7.3.1): X5-4 hips, X8-3 knees.
    pub const THESIS: FiveLinkActuators = FiveLinkActuators {
        hip: Actuator::X5_4,
        knee: Actuator::X8_3,
    };

    /// The actuator of the model's joint `j` (1 stance knee, 2 stance hip, 3 swing hip, 4 swing
    /// knee; joint 0, the stance foot's pin, has none).
    pub fn of_joint(&self, j: usize) -> Option<Actuator> {
        match j {
            1 | 4 => Some(self.knee),
            2 | 3 => Some(self.hip),
            _ => None,
        }
    }

    /// The model's joint names, in joint order 1-4.
    pub const JOINT_NAMES: [&'static str; 4] =
        ["stance_knee", "stance_hip", "swing_hip", "swing_knee"];

    /// Clamp the joint torques `tau` (model joints 0-4) to the envelopes at the joint rates
    /// `rate`, in place; returns how many were clamped.
    pub fn clamp_joint_torques(&self, tau: &mut [f64], rate: &[f64]) -> usize {
        let mut n = 0;
        for j in 1..tau.len().min(5) {
            if let Some(a) = self.of_joint(j) {
                let v = a.limits().clamp(tau[j], rate[j]);
                n += usize::from(v != tau[j]);
                tau[j] = v;
            }
        }
        n
    }
}

/// Which actuators a simulated or planned 5-link has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorChoice {
    /// The thesis robot's modules ([`FiveLinkActuators::THESIS`]).
    Thesis,
    /// Unlimited torque and speed (the model before actuators).
    #[default]
    Ideal,
}

impl ActuatorChoice {
    /// `thesis` or `ideal`, as the option takes it.
    pub fn name(self) -> &'static str {
        match self {
            ActuatorChoice::Thesis => "thesis",
            ActuatorChoice::Ideal => "ideal",
        }
    }

    pub fn five_link(self) -> Option<FiveLinkActuators> {
        match self {
            ActuatorChoice::Thesis => Some(FiveLinkActuators::THESIS),
            ActuatorChoice::Ideal => None,
        }
    }
}

impl FromStr for ActuatorChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "thesis" => Ok(ActuatorChoice::Thesis),
            "ideal" => Ok(ActuatorChoice::Ideal),
            _ => Err(format!(
                "unknown actuators {s:?}: `thesis` (X5-4 hips, X8-3 knees) or `ideal` (unlimited)"
            )),
        }
    }
}

/// How the 5-link's link inertias are read from Table 7.2.
///
/// Table 7.2's j_i (0.10, 0.22, 0.40, 0.22, 0.10 kg·m²) cannot be the links' own inertias about
/// their centres of mass: a link of mass m whose mass lies within its length a has at most
/// m·a²/4 (all of it at the two ends), 0.006 kg·m² for a calf and 0.016 for a thigh, 14-17x less
/// than the table; the torso's 0.40 needs a radius of gyration of 0.37 m on a robot whose legs
/// are 0.58 m. `Bars` takes each leg link as a uniform bar (m·a²/12) and the torso as one
/// reaching from the hips to twice its centre of mass (m·(2 l_c)²/12); `Table` keeps the
/// table's numbers (the model before this reading, for old figures).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum InertiaReading {
    #[default]
    Table,
    Bars,
}

impl FromStr for InertiaReading {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "table" => Ok(InertiaReading::Table),
            "bars" => Ok(InertiaReading::Bars),
            _ => Err(format!(
                "unknown inertia reading {s:?}: `table` (Table 7.2's j_i as printed) or `bars` \
                 (each link's inertia from its mass and length)"
            )),
        }
    }
}

/// The physical 5-link a walk runs on: its actuators and how its inertias are read. Every node
/// of a run (the simulated robot, its controller, the planner) builds its model from the same
/// spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct FiveLinkSpec {
    pub actuators: ActuatorChoice,
    pub inertia: InertiaReading,
}

/// How hard a walk drove one joint, measured against an actuator's envelope.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointUse {
    /// The model's joint (`stance_knee`, `stance_hip`, `swing_hip`, `swing_knee`).
    pub joint: String,
    /// The module whose envelope the ticks are measured against.
    pub actuator: Actuator,
    pub peak_torque_nm: f64,
    pub peak_rate_rad_s: f64,
    /// Ticks whose commanded torque was at the envelope or within 2 % of the peak torque of it.
    pub ticks_at_limit: u64,
    /// Ticks whose commanded |torque| was at the module's peak torque or within 2 % of it
    /// (the speed-independent count; `ticks_at_limit` also counts the envelope's fall with
    /// speed).
    pub ticks_near_peak: u64,
    /// Ticks whose commanded |torque| exceeded the module's peak torque (by more than
    /// [`ABOVE_PEAK_TOLERANCE_NM`]: a torque clamped to the peak and carried through the
    /// generalized forces comes back a rounding off it).
    pub ticks_above_peak: u64,
    /// Ticks whose |rate| exceeded the module's top speed.
    pub ticks_above_top_speed: u64,
    /// `ticks_at_limit` over the walk's ticks.
    pub fraction_at_limit: f64,
}

/// How hard a walk drove the 5-link's joints, tick by tick (`footfall sim --json`'s `actuator`
/// section): measured against the thesis robot's modules whether or not the simulated robot
/// has them, so an ideal robot's walk says what it would have asked of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorUse {
    /// Whether the simulated robot's joints were limited (`thesis`) or not (`ideal`).
    pub actuators: ActuatorChoice,
    pub ticks: u64,
    /// Joint-ticks at or within 2 % of the module's peak torque over all joint-ticks (4 a tick).
    pub near_peak_fraction: f64,
    pub joints: Vec<JointUse>,
}

/// A tick is at the limit when its torque is within this fraction of the peak of the envelope.
pub const AT_LIMIT_FRACTION: f64 = 0.02;

/// How far above a module's peak torque a commanded torque must be to count as above it, N·m.
pub const ABOVE_PEAK_TOLERANCE_NM: f64 = 1e-9;

impl ActuatorUse {
    /// No ticks yet, measured against `against`'s envelopes.
    pub fn new(actuators: ActuatorChoice, against: FiveLinkActuators) -> ActuatorUse {
        let joints = FiveLinkActuators::JOINT_NAMES
            .iter()
            .enumerate()
            .map(|(i, name)| JointUse {
                joint: name.to_string(),
                // joints 1-4 all have a module
                actuator: against.of_joint(i + 1).unwrap_or(against.knee),
                peak_torque_nm: 0.0,
                peak_rate_rad_s: 0.0,
                ticks_at_limit: 0,
                ticks_near_peak: 0,
                ticks_above_peak: 0,
                ticks_above_top_speed: 0,
                fraction_at_limit: 0.0,
            })
            .collect();
        ActuatorUse {
            actuators,
            ticks: 0,
            near_peak_fraction: 0.0,
            joints,
        }
    }

    /// One tick: the commanded generalized force `force` (absolute coordinates, the 5-link's
    /// five) at link rates `dphi`.
    pub fn observe(&mut self, force: &[f64], dphi: &[f64]) {
        if force.len() != 5 || dphi.len() < 5 {
            return;
        }
        let mut tau = [0.0; 5];
        crate::Chain::joint_torques_of(force, &mut tau);
        self.ticks += 1;
        for (i, ju) in self.joints.iter_mut().enumerate() {
            let j = i + 1;
            let rate = dphi[j] - dphi[j - 1];
            ju.peak_torque_nm = ju.peak_torque_nm.max(tau[j].abs());
            ju.peak_rate_rad_s = ju.peak_rate_rad_s.max(rate.abs());
            let l = ju.actuator.limits();
            ju.ticks_at_limit += u64::from(l.at_limit(tau[j], rate, AT_LIMIT_FRACTION));
            ju.ticks_above_peak +=
                u64::from(tau[j].abs() > l.peak_torque_nm + ABOVE_PEAK_TOLERANCE_NM);
            ju.ticks_above_top_speed += u64::from(rate.abs() > l.top_speed_rad_s);
            ju.ticks_near_peak +=
                u64::from(tau[j].abs() >= (1.0 - AT_LIMIT_FRACTION) * l.peak_torque_nm);
            ju.fraction_at_limit = ju.ticks_at_limit as f64 / self.ticks as f64;
        }
        let near: u64 = self.joints.iter().map(|j| j.ticks_near_peak).sum();
        self.near_peak_fraction = near as f64 / (self.ticks * self.joints.len() as u64) as f64;
    }

    /// The largest fraction of ticks at a limit over the joints.
    pub fn worst_fraction_at_limit(&self) -> f64 {
        self.joints
            .iter()
            .map(|j| j.fraction_at_limit)
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn the_envelope_is_linear_from_the_peak_at_rest_to_zero_at_top_speed() {
        let l = Actuator::X5_4.limits();
        assert_eq!(l.bounds(0.0), (-7.0, 7.0));
        let (lo, hi) = l.bounds(0.5 * 3.351);
        assert!((hi - 3.5).abs() < 1e-12 && lo == -7.0);
        let (lo, hi) = l.bounds(-3.351);
        assert!(lo.abs() < 1e-12 && hi == 7.0);
        // past top speed the drive only brakes
        let (lo, hi) = l.bounds(2.0 * 3.351);
        assert!((hi + 7.0).abs() < 1e-12 && lo == -7.0);
    }

    #[test]
    fn a_torque_above_the_limit_is_delivered_at_the_limit() {
        let l = Actuator::X8_3.limits();
        assert_eq!(l.clamp(20.0, 0.0), 7.0);
        assert_eq!(l.clamp(-20.0, 0.0), -7.0);
        assert_eq!(l.clamp(3.0, 0.0), 3.0);
        // motoring at half top speed: half the peak
        assert!((l.clamp(20.0, 0.5 * 8.796) - 3.5).abs() < 1e-12);
        // braking at the same speed: the full peak
        assert_eq!(l.clamp(-20.0, 0.5 * 8.796), -7.0);
        assert!(l.at_limit(6.9, 0.0, 0.02) && !l.at_limit(6.8, 0.0, 0.02));
        // a diverged estimate's rate does not panic the clamp
        assert_eq!(l.clamp(20.0, f64::NAN), 7.0);
        assert!(l.clamp(f64::NAN, 1.0).is_nan());
    }

    #[test]
    fn the_smooth_clamp_follows_the_hard_one_and_its_derivative_is_exact() {
        let l = Actuator::X5_4.limits();
        for &(tau, rate) in &[
            (0.0, 0.0),
            (3.0, 1.0),
            (20.0, 0.0),
            (-20.0, 1.0),
            (6.5, -2.0),
        ] {
            let s: f64 = l.smooth_clamp(tau, rate);
            assert!((s - l.clamp(tau, rate)).abs() < 0.06, "{tau} {rate}: {s}");
            assert!(s <= l.peak_torque_nm + 1e-3 && s >= -l.peak_torque_nm - 1e-3);
            let h = 1e-6;
            let d = l
                .smooth_clamp(Dual64::new(tau, 1.0), Dual64::from(rate))
                .eps;
            let fd = (l.smooth_clamp(tau + h, rate) - l.smooth_clamp(tau - h, rate)) / (2.0 * h);
            assert!((d - fd).abs() < 1e-6, "d/dtau {d} vs {fd}");
            let d = l
                .smooth_clamp(Dual64::from(tau), Dual64::new(rate, 1.0))
                .eps;
            let fd = (l.smooth_clamp(tau, rate + h) - l.smooth_clamp(tau, rate - h)) / (2.0 * h);
            assert!((d - fd).abs() < 1e-6, "d/drate {d} vs {fd}");
        }
    }

    #[test]
    fn a_walk_s_use_counts_ticks_at_and_above_the_limits() {
        let mut u = ActuatorUse::new(ActuatorChoice::Ideal, FiveLinkActuators::THESIS);
        // joint torques τ = [0, 8, 1, -6.9, 0.5] as absolute forces Q_b = τ_b − τ_{b+1}
        let tau = [0.0, 8.0, 1.0, -6.9, 0.5];
        let mut q = [0.0; 5];
        crate::Chain::add_joint_torques(&tau, &mut q);
        u.observe(&q, &[0.0; 5]);
        u.observe(&[0.0; 5], &[0.0, 1.0, 1.0, 1.0, 4.0]);
        assert_eq!(u.ticks, 2);
        let knee = &u.joints[0];
        assert_eq!((knee.ticks_at_limit, knee.ticks_above_peak), (1, 1));
        assert!((knee.peak_torque_nm - 8.0).abs() < 1e-12 && knee.peak_rate_rad_s == 1.0);
        assert_eq!(u.joints[2].ticks_at_limit, 1);
        assert_eq!(u.joints[2].ticks_above_peak, 0);
        assert_eq!(u.joints[1].ticks_at_limit, 0);
        assert_eq!(u.joints[3].peak_rate_rad_s, 3.0);
        assert_eq!(u.joints[3].ticks_above_top_speed, 0);
        assert_eq!(u.worst_fraction_at_limit(), 0.5);
        assert_eq!(
            (u.joints[0].ticks_near_peak, u.joints[2].ticks_near_peak),
            (1, 1)
        );
        assert_eq!(u.near_peak_fraction, 2.0 / 8.0);
        // the swing hip at 4 rad/s, past an X5-4's 3.35
        u.observe(&[0.0; 5], &[0.0, 0.0, 0.0, 4.0, 4.0]);
        assert_eq!(u.joints[2].ticks_above_top_speed, 1);
        assert_eq!(
            u.joints[3].ticks_above_top_speed, 0,
            "the swing knee turns at 0"
        );
    }

    #[test]
    fn a_huge_torque_is_clamped_to_the_limit_not_to_rounding_noise() {
        let l = Actuator::X8_3.limits();
        for tau in [1e90, -1e90, 1e20, -3e15] {
            let s: f64 = l.smooth_clamp(tau, 0.3);
            assert!((s - l.clamp(tau, 0.3)).abs() < 0.02, "{tau}: {s}");
        }
        assert!(l.smooth_clamp(f64::NAN, 0.0).is_nan());
    }

    #[test]
    fn names_parse_and_print() {
        for a in Actuator::ALL {
            assert_eq!(a.name().parse::<Actuator>(), Ok(a));
            let json = serde_json_like(a);
            assert_eq!(json, a.name());
        }
        assert!("X9-1".parse::<Actuator>().unwrap_err().contains("X5-4"));
    }

    fn serde_json_like(a: Actuator) -> String {
        toml::Value::try_from(std::collections::BTreeMap::from([("a", a)])).unwrap()["a"]
            .as_str()
            .unwrap()
            .to_string()
    }
}
