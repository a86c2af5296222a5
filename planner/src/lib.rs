//! The planner library (thesis Ch. 4, App. A): terrain-cost polynomials, the shooting problem of
//! N once-per-step Poincaré maps, and the SLQ solver that picks footholds, motion and feedback
//! gains at once. No I/O: a plan is a deterministic function of its inputs. No threads, with one
//! documented exception: the SLQ solver linearizes a rollout's N steps on
//! [`SlqOptions::threads`] threads (helpers started per solve that end with it; see
//! `slq/linearize.rs`), and the plan is bit-identical to the serial one. The planner node (zenoh,
//! the once-per-step loop) is the package `footfall-planner-node` in `planner/node/`.

// Index loops read like the equations they implement; keep them.
#![allow(clippy::needless_range_loop)]

pub mod boundary;
pub mod capture;
pub mod curves;
pub mod energy;
pub mod energy_cgw;
pub mod energy_five_link;
pub mod foothold_problem;
pub mod gap;
pub mod mpc;
pub mod plan_report;
pub mod plan_setup;
pub mod problem;
pub mod qp;
pub mod rollout;
pub mod seed;
pub mod slq;
pub mod terrain_cost;

pub use problem::{
    Cost, CostScratch, FootholdCost, LinearModel, PoincareModel, StepEval, StepModel, Weights,
};
pub use slq::{
    solve, solve_constrained, solve_seeded, solve_warm, Bounds, IterationLog, SectionConstraint,
    SlqOptions, SlqSolution, Status,
};

/// Everything that can go wrong in the planner. Outcomes of a solve (converged, line search
/// failed, infeasible seed) are [`Status`], not errors.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("bad planner input: {0}")]
    Input(String),
    #[error(transparent)]
    Model(#[from] footfall_model::ModelError),
    #[error(transparent)]
    Qp(#[from] qp::QpError),
    #[error("terrain cost: {0}")]
    TerrainCost(#[from] terrain_cost::CostError),
    /// A solve's deadline left no time for the next evaluation of P. Internal to the solver:
    /// [`slq::solve`] ends with [`Status::Deadline`] and the best iterate instead.
    #[error("the solve's deadline left no time for another step")]
    Deadline,
}
