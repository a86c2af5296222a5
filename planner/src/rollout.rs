//! Rolling a shooting problem's controls forward without Jacobians: the energies a seed
//! predicts, as the solver's iteration 0 sees them (thesis 4.2.1, before the first backward pass).

use nalgebra::DVector;

use crate::problem::{StepEval, StepModel};
use crate::slq::Bounds;

/// The energies at x_1..N of `seed` (clamped to `bounds`, as the solver does) rolled out from
/// `x0` with `model.step`: the solver's iteration-0 rollout without its Jacobians. NaN from the
/// first step on where the seed does not walk.
pub fn seed_energies<M: StepModel>(
    model: &mut M,
    x0: &DVector<f64>,
    seed: &[DVector<f64>],
    bounds: Option<&Bounds>,
) -> Vec<f64> {
    let n = seed.len();
    let mut eval = StepEval::new(model.nx(), model.nu());
    let mut x = x0.clone();
    let mut out = Vec::with_capacity(n);
    for u in seed {
        let mut u = u.clone();
        if let Some(b) = bounds {
            for j in 0..u.len() {
                u[j] = u[j].clamp(b.lower[j], b.upper[j]);
            }
        }
        if model.step(&x, &u, false, &mut eval).is_err() {
            break;
        }
        x.copy_from(&eval.x_next);
        out.push(eval.energy);
    }
    out.resize(n, f64::NAN);
    out
}
