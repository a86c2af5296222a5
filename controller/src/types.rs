//! Interface types shared with the simulated robot, the bridge and the network messages.

use serde::{Deserialize, Serialize};

/// One control tick's sensor readings. Angles in radians.
///
/// Coordinates follow the model's current labelling: link 0 is the stance leg (its foot is the
/// base of the chain), the last link is the swing leg's distal link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Time, s (sim time or robot clock).
    pub t: f64,
    /// Joint encoders: relative angles θ of the chain's dynamic links (θ_0 is the stance leg's
    /// absolute angle as seen by the IMU-less kinematics; θ_i, i ≥ 1, are relative joint angles).
    pub encoders: Vec<f64>,
    /// IMU: absolute angle of link 0 from the world vertical, rad (an attitude estimate).
    pub imu_angle: f64,
    /// IMU: absolute angular rate of link 0, rad/s.
    pub imu_rate: f64,
    /// Foot contact switches [stance foot, swing foot].
    pub contact: [bool; 2],
}

/// One step of a plan: the predicted pre-impact section state x*_n, the nominal controls u*_n
/// and the feedback gain K_n (n_u × n_x, row-major).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepPlan {
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub k: Vec<f64>,
}

/// The planner's plan: `steps[i]` is executed at touchdown `first_step + i`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecutablePlan {
    pub first_step: u64,
    pub steps: Vec<StepPlan>,
    /// Control bounds; the executed u is clipped to them.
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
}
