//! Launching footfall's processes from a program: what `footfall sim`, `footfall bench stack`,
//! `footfall replay --check-planner` (and the campaign) run, as library calls that return data
//! for the command line to render.
//!
//! - [`stack`]: the whole stack on one machine: footfall-sim, footfall-perception and
//!   footfall-planner as separate processes on zenoh (loopback, peer mode, free ports), optionally
//!   recorded to MCAP; [`stack::run`] reports each touchdown as an [`stack::Event`] and returns
//!   the walk's [`stack::SimReport`].
//! - [`campaign`]: many generated courses walked in the stack, `jobs` at a time, and the
//!   statistics of how they ended (success rate with its Wilson interval, by obstacle kind and size);
//!   [`campaign_figure`] draws them.
//! - [`replay_check`]: a recording's planner inputs fed to a fresh planner with the recorded
//!   planner configuration, its plans compared bit for bit with the recorded ones.
//! - [`grid`]: the planner's curve grids spread over threads (`footfall curves`).
//! - [`nodes`]: every node in-process (`footfall node <name>`).
//! - [`bench`]: plan delivery latency over loopback, the simulated robot's real-time factor and
//!   the replan time of a walk.
//! - [`bench_jacobians`]: the time and accuracy of analytic Jacobians of P against finite
//!   differences (thesis Table 7.1); [`bench_plan`]: cold and warm SLQ plans against the step
//!   period; both time with [`timing`].
//!
//! The node binaries are found next to the running executable (`cargo build --release` puts
//! them together). Errors are `anyhow` with context: this crate sits at the edge, where the
//! reasons are for a person to read.

pub mod bench;
pub mod bench_jacobians;
pub mod bench_plan;
pub mod campaign;
pub mod campaign_figure;
pub mod certs;
pub mod grid;
pub mod nodes;
pub mod replay_check;
pub mod roles;
pub mod stack;
pub mod timing;
