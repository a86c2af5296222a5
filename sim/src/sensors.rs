//! The simulated robot's sensors: joint encoders, an IMU on the stance leg, foot contact
//! switches (what the controller's estimator reads, thesis 7.3.1), and the range camera's pose.
//!
//! Readings follow the model's current labelling, as [`Measurement`] documents: link 0 is the
//! stance leg, whose foot is the base of the chain; the legs swap at every impact.

use footfall_controller::Measurement;
use footfall_model::camera::{mount_pose, SensorPose};
use footfall_model::models::clearance;
use footfall_model::Walker;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::World;

/// A foot is in contact when its clearance above the ground is at most this, m.
pub const CONTACT_EPS_M: f64 = 1e-3;

/// Height of the 5-link's camera above the hip along the torso, m (the model crate's).
pub use footfall_model::camera::FIVE_LINK_CAMERA_HEIGHT_M;

/// Standard deviations of the sensors' white Gaussian noise.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorNoise {
    /// Joint encoders, rad.
    pub encoder_std_rad: f64,
    /// IMU attitude (absolute angle of the stance leg), rad.
    pub imu_angle_std_rad: f64,
    /// IMU rate (absolute angular rate of the stance leg), rad/s.
    pub imu_rate_std_rad_s: f64,
}

impl Default for SensorNoise {
    /// Small but nonzero: a 4096-count-per-turn class encoder (≈ 1.5e-3 rad resolution, σ ≈
    /// 5e-4), an attitude estimate good to ≈ 0.1° and a MEMS gyro's rate noise at 1 kHz.
    fn default() -> Self {
        SensorNoise {
            encoder_std_rad: 5e-4,
            imu_angle_std_rad: 2e-3,
            imu_rate_std_rad_s: 1e-2,
        }
    }
}

impl SensorNoise {
    /// Perfect sensors (for tests).
    pub fn zero() -> Self {
        SensorNoise {
            encoder_std_rad: 0.0,
            imu_angle_std_rad: 0.0,
            imu_rate_std_rad_s: 0.0,
        }
    }
}

/// One tick's sensor readings of the true state.
///
/// - `encoders`: the relative angles of the dynamic links, θ_0 = φ_0 (absolute angle of link 0)
///   and θ_i = φ_i − φ_{i−1}, each with encoder noise;
/// - `imu_angle`, `imu_rate`: absolute angle and rate of link 0, with IMU noise;
/// - `contact`: [stance foot, swing foot], each true when its clearance is ≤ [`CONTACT_EPS_M`]
///   (noise-free switches).
///
/// ```
/// use footfall_model::gait::starting_gait;
/// use footfall_model::poincare::Settings;
/// use footfall_sim::{measure, SensorNoise, World};
/// use rand::SeedableRng;
///
/// let (walker, gait) =
///     starting_gait(footfall_model::ModelKind::Cgw, 0.0524, &Settings::default()).unwrap();
/// let world = World::new(walker, &gait.x, &gait.u).unwrap();
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
/// let m = measure(&world, &SensorNoise::zero(), &mut rng);
/// assert_eq!(m.imu_angle, world.state().phi[0]);
/// assert_eq!(m.contact, [true, true]); // just after the impact both feet are down
/// ```
pub fn measure(world: &World, noise: &SensorNoise, rng: &mut impl Rng) -> Measurement {
    let mut m = Measurement {
        t: 0.0,
        encoders: Vec::with_capacity(world.walker().chain().dynamic_dof()),
        imu_angle: 0.0,
        imu_rate: 0.0,
        contact: [false; 2],
    };
    measure_into(world, noise, rng, &mut m);
    m
}

/// [`measure`] into an existing [`Measurement`], reusing its encoder buffer (no allocation once
/// the buffer has the right capacity).
pub fn measure_into(world: &World, noise: &SensorNoise, rng: &mut impl Rng, m: &mut Measurement) {
    let q = world.state();
    let w = world.walker();
    let k = w.chain().dynamic_dof();
    let mut gauss = |std: f64| -> f64 {
        if std > 0.0 {
            std * rng.sample::<f64, _>(StandardNormal)
        } else {
            0.0
        }
    };
    m.t = world.time();
    m.encoders.clear();
    for i in 0..k {
        let theta = if i == 0 {
            q.phi[0]
        } else {
            q.phi[i] - q.phi[i - 1]
        };
        m.encoders.push(theta + gauss(noise.encoder_std_rad));
    }
    m.imu_angle = q.phi[0] + gauss(noise.imu_angle_std_rad);
    m.imu_rate = q.dphi[0] + gauss(noise.imu_rate_std_rad_s);
    let terrain = w.terrain();
    m.contact = [
        clearance(terrain, world.stance_foot()) <= CONTACT_EPS_M,
        clearance(terrain, world.swing_foot()) <= CONTACT_EPS_M,
    ];
}

/// Where the range camera truly is: [`footfall_model::camera::mount_pose`] of the true state
/// (the controller's estimate of it calls the same function with its estimate).
pub fn camera_pose(world: &World) -> SensorPose {
    mount_pose(world.walker(), world.state())
}
