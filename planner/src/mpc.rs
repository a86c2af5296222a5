//! Receding-horizon planning, once per step (thesis 6.2, Fig 6.6).
//!
//! At touchdown n the robot reports the section state it measured, x_n, and the controls it
//! executed, u_n. The plan for the steps after the next touchdown is made while the robot swings:
//!
//! 1. predict the next touchdown x_{n+1} = P(x_n, u_n) on the terrain as perceived now;
//! 2. stitch the seed: the previous plan's controls for the steps it still covers, then seed
//!    controls for the steps beyond it (the gait's, or the energy method's when it finds them);
//! 3. SLQ over N steps from x_{n+1}, within a deadline: past it the best iterate is returned;
//!    a seed that SLQ cannot improve is returned as it is. Something is always returned.
//!
//! No I/O: the planner node feeds it messages and publishes what it returns.

use std::time::Instant;

use footfall_model::gait::Gait;
use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
use footfall_model::terrain::Terrain;
use footfall_model::{AnyWalker, Walker};
use nalgebra::DVector;

use crate::slq::{self, Plan, Status};
use crate::terrain_cost::CostCloud;
use crate::walk::{walk_problem, WalkSettings};
use crate::PlanError;

/// How the horizon is planned.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSettings {
    /// Horizon N, steps.
    pub steps: usize,
    pub method: JacobianMethod,
    pub max_iterations: usize,
}

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            steps: 5,
            method: JacobianMethod::Analytic,
            max_iterations: 20,
        }
    }
}

/// One receding-horizon update.
#[derive(Debug, Clone)]
pub struct Replan {
    /// Step `i` of `plan` is executed at touchdown `first_step + i`.
    pub first_step: u64,
    /// x*_0 is the predicted pre-impact state of touchdown `first_step`.
    pub plan: Plan,
    /// How many of the seed's steps came from the previous plan.
    pub stitched_steps: usize,
    /// What the robot should know about this plan (a fallback seed, a stale map, ...).
    pub warnings: Vec<String>,
}

impl Replan {
    /// Foothold x of the touching foot at each planned touchdown (x_stance + step).
    pub fn footholds(&self) -> Vec<f64> {
        self.plan
            .x
            .iter()
            .take(self.plan.u.len())
            .map(|x| x[0] + x[1])
            .collect()
    }
}

/// The planner's state between steps: the walker, its gait and the last plan.
pub struct Mpc {
    walker: AnyWalker,
    gait: Gait,
    settings: MpcSettings,
    last: Option<(u64, Plan)>,
    data: StepData,
}

impl Mpc {
    pub fn new(walker: AnyWalker, gait: Gait, settings: MpcSettings) -> Mpc {
        let data = StepData::new(&walker);
        Mpc {
            walker,
            gait,
            settings,
            last: None,
            data,
        }
    }

    pub fn walker(&self) -> &AnyWalker {
        &self.walker
    }

    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// The last plan and the touchdown its step 0 is for.
    pub fn last(&self) -> Option<&(u64, Plan)> {
        self.last.as_ref()
    }

    /// Plan touchdowns n+1 .. n+N from touchdown n's measured state `x_n` and executed `u_n`,
    /// over the perceived `terrain` and its `cloud`.
    pub fn replan(
        &mut self,
        n: u64,
        x_n: &[f64],
        u_n: &[f64],
        terrain: Terrain,
        cloud: &CostCloud,
        deadline: Option<Instant>,
    ) -> Result<Replan, PlanError> {
        let walker = self.walker.on(terrain);
        let nu = walker.nu();
        let mut warnings = Vec::new();
        // 1. the next touchdown
        step(
            &walker,
            &mut self.data,
            x_n,
            u_n,
            None,
            &Settings::default(),
        )?;
        let x1 = DVector::from_column_slice(&self.data.x_next);
        // 2. the stitched seed
        let n_steps = self.settings.steps;
        let first = n + 1;
        let mut seed: Vec<DVector<f64>> = Vec::with_capacity(n_steps);
        if let Some((f, prev)) = &self.last {
            if *f <= first {
                let skip = (first - f) as usize;
                seed.extend(prev.u.iter().skip(skip).take(n_steps).cloned());
            }
        }
        let stitched = seed.len();
        let nominal = DVector::from_column_slice(&self.gait.u);
        seed.resize(n_steps, nominal.clone());
        // 3. SLQ from x_{n+1}
        let mut ws = WalkSettings::for_model(walker.kind(), n_steps, x1[0]);
        ws.steps = n_steps;
        let mut problem = walk_problem(walker, &self.gait, cloud, &ws, self.settings.method)?;
        problem.x0 = x1.clone();
        problem.options.max_iterations = self.settings.max_iterations;
        problem.options.deadline = deadline;
        debug_assert!(seed.iter().all(|u| u.len() == nu));
        let mut plan = slq::solve(
            &mut problem.model,
            &problem.cost,
            &problem.x0,
            &seed,
            &problem.options,
        )?;
        if matches!(plan.status, Status::Infeasible(_)) && stitched > 0 {
            warnings.push(format!(
                "the stitched seed does not walk ({}); reseeded with the gait",
                status_text(&plan.status)
            ));
            let gait_seed = vec![nominal; n_steps];
            plan = slq::solve(
                &mut problem.model,
                &problem.cost,
                &problem.x0,
                &gait_seed,
                &problem.options,
            )?;
        }
        if let Status::Infeasible(why) = &plan.status {
            warnings.push(format!("no feasible plan: {why}"));
        }
        self.last = Some((first, plan.clone()));
        Ok(Replan {
            first_step: first,
            plan,
            stitched_steps: stitched,
            warnings,
        })
    }
}

/// A short name of a solve's outcome, for messages.
pub fn status_text(s: &Status) -> String {
    match s {
        Status::Converged => "converged".into(),
        Status::MaxIterations => "max_iterations".into(),
        Status::LineSearchFailed => "line_search_failed".into(),
        Status::Deadline => "deadline".into(),
        Status::Infeasible(why) => format!("infeasible: {why}"),
    }
}
