//! Forward-mode automatic differentiation for the once-per-step maps.
//!
//! The section maps D, D⁻¹, the impact map M and the guard φ are closed-form algebra evaluated
//! once per step. They are written once, generic over a scalar [`Num`], and differentiated
//! exactly (to rounding) by evaluating them on dual numbers from `num-dual`, one input direction
//! at a time. The continuous dynamics, evaluated at every integrator stage, have hand-written
//! derivatives instead (see [`crate::chain`]).

use num_dual::{Dual64, DualNum, DualSVec64};

/// A scalar the generic maps can be evaluated on: `f64`, or a dual number for derivatives.
pub trait Num: DualNum<f64> + Copy {
    /// The real part (the value without derivatives).
    fn value(self) -> f64;
}

impl Num for f64 {
    #[inline]
    fn value(self) -> f64 {
        self
    }
}

impl Num for Dual64 {
    #[inline]
    fn value(self) -> f64 {
        self.re
    }
}

/// The number of directions carried at once by [`DualMany`].
pub const MANY: usize = 16;

/// A dual number carrying [`MANY`] derivative directions at once: one evaluation gives a whole
/// Jacobian row block (the 5-link's controller: 2·5 + 6 = 16 directions).
pub type DualMany = DualSVec64<MANY>;

impl Num for DualMany {
    #[inline]
    fn value(self) -> f64 {
        self.re
    }
}

/// A constant of type `T`.
#[inline]
pub fn c<T: Num>(v: f64) -> T {
    T::from(v)
}

/// The most inputs or outputs [`jacobian`] handles.
pub const MAX_AD: usize = 32;

/// Jacobian `jac[i * n_in + j] = ∂out_i/∂in_j` of `f` at `x`, by one dual-number evaluation per
/// input. Also writes the value of `f` at `x` to `value`. Allocates nothing.
pub fn jacobian<F>(x: &[f64], n_out: usize, mut f: F, value: &mut [f64], jac: &mut [f64])
where
    F: FnMut(&[Dual64], &mut [Dual64]),
{
    let n_in = x.len();
    assert!(
        n_in <= MAX_AD && n_out <= MAX_AD,
        "jacobian: dimension over MAX_AD"
    );
    let mut xin = [Dual64::from(0.0); MAX_AD];
    let mut out = [Dual64::from(0.0); MAX_AD];
    for j in 0..n_in {
        for (k, xi) in x.iter().enumerate() {
            xin[k] = Dual64::new(*xi, if k == j { 1.0 } else { 0.0 });
        }
        f(&xin[..n_in], &mut out[..n_out]);
        for i in 0..n_out {
            jac[i * n_in + j] = out[i].eps;
            if j == 0 {
                value[i] = out[i].re;
            }
        }
    }
    if n_in == 0 {
        f(&xin[..0], &mut out[..n_out]);
        for i in 0..n_out {
            value[i] = out[i].re;
        }
    }
}

/// Wrap an angle to (-π, π].
#[inline]
pub fn wrap<T: Num>(a: T) -> T {
    let w = a.value().sin().atan2(a.value().cos());
    a + c::<T>(w - a.value())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_of_a_known_function() {
        let mut v = [0.0; 2];
        let mut j = [0.0; 4];
        jacobian(
            &[0.3, 2.0],
            2,
            |x, o| {
                o[0] = x[0].sin() * x[1];
                o[1] = x[1] * x[1];
            },
            &mut v,
            &mut j,
        );
        assert!((v[0] - 0.3f64.sin() * 2.0).abs() < 1e-15);
        assert!((j[0] - 0.3f64.cos() * 2.0).abs() < 1e-15);
        assert!((j[1] - 0.3f64.sin()).abs() < 1e-15);
        assert_eq!(j[2], 0.0);
        assert!((j[3] - 4.0).abs() < 1e-15);
    }

    #[test]
    fn wrap_keeps_the_derivative() {
        let a = Dual64::new(3.0 * std::f64::consts::PI, 1.0);
        let w = wrap(a);
        assert!((w.re - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(w.eps, 1.0);
    }
}
