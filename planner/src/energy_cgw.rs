//! The compass gait walker's curve of capture under policy U (thesis 6.1.1, (6.1)-(6.3),
//! Fig 6.4, Table C.3).
//!
//! A CGW swinging its leg by policy U ([`PolicyU`], computed torque on the inter-leg angle)
//! touches down Δx ahead and Δz higher (Δz > 0 up) with energy E_[n-1]; the model's own impact
//! map ([`Walker::impact`], zero toe impulses) starts the next swing, again under policy U. Short
//! steps let it vault over the new stance foot (walks on), long ones make it fall back; the
//! curve of capture Δx(E_[n-1], Δz) (6.3) is the boundary between the two.
//!
//! # Definitions (the thesis leaves them open)
//!
//! - **E_[n-1]** is the *kinetic* energy 𝒯⁻ just before the touchdown, of a walker that is rigid
//!   then (θ̇2⁻ = 0, the thesis' phase b: "the system becomes rigid and rotates about the stance
//!   foot") and moving forward (θ̇1⁻ < 0). The potential 𝒰⁻ is fixed by the geometry (Δx, Δz) and
//!   so is not an input; [`pre_impact_potential`] gives it, measured from the stance foot, for
//!   converting to the mechanical energy 𝒯⁻ + 𝒰⁻. With the thesis' walker (Fig 7.1, 20 kg,
//!   l = 1 m) 𝒰⁻ is about 90-150 J on the curve (91.8 J at Δz = -0.3 m, 134 J at Δz = 0,
//!   E_[n-1] = 60.8 J), so a mechanical-energy reading of Table C.3's domain
//!   (μ_E ± σ_E = 60.8 ± 34.9 J, i.e. 25.9-95.7 J) is essentially unreachable: the table cannot
//!   mean 𝒯⁻ + 𝒰⁻ with 𝒰 measured from the stance foot. The kinetic reading reaches all of it.
//! - **The terrain** of a step is level at z = 0 up to Δx/2 and at z = Δz after
//!   ([`step_terrain`]).
//! - **Walks on / falls back** ([`capture_outcome`]): the first of two events after the impact,
//!   checked at every accepted integrator point: the stance leg reaches the vertical (φ1 ≤ 0:
//!   walks on) or the stance leg stops (φ̇1 ≥ 0 with φ1 > 0: falls back). A swing that ends
//!   without either (a touchdown first) walks on; one that ends in a fall without either falls
//!   back. (Under the default gains a fast walker's swing foot can scuff at mid-stance and then
//!   never touch down; the decision is made before that and does not depend on it.)
//!
//! # The thesis' own definitions (issue 17)
//!
//! The thesis defines capture for phase (d) of Fig 6.3: once policy U has brought the swing leg
//! to its nominal step length the walker is rigid and captures if it has just enough energy,
//! judged with the centre-of-mass reduced model of Fig 6.2; and its energies are total energies
//! (𝒯 + 𝒰, (5.2)-(5.3), Fig 7.11). Those readings are here beside the original one:
//! [`EnergyDatum`] (kinetic, total), [`CaptureTest`] (the stance angle; Fig 6.2's model at the
//! post-impact state; Fig 6.2's model once the leg is at its nominal step length) and the hip law
//! [`HipLaw`] (the computed torque; (6.2) as printed). `planner/examples/table_c3.rs` measures
//! Table C.3 against every combination ([`crate::curves::cgw::table_c3_readings`]).
//!
//! Measured (9 × 9 grid over μ ± 1σ, K_p2 = 100 s⁻², K_d2 = 20 s⁻¹, x_step^d = 0.5 m), max / rms
//! |table - exact|, printed and transposed:
//!
//! | law | E_[n-1] | capture test | roots | printed | transposed | exact at μ |
//! |---|---|---|---|---|---|---|
//! | computed torque | kinetic | stance angle | 81 | 0.869 / 0.580 | 0.652 / 0.564 | 0.9158 m |
//! | (6.2) | kinetic | stance angle | 81 | 0.870 / 0.581 | 0.654 / 0.565 | 0.9172 m |
//! | either | kinetic | Fig 6.2, post-impact | 81 | 1.060 / 0.687 | 0.766 / 0.666 | 1.0134 m |
//! | computed torque | kinetic | Fig 6.2, rigid | 81 | 0.869 / 0.580 | 0.652 / 0.564 | 0.9159 m |
//! | (6.2) | kinetic | Fig 6.2, rigid | 81 | 0.870 / 0.581 | 0.654 / 0.565 | 0.9172 m |
//! | computed torque | total | stance angle | 1 | 0.591 | 0.297 | - |
//! | (6.2) | total | stance angle | 1 | 0.590 | 0.296 | - |
//! | either | total | Fig 6.2, post-impact | 1 | 0.876 | 0.582 | - |
//! | computed torque / (6.2) | total | Fig 6.2, rigid | 1 | 0.591 / 0.590 | 0.297 / 0.296 | - |
//!
//! The table gives 0.3510 m at μ. None of the readings reproduces it; the nearest is the
//! transposed table against the kinetic reading (rms 0.56 m, against a curve spanning 0.67-1.01
//! m). Under the thesis' total energy the table's domain is all but unreachable: 𝒰⁻ measured from
//! the stance foot is 90-150 J for the Fig 7.1 walker (20 kg, l = 1 m) while μ_E = 60.8 J, so the
//! table's mean energy lies below the potential of every configuration near its curve (only 10 of
//! the 81 printed and 3 of the transposed (E_[n-1], Δz, Δx) points satisfy E_[n-1] ≥ 𝒰⁻), and 1
//! of 81 grid points has a curve of capture at all. So the thesis' CGW for Fig 6.4 was not the
//! Fig 7.1 walker with 𝒰 measured from the stance foot, or its E_[n-1] is not 𝒯 + 𝒰.
//!
//! Fig 6.2's rigid test agrees with the stance angle (0.1 mm at μ, within 1 mm over the grid,
//! `the_reduced_model_once_rigid_is_the_stance_angle_test`): once the leg is at its nominal
//! step length the rigid walker's energy is conserved, so the reduced model is exact from then
//! on, and a walker that passes the vertical or stops before that is decided as the stance angle
//! decides it. At the post-impact
//! state it is not: it leaves out the work policy U does during the swing, and its curve lies
//! up to 0.2 m further out (0.1 m at μ). (6.2) as printed and the computed torque differ by under 1.5 mm at μ
//! for these gains (and under 6 mm for K_p2 = 25 s⁻², K_d2 = 10 s⁻¹); the gains move the curve by
//! about 1 cm (0.905 / 0.916 / 0.926 m at μ for K_p2 = 25 / 100 / 400 s⁻²) and the table's
//! distance not at all.
//!
//! # Table C.3 (numbers from `compare_table` in `planner/tests/energy_cgw.rs`, ignored)
//!
//! **Unverified**: `compare_table` prints these numbers and CI does not run it. CI checks, in
//! `table_c3_against_the_computed_curve`, on a 5 × 5 grid over μ ± 1σ: either reading of the
//! table is off by more RMS than the curve's whole span, only the transposed one has the
//! physical gradient signs, and our own order-3 fit is within 2 % of the span on a held-out grid.
//!
//! Policy U with K_p2 = 100 s⁻², K_d2 = 20 s⁻¹, x_step^d = 0.5 m, on a 9 × 9 grid over the
//! table's μ ± 1σ (all 81 points have a root): the exact curve spans Δx = 0.672-1.005 m and is
//! 0.9158 m at the table's mean point, where the table (either way) gives 0.3510 m. Max / rms
//! |table - exact|: as printed 0.869 / 0.580 m, transposed 0.652 / 0.564 m; neither reading is
//! this curve. Gradients at μ, (∂/∂E m/J, ∂/∂Δz): exact (+0.0019, -0.449), printed
//! (-0.0035, +0.141), transposed (+0.0006, -0.781): only the transposed table has the physical
//! signs (further with energy, shorter upwards), as for C.1 and C.2. The target step barely
//! matters (0.9114 / 0.9158 / 0.9199 m at μ for x_step^d = 0.3 / 0.5 / 0.7 m): the fate is
//! decided early in the swing. Our own order-5 [`crate::energy::Regression::fit`] on those 81
//! samples: max 0.0011 m, rms 0.00026 m (normalization μ_E 60.80 J, σ_E 22.51 J, μ_Δz -0.1511 m,
//! σ_Δz 0.1011 m; c00 0.9155, c(E*) 0.0424, c(Δz*) -0.0452). Unknown: the thesis' gains, target
//! step, energy datum and capture criterion; with ours Table C.3 is not reproduced.

use footfall_model::integrate::Tolerances;
pub use footfall_model::models::cgw::{HipLaw, PolicyU};
use footfall_model::models::{CompassGait, FullState, Walker};
use footfall_model::poincare::trajectory;
use footfall_model::{ModelError, Terrain};

use crate::boundary::{capture_boundary, BoundarySearch};
use crate::energy::{Curve, EnergyError};

/// The fate of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Outcome {
    /// The stance leg passes the vertical: the walker vaults over its new foot.
    WalksOn,
    /// The stance leg stops short of the vertical: the walker falls back.
    FallsBack,
}

/// A level-ground policy U with the given target step (gains K_p2 = 100 s⁻², K_d2 = 20 s⁻¹:
/// critically damped at 10 rad/s).
pub fn default_policy(step_target: f64) -> PolicyU {
    PolicyU {
        kp2: 100.0,
        kd2: 20.0,
        step_target,
        law: HipLaw::ComputedTorque,
    }
}

/// Ground at z = 0 up to Δx/2 and at z = Δz beyond (a vertical face in between).
pub fn step_terrain(dx: f64, dz: f64) -> Terrain {
    let mut t = Terrain::flat();
    t.name = "step".into();
    let mid = 0.5 * dx;
    t.profile = if dz == 0.0 {
        vec![[-1e6, 0.0], [1e6, 0.0]]
    } else {
        vec![[-1e6, 0.0], [mid, 0.0], [mid, dz], [1e6, dz]]
    };
    t
}

fn check(e_prev: f64, dx: f64, dz: f64) -> Result<(), EnergyError> {
    for (v, what) in [(e_prev, "E_[n-1]"), (dx, "Δx"), (dz, "Δz")] {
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
    Ok(())
}

fn geometry(
    w: &CompassGait,
    dx: f64,
    dz: f64,
) -> Result<(CompassGait, FullState<f64>), EnergyError> {
    let walker = w.on(step_terrain(dx, dz));
    let mut q = FullState::<f64>::zeros(2);
    walker
        .unproject(&[0.0, dx, 0.0, 0.0], &mut q)
        .map_err(|_| EnergyError::OutOfReach { dx, dz })?;
    Ok((walker, q))
}

/// 𝒰⁻: the potential energy of the pre-impact configuration of a step (Δx, Δz), measured from
/// the stance foot, J.
pub fn pre_impact_potential(w: &CompassGait, dx: f64, dz: f64) -> Result<f64, EnergyError> {
    check(0.0, dx, dz)?;
    let (walker, q) = geometry(w, dx, dz)?;
    Ok(walker.chain().potential_energy([0.0; 2], &q.phi[..2]))
}

/// The pre-impact section state x = [0, Δx, θ̇1⁻, 0] of a rigid walker with kinetic energy
/// E_[n-1] moving forward, and the walker on its step terrain.
pub fn pre_impact_section(
    w: &CompassGait,
    e_prev: f64,
    dx: f64,
    dz: f64,
) -> Result<(CompassGait, [f64; 4]), EnergyError> {
    check(e_prev, dx, dz)?;
    let (walker, q) = geometry(w, dx, dz)?;
    // 𝒯 = ½ I ω² for φ̇ = [ω, ω]
    let half_i = walker
        .chain()
        .kinetic_energy([0.0; 2], &q.phi[..2], &[1.0, 1.0]);
    let omega = -(e_prev / half_i).sqrt();
    Ok((walker, [0.0, dx, omega, 0.0]))
}

/// Integrator settings for the capture decision (4 s is ample for either event).
pub fn capture_tolerances() -> Tolerances {
    Tolerances {
        t_max: 4.0,
        ..Tolerances::default()
    }
}

/// Does a walker at E_[n-1] stepping (Δx, Δz) walk on or fall back under its policy U? The
/// walker should have a policy U installed ([`CompassGait::with_policy_u`]); without one its
/// leg swings passively (zero gains).
pub fn capture_outcome(
    w: &CompassGait,
    e_prev: f64,
    dx: f64,
    dz: f64,
) -> Result<Outcome, EnergyError> {
    let (walker, x) = pre_impact_section(w, e_prev, dx, dz)?;
    stance_angle_outcome(&walker, &x)
}

/// [`capture_outcome`]'s test from the pre-impact section state `x` of `walker` on its step.
fn stance_angle_outcome(walker: &CompassGait, x: &[f64; 4]) -> Result<Outcome, EnergyError> {
    let u = [0.0; 6];
    let mut first: Option<Outcome> = None;
    let mut rec = |_t: f64, q: &FullState<f64>, _dd: &[f64]| {
        if first.is_none() {
            if q.phi[0] <= 0.0 {
                first = Some(Outcome::WalksOn);
            } else if q.dphi[0] >= 0.0 {
                first = Some(Outcome::FallsBack);
            }
        }
    };
    let r = trajectory(walker, x, &u, &capture_tolerances(), &mut rec);
    if let Some(o) = first {
        return Ok(o);
    }
    match r {
        Ok(_) => Ok(Outcome::WalksOn),
        Err(ModelError::Fell(_)) => Ok(Outcome::FallsBack),
        Err(e) => Err(e.into()),
    }
}

/// What E_[n-1] of (6.3) is taken to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EnergyDatum {
    /// The kinetic energy 𝒯⁻ just before touchdown (this module's original reading).
    Kinetic,
    /// The total energy 𝒯⁻ + 𝒰⁻, 𝒰 measured from the stance foot, as the NIP's E⁻ of
    /// (5.2)-(5.4) and the 5-link's E_[n] of Fig 7.11. Below 𝒰⁻ a step has no state.
    Total,
}

/// How the fate of the step after an impact is judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CaptureTest {
    /// The stance leg reaches the vertical before it stops ([`capture_outcome`]).
    StanceAngle,
    /// Fig 6.2's reduced model at the post-impact state: the total energy E⁺ (from the new
    /// stance foot) against 𝒰_apex = M g r_com, the potential of the centre of mass straight
    /// above the foot for the rigid walker of phase (d), its leg at the nominal step length
    /// (θ2 = θ2_d). No swing is integrated; the policy enters only through θ2_d.
    ComPostImpact,
    /// Fig 6.2's reduced model once phase (d) is done: the swing under policy U is integrated
    /// until the leg reaches its nominal step length (|θ2 - θ2_d| ≤ [`RIGID_TOL_RAD`]) or the
    /// joint stops (θ̇2 changes sign: a law that does not track exactly may stop short); the
    /// walker is then rigid and captures if its total energy there reaches M g r_com of its
    /// configuration there. A stance leg that passes the vertical first walks on, one that stops
    /// first falls back.
    ComRigid,
}

/// How close to θ2_d the leg counts as at its nominal step length for [`CaptureTest::ComRigid`],
/// rad (about 1 cm of step at the thesis' 1 m legs).
pub const RIGID_TOL_RAD: f64 = 0.01;

/// A reading of Table C.3's curve: what E_[n-1] is and how capture is judged. The hip law is the
/// walker's policy U ([`HipLaw`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct CaptureReading {
    pub energy: EnergyDatum,
    pub test: CaptureTest,
}

impl CaptureReading {
    /// This module's original reading: kinetic energy, the stance angle.
    pub const ORIGINAL: CaptureReading = CaptureReading {
        energy: EnergyDatum::Kinetic,
        test: CaptureTest::StanceAngle,
    };
}

/// The rigid walker of Fig 6.2 with inter-leg angle `theta2`: its total mass M, kg, and the
/// distance r_com from the stance foot to its centre of mass, m (both legs straight, any stance
/// angle: the configuration is rigid).
pub fn rigid_com(w: &CompassGait, theta2: f64) -> (f64, f64) {
    let ch = w.chain();
    let phi = [0.0, theta2];
    let (mut m, mut r) = (0.0, [0.0; 2]);
    for (a, link) in ch.links().iter().enumerate() {
        let p = ch.com([0.0; 2], &phi, a);
        m += link.mass;
        r[0] += link.mass * p[0];
        r[1] += link.mass * p[1];
    }
    (m, r[0].hypot(r[1]) / m)
}

/// 𝒰_apex = M g r_com: the potential of the rigid walker with inter-leg angle `theta2` balanced
/// with its centre of mass straight above the stance foot, J.
pub fn apex_potential(w: &CompassGait, theta2: f64) -> f64 {
    let (m, r) = rigid_com(w, theta2);
    m * w.chain().gravity() * r
}

/// The total energy 𝒯 + 𝒰 of a state, 𝒰 measured from its stance foot, J.
pub fn total_energy_from_foot(w: &CompassGait, q: &FullState<f64>) -> f64 {
    let ch = w.chain();
    ch.kinetic_energy([0.0; 2], &q.phi[..2], &q.dphi[..2])
        + ch.potential_energy([0.0; 2], &q.phi[..2])
}

/// The pre-impact section state of a rigid walker stepping (Δx, Δz) with E_[n-1] = `e_prev` read
/// as `datum`, and the walker on its step terrain.
pub fn pre_impact_section_as(
    w: &CompassGait,
    datum: EnergyDatum,
    e_prev: f64,
    dx: f64,
    dz: f64,
) -> Result<(CompassGait, [f64; 4]), EnergyError> {
    let kinetic = match datum {
        EnergyDatum::Kinetic => e_prev,
        EnergyDatum::Total => {
            check(e_prev, dx, dz)?;
            let potential = pre_impact_potential(w, dx, dz)?;
            if e_prev < potential {
                return Err(EnergyError::Unreachable {
                    e_minus: e_prev,
                    potential,
                });
            }
            e_prev - potential
        }
    };
    pre_impact_section(w, kinetic, dx, dz)
}

/// E - 𝒰_apex of Fig 6.2's reduced model for a step (Δx, Δz) at E_[n-1] = `e_prev` under
/// `reading` (not [`CaptureTest::StanceAngle`], which has no margin), J: positive walks on,
/// negative falls back. Under [`CaptureTest::ComRigid`] a walker whose stance leg passes the
/// vertical before it is rigid gives +∞, one whose stance leg stops first -∞. The walker must
/// have a policy U (its θ2_d is the nominal step length).
pub fn com_capture_margin(
    w: &CompassGait,
    reading: CaptureReading,
    e_prev: f64,
    dx: f64,
    dz: f64,
) -> Result<f64, EnergyError> {
    let (walker, x) = pre_impact_section_as(w, reading.energy, e_prev, dx, dz)?;
    let leg = w.params.leg_length();
    let policy = w
        .policy_u()
        .copied()
        .ok_or_else(|| EnergyError::Walk("the reduced model needs the walker's policy U".into()))?;
    let theta2_d = policy.theta2_target(leg);
    match reading.test {
        CaptureTest::StanceAngle => Err(EnergyError::Walk(
            "the stance-angle test has no energy margin".into(),
        )),
        CaptureTest::ComPostImpact => {
            let mut q_minus = FullState::<f64>::zeros(2);
            walker.unproject(&x, &mut q_minus)?;
            let mut q_plus = FullState::<f64>::zeros(2);
            walker.impact(&q_minus, &[0.0; 6], &mut q_plus);
            Ok(total_energy_from_foot(&walker, &q_plus) - apex_potential(&walker, theta2_d))
        }
        CaptureTest::ComRigid => {
            let mut found: Option<f64> = None;
            let mut start_rate: Option<f64> = None;
            let mut rec = |_t: f64, q: &FullState<f64>, _dd: &[f64]| {
                if found.is_some() {
                    return;
                }
                let th2 = q.phi[1] - q.phi[0];
                let dth2 = q.dphi[1] - q.dphi[0];
                if q.phi[0] <= 0.0 {
                    found = Some(f64::INFINITY);
                    return;
                }
                if q.dphi[0] >= 0.0 {
                    found = Some(f64::NEG_INFINITY);
                    return;
                }
                let first = *start_rate.get_or_insert(dth2);
                let stopped = first != 0.0 && dth2.signum() != first.signum();
                if (th2 - theta2_d).abs() <= RIGID_TOL_RAD || stopped {
                    found = Some(total_energy_from_foot(&walker, q) - apex_potential(&walker, th2));
                }
            };
            let r = trajectory(&walker, &x, &[0.0; 6], &capture_tolerances(), &mut rec);
            match (found, r) {
                (Some(m), _) => Ok(m),
                (None, Ok(_)) => Ok(f64::INFINITY),
                (None, Err(ModelError::Fell(_))) => Ok(f64::NEG_INFINITY),
                (None, Err(e)) => Err(e.into()),
            }
        }
    }
}

/// The fate of a step under `reading`.
pub fn capture_outcome_as(
    w: &CompassGait,
    reading: CaptureReading,
    e_prev: f64,
    dx: f64,
    dz: f64,
) -> Result<Outcome, EnergyError> {
    if reading.test == CaptureTest::StanceAngle {
        let (walker, x) = pre_impact_section_as(w, reading.energy, e_prev, dx, dz)?;
        return stance_angle_outcome(&walker, &x);
    }
    let m = com_capture_margin(w, reading, e_prev, dx, dz)?;
    Ok(if m >= 0.0 {
        Outcome::WalksOn
    } else {
        Outcome::FallsBack
    })
}

/// The curve of capture (6.3) under `reading`: the first walk-on → fall-back change on a 48-point
/// scan of 0.02 m ≤ Δx < √(4l² - Δz²), bisected to 1e-9 m.
pub fn cgw_curve_of_capture_as(
    w: &CompassGait,
    reading: CaptureReading,
    e_prev: f64,
    dz: f64,
) -> Result<f64, EnergyError> {
    check(e_prev, 1.0, dz)?;
    let search = BoundarySearch {
        dx_min: 0.02,
        dx_max: dx_max(w, dz),
        scan_points: 48,
        tol_m: 1e-9,
    };
    let fate = |dx: f64| capture_outcome_as(w, reading, e_prev, dx, dz).ok();
    capture_boundary(&search, fate)?.ok_or(EnergyError::NoRoot {
        curve: Curve::Capture,
        e_minus: e_prev,
        dz,
        dx_max: search.dx_max,
    })
}

/// The longest reachable step with the hip above both feet, scanned over.
fn dx_max(w: &CompassGait, dz: f64) -> f64 {
    let l = w.params.leg_length();
    (4.0 * l * l - dz * dz).max(0.0).sqrt() * 0.999
}

/// The curve of capture (6.3): the Δx between walking on (shorter) and falling back (longer),
/// found as the first walk-on → fall-back change on a 48-point scan of 0.02 m ≤ Δx < √(4l² - Δz²)
/// and bisected to 1e-9 m.
pub fn cgw_curve_of_capture(w: &CompassGait, e_prev: f64, dz: f64) -> Result<f64, EnergyError> {
    cgw_curve_of_capture_as(w, CaptureReading::ORIGINAL, e_prev, dz)
}

/// Sample the curve of capture on an `n_e` × `n_dz` grid of (E_[n-1], Δz) (endpoints
/// included), skipping points without a root. Returns (E_[n-1], Δz, Δx), ready for
/// [`crate::energy::Regression::fit`].
pub fn sample_cgw_curve(
    w: &CompassGait,
    e_range: (f64, f64),
    dz_range: (f64, f64),
    n_e: usize,
    n_dz: usize,
) -> Vec<[f64; 3]> {
    let at = |r: (f64, f64), n: usize, i: usize| {
        if n <= 1 {
            0.5 * (r.0 + r.1)
        } else {
            r.0 + (r.1 - r.0) * i as f64 / (n - 1) as f64
        }
    };
    let mut out = Vec::with_capacity(n_e * n_dz);
    for i in 0..n_e {
        let e = at(e_range, n_e, i);
        for j in 0..n_dz {
            let dz = at(dz_range, n_dz, j);
            if let Ok(dx) = cgw_curve_of_capture(w, e, dz) {
                out.push([e, dz, dx]);
            }
        }
    }
    out
}
