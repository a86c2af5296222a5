//! Setting up and solving a walker's N-step foothold plan over a terrain (thesis 4.2, 7.1), as
//! `footfall plan` and `footfall bench plan` do: the starting gait on the terrain's slope, the
//! terrain-cost cloud over the horizon, fitted by local quadratics around the iterate's footholds
//! as they move ([`foothold_problem`]), and one [`solve`] from the gait's controls.
//!
//! The errors' messages name the `footfall` options the values come from (`--steps`,
//! `--start-x`), since that is where they are shown.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::text::describe_slope;
use footfall_model::{ModelError, ModelKind, Terrain};

use crate::foothold_problem::{foothold_problem, FootholdSettings};
use crate::plan_report::{horizon_cloud, plan_report, seed_energies, PlanReport, PlanSetup};
use crate::{solve, PlanError, SlqSolution};

/// Longest horizon a plan may have.
pub const MAX_STEPS: usize = 50;

/// Why a plan could not be set up or solved. A plan that was computed, whatever its status, is
/// not an error.
#[derive(Debug, thiserror::Error)]
pub enum PlanSetupError {
    #[error("--steps must be between 1 and {MAX_STEPS}, got {0}")]
    Steps(usize),
    #[error("--start-x must be a finite number of metres, got {0}")]
    StartX(f64),
    #[error(
        "the NIP is passive: on level or uphill ground it has no period-one gait to plan from; \
         give it a terrain with a downhill `slope` > 0 (this terrain: {}), or plan the cgw or \
         five-link",
        describe_slope(*.0)
    )]
    NipNotDownhill(f64),
    #[error("finding the {} gait on {}", .kind.name(), describe_slope(*.slope))]
    Gait {
        kind: ModelKind,
        slope: f64,
        #[source]
        source: ModelError,
    },
    #[error("setting up the {steps}-step {} plan from x = {start_x} m ({span})", .kind.name())]
    Problem {
        kind: ModelKind,
        steps: usize,
        start_x: f64,
        /// What the cost cloud covers, as text.
        span: String,
        #[source]
        source: Box<PlanError>,
    },
    #[error("solving the plan")]
    Solve(#[source] Box<PlanError>),
}

/// Reject a horizon of no steps or more than [`MAX_STEPS`], and a start that is not a finite
/// position.
pub fn check_horizon(steps: usize, start_x: f64) -> Result<(), PlanSetupError> {
    if steps == 0 || steps > MAX_STEPS {
        return Err(PlanSetupError::Steps(steps));
    }
    if !start_x.is_finite() {
        return Err(PlanSetupError::StartX(start_x));
    }
    Ok(())
}

impl PlanSetup {
    /// Find the starting gait of `kind` on the terrain's slope, derive the cost cloud over the
    /// horizon and set up the `steps`-step problem from the stance foot at `start_x`.
    pub fn new(
        kind: ModelKind,
        terrain: Terrain,
        steps: usize,
        start_x: f64,
        method: JacobianMethod,
    ) -> Result<PlanSetup, PlanSetupError> {
        check_horizon(steps, start_x)?;
        if kind == ModelKind::Nip && terrain.slope <= 0.0 {
            return Err(PlanSetupError::NipNotDownhill(terrain.slope));
        }
        let settings = Settings::default();
        let (walker, gait) = starting_gait(kind, terrain.slope, &settings).map_err(|source| {
            PlanSetupError::Gait {
                kind,
                slope: terrain.slope,
                source,
            }
        })?;
        let walker = walker.on(terrain.clone());
        let cloud = horizon_cloud(&terrain, &gait, steps, start_x);
        let ws = FootholdSettings::for_model(kind, steps, start_x);
        let problem = foothold_problem(walker, &gait, &cloud, &ws, method).map_err(|source| {
            let span = match (cloud.points.first(), cloud.points.last()) {
                (Some(a), Some(b)) => format!("the terrain cost covers x = {} .. {} m", a[0], b[0]),
                _ => "the terrain has no cost points near the walk".to_string(),
            };
            PlanSetupError::Problem {
                kind,
                steps,
                start_x,
                span,
                source: Box::new(source),
            }
        })?;
        Ok(PlanSetup {
            kind,
            terrain,
            gait,
            cloud,
            problem,
            method,
        })
    }

    /// Solve the problem from its seed.
    pub fn solve(&mut self) -> Result<SlqSolution, PlanSetupError> {
        let p = &mut self.problem;
        solve(&mut p.model, &p.cost, &p.x0, &p.seed, &p.options)
            .map_err(|e| PlanSetupError::Solve(Box::new(e)))
    }

    /// Solve from the seed and report the plan beside the seed's energies; `terrain_file` only
    /// labels the report.
    pub fn solve_report(&mut self, terrain_file: &str) -> Result<PlanReport, PlanSetupError> {
        let seed_energy_j = seed_energies(&mut self.problem);
        let plan = self.solve()?;
        Ok(plan_report(self, &plan, seed_energy_j, terrain_file))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_checked() {
        assert!(matches!(
            check_horizon(0, 0.0),
            Err(PlanSetupError::Steps(0))
        ));
        assert!(matches!(
            check_horizon(51, 0.0),
            Err(PlanSetupError::Steps(51))
        ));
        assert!(check_horizon(MAX_STEPS, -1.5).is_ok());
        let e = check_horizon(4, f64::NAN).unwrap_err().to_string();
        assert!(e.contains("--start-x"), "{e}");
        let e = PlanSetup::new(
            ModelKind::Cgw,
            Terrain::flat(),
            0,
            0.0,
            JacobianMethod::Analytic,
        );
        assert!(matches!(e, Err(PlanSetupError::Steps(0))));
    }

    #[test]
    fn the_nip_on_flat_ground_is_a_clear_error() {
        let e = PlanSetup::new(
            ModelKind::Nip,
            Terrain::flat(),
            4,
            0.0,
            JacobianMethod::Analytic,
        )
        .err()
        .unwrap();
        assert!(matches!(e, PlanSetupError::NipNotDownhill(s) if s == 0.0));
        let msg = e.to_string();
        assert!(msg.contains("NIP") && msg.contains("flat ground"), "{msg}");
    }

    #[test]
    fn a_cgw_plan_on_flat_ground_is_set_up_solved_and_reported() {
        let mut s = PlanSetup::new(
            ModelKind::Cgw,
            Terrain::flat(),
            3,
            0.0,
            JacobianMethod::Analytic,
        )
        .unwrap();
        assert_eq!(s.problem.seed.len(), 3);
        let r = s.solve_report("flat").unwrap();
        assert_eq!((r.steps, r.terrain_file.as_str()), (3, "flat"));
        assert_eq!(r.footholds_x.len(), 3);
        assert_eq!(r.seed_energy_j.len(), 3);
        assert!(r.cost_per_iteration.first().is_some_and(|c| *c >= r.cost));
    }
}
