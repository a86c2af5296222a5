//! The simulated robot's odometry errors: what makes the robot's belief of where it is drift
//! from where it is (issue 14; thesis 1.1 and 7.3.1 estimate the robot's pose by EKF SLAM
//! because the kinematic chain of stance feet drifts).
//!
//! - Foot slip at touchdown: the true new stance foot lands `slip_mean_fraction × step length +
//!   N(0, slip_std_m²)` further along the ground than the legs' kinematics put it
//!   ([`World::apply_impact_slipping`](crate::World::apply_impact_slipping)); the controller is
//!   not told, so its odometry misses every slip. A negative mean fraction of −0.02 makes the
//!   odometry overestimate the distance walked by 2 %.
//! - Encoder bias: a constant offset per joint, drawn once from N(0, encoder_bias_std_rad²),
//!   added to every encoder reading.
//! - Gyro bias: a constant `gyro_bias_rad_s` added to the IMU's rate.
//!
//! The draws come from their own ChaCha8 stream, so the sensors' noise stream is the same with
//! and without odometry error; with every magnitude zero nothing is drawn or added.

use footfall_controller::Measurement;
use footfall_model::MAX_LINKS;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The magnitudes of the odometry errors (all zero by default: odometry as good as the
/// encoders' noise).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OdometryErrorConfig {
    /// Mean slip of the new stance foot at touchdown as a fraction of the step length
    /// (negative: backwards, the foot lands short of where the legs say).
    pub slip_mean_fraction: f64,
    /// Standard deviation of the slip at touchdown, m.
    pub slip_std_m: f64,
    /// Standard deviation of the constant per-joint encoder bias, rad.
    pub encoder_bias_std_rad: f64,
    /// Constant bias of the IMU's rate, rad/s.
    pub gyro_bias_rad_s: f64,
}

impl Default for OdometryErrorConfig {
    fn default() -> Self {
        OdometryErrorConfig {
            slip_mean_fraction: 0.0,
            slip_std_m: 0.0,
            encoder_bias_std_rad: 0.0,
            gyro_bias_rad_s: 0.0,
        }
    }
}

impl OdometryErrorConfig {
    /// A realistic robot: feet slipping back 2 % of the step (± 3 mm), encoders biased by about
    /// a milliradian (a calibration's residual), a MEMS gyro's 0.005 rad/s (0.3 °/s) bias.
    pub fn realistic() -> Self {
        OdometryErrorConfig {
            slip_mean_fraction: -0.02,
            slip_std_m: 0.003,
            encoder_bias_std_rad: 1e-3,
            gyro_bias_rad_s: 0.005,
        }
    }

    /// Whether every magnitude is zero.
    pub fn is_zero(&self) -> bool {
        *self == OdometryErrorConfig::default()
    }
}

/// The drawn errors of one simulated robot: its encoder biases, and the stream its slips are
/// drawn from.
#[derive(Debug, Clone)]
pub struct OdometryError {
    cfg: OdometryErrorConfig,
    rng: ChaCha8Rng,
    encoder_bias: [f64; MAX_LINKS],
}

impl OdometryError {
    /// The errors of `cfg` for a robot with `encoders` joint encoders: the biases are drawn
    /// here, in joint order, from a ChaCha8 stream seeded with `seed` (which then draws the
    /// slips).
    ///
    /// ```
    /// use footfall_sim::{OdometryError, OdometryErrorConfig};
    ///
    /// let mut none = OdometryError::new(OdometryErrorConfig::default(), 5, 1);
    /// assert_eq!(none.slip(0.4), 0.0);
    /// let mut real = OdometryError::new(OdometryErrorConfig::realistic(), 5, 1);
    /// let s = real.slip(0.4);
    /// assert!(s < 0.0 && (s + 0.008).abs() < 0.02);
    /// ```
    pub fn new(cfg: OdometryErrorConfig, encoders: usize, seed: u64) -> OdometryError {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut encoder_bias = [0.0; MAX_LINKS];
        if cfg.encoder_bias_std_rad > 0.0 {
            for b in encoder_bias.iter_mut().take(encoders.min(MAX_LINKS)) {
                *b = cfg.encoder_bias_std_rad * rng.sample::<f64, _>(StandardNormal);
            }
        }
        OdometryError {
            cfg,
            rng,
            encoder_bias,
        }
    }

    pub fn config(&self) -> &OdometryErrorConfig {
        &self.cfg
    }

    /// The constant encoder biases, one per joint, rad.
    pub fn encoder_bias(&self) -> &[f64] {
        &self.encoder_bias
    }

    /// Add the biases to a reading (nothing is added where a bias is zero, so a robot without
    /// odometry error reads bit for bit what it read before).
    pub fn bias(&self, m: &mut Measurement) {
        for (e, b) in m.encoders.iter_mut().zip(&self.encoder_bias) {
            if *b != 0.0 {
                *e += b;
            }
        }
        if self.cfg.gyro_bias_rad_s != 0.0 {
            m.imu_rate += self.cfg.gyro_bias_rad_s;
        }
    }

    /// The slip of the new stance foot at a touchdown after a step of `step_length_m` (the
    /// kinematic offset of the swing foot along x): `slip_mean_fraction × step_length_m +
    /// N(0, slip_std_m²)`, m. Draws a number only when `slip_std_m` is positive.
    pub fn slip(&mut self, step_length_m: f64) -> f64 {
        let mut s = self.cfg.slip_mean_fraction * step_length_m;
        if self.cfg.slip_std_m > 0.0 {
            s += self.cfg.slip_std_m * self.rng.sample::<f64, _>(StandardNormal);
        }
        if s.is_finite() {
            s
        } else {
            0.0
        }
    }
}
