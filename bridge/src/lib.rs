//! The robot-side process: one control loop running the `controller` at feedback rate over a
//! hardware interface — HEBI actuators through libhebi (loaded at run time), HEBI's imitation
//! group, or the simulated robot (`../shared/DESIGN.md`, "bridge").
//!
//! - [`hebi`]: a safe typed binding of the part of HEBI's C API the bridge needs.
//! - [`joints`]: each joint's sign, offset and gear, with the limits applied before anything
//!   is sent.
//! - [`five_link`]: the one place the robot's left/right joints and torso IMU become the
//!   model's stance/swing coordinates, and the controller's forces joint efforts.
//! - [`config`]: the JSON5 file that says which module is which joint.
//! - [`hardware`]: the interface the loop drives, and the HEBI modules (or imitation group)
//!   behind it.
//! - [`sim_hardware`]: the simulated robot behind the same interface.
//! - [`control_loop`]: the loop itself, its pacing, its endings, its summary, and the
//!   [`Hooks`](control_loop::Hooks) a process adds around it.
//! - [`topics`]: the robot side's zenoh topics (`robot/feedback`, `robot/state`,
//!   `robot/impact`, `plan`, the planner's liveliness), the same for the robot and the sim.
//! - [`sim_node`]: the simulated robot's node (`footfall-sim`, run by `footfall sim`): this loop
//!   over [`SimHardware`](sim_hardware::SimHardware), with the sim's scans, truth, lockstep
//!   waits and real-time pacing as hooks.
//!
//! The simulated robot's node lives here, not in `sim`, because it is this crate's loop: `sim`
//! stays the simulated robot itself (physics, sensors; no network), which the bridge depends on
//! to run over it, as it depends on libhebi to run over the modules.

pub mod cli;
pub mod config;
pub mod control_loop;
pub mod five_link;
pub mod hardware;
pub mod hebi;
pub mod joints;
pub mod sim_hardware;
pub mod sim_node;
pub mod topics;

pub use config::{BridgeConfig, ConfigError, KneeControl};
pub use five_link::{
    joints_of, leg_efforts, leg_targets, BodyReading, JointTarget, Leg, LegEfforts, LegReading,
    LegTargets,
};
pub use hebi::{
    Group, GroupCommand, GroupFeedback, Hebi, HebiError, LibrarySource, ModuleCommand,
    ModuleFeedback,
};
pub use joints::{ActuatorCommand, JointCommand, JointConfig, JointReading};

use footfall_controller::{Controller, ControllerConfig};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::{FullState, ModelKind};

/// What the bridge can fail with before or around its loop.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Hebi(#[from] HebiError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("the 5-link gait to start from: {0}")]
    Gait(#[source] footfall_model::ModelError),
    #[error("the starting state: {0}")]
    Start(#[source] footfall_sim::SimError),
}

/// The 5-link controller started at touchdown 0 of the thesis gait on flat ground, and that
/// post-impact state.
pub fn thesis_controller() -> Result<(Controller, FullState<f64>), BridgeError> {
    let (walker, gait) =
        starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).map_err(BridgeError::Gait)?;
    let world =
        footfall_sim::World::new(walker.clone(), &gait.x, &gait.u).map_err(BridgeError::Start)?;
    let q0 = *world.state();
    Ok((
        Controller::new(walker, ControllerConfig::default(), &q0, gait.u.clone()),
        q0,
    ))
}

/// The joint angles (left hip, left knee, right hip, right knee; joint convention) of the
/// 5-link state `q` with `stance` as the stance leg.
pub fn initial_pose(q: &FullState<f64>, stance: Leg) -> [f64; 4] {
    five_link::joints_of(q, stance).0
}
