//! Launching footfall's processes from a program: what `footfall sim`, `footfall bench stack`,
//! `footfall replay --check-planner` (and the campaign) run, as library calls that return data
//! for the command line to render.
//!
//! - [`stack`]: the whole stack on one machine: footfall-sim, footfall-perception and
//!   footfall-planner as separate processes on zenoh (loopback, peer mode, free ports), optionally
//!   recorded to MCAP; [`stack::run`] reports each touchdown as an [`stack::Event`] and returns
//!   the walk's [`stack::SimReport`].
//! - [`campaign`]: many generated courses walked in the stack, `jobs` at a time, and the
//!   statistics of how they ended (success rate with its Wilson interval, by obstacle kind and size).
//! - [`replay_check`]: a recording's planner inputs fed to a fresh planner with the recorded
//!   planner configuration, its plans compared bit for bit with the recorded ones.
//! - [`nodes`]: every node in-process (`footfall node <name>`).
//! - [`bench`]: plan delivery latency over loopback, the simulated robot's real-time factor and
//!   the replan time of a walk.
//!
//! The node binaries are found next to the running executable (`cargo build --release` puts
//! them together). Errors are `anyhow` with context: this crate sits at the edge, where the
//! reasons are for a person to read.

pub mod bench;
pub mod campaign;
pub mod nodes;
pub mod replay_check;
pub mod stack;
