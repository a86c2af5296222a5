//! The robot-side process: one control loop running the `controller` at feedback rate over a
//! hardware interface — HEBI actuators through libhebi (loaded at run time), HEBI's imitation
//! group, or the simulated robot (`../shared/DESIGN.md`, "bridge").
//!
//! This crate so far holds the hardware layer: [`hebi`], a safe typed binding of the part of
//! HEBI's C API the bridge needs, and [`joints`], the mapping between the model's joint angles
//! and the actuators' with the limits applied before anything is sent.

pub mod hebi;
pub mod joints;

pub use hebi::{
    Group, GroupCommand, GroupFeedback, Hebi, HebiError, LibrarySource, ModuleCommand,
    ModuleFeedback,
};
pub use joints::{ActuatorCommand, JointCommand, JointConfig, JointReading};
