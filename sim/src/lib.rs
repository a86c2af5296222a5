//! The simulated robot (no I/O, no threads, deterministic): ground-truth physics of a walking
//! model on its terrain, and the sensors the controller reads.
//!
//! - [`World`]: the true hybrid state of an [`AnyWalker`](footfall_model::AnyWalker), advanced by
//!   one control tick at a time under the controller's held generalized force, with touchdowns
//!   located at their exact instant (thesis 3.1, (3.5), (4.8)) and the impact map applied with
//!   the step's impulses (3.12), (4.1) when the caller says so.
//! - [`measure`]: joint encoders, the IMU on the stance leg and the foot contact switches, with
//!   Gaussian noise ([`SensorNoise`]), as a [`footfall_controller::Measurement`].
//! - [`camera_pose`]: where the range camera truly sits (the hip, or the top of the 5-link's
//!   torso), through the mount geometry the controller's estimate shares.
//! - [`OdometryError`]: foot slip at touchdown, encoder and gyro biases ([`OdometryErrorConfig`]),
//!   what makes the robot's odometry drift from the truth.
//! - [`SimRobot`]: the control loop without the network, one tick at a time (pushes, sensors,
//!   controller, physics), for `footfall bench stack` and the tests.
//!
//! The simulated robot's node (`footfall-sim`) is the robot's own control loop over this
//! simulation: `footfall_bridge::sim_node`.

// Index loops read like the equations they implement; keep them (as in footfall-model).
#![allow(clippy::needless_range_loop)]

mod odometry;
mod robot;
mod sensors;
mod world;

pub use odometry::{OdometryError, OdometryErrorConfig};
pub use robot::{odometry_seed, step_length, PushSchedule, SimRobot};
pub use sensors::{
    camera_pose, measure, measure_into, SensorNoise, CONTACT_EPS_M, FIVE_LINK_CAMERA_HEIGHT_M,
};
pub use world::{Advance, World, WorldSettings};

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Model(#[from] footfall_model::ModelError),
    #[error("apply_impact needs a touchdown, but the walker is {0}")]
    NotAtTouchdown(&'static str),
    #[error("non-finite {0}")]
    NonFinite(&'static str),
}
