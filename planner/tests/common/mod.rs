//! Checks of a plan computed apart from the solver: the objective by stepping the model, and
//! first-order optimality by central differences of it.
#![allow(dead_code)]

use footfall_planner::foothold_problem::FootholdProblem;
use footfall_planner::{StepEval, StepModel};
use nalgebra::DVector;

/// The SLQ objective of the controls `u` from `p.x0`, computed here by stepping the model and
/// summing the cost; None when the rollout falls.
pub fn objective(p: &mut FootholdProblem, u: &[DVector<f64>]) -> Option<f64> {
    let mut eval = StepEval::new(p.model.nx(), p.model.nu());
    let mut x = vec![p.x0.clone()];
    for ui in u {
        p.model.step(x.last().unwrap(), ui, false, &mut eval).ok()?;
        x.push(eval.x_next.clone());
    }
    Some(p.cost.total(&x, u))
}

/// The steepest first-order descent of the objective at `u` along any one control, by one-sided
/// differences of it each way (a step that would leave the box is not taken), scaled by the
/// bound's width: the first-order optimality measure of a box-constrained minimum, independent
/// of SLQ's own linearization. 0 at a stationary point. Where the objective is smooth this is
/// the largest |∂J/∂u| · width of the controls not held at a bound (as central differences
/// measure it); where it has a kink (a foothold on a cost edge: both ways up) no descent is
/// counted, where central differences would see the kink's jump as a slope.
pub fn projected_gradient(p: &mut FootholdProblem, u: &[DVector<f64>]) -> f64 {
    let b = p.options.bounds.clone().expect("walk problems have bounds");
    let Some(j0) = objective(p, u) else {
        return f64::INFINITY;
    };
    let mut worst: f64 = 0.0;
    for n in 0..u.len() {
        for j in 0..u[n].len() {
            let width = b.upper[j] - b.lower[j];
            let h = 1e-6 * width;
            for to in [(u[n][j] + h).min(b.upper[j]), (u[n][j] - h).max(b.lower[j])] {
                if to == u[n][j] {
                    continue;
                }
                let mut moved = u.to_vec();
                moved[n][j] = to;
                if let Some(jm) = objective(p, &moved) {
                    worst = worst.max((j0 - jm) / (to - u[n][j]).abs() * width);
                }
            }
        }
    }
    worst
}
