//! How SLQ reports a solve whose line search accepts nothing: not as converged.

use footfall_planner::problem::{Cost, StepEval, StepModel, Weights};
use footfall_planner::{solve, PlanError, SlqOptions, Status};
use nalgebra::DVector;

/// x1 = 1 + |u|: the cost ½ x1² is least at the kink u = 0, where the one-sided Jacobian
/// (d|u|/du = 1 at u = 0, as `signum` gives) promises a descent along -u that does not exist.
struct Kink;

impl StepModel for Kink {
    fn nx(&self) -> usize {
        1
    }
    fn nu(&self) -> usize {
        1
    }
    fn step(
        &mut self,
        _x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError> {
        out.x_next[0] = 1.0 + u[0].abs();
        if jacobians {
            out.a[(0, 0)] = 0.0;
            out.b[(0, 0)] = u[0].signum();
        }
        Ok(())
    }
}

fn kink_cost() -> Cost {
    Cost {
        weights: Weights {
            q: DVector::zeros(1),
            r: DVector::zeros(1),
            q_final: DVector::from_element(1, 1.0),
            terrain: 0.0,
        },
        x_des: vec![DVector::zeros(1); 2],
        u_des: vec![DVector::zeros(1)],
        foothold: DVector::zeros(1),
        terrain: vec![None],
        terrain_fit: None,
    }
}

#[test]
fn a_line_search_that_accepts_nothing_is_not_convergence() {
    // Every trial raises the cost, so μ grows until ‖u_ff‖ = 1 / (1 + μ) is below tol_uff: that
    // is the regularization talking, not a stationary point.
    let seed = vec![DVector::zeros(1)];
    let plan = solve(
        &mut Kink,
        &kink_cost(),
        &DVector::zeros(1),
        &seed,
        &SlqOptions::default(),
    )
    .unwrap();
    assert_eq!(plan.status, Status::LineSearchFailed, "{:?}", plan.log);
    // nothing was accepted: the plan is the seed
    assert_eq!(plan.iterations(), 0);
    assert_eq!(plan.u, seed);
    assert_eq!(plan.cost, 0.5);
}
