//! A walker's N-step foothold problem (thesis 4.2, 7.1): start from a period-one gait, hand the
//! solver the terrain-cost cloud to fit its local polynomials around the iterate's footholds, and
//! set up the cost that tracks the gait, pushes footholds off costly terrain, and weights the
//! last step heavily so that the walker regains its gait (4.2.1).

use std::sync::Arc;

use footfall_model::gait::Gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{AnyWalker, ModelKind, Walker};
use nalgebra::DVector;

use crate::problem::{Cost, FootholdCost, PoincareModel, Weights};
use crate::slq::{Bounds, SlqOptions};
use crate::terrain_cost::{fit_free, CostCloud, CostError, FitParams, IterateFit};
use crate::PlanError;

/// Everything that defines a walker's plan, besides the walker and its gait.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FootholdSettings {
    pub steps: usize,
    /// The stance foot at the start, m.
    pub start_x: f64,
    pub weights: Weights,
    pub bounds: Bounds,
    pub fit: FitParams,
    /// How SLQ's rollouts and linearizations evaluate P ([`slq_poincare`]).
    pub integrator: Settings,
}

/// The relative tolerance of the 5-link's SLQ rollouts and linearizations. At the default
/// 1e-9 a 5-link step takes about 200 integrator steps, most of them for its stiff knee loops;
/// at 1e-7 about 80, and an SLQ iteration 2.3x less time, with the same iterations and footholds
/// within 1e-7 m of the 1e-9 plan (`planner/tests/slq_tolerance.rs`). That brings the cold
/// 10-step plan under one step period and the warm replans inside their real-time deadline
/// (BENCHMARKS.md, stop 36). The MPC predicts the touchdown under way at the same tolerance
/// (so that a touchdown where the plan said is its x* bit for bit); the simulated robot, the
/// seed's and the plan's walk checks keep the default.
pub const FIVE_LINK_SLQ_RTOL: f64 = 1e-7;

/// The integrator settings of SLQ's evaluations of P for `kind` ([`FIVE_LINK_SLQ_RTOL`]; the
/// CGW and the NIP keep the default).
pub fn slq_poincare(kind: ModelKind) -> Settings {
    default_but_five_link_at(kind, FIVE_LINK_SLQ_RTOL)
}

/// The default integrator settings, for the 5-link at relative tolerance `rtol`.
pub(crate) fn default_but_five_link_at(kind: ModelKind, rtol: f64) -> Settings {
    let s = Settings::default();
    match kind {
        ModelKind::FiveLink => Settings {
            tol: s.tol.with_rtol(rtol),
            ..s
        },
        ModelKind::Cgw | ModelKind::Nip => s,
    }
}

impl FootholdSettings {
    /// Defaults per model: what is tracked, how heavily, and the control bounds.
    /// The settings the MPC plans with (`Mpc::replan` and the planner node's plan bounds):
    /// [`FootholdSettings::for_model`]'s, with the CGW's gain bounds raised to the seeder's
    /// stiffest candidates (kp [`crate::seed::CGW_STIFF_SWING_KP`], kd a tenth of it), so that
    /// SLQ does not clamp a seed the seeder rolled out into another, softer swing. A plan seeded
    /// with the gait (`footfall plan`) keeps the model's bounds.
    pub fn for_mpc(kind: ModelKind, steps: usize, start_x: f64) -> FootholdSettings {
        let mut s = Self::for_model(kind, steps, start_x);
        if kind == ModelKind::Cgw {
            let kp = crate::seed::CGW_STIFF_SWING_KP;
            for (i, v) in [(2, kp), (3, kp), (4, 0.1 * kp), (5, 0.1 * kp)] {
                s.bounds.upper[i] = s.bounds.upper[i].max(v);
            }
        }
        s
    }

    pub fn for_model(kind: ModelKind, steps: usize, start_x: f64) -> FootholdSettings {
        let v = |s: &[f64]| DVector::from_column_slice(s);
        let (weights, bounds) = match kind {
            // x = [x_stance, step, θ̇1, θ̇2], u = [u_I1, u_I2, kp1, kp2, kd1, kd2]
            ModelKind::Cgw => (
                Weights {
                    q: v(&[0.0, 0.1, 0.01, 0.01]),
                    r: v(&[1e-2, 1e-2, 1e-3, 1e-3, 1e-3, 1e-3]),
                    q_final: v(&[0.0, 1e3, 1e2, 1e2]),
                    terrain: 10.0,
                },
                Bounds {
                    lower: v(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                    upper: v(&[5.0, 10.0, 100.0, 100.0, 20.0, 20.0]),
                },
            ),
            // x = [x_stance, step, knee_st, knee_sw, torso, θ̇1..5], u = [Kp3, Kp4, Kd3, Kd4, l_step, l_swing]
            ModelKind::FiveLink => (
                Weights {
                    q: v(&[0.0, 1.0, 0.1, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.01]),
                    r: v(&[1e-4, 1e-4, 1e-3, 1e-3, 1.0, 1.0]),
                    q_final: v(&[0.0, 1e3, 10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0]),
                    terrain: 1.0,
                },
                Bounds {
                    lower: v(&[0.0, 0.0, 0.0, 0.0, 0.1, 0.85]),
                    upper: v(&[200.0, 200.0, 30.0, 30.0, 0.6, 0.99]),
                },
            ),
            // x = [x_stance, step, θ̇1], u = [next_step]
            ModelKind::Nip => (
                Weights {
                    q: v(&[0.0, 1.0, 0.1]),
                    r: v(&[1.0]),
                    q_final: v(&[0.0, 1e3, 1e2]),
                    terrain: 1.0,
                },
                Bounds {
                    lower: v(&[0.05]),
                    upper: v(&[1.2]),
                },
            ),
        };
        // The terrain polynomials are fitted around the iterate's footholds with any curvature
        // (`fit_free`); `eps` only matters to the convex `fit_local`.
        let fit = FitParams::default();
        FootholdSettings {
            steps,
            start_x,
            weights,
            bounds,
            fit,
            integrator: slq_poincare(kind),
        }
    }
}

/// The pieces `slq::solve` takes.
pub struct FootholdProblem {
    pub model: PoincareModel<AnyWalker>,
    pub cost: Cost,
    pub x0: DVector<f64>,
    /// The seed: the gait's controls at every step.
    pub seed: Vec<DVector<f64>>,
    pub options: SlqOptions,
    /// The gait's nominal footholds (`cost.terrain` holds the fits around them; the solver
    /// refits around its iterate's footholds through `cost.terrain_fit`).
    pub nominal_footholds: Vec<f64>,
}

/// Set up the plan of `walker` from its `gait`, over the cost cloud of its terrain.
pub fn foothold_problem(
    walker: AnyWalker,
    gait: &Gait,
    cloud: &CostCloud,
    settings: &FootholdSettings,
    method: JacobianMethod,
) -> Result<FootholdProblem, PlanError> {
    let n = settings.steps;
    if n == 0 {
        return Err(PlanError::Input("a plan needs at least one step".into()));
    }
    if !settings.start_x.is_finite() {
        return Err(PlanError::Input("the start position is not finite".into()));
    }
    let nx = walker.nx();
    let mut x0 = DVector::from_column_slice(&gait.x);
    x0[0] = settings.start_x;
    let step = gait.step_length_m;
    let nominal_footholds: Vec<f64> = (1..=n)
        .map(|i| settings.start_x + (i + 1) as f64 * step)
        .collect();
    let half_window = settings.fit.window_fraction * step.abs();
    let mut terrain = Vec::with_capacity(n);
    for &f in &nominal_footholds {
        // beyond the known terrain cost there is nothing to push the foothold with
        match fit_free(cloud, f, half_window, settings.fit.min_points) {
            Ok(m) => terrain.push(Some(FootholdCost {
                center: m.poly.center,
                c: m.poly.c,
            })),
            Err(CostError::TooFewPoints { .. }) => terrain.push(None),
            Err(e) => return Err(e.into()),
        }
    }
    let x_des = (0..=n)
        .map(|i| {
            let mut x = DVector::from_column_slice(&gait.x);
            x[0] = settings.start_x + i as f64 * step;
            x
        })
        .collect();
    let u = DVector::from_column_slice(&gait.u);
    let mut foothold = DVector::zeros(nx);
    foothold[0] = 1.0;
    foothold[1] = 1.0;
    let cost = Cost {
        weights: settings.weights.clone(),
        x_des,
        u_des: vec![u.clone(); n],
        foothold,
        terrain,
        terrain_fit: Some(IterateFit {
            cloud: Arc::new(cloud.clone()),
            half_window,
            min_points: settings.fit.min_points,
        }),
    };
    let options = SlqOptions {
        bounds: Some(settings.bounds.clone()),
        ..SlqOptions::default()
    };
    Ok(FootholdProblem {
        model: PoincareModel::new(walker, settings.integrator, method),
        cost,
        x0,
        seed: vec![u; n],
        options,
        nominal_footholds,
    })
}

/// Step-length limits as section constraints (App. A.1) for walkers whose step is a state, not
/// a control (the CGW): step ≤ max, or step ≥ min, on x_1..N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepLength {
    AtMost(f64),
    AtLeast(f64),
}

impl crate::slq::SectionConstraint for StepLength {
    fn eval(&self, _n: usize, x: &DVector<f64>) -> Option<(f64, DVector<f64>)> {
        let mut dg = DVector::zeros(x.len());
        match *self {
            StepLength::AtMost(max) => {
                dg[1] = 1.0;
                Some((x[1] - max, dg))
            }
            StepLength::AtLeast(min) => {
                dg[1] = -1.0;
                Some((min - x[1], dg))
            }
        }
    }
}
