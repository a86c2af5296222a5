//! The nonlinear inverted pendulum walker (thesis 3.2.1, Table 3.1): a point mass on massless
//! straight legs, passive, controlled only by where the massless swing foot lands.
//!
//! Section coordinates (pre-impact): x = [x_stance, step, θ̇1] with `step` the horizontal
//! distance from the stance foot to the touching foot; the hip is the upper intersection of the
//! two leg circles, so x rebuilds the state exactly. The one control is u = [next_step]: the
//! horizontal distance from the new stance foot to where the swing foot will land. The massless
//! leg is placed there when the hip comes within a leg length of it (the guard
//! φ = |hip - foothold|² - l², crossing from positive while the hip approaches).
//!
//! The impact (3.21) conserves angular momentum about the new foot: the hip keeps the velocity
//! component normal to the new leg, θ̇⁺ = cos(2α) θ̇⁻ with 2α the angle between the legs. (The
//! thesis writes cos θ2 with θ2 the inter-leg angle; in the DH convention used here θ2 = φ2 - φ1
//! is that angle measured from the stance leg's upward direction, which differs by π.)
//!
//! The parameters default to mgl = 10 J with l = 1 m, as Fig 5.6 and 7.4 use.

use super::{FullState, ModelKind, Walker};
use crate::ad::{c, wrap, Num};
use crate::chain::{Chain, DhLink};
use crate::terrain::Terrain;
use crate::{Fall, ModelError, GRAVITY};

/// The NIP walker.
#[derive(Debug, Clone)]
pub struct InvertedPendulum {
    /// Hip mass, kg.
    pub mass: f64,
    /// Leg length, m.
    pub leg: f64,
    pub(crate) chain: Chain,
    pub(crate) terrain: Terrain,
}

const STATE: &[&str] = &["x_stance", "step", "dtheta1"];
const CONTROL: &[&str] = &["next_step"];

impl InvertedPendulum {
    pub fn new(mass: f64, leg: f64, terrain: Terrain) -> Result<Self, ModelError> {
        // Table 3.1: the mass sits at the hip end of the stance leg; the swing leg is massless.
        let chain = Chain::new(
            vec![
                DhLink::new(leg, mass, leg, 0.0),
                DhLink::new(leg, 0.0, 0.0, 0.0),
            ],
            GRAVITY,
        )?;
        Ok(InvertedPendulum {
            mass,
            leg,
            chain,
            terrain,
        })
    }

    /// mgl = 10 J, l = 1 m.
    pub fn thesis(terrain: Terrain) -> Result<Self, ModelError> {
        Self::new(10.0 / GRAVITY, 1.0, terrain)
    }

    /// mgl, J.
    pub fn mgl(&self) -> f64 {
        self.mass * GRAVITY * self.leg
    }

    /// Energy with the potential measured from the stance foot (as in Ch. 5): ml²θ̇²/2 + mgl cos θ.
    pub fn local_energy(&self, q: &FullState<f64>) -> f64 {
        0.5 * self.mass * self.leg * self.leg * q.dphi[0] * q.dphi[0] + self.mgl() * q.phi[0].cos()
    }

    fn target<T: Num>(&self, q: &FullState<T>, u: &[T]) -> [T; 2] {
        let x = q.base[0] + u[0];
        [x, super::ground_height(&self.terrain, x)]
    }
}

impl Walker for InvertedPendulum {
    fn kind(&self) -> ModelKind {
        ModelKind::Nip
    }
    fn chain(&self) -> &Chain {
        &self.chain
    }
    fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATE
    }
    fn control_names(&self) -> &'static [&'static str] {
        CONTROL
    }
    fn hip_joint(&self) -> usize {
        1
    }
    fn min_step(&self) -> f64 {
        0.0
    }
    fn passive_control(&self) -> Vec<f64> {
        vec![0.5 * self.leg]
    }

    fn unproject<T: Num>(&self, x: &[T], q: &mut FullState<T>) -> Result<(), ModelError> {
        super::straight_legs(&self.terrain, x, self.leg, q)?;
        q.dphi[0] = x[2];
        q.dphi[1] = x[2];
        Ok(())
    }

    fn project<T: Num>(&self, q: &FullState<T>, u: &[T], x: &mut [T]) {
        x[0] = q.base[0];
        x[1] = u[0];
        x[2] = q.dphi[0];
    }

    fn impact<T: Num>(&self, q: &FullState<T>, _u: &[T], out: &mut FullState<T>) {
        let pi = c::<T>(std::f64::consts::PI);
        let foot = self.chain.end_effector(q.base, &q.phi[..2]);
        *out = FullState::zeros(2);
        out.base = foot;
        out.phi[0] = wrap(q.phi[1] + pi);
        out.phi[1] = out.phi[0] + wrap(q.phi[0] + pi - out.phi[0]);
        // L about the new foot: (hip - foot) × m v_hip = m l² φ̇⁺
        let hip = self.chain.joint(q.base, &q.phi[..2], 1);
        let v = [
            -(q.phi[0].cos()) * q.dphi[0] * self.leg,
            -(q.phi[0].sin()) * q.dphi[0] * self.leg,
        ];
        let lmom = super::cross2([hip[0] - foot[0], hip[1] - foot[1]], v);
        out.dphi[0] = lmom / (self.leg * self.leg);
        out.dphi[1] = out.dphi[0];
    }

    fn control_force<T: Num>(&self, _t: f64, _phi: &[T], _dphi: &[T], _u: &[T], out: &mut [T]) {
        out[0] = c(0.0);
    }

    fn guard<T: Num>(&self, q: &FullState<T>, u: &[T]) -> T {
        let hip = self.chain.joint(q.base, &q.phi[..2], 1);
        let f = self.target(q, u);
        let d = [hip[0] - f[0], hip[1] - f[1]];
        d[0] * d[0] + d[1] * d[1] - c::<T>(self.leg * self.leg)
    }

    fn counts(&self, q: &FullState<f64>, u: &[f64]) -> bool {
        // the hip must be moving towards the foothold, which the sign change already says,
        // and the foothold must be ahead of the stance foot
        u[0] > 0.0 && q.dphi[0] < 0.0
    }

    fn check_swing(&self, q_plus: &FullState<f64>, u: &[f64]) -> Result<(), ModelError> {
        let x = q_plus.base[0] + u[0];
        match self.terrain.ground(x) {
            crate::terrain::Ground::Gap { .. } => Err(ModelError::Fell(Fall::FootInGap { x })),
            crate::terrain::Ground::Solid { .. } => Ok(()),
        }
    }

    fn fall(&self, t: f64, q: &FullState<f64>) -> Option<Fall> {
        let hip = self.chain.joint(q.base, &q.phi[..2], 1);
        (self.terrain.clearance(hip[0], hip[1]) < 0.0).then_some(Fall::HipBelowGround { t })
    }
}
