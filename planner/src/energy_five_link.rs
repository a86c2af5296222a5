//! The 5-link's capture boundary with the swing-leg length at touchdown as an input (thesis
//! 6.1.2, Fig 6.5), by simulating the model and regressing as in App. C.
//!
//! A 5-link whose joints have stopped (Fig 6.3 (b): "the system becomes rigid and rotates about
//! the stance foot") touches down Δx ahead on level ground with kinetic energy E_[n-1], its stance
//! knee straight, its torso at the controller's lean and its swing leg bent to `l_swing` of its
//! full length ([`pre_impact_section`]). The model's own impact map ([`Walker::impact`]) makes the
//! bent leg the new stance leg, and the swing that follows runs under the 5-link controller
//! (7.1), (7.2) with the given once-per-step controls, which straighten the new stance knee
//! (the "lift-off" of 7.4). Short steps vault over the new foot, long ones fall back; the boundary
//! Δx_cp(E_[n-1], l_swing) ([`five_link_curve_of_capture`]) is found by a scan and bisection over
//! Δx and regressed with [`crate::energy::Regression::fit`], the second input being the leg
//! length fraction instead of Δz (its μ, σ are in the regression's `mu_dz`, `sigma_dz`).
//!
//! # Definitions (the thesis leaves them open)
//!
//! - **E_[n-1]** is the kinetic energy 𝒯⁻ of the rigid walker moving forward (all link rates
//!   equal, φ̇ < 0), as for the CGW in [`crate::energy_cgw`].
//! - **Walks on / falls back** ([`capture_outcome`]): the first of two events after the impact,
//!   checked at every accepted integrator point: the line from the new stance foot to the hip
//!   passes the vertical (walks on), or the hip's horizontal velocity stops while it is still
//!   behind the foot (falls back). A swing that ends in a touchdown first walks on, one that ends
//!   in a fall first falls back.

use footfall_model::gait::five_link_controls;
use footfall_model::models::{direction_angle, FiveLink, FullState, Walker};
use footfall_model::poincare::trajectory;
use footfall_model::{AnyWalker, ModelError, Terrain};

use crate::boundary::{capture_boundary, BoundarySearch};
use crate::energy::{Curve, EnergyError};
pub use crate::energy_cgw::Outcome;
use crate::energy_cgw::{capture_tolerances, step_terrain};

/// The smallest and largest swing-leg length fractions the boundary is defined for (the knee map
/// of [`FiveLink::knee_for_length`] needs (0.3, 1); the planner's bounds are 0.85 .. 0.99).
pub const L_SWING_RANGE: (f64, f64) = (0.5, 0.999);

/// The 5-link and the controls of the step after the impact.
#[derive(Debug, Clone)]
pub struct FiveLinkCapture {
    pub walker: FiveLink,
    /// Once-per-step controls [Kp3, Kp4, Kd3, Kd4, l_step, l_swing] of the swing after impact.
    pub u: [f64; 6],
    /// Step height Δz of the touchdown, m (0: level ground).
    pub dz: f64,
}

impl FiveLinkCapture {
    /// Table 7.2's walker with the default controls of its starting gait, on level ground.
    pub fn thesis() -> Result<FiveLinkCapture, EnergyError> {
        let walker = FiveLink::thesis(Terrain::flat())?;
        let c = five_link_controls();
        let mut u = [0.0; 6];
        u.copy_from_slice(&c[..6]);
        Ok(FiveLinkCapture { walker, u, dz: 0.0 })
    }
}

/// The same walker on another terrain (through [`AnyWalker::on`], which keeps its gains).
fn on_terrain(w: &FiveLink, t: Terrain) -> Result<FiveLink, EnergyError> {
    match AnyWalker::FiveLink(w.clone()).on(t) {
        AnyWalker::FiveLink(w) => Ok(w),
        _ => Err(EnergyError::Walk("not a 5-link".into())),
    }
}

fn check(e_prev: f64, dx: f64, l_swing: f64) -> Result<(), EnergyError> {
    for (v, what) in [(e_prev, "E_[n-1]"), (dx, "Δx"), (l_swing, "l_swing")] {
        if !v.is_finite() {
            return Err(EnergyError::NonFinite { what });
        }
    }
    if dx <= 0.0 {
        return Err(EnergyError::NotForward { dx });
    }
    if e_prev < 0.0 {
        return Err(EnergyError::Unreachable {
            e_minus: e_prev,
            potential: 0.0,
        });
    }
    if !(L_SWING_RANGE.0..=L_SWING_RANGE.1).contains(&l_swing) {
        return Err(EnergyError::Walk(format!(
            "swing-leg length fraction {l_swing} outside [{}, {}]",
            L_SWING_RANGE.0, L_SWING_RANGE.1
        )));
    }
    Ok(())
}

/// The pre-impact section state of the rigid walker (stance knee straight, torso at the
/// controller's lean, swing leg at `l_swing` of its length, every link turning at the same rate
/// with kinetic energy E_[n-1]) touching down Δx ahead, and the walker on its step terrain.
pub fn pre_impact_section(
    c: &FiveLinkCapture,
    e_prev: f64,
    dx: f64,
    l_swing: f64,
) -> Result<(FiveLink, [f64; 10]), EnergyError> {
    check(e_prev, dx, l_swing)?;
    let walker = on_terrain(&c.walker, step_terrain(dx, c.dz))?;
    let knee = walker.knee_for_length(l_swing);
    let mut x = [0.0; 10];
    x[1] = dx;
    x[3] = knee;
    x[4] = walker.gains.torso_ref;
    let mut q = FullState::<f64>::zeros(5);
    walker
        .unproject(&x, &mut q)
        .map_err(|_| EnergyError::OutOfReach { dx, dz: c.dz })?;
    // 𝒯 = ½ I ω² for φ̇ = ω [1, 1, 1, 1, 1]
    let half_i = walker
        .chain()
        .kinetic_energy([0.0; 2], &q.phi[..5], &[1.0; 5]);
    x[5] = -(e_prev / half_i).sqrt();
    Ok((walker, x))
}

/// Does the rigid walker at E_[n-1] touching down Δx ahead with its swing leg at `l_swing` walk
/// on or fall back under the controls `c.u`?
pub fn capture_outcome(
    c: &FiveLinkCapture,
    e_prev: f64,
    dx: f64,
    l_swing: f64,
) -> Result<Outcome, EnergyError> {
    let (walker, x) = pre_impact_section(c, e_prev, dx, l_swing)?;
    let hip = walker.hip_joint();
    let arms: Vec<f64> = walker.chain().links()[..hip].iter().map(|l| l.a).collect();
    let mut first: Option<Outcome> = None;
    let mut rec = |_t: f64, q: &FullState<f64>, _dd: &[f64]| {
        if first.is_some() {
            return;
        }
        let p = walker.chain().joint(q.base, &q.phi[..5], hip);
        let lean = direction_angle([p[0] - q.base[0], p[1] - q.base[1]]);
        // hip velocity along x: Σ a_b d/dt(-sin φ_b)
        let vx: f64 = (0..hip)
            .map(|b| -arms[b] * q.phi[b].cos() * q.dphi[b])
            .sum();
        if lean <= 0.0 {
            first = Some(Outcome::WalksOn);
        } else if vx <= 0.0 {
            first = Some(Outcome::FallsBack);
        }
    };
    let r = trajectory(&walker, &x, &c.u, &capture_tolerances(), &mut rec);
    if let Some(o) = first {
        return Ok(o);
    }
    match r {
        Ok(_) => Ok(Outcome::WalksOn),
        Err(ModelError::Fell(_)) => Ok(Outcome::FallsBack),
        Err(e) => Err(e.into()),
    }
}

/// Points of the Δx scan before bisection.
const SCAN: usize = 24;

/// The capture boundary (Fig 6.5): the Δx between walking on (shorter) and falling back
/// (longer) at E_[n-1] with the swing leg at `l_swing`, found as the first walk-on → fall-back
/// change on a 24-point scan of 0.02 m ≤ Δx < the legs' reach and bisected to 1e-5 m.
pub fn five_link_curve_of_capture(
    c: &FiveLinkCapture,
    e_prev: f64,
    l_swing: f64,
) -> Result<f64, EnergyError> {
    check(e_prev, 1.0, l_swing)?;
    let full = c.walker.leg_length();
    let reach = ((full * (1.0 + l_swing)).powi(2) - c.dz * c.dz)
        .max(0.0)
        .sqrt();
    let search = BoundarySearch {
        dx_min: 0.02,
        dx_max: 0.98 * reach,
        scan_points: SCAN,
        tol_m: 1e-5,
    };
    let fate = |dx: f64| capture_outcome(c, e_prev, dx, l_swing).ok();
    capture_boundary(&search, fate)?.ok_or(EnergyError::NoRoot {
        curve: Curve::Capture,
        e_minus: e_prev,
        dz: c.dz,
        dx_max: search.dx_max,
    })
}

/// The kinetic energy of the 5-link's starting gait just before touchdown, J: the natural scale
/// of E_[n-1].
pub fn gait_kinetic_energy(w: &FiveLink, x: &[f64]) -> Result<f64, EnergyError> {
    let mut q = FullState::<f64>::zeros(5);
    w.unproject(x, &mut q)?;
    Ok(w.chain()
        .kinetic_energy([0.0; 2], &q.phi[..5], &q.dphi[..5]))
}

/// Grid coordinate i of n over [r.0, r.1] (the midpoint for n = 1).
pub fn grid_at(r: (f64, f64), n: usize, i: usize) -> f64 {
    if n <= 1 {
        0.5 * (r.0 + r.1)
    } else {
        r.0 + (r.1 - r.0) * i as f64 / (n - 1) as f64
    }
}

/// Sample the boundary on an `n_e` × `n_l` grid of (E_[n-1], l_swing) (endpoints included),
/// skipping points without a root, calling `progress(done, total)` after each. Returns
/// (E_[n-1], l_swing, Δx), ready for [`crate::energy::Regression::fit`].
pub fn sample_five_link_curve(
    c: &FiveLinkCapture,
    e_range: (f64, f64),
    l_range: (f64, f64),
    n_e: usize,
    n_l: usize,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<[f64; 3]> {
    let total = n_e * n_l;
    let mut out = Vec::with_capacity(total);
    for i in 0..n_e {
        let e = grid_at(e_range, n_e, i);
        for j in 0..n_l {
            let l = grid_at(l_range, n_l, j);
            if let Ok(dx) = five_link_curve_of_capture(c, e, l) {
                out.push([e, l, dx]);
            }
            progress(i * n_l + j + 1, total);
        }
    }
    out
}
