//! What `footfall gait` and `footfall step` report: a model's starting gait with its fixed point,
//! link angles and stability (thesis 3.3), and one evaluation of the Poincaré map P with its
//! Jacobians A, B and the energies around the impact (B.9-B.15). Plain data, ready to print.

use nalgebra::DMatrix;
use serde::Serialize;

use crate::gait::{starting_gait, Gait};
use crate::models::direction_angle;
use crate::poincare::{step, JacobianMethod, Settings, StepData};
use crate::text::{describe_slope, name_values};
use crate::{AnyWalker, ModelError, ModelKind, Walker};

/// Names of the links of a model's chain, stance foot first.
pub fn link_names(kind: ModelKind, n: usize) -> Vec<String> {
    let known: &[&str] = match kind {
        ModelKind::Nip | ModelKind::Cgw => &["stance leg", "swing leg"],
        ModelKind::FiveLink => &[
            "stance calf",
            "stance thigh",
            "torso",
            "swing thigh",
            "swing calf",
        ],
    };
    (0..n)
        .map(|i| match known.get(i) {
            Some(name) => format!("link {} ({name})", i + 1),
            None => format!("link {}", i + 1),
        })
        .collect()
}

/// An angle wrapped to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut w = a.rem_euclid(tau); // [0, 2π)
    if w > std::f64::consts::PI {
        w -= tau;
    }
    w
}

/// Rows of a matrix as nested vectors (row-major), for JSON.
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// A starting gait, its fixed point and stability. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct GaitReport {
    pub model: &'static str,
    pub slope_rad: f64,
    pub section_names: Vec<&'static str>,
    /// The pre-impact fixed point x, stance foot at x = 0.
    pub section: Vec<f64>,
    pub link_names: Vec<String>,
    /// Absolute link angles from the vertical at the pre-impact state, wrapped to (-π, π].
    pub absolute_angles_rad: Vec<f64>,
    /// Absolute leg angles from the vertical at the pre-impact state: the line from each foot to
    /// the hip, [stance, swing] (φ = 0 up, positive leaning back).
    pub leg_angles_rad: [f64; 2],
    /// Eigenvalues of A without the translation coordinate, as [re, im].
    pub eigenvalues: Vec<[f64; 2]>,
    pub eigenvalue_magnitudes: Vec<f64>,
    pub spectral_radius: f64,
    pub stable: bool,
    pub period_s: f64,
    pub step_length_m: f64,
    pub speed_mps: f64,
    pub control_names: Vec<&'static str>,
    pub controls: Vec<f64>,
    /// Newton's final periodicity residual (max-norm) and its iterations.
    pub residual: f64,
    pub iterations: usize,
}

/// The report of `walker`'s `gait` (of model `kind` on `slope`): one step at the gait rebuilds
/// the full pre-impact state D⁻¹(x) the link and leg angles are read from.
pub fn gait_report<W: Walker>(
    kind: ModelKind,
    slope: f64,
    walker: &W,
    gait: &Gait,
    settings: &Settings,
) -> Result<GaitReport, ModelError> {
    let mut data = StepData::new(walker);
    step(walker, &mut data, &gait.x, &gait.u, None, settings)?;
    let q = data.q_minus;
    let absolute_angles_rad: Vec<f64> = q.phi[..q.n].iter().map(|&a| wrap_angle(a)).collect();
    let ch = walker.chain();
    let hip = ch.joint(q.base, &q.phi[..q.n], walker.hip_joint());
    let swing_foot = ch.end_effector(q.base, &q.phi[..q.n]);
    let leg = |foot: [f64; 2]| direction_angle([hip[0] - foot[0], hip[1] - foot[1]]);
    Ok(GaitReport {
        model: kind.name(),
        slope_rad: slope,
        section_names: walker.state_names().to_vec(),
        section: gait.x.clone(),
        link_names: link_names(kind, q.n),
        absolute_angles_rad,
        leg_angles_rad: [leg(q.base), leg(swing_foot)],
        eigenvalues: gait.eigenvalues.iter().map(|e| [e.re, e.im]).collect(),
        eigenvalue_magnitudes: gait.eigenvalues.iter().map(|e| e.norm()).collect(),
        spectral_radius: gait.spectral_radius(),
        stable: gait.is_stable(),
        period_s: gait.period_s,
        step_length_m: gait.step_length_m,
        speed_mps: gait.speed_mps,
        control_names: walker.control_names().to_vec(),
        controls: gait.u.clone(),
        residual: gait.residual,
        iterations: gait.iterations,
    })
}

/// Integrator statistics of a step's nominal rollout.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StepStats {
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub rhs_evals: usize,
}

/// One step of P from x under u. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct StepReport {
    pub model: &'static str,
    pub slope_rad: f64,
    pub method: JacobianMethod,
    pub state_names: Vec<&'static str>,
    pub control_names: Vec<&'static str>,
    pub state: Vec<f64>,
    pub control: Vec<f64>,
    /// Where state and control came from: "given" or "starting gait".
    pub state_source: &'static str,
    pub control_source: &'static str,
    pub x_next: Vec<f64>,
    pub t_c: f64,
    /// A = ∂P/∂x, row-major.
    pub a: Vec<Vec<f64>>,
    /// B = ∂P/∂u, row-major.
    pub b: Vec<Vec<f64>>,
    /// Total mechanical energy at the pre-impact state D⁻¹(x), J (potential from z = 0).
    pub energy_before_j: f64,
    /// Just after the impact and impulses, J.
    pub energy_after_impact_j: f64,
    /// At the next touchdown (the state x_next describes), J.
    pub energy_after_j: f64,
    /// Integrator statistics of the nominal rollout.
    pub stats: StepStats,
}

/// Where a step's state or controls came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Given,
    StartingGait,
}

impl Source {
    fn name(self) -> &'static str {
        match self {
            Source::Given => "given",
            Source::StartingGait => "starting gait",
        }
    }
}

/// Step `walker` (of model `kind` on `slope`) once from `x` under `u`, with the Jacobians by
/// `method`; `sources` says where x and u came from.
#[allow(clippy::too_many_arguments)]
pub fn step_report<W: Walker>(
    kind: ModelKind,
    slope: f64,
    walker: &W,
    x: Vec<f64>,
    u: Vec<f64>,
    sources: [Source; 2],
    method: JacobianMethod,
    settings: &Settings,
) -> Result<StepReport, ModelError> {
    let mut data = StepData::new(walker);
    let out = step(walker, &mut data, &x, &u, Some(method), settings)?;
    Ok(StepReport {
        model: kind.name(),
        slope_rad: slope,
        method,
        state_names: walker.state_names().to_vec(),
        control_names: walker.control_names().to_vec(),
        state_source: sources[0].name(),
        control_source: sources[1].name(),
        state: x,
        control: u,
        x_next: data.x_next.clone(),
        t_c: out.t_c,
        a: rows(&data.a),
        b: rows(&data.b),
        energy_before_j: walker.energy(&data.q_minus),
        energy_after_impact_j: walker.energy(&data.q_plus),
        energy_after_j: walker.energy(&data.q_end),
        stats: StepStats {
            accepted_steps: out.stats.accepted,
            rejected_steps: out.stats.rejected,
            rhs_evals: out.stats.rhs_evals,
        },
    })
}

/// Why [`starting_gait_report`] has no report.
#[derive(Debug, thiserror::Error)]
pub enum GaitReportError {
    #[error("finding the {} gait on {}", .kind.name(), describe_slope(*.slope))]
    NoGait {
        kind: ModelKind,
        slope: f64,
        #[source]
        source: ModelError,
    },
    #[error("stepping at the gait")]
    Step(#[source] ModelError),
}

/// The starting gait of `kind` on `slope` and its report, as `footfall gait` shows it.
pub fn starting_gait_report(kind: ModelKind, slope: f64) -> Result<GaitReport, GaitReportError> {
    starting_gait_report_of(kind, slope, &crate::actuator::FiveLinkSpec::default())
}

/// [`starting_gait_report`] with the 5-link built as `spec` says.
pub fn starting_gait_report_of(
    kind: ModelKind,
    slope: f64,
    spec: &crate::actuator::FiveLinkSpec,
) -> Result<GaitReport, GaitReportError> {
    let settings = Settings::default();
    let (walker, gait) =
        crate::gait::starting_gait_of(kind, slope, &settings, spec).map_err(|source| {
            GaitReportError::NoGait {
                kind,
                slope,
                source,
            }
        })?;
    gait_report(kind, slope, &walker, &gait, &settings).map_err(GaitReportError::Step)
}

/// Why [`step_from`] did not step. The messages name the `footfall step` options.
#[derive(Debug, thiserror::Error)]
pub enum StepFromError {
    #[error(
        "finding the {} starting gait on {} (needed because --state or --control was omitted)",
        .kind.name(),
        describe_slope(*.slope)
    )]
    NoGait {
        kind: ModelKind,
        slope: f64,
        #[source]
        source: ModelError,
    },
    /// `what` names the model, the state and the controls.
    #[error("{what}")]
    Step {
        what: String,
        #[source]
        source: ModelError,
    },
}

/// One step of `kind` on `slope` as `footfall step` takes it: from `state` under `control`,
/// each the starting gait's when `None`. The starting gait is sought in any case (the CGW's hip
/// PD acts about its swing trajectory); without one, `bare` (the model on the same terrain)
/// steps the given values, and for the CGW a note says what that means for its gains.
pub fn step_from(
    kind: ModelKind,
    slope: f64,
    bare: AnyWalker,
    state: Option<Vec<f64>>,
    control: Option<Vec<f64>>,
    method: JacobianMethod,
) -> Result<(StepReport, Option<String>), StepFromError> {
    let settings = Settings::default();
    let sources = [&state, &control].map(|v| match v {
        Some(_) => Source::Given,
        None => Source::StartingGait,
    });
    let mut note = None;
    let (walker, x, u) = match (starting_gait(kind, slope, &settings), state, control) {
        (Ok((w, g)), s, c) => (w, s.unwrap_or(g.x), c.unwrap_or(g.u)),
        (Err(e), Some(s), Some(c)) => {
            if kind == ModelKind::Cgw {
                note = Some(format!(
                    "no starting gait on {} ({e}); the hip PD has no reference trajectory and its torque is zero \
                     whatever the gains; the library's analytic A, B still differentiate the gains, so with \
                     nonzero gains prefer --method central",
                    describe_slope(slope)
                ));
            }
            (bare, s, c)
        }
        (Err(source), _, _) => {
            return Err(StepFromError::NoGait {
                kind,
                slope,
                source,
            })
        }
    };
    let what = format!(
        "stepping {} from {} under {}",
        kind.name(),
        name_values(walker.state_names(), &x),
        name_values(walker.control_names(), &u)
    );
    let report = step_report(kind, slope, &walker, x, u, sources, method, &settings)
        .map_err(|source| StepFromError::Step { what, source })?;
    Ok((report, note))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_angles_to_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-0.3) + 0.3).abs() < 1e-15);
        assert!((wrap_angle(0.3 + 4.0 * PI) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn names_and_rows() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, -2.5, 0.0, 1e-9]);
        assert_eq!(rows(&m), vec![vec![1.0, -2.5], vec![0.0, 1e-9]]);
        assert_eq!(
            link_names(ModelKind::Cgw, 2),
            vec!["link 1 (stance leg)", "link 2 (swing leg)"]
        );
        assert_eq!(link_names(ModelKind::FiveLink, 5).len(), 5);
    }

    #[test]
    fn the_starting_gait_is_reported_or_its_absence_explained() {
        let r = starting_gait_report(ModelKind::Cgw, 3f64.to_radians()).unwrap();
        assert!(r.period_s > 0.0 && !r.eigenvalues.is_empty(), "{r:?}");
        let e = starting_gait_report(ModelKind::Nip, 0.0).unwrap_err();
        assert!(matches!(e, GaitReportError::NoGait { .. }), "{e}");
        assert!(e.to_string().contains("nip gait on flat ground"), "{e}");
    }

    #[test]
    fn steps_from_the_starting_gait_or_from_what_is_given() {
        use crate::Terrain;
        let slope = 3f64.to_radians();
        let bare = || AnyWalker::new(ModelKind::Cgw, Terrain::sloped(slope)).unwrap();
        let m = JacobianMethod::Analytic;
        let (r, note) = step_from(ModelKind::Cgw, slope, bare(), None, None, m).unwrap();
        assert_eq!(
            (r.state_source, r.control_source),
            ("starting gait", "starting gait")
        );
        assert!(note.is_none() && r.t_c > 0.0);
        let x = vec![0.0, 2.5, -1.0, 1.0];
        let e = step_from(
            ModelKind::Cgw,
            slope,
            bare(),
            Some(x),
            Some(vec![0.0; 6]),
            m,
        );
        let e = e.unwrap_err();
        assert!(matches!(e, StepFromError::Step { .. }), "{e}");
        assert!(e.to_string().contains("x_stance=0 step=2.5"), "{e}");
        // no NIP gait on flat ground: the defaults are missing
        let bare = AnyWalker::new(ModelKind::Nip, Terrain::flat()).unwrap();
        let e = step_from(ModelKind::Nip, 0.0, bare, None, None, m).unwrap_err();
        assert!(matches!(e, StepFromError::NoGait { .. }), "{e}");
    }
}
