//! The curve of capture as a state constraint of SLQ (thesis 5.1 and the future work of 8.2),
//! through the section-constraint hook of [`crate::slq`].
//!
//! For the NIP, stepping left of the curve of capture means exactly that the post-impact energy
//! is enough to vault over the new stance foot: E⁺ ≥ mgl (5.2). On the section state x_n (the
//! pre-impact state of touchdown n) that is g(x_n) = mgl + margin - E⁺(x_n) ≤ 0, with
//! E⁺(x) = 𝒯 + 𝒰 local to the new foot after the model's own impact map M(D⁻¹(x)). Both maps are
//! generic over the scalar, so ∂g/∂x is exact (dual numbers), not a difference quotient.

use footfall_model::ad::{c, jacobian};
use footfall_model::models::{FullState, InvertedPendulum, Walker};
use nalgebra::DVector;
use num_dual::{Dual64, DualNum};

use crate::slq::SectionConstraint;

/// E⁺ ≥ mgl + margin at every touchdown of the plan.
#[derive(Debug, Clone)]
pub struct CaptureConstraint {
    pub nip: InvertedPendulum,
    /// Energy to keep above the capture point, J.
    pub margin: f64,
}

/// Post-impact local energy of a section state, generic over the scalar.
fn post_impact_local_energy(nip: &InvertedPendulum, x: &[Dual64]) -> Option<Dual64> {
    let mut q = FullState::<Dual64>::zeros(2);
    nip.unproject(x, &mut q).ok()?;
    let mut plus = FullState::<Dual64>::zeros(2);
    nip.impact(&q, &[c(0.0)], &mut plus);
    let (m, l) = (nip.mass, nip.leg);
    Some(plus.dphi[0] * plus.dphi[0] * (0.5 * m * l * l) + plus.phi[0].cos() * nip.mgl())
}

impl CaptureConstraint {
    /// E⁺ at a section state, J.
    pub fn post_impact_energy(&self, x: &DVector<f64>) -> Option<f64> {
        let xd: Vec<Dual64> = x.iter().map(|&v| Dual64::from(v)).collect();
        post_impact_local_energy(&self.nip, &xd).map(|e| e.re)
    }
}

impl SectionConstraint for CaptureConstraint {
    fn eval(&self, _n: usize, x: &DVector<f64>) -> Option<(f64, DVector<f64>)> {
        // infeasible states (a foothold out of reach) are the dynamics' problem, not this one's
        self.post_impact_energy(x)?;
        let mut value = [0.0];
        let mut grad = vec![0.0; x.len()];
        jacobian(
            x.as_slice(),
            1,
            |v, o| {
                o[0] = post_impact_local_energy(&self.nip, v).unwrap_or(Dual64::from(f64::NAN));
            },
            &mut value,
            &mut grad,
        );
        let g = self.nip.mgl() + self.margin - value[0];
        Some((g, -DVector::from_vec(grad)))
    }
}
