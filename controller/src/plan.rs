//! Executing the planner's steps: the once-per-step feedback law u_n = u*_n + K_n (x_n - x*_n)
//! of the SLQ solution (thesis 4.2.1, (4.20): the controls and gains of the backward pass),
//! its correction within a trust region and the result clipped to the control bounds
//! ([`footfall_model::feedback`]), and the checks a plan from the network must pass first.

use footfall_model::feedback::feedback_law;

use crate::{ControllerError, ExecutablePlan};

/// Check a plan's sizes and numbers against a model with `nx` section coordinates and `nu`
/// controls: every step has x (n_x), u (n_u) and K (n_u × n_x) of finite numbers, the bounds
/// have n_u entries, are not NaN and satisfy u_min ≤ u_max, and there is at least one step.
pub fn validate_plan(plan: &ExecutablePlan, nx: usize, nu: usize) -> Result<(), ControllerError> {
    if plan.steps.is_empty() {
        return Err(ControllerError::EmptyPlan);
    }
    let dim = |what: &'static str, step: Option<usize>, got: usize, expected: usize| {
        if got == expected {
            Ok(())
        } else {
            Err(ControllerError::Dimension {
                what,
                step,
                got,
                expected,
            })
        }
    };
    dim("u_min", None, plan.u_min.len(), nu)?;
    dim("u_max", None, plan.u_max.len(), nu)?;
    for j in 0..nu {
        let (lo, hi) = (plan.u_min[j], plan.u_max[j]);
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(ControllerError::BadBounds {
                index: j,
                min: lo,
                max: hi,
            });
        }
    }
    for (i, s) in plan.steps.iter().enumerate() {
        dim("x", Some(i), s.x.len(), nx)?;
        dim("u", Some(i), s.u.len(), nu)?;
        dim("k", Some(i), s.k.len(), nu * nx)?;
        for (what, v) in [("x", &s.x), ("u", &s.u), ("k", &s.k)] {
            if let Some(index) = v.iter().position(|e| !e.is_finite()) {
                return Err(ControllerError::NonFinite {
                    what,
                    step: i,
                    index,
                    value: v[index],
                });
            }
        }
    }
    Ok(())
}

/// The controls of plan step `n` at the measured section state `x`:
/// u = clip(u*_n + K_n (x - x*_n), u_min, u_max), into `u`, the correction K_n (x - x*_n) of
/// each control kept within `limit` of its range
/// ([`footfall_model::feedback::FEEDBACK_LIMIT_FRACTION`]; infinite: none). Returns `false`
/// (and leaves `u` alone) when the plan has no step `n` (it starts later, or its steps ran
/// out). The plan must have passed [`validate_plan`].
///
/// ```
/// use footfall_controller::{execute_step, ExecutablePlan, StepPlan};
/// let plan = ExecutablePlan {
///     first_step: 3,
///     steps: vec![StepPlan { x: vec![1.0], u: vec![0.5], k: vec![2.0] }],
///     u_min: vec![0.0],
///     u_max: vec![1.0],
/// };
/// let mut u = [0.0];
/// assert!(execute_step(&plan, 3, &[1.1], f64::INFINITY, &mut u));
/// assert!((u[0] - 0.7).abs() < 1e-12); // 0.5 + 2 (1.1 - 1)
/// assert!(execute_step(&plan, 3, &[1.1], 0.1, &mut u));
/// assert!((u[0] - 0.6).abs() < 1e-12); // the correction cut to 0.1 of the range
/// assert!(!execute_step(&plan, 4, &[1.1], 0.1, &mut u)); // no step 4
/// ```
pub fn execute_step(plan: &ExecutablePlan, n: u64, x: &[f64], limit: f64, u: &mut [f64]) -> bool {
    let Some(step) = step_of(plan, n) else {
        return false;
    };
    feedback_law(
        &step.u,
        &step.k,
        x,
        &step.x,
        &plan.u_min,
        &plan.u_max,
        limit,
        u,
    );
    true
}

/// Step `n` of the plan, if it has one: `steps[n - first_step]`.
pub fn step_of(plan: &ExecutablePlan, n: u64) -> Option<&crate::StepPlan> {
    let i = n.checked_sub(plan.first_step)?;
    plan.steps.get(usize::try_from(i).ok()?)
}

/// The last touchdown index a plan covers.
pub fn last_step(plan: &ExecutablePlan) -> u64 {
    plan.first_step + plan.steps.len() as u64 - 1
}
