//! The robot-side controller (no I/O, no threads): the same code runs in the simulated robot
//! (`footfall-sim`) and on hardware (`footfall-bridge`).
//!
//! - [`Measurement`]: what the sensors give at each control tick.
//! - [`ExecutablePlan`]: the planner's N steps, executed one per touchdown as u_n = u*_n + K_n (x_n - x*_n),
//!   the correction within a trust region, clipped to the bounds ([`execute_step`], thesis
//!   4.2.1, [`footfall_model::feedback`]). The planner's stop (a plan without steps) ends the
//!   held plan at its touchdown ([`Controller::stop_at`]): the capture step comes there.
//! - [`Estimator`]: the EKF on encoders, IMU and the impact map (thesis 7.3.1), and the
//!   odometry of the stance foot chained through the touchdowns.
//! - [`Controller`]: estimation, the step state machine, plan execution and the safe stop
//!   ([`capture`]).
//!
//! The controller is a deterministic function of its inputs: the same measurements, plans and
//! liveliness changes give bit-identical forces and touchdown controls.

// Index loops read like the equations they implement; keep them.
#![allow(clippy::needless_range_loop)]

pub mod capture;
mod config;
mod controller;
mod estimator;
pub mod ground;
mod plan;
mod types;

pub use config::{CaptureConfig, ControllerConfig};
pub use controller::{Controller, Mode, StepSource, Touchdown};
pub use estimator::Estimator;
pub use ground::GroundMap;
pub use plan::{execute_step, last_step, step_of, validate_plan};
pub use types::*;

/// Why a plan was refused. The controller keeps executing what it had.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    #[error("the plan has no steps")]
    EmptyPlan,
    #[error("plan {what}{} has length {got}, expected {expected}", at_step(*.step))]
    Dimension {
        what: &'static str,
        step: Option<usize>,
        got: usize,
        expected: usize,
    },
    #[error("non-finite plan {what}[{index}] = {value} in step {step}")]
    NonFinite {
        what: &'static str,
        step: usize,
        index: usize,
        value: f64,
    },
    #[error("bad control bounds for u[{index}]: [{min}, {max}]")]
    BadBounds { index: usize, min: f64, max: f64 },
    #[error(
        "the plan ends at touchdown {last} but the next touchdown is {next}: it is out of date"
    )]
    Expired { last: u64, next: u64 },
    #[error("the plan starts at touchdown {got}, before the current plan's {current}")]
    OutOfOrder { got: u64, current: u64 },
}

fn at_step(step: Option<usize>) -> String {
    step.map_or_else(String::new, |i| format!(" of step {i}"))
}
