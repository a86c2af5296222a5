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

/// The largest component of the objective's gradient at `u`, by central differences, projected
/// onto the control bounds (a component that pushes out of the box at a bound counts as 0) and
/// scaled by the bound's width: the first-order optimality measure of a box-constrained
/// minimum, independent of SLQ's own linearization. 0 at a stationary point.
pub fn projected_gradient(p: &mut FootholdProblem, u: &[DVector<f64>]) -> f64 {
    let b = p.options.bounds.clone().expect("walk problems have bounds");
    let mut worst: f64 = 0.0;
    for n in 0..u.len() {
        for j in 0..u[n].len() {
            let width = b.upper[j] - b.lower[j];
            let h = 1e-6 * width;
            let (mut up, mut down) = (u.to_vec(), u.to_vec());
            up[n][j] = (u[n][j] + h).min(b.upper[j]);
            down[n][j] = (u[n][j] - h).max(b.lower[j]);
            let (Some(jp), Some(jm)) = (objective(p, &up), objective(p, &down)) else {
                continue;
            };
            let g = (jp - jm) / (up[n][j] - down[n][j]);
            let held_at_lower = u[n][j] <= b.lower[j] + 1e-9 && g > 0.0;
            let held_at_upper = u[n][j] >= b.upper[j] - 1e-9 && g < 0.0;
            if !(held_at_lower || held_at_upper) {
                worst = worst.max(g.abs() * width);
            }
        }
    }
    worst
}
