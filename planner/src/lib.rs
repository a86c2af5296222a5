//! The planner library.
pub mod qp;
pub mod terrain_cost;
