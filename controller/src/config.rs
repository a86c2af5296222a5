//! Settings of the controller: sensor noise for the EKF, process noise, the safe stop.

use serde::{Deserialize, Serialize};

/// Settings of a [`crate::Controller`]. `Default` suits the simulated robot's default sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Standard deviation of the joint encoders, rad.
    pub encoder_std: f64,
    /// Standard deviation of the IMU's angle of link 0, rad.
    pub imu_angle_std: f64,
    /// Standard deviation of the IMU's rate of link 0, rad/s.
    pub imu_rate_std: f64,
    /// Use `encoders[0]` as a measurement of link 0's absolute angle (a robot with an ankle
    /// encoder and a known ground). Off by default: the ankle is a free pin.
    pub ankle_encoder: bool,
    /// Process noise: white angular acceleration of every link, rad/s² per √Hz (model error,
    /// unmodelled pushes).
    pub accel_noise: f64,
    /// Initial uncertainty of the link angles, rad, and rates, rad/s.
    pub initial_angle_std: f64,
    pub initial_rate_std: f64,
    /// Extra rate uncertainty added at each impact (the rigid impact is an idealization), rad/s.
    pub impact_rate_std: f64,
    /// Prior standard deviation of the gyro's constant rate bias, rad/s: the filter estimates
    /// the bias as a state (the IMU's absolute angle and the model's dynamics make it
    /// observable). 0 with [`Self::gyro_bias_walk`] 0: no bias state (the filter as before).
    pub gyro_bias_std: f64,
    /// Random walk of the gyro bias, rad/s per √s (its slow drift with temperature; 1e-5 lets
    /// it drift 1e-4 rad/s in 100 s. 1e-4 kept the estimate noisier, ±4e-4 rad/s, and changed
    /// the walk of the example course to a stand before its gap).
    pub gyro_bias_walk: f64,
    /// Longest RK4 substep of the prediction, s.
    pub max_substep: f64,
    /// Time of impact 0, the moment [`crate::Controller::new`]'s state is valid, s.
    pub start_time: f64,
    /// Both feet in contact this long without a touchdown event means the walker stands, s.
    pub standing_time: f64,
    /// Joint stiffness and damping that hold the pose once stopped, N m/rad and N m s/rad.
    pub hold_kp: f64,
    pub hold_kd: f64,
    /// The trust region of the plan's feedback law: the largest correction |K (x - x*)| of a
    /// control, as a fraction of its range ([`footfall_model::feedback::FEEDBACK_LIMIT_FRACTION`]).
    pub feedback_limit: f64,
    pub capture: CaptureConfig,
    /// Without a planner, a step of the last plan is walked only if its foothold ± this lies
    /// on mapped ground (see [`crate::ground`]), m.
    pub foothold_half_width: f64,
    /// ... at the height it had when the plan arrived, within this, m.
    pub ground_change_tolerance: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            encoder_std: 1e-3,
            imu_angle_std: 5e-3,
            imu_rate_std: 2e-2,
            ankle_encoder: false,
            accel_noise: 0.1,
            initial_angle_std: 0.02,
            initial_rate_std: 0.2,
            impact_rate_std: 0.05,
            gyro_bias_std: 0.01,
            gyro_bias_walk: 1e-5,
            max_substep: 1e-3,
            start_time: 0.0,
            standing_time: 0.05,
            hold_kp: 60.0,
            hold_kd: 6.0,
            feedback_limit: footfall_model::feedback::FEEDBACK_LIMIT_FRACTION,
            capture: CaptureConfig::default(),
            foothold_half_width: 0.03,
            ground_change_tolerance: 0.02,
        }
    }
}

/// The capture step of the safe stop (see [`crate::capture`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaptureConfig {
    /// CGW: the forward rate of the new stance leg the braking impulse leaves, as a fraction of
    /// the rate that would just carry an inverted pendulum of leg length over the vertical
    /// (below 1: it falls back; negative: it is thrown back).
    pub cgw_rate_fraction: f64,
    /// CGW: the largest front-toe impulse, N s.
    pub cgw_max_impulse: f64,
    /// 5-link: the capture step length, m, and the hip gains [Kp3, Kp4, Kd3, Kd4] of that step.
    pub five_link_step: f64,
    pub five_link_kp3: f64,
    pub five_link_kp4: f64,
    pub five_link_kd3: f64,
    pub five_link_kd4: f64,
    /// 5-link: the step target of every swing after the capture step, m (negative: behind the
    /// stance foot). The trailing leg stays back so that the walker, falling back after the
    /// capture step, lands on it and stands.
    pub five_link_catch_step: f64,
    /// NIP: the capture foothold as a fraction of the longest step (2 l).
    pub nip_step_fraction: f64,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        CaptureConfig {
            cgw_rate_fraction: -0.1,
            cgw_max_impulse: 80.0,
            five_link_step: 0.65,
            five_link_kp3: 20.0,
            five_link_kp4: 15.0,
            five_link_kd3: 6.0,
            five_link_kd4: 4.0,
            five_link_catch_step: -0.3,
            nip_step_fraction: 0.9,
        }
    }
}
