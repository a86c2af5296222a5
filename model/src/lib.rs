//! Planar hybrid walking models and their once-per-step Poincaré map.
//!
//! This crate is the physics under footfall (thesis Ch. 3, 4.1 and App. B):
//!
//! - [`chain`]: planar open-chain dynamics from DH parameters and mass properties, pinned at the
//!   stance foot: M(Θ), C(Θ, Θ̇), g(Θ), viscous friction F_v (3.4), (3.5), 7.3.2; kinematics,
//!   energy and angular momentum (3.8).
//! - [`terrain`]: terrain profiles from TOML, their height and the touchdown guard φ (4.8).
//! - [`terrain_cost`]: the terrain-cost point cloud given by a terrain file or derived from its
//!   profile (4.2, 7.3.2), which perception, the planner and the report share.
//! - [`camera`]: the planar range camera's geometry and its exact ray cast against a terrain
//!   (1.1, 7.3.1), which the simulated robot and perception share.
//! - [`integrate`]: an adaptive Dormand–Prince 5(4) integrator with dense output and event
//!   location, carrying forward sensitivities (B.9)-(B.11) with the state.
//! - [`models`]: the nonlinear inverted pendulum (Table 3.1), the compass gait walker (Table 3.2,
//!   Fig 7.1) and the 5-link biped (Table 7.2), with their impact maps (3.6)-(3.12), (4.1),
//!   sections D / D⁻¹ (4.5) and continuous controllers parameterized by u (4.2), (4.3).
//! - [`poincare`]: the map P (4.7) and its Jacobians A = ∂P/∂x, B = ∂P/∂u, either analytic from
//!   one forward integration of the sensitivities plus the impact-time gradient (B.12)-(B.15), or
//!   by forward / central differences for comparison.
//! - [`course`]: random courses within a model's declared obstacle envelope, for the campaign.
//! - [`gait`]: Newton's method on P for period-one gaits and their eigenvalues.
//! - [`figure`]: a walker's pose as a stick figure (link segments in the world), for the plots.
//! - [`text`]: numbers, slopes and the walkers' named coordinates (with their units) as text.
//!
//! The crate does no I/O and starts no threads: every function is a deterministic function of
//! its inputs (the camera's range noise draws from an RNG the caller passes in). Models are immutable; the scratch buffers of an evaluation live in a separate
//! [`poincare::StepData`] that is allocated once (the Model/Data split of Pinocchio and
//! Crocoddyl), so evaluating P allocates nothing once warmed up.

// Index loops read like the equations they implement (Σ_c μ_bc …); keep them.
#![allow(clippy::needless_range_loop)]

pub mod actuator;
pub mod ad;
pub mod alloc_count;
pub mod camera;
pub mod chain;
pub mod course;
pub mod feedback;
pub mod figure;
pub mod gait;
pub mod integrate;
pub mod jacobian_accuracy;
pub mod linalg;
pub mod models;
pub mod poincare;
pub mod report;
pub mod terrain;
pub mod terrain_cost;
pub mod text;

pub use chain::{Chain, DhLink};
pub use models::{AnyWalker, FullState, ModelKind, PositionLoop, PositionLoops, Walker};
pub use poincare::{JacobianMethod, StepData, StepOutcome};
pub use terrain::Terrain;

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.81;

/// The most links a chain may have. The once-per-step maps work on stack arrays of this size so
/// that they allocate nothing.
pub const MAX_LINKS: usize = 8;

/// Why a walker did not complete its step. Falls are outcomes of the physics, not bugs: they are
/// reported as data so that a planner can back away from them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Fall {
    /// The hip went below the ground.
    HipBelowGround { t: f64 },
    /// The swing foot never met the ground within the time limit (it fell backwards, or
    /// stalled).
    NoTouchdown { t_max: f64 },
    /// The swing foot dropped into a gap below the height of its lips.
    FootInGap { x: f64 },
    /// The hip's forward speed dropped below a planning margin (a walker that barely makes it
    /// over its stance foot: a step a real robot does not complete reliably). Only a walker with
    /// planning margins reports it; the physics never does.
    Stalled { t: f64, speed: f64 },
    /// The swing foot met the ground ahead of the stance foot without a clean touchdown: it came
    /// down slower than a planning margin, or it was under the ground (from a scuff) and rising
    /// or coming down slowly: a grazing contact whose place a millimetre moves by decimetres.
    /// Only a walker with planning margins reports it.
    Grazing { x: f64, descent: f64 },
    /// The swing foot met the ground (or went under it) less than a planning margin further
    /// ahead of the stance foot than the shortest step that counts: a touchdown that a
    /// millimetre turns into none. Only a walker with planning margins reports it.
    ShortStep { x: f64, step: f64 },
    /// The swing foot met the ground (or went under it) within a planning margin of a vertical
    /// face (a step's edge), where a centimetre of the map decides on which side it lands. Only
    /// a walker with planning margins reports it.
    AtFace { x: f64, face: f64 },
    /// The physics could not be integrated on (its step size underflowed under the held force):
    /// a walker driven so hard it left any state a robot can be in. The simulated robot's
    /// world reports it; the model's step never does.
    Diverged { t: f64 },
}

impl std::fmt::Display for Fall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fall::HipBelowGround { t } => {
                write!(f, "the hip went below the ground at t = {t:.3} s")
            }
            Fall::NoTouchdown { t_max } => {
                write!(
                    f,
                    "no touchdown within {t_max:.2} s (the walker fell back or stalled)"
                )
            }
            Fall::FootInGap { x } => write!(f, "the swing foot fell into a gap at x = {x:.3} m"),
            Fall::Stalled { t, speed } => write!(
                f,
                "the hip slowed to {speed:.3} m/s at t = {t:.3} s, below the planning margin"
            ),
            Fall::ShortStep { x, step } => write!(
                f,
                "the swing foot met the ground at x = {x:.3} m, {step:.3} m ahead of the stance \
                 foot: within the planning margin of the shortest step"
            ),
            Fall::Diverged { t } => write!(
                f,
                "the physics diverged at t = {t:.3} s (the integrator's step size underflowed)"
            ),
            Fall::AtFace { x, face } => write!(
                f,
                "the swing foot met the ground at x = {x:.3} m, within the planning margin of \
                 the vertical face at {face:.3} m"
            ),
            Fall::Grazing { x, descent } => write!(
                f,
                "the swing foot met the ground at x = {x:.3} m descending at {descent:.3} m/s, \
                 below the planning margin"
            ),
        }
    }
}

/// Everything that can go wrong in this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("the walker fell: {0}")]
    Fell(Fall),
    #[error("non-finite {what}: {name} = {value}")]
    NonFinite {
        what: &'static str,
        name: String,
        value: f64,
    },
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("bad DH data for link {link}: {reason}")]
    BadDh { link: usize, reason: String },
    #[error("infeasible section state: {0}")]
    Infeasible(String),
    #[error("the integrator failed: {0}")]
    Integrator(#[from] integrate::IntegrateError),
    #[error("no period-one gait found: {0}")]
    NoGait(String),
    #[error(transparent)]
    Terrain(#[from] terrain::TerrainError),
    #[error("no course envelope for the {0} model (it has no controller to walk a course)")]
    NoEnvelope(&'static str),
}

/// Reject non-finite entries of a vector that came from outside, naming the offending entry.
pub fn check_finite(what: &'static str, names: &[&str], v: &[f64]) -> Result<(), ModelError> {
    for (i, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            let name = names
                .get(i)
                .map_or_else(|| format!("[{i}]"), |n| (*n).to_string());
            return Err(ModelError::NonFinite { what, name, value });
        }
    }
    Ok(())
}
