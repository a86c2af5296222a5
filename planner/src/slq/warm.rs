//! The warm start of a receding-horizon replan (thesis 6.2, Fig 6.6): the seed's rollout takes
//! A_n, B_n from the previous plan wherever step n of the new horizon starts where that plan's
//! step n + shift was linearized, so a replan one step later linearizes one new step instead of
//! N.
//!
//! "Where it was linearized" is exact by default ([`SlqOptions::reuse_tol`] = 0): the same
//! inputs give the same states and Jacobians, so the plan is bit-identical to a cold solve from
//! the same seed. With a tolerance, Jacobians computed at a nearby (x, u) are taken as they are:
//! only the first backward pass sees them (every accepted iterate is linearized afresh), the line
//! search still measures every trial on the true map, and each reused A, B keeps the point it was
//! computed at, so reuse never drifts from one replan to the next.
//!
//! [`SlqOptions::reuse_tol`]: super::SlqOptions::reuse_tol

use nalgebra::DVector;

use super::{Rollout, Scratch, SlqSolution};
use crate::problem::{Cost, StepModel};
use crate::PlanError;

/// A previous plan whose linearization a solve may reuse: step n of the new solve is step
/// n + `shift` of `previous` (1 for the replan at the next touchdown).
#[derive(Debug, Clone, Copy)]
pub struct WarmStart<'a> {
    pub previous: &'a SlqSolution,
    pub shift: usize,
    /// Only the first `steps` steps of the new solve may reuse (`usize::MAX`: all; fewer where
    /// the model changed under the later ones, e.g. the terrain was perceived anew).
    pub steps: usize,
}

impl WarmStart<'_> {
    /// Whether `previous` carries a linearization to reuse at all.
    pub(super) fn usable(&self) -> bool {
        let p = self.previous;
        !p.a.is_empty()
            && p.a.len() == p.u.len()
            && p.b.len() == p.u.len()
            && p.linearized_at.len() == p.u.len()
            && p.x.len() == p.u.len() + 1
    }
}

/// Whether (x, u) is within `tol` of the point (x_lin, u_lin) a Jacobian was computed at: every
/// state component within `tol` absolutely (m, rad, rad/s: the section coordinates), every
/// control within `tol` relative to max(1, |u_lin|) (gains and lengths differ in scale). `tol`
/// = 0 asks for bit-identical inputs.
pub(super) fn near(
    x: &DVector<f64>,
    u: &DVector<f64>,
    (x_lin, u_lin): &(DVector<f64>, DVector<f64>),
    tol: f64,
) -> bool {
    if x.len() != x_lin.len() || u.len() != u_lin.len() {
        return false;
    }
    if tol == 0.0 {
        return x == x_lin && u == u_lin;
    }
    x.iter()
        .zip(x_lin.iter())
        .all(|(a, b)| (a - b).abs() <= tol)
        && u.iter()
            .zip(u_lin.iter())
            .all(|(a, b)| (a - b).abs() <= tol * b.abs().max(1.0))
}

/// The seed's rollout for a warm start. Per step i (j = i + shift in the previous plan):
/// - (x_i, u_i) within `tol` of where step j's A, B were computed: that A, B is taken, and P is
///   stepped without Jacobians, or not at all when the state and control are bit-identical to
///   step j's (its successor state is then taken as it is);
/// - else the step is stepped and linearized.
pub(super) fn shifted_rollout<M: StepModel>(
    model: &mut M,
    cost: &Cost,
    x0: &DVector<f64>,
    u: &[DVector<f64>],
    warm: WarmStart<'_>,
    tol: f64,
    s: &mut Scratch,
) -> Result<Rollout, PlanError> {
    let eval = &mut s.eval;
    let prev = warm.previous;
    let n = u.len();
    let mut r = Rollout {
        x: vec![x0.clone()],
        u: u.to_vec(),
        a: Vec::with_capacity(n),
        b: Vec::with_capacity(n),
        at: Vec::with_capacity(n),
        t_c: Vec::with_capacity(n),
        energy: Vec::with_capacity(n),
        cost: 0.0,
    };
    for i in 0..n {
        let j = i + warm.shift;
        let known = i < warm.steps && j < prev.u.len();
        let same_inputs = known && r.x[i] == prev.x[j] && u[i] == prev.u[j];
        let reuse = known && near(&r.x[i], &u[i], &prev.linearized_at[j], tol);
        if same_inputs && reuse {
            r.x.push(prev.x[j + 1].clone());
            r.t_c.push(prev.step_period[j]);
            r.energy.push(prev.energy[j]);
        } else {
            model.step(&r.x[i], &u[i], !reuse, eval)?;
            r.x.push(eval.x_next.clone());
            r.t_c.push(eval.t_c);
            r.energy.push(eval.energy);
        }
        if reuse {
            r.a.push(prev.a[j].clone());
            r.b.push(prev.b[j].clone());
            r.at.push(prev.linearized_at[j].clone());
        } else {
            r.a.push(eval.a.clone());
            r.b.push(eval.b.clone());
            r.at.push((r.x[i].clone(), u[i].clone()));
        }
    }
    r.cost = cost.total_in(&r.x, &r.u, &mut s.cost);
    Ok(r)
}
