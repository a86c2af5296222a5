//! The robot-side process: one control loop running the `controller` at feedback rate over a
//! hardware interface — HEBI actuators through libhebi (loaded at run time), HEBI's imitation
//! group, or the simulated robot (`../shared/DESIGN.md`, "bridge").
//!
//! This crate so far holds the hardware layer: [`hebi`], a safe typed binding of the part of
//! HEBI's C API the bridge needs; [`joints`], each joint's sign, offset and gear with the limits
//! applied before anything is sent; [`five_link`], the one place the robot's left/right joints
//! and IMU become the model's stance/swing coordinates; and [`config`], the JSON5 file that says
//! which module is which joint. The control loop over this hardware comes next (issue 13).

pub mod config;
pub mod five_link;
pub mod hebi;
pub mod joints;

pub use config::{BridgeConfig, ConfigError};
pub use five_link::{leg_efforts, BodyReading, Leg, LegEfforts, LegReading};
pub use hebi::{
    Group, GroupCommand, GroupFeedback, Hebi, HebiError, LibrarySource, ModuleCommand,
    ModuleFeedback,
};
pub use joints::{ActuatorCommand, JointCommand, JointConfig, JointReading};
