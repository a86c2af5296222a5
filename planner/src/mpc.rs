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

use crate::foothold_problem::{foothold_problem, FootholdSettings};
use crate::seed::{seed_horizon, SeedError, SeedSettings};
use crate::slq::{self, SlqSolution, Status};
use crate::terrain_cost::CostCloud;
use crate::PlanError;

/// How the horizon is planned.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSettings {
    /// Horizon N, steps.
    pub steps: usize,
    pub method: JacobianMethod,
    pub max_iterations: usize,
    /// Gaps are planned as this much wider on each side, m: footholds keep clear of the lips by
    /// more than the robot's execution error.
    pub gap_margin_m: f64,
}

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            steps: 5,
            method: JacobianMethod::Analytic,
            max_iterations: 20,
            gap_margin_m: 0.05,
        }
    }
}

/// One receding-horizon update.
#[derive(Debug, Clone)]
pub struct Replan {
    /// Step `i` of `plan` is executed at touchdown `first_step + i`.
    pub first_step: u64,
    /// x*_0 is the predicted pre-impact state of touchdown `first_step`.
    pub plan: SlqSolution,
    /// How many of the seed's steps came from the previous plan.
    pub stitched_steps: usize,
    /// What the robot should know about this plan (a fallback seed, a stale map, ...).
    pub warnings: Vec<String>,
    /// `None` for a new plan starting at the next touchdown. Otherwise why not: `plan` is the
    /// previous plan kept (the robot continues it), or it has no steps at all (no plan walks in
    /// the planner's model: the robot stops rather than execute a seed that falls).
    pub continued_reason: Option<String>,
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
    last: Option<(u64, SlqSolution)>,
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
    pub fn last(&self) -> Option<&(u64, SlqSolution)> {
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
        // the step under way is predicted by the physics; the plan keeps the planning margins
        let physical = self.walker.with_planning_margins(false).on(terrain.clone());
        let walker = self
            .walker
            .with_planning_margins(true)
            .on(widen_gaps(terrain, self.settings.gap_margin_m));
        let nu = walker.nu();
        let mut warnings = Vec::new();
        // 1. the next touchdown, on the terrain as it is
        step(
            &physical,
            &mut self.data,
            x_n,
            u_n,
            None,
            &Settings::default(),
        )?;
        let x1 = DVector::from_column_slice(&self.data.x_next);
        // 2. the stitched seed: the previous plan's remaining controls, then the energy method
        //    (6.2) for the steps beyond it, over the terrain as perceived now
        let n_steps = self.settings.steps;
        let first = n + 1;
        let mut prefix: Vec<Vec<f64>> = Vec::new();
        if let Some((f, prev)) = &self.last {
            if *f <= first && !matches!(prev.status, Status::Infeasible(_)) {
                let skip = (first - f) as usize;
                prefix.extend(
                    prev.u
                        .iter()
                        .skip(skip)
                        .take(n_steps.saturating_sub(1))
                        .map(|u| u.as_slice().to_vec()),
                );
            }
        }
        let nominal = DVector::from_column_slice(&self.gait.u);
        let ss = SeedSettings::for_gait(&walker, &self.gait);
        let x1s = x1.as_slice().to_vec();
        // how many of the previous plan's remaining steps still walk on the terrain seen now
        let mut prefix_walks = prefix.len();
        let (seed, stitched) = match seed_horizon(&walker, &x1s, &prefix, n_steps, &ss) {
            Ok(s) => (s.controls(), prefix.len()),
            Err(e) => {
                if let SeedError::PrefixFalls { step, .. } = &e {
                    prefix_walks = *step;
                }
                let fresh = if prefix.is_empty() {
                    Err(e)
                } else {
                    warnings.push(format!(
                        "the previous plan does not walk on the terrain seen now ({e}); reseeded"
                    ));
                    seed_horizon(&walker, &x1s, &[], n_steps, &ss)
                };
                match fresh {
                    Ok(s) => (s.controls(), 0),
                    Err(e) => {
                        warnings.push(format!("no energy-method seed ({e}); seeded with the gait"));
                        (vec![nominal.clone(); n_steps], 0)
                    }
                }
            }
        };
        // 3. SLQ from x_{n+1}
        let mut ws = FootholdSettings::for_model(walker.kind(), n_steps, x1[0]);
        ws.steps = n_steps;
        let gaps = walker.terrain().gaps.clone();
        let mut problem = foothold_problem(walker, &self.gait, cloud, &ws, self.settings.method)?;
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
        // the step after the horizon is not rolled out: a last foothold just past a gap would
        // drop that swing into it, too late to replan (the seeder keeps its footholds clear)
        if !matches!(plan.status, Status::Infeasible(_)) {
            if let Some(why) = swing_over_gap(&plan.x, &gaps, ss.swing_margin) {
                plan.status = Status::Infeasible(why);
            }
        }
        if let Status::Infeasible(why) = &plan.status {
            // keep the last plan that walked: the robot goes on with its remaining steps, and
            // the next touchdown gets another try
            // only as far as it walks on the terrain seen now
            if let Some((f, prev)) = &self.last {
                if *f + prev.u.len() as u64 > first && prefix_walks > 0 {
                    let keep = (first - f) as usize + prefix_walks;
                    let reason = format!(
                        "no feasible plan ({why}); the robot keeps the plan made for touchdown \
                         {f}, {prefix_walks} more steps"
                    );
                    warnings.push(reason.clone());
                    let mut kept = prev.clone();
                    kept.u.truncate(keep);
                    kept.k_fb.truncate(keep);
                    kept.x.truncate(keep + 1);
                    kept.footholds.truncate(keep);
                    kept.energy.truncate(keep);
                    kept.step_period.truncate(keep);
                    return Ok(Replan {
                        first_step: *f,
                        plan: kept,
                        stitched_steps: 0,
                        continued_reason: Some(with_seed_warnings(reason, &warnings)),
                        warnings,
                    });
                }
            }
            // nothing left that walks: no steps at all, so the robot takes its capture step
            // instead of a seed that falls in the planner's own model
            let reason =
                format!("no feasible plan ({why}) and no previous plan that walks from here: stop");
            warnings.push(reason.clone());
            let mut stop = plan;
            stop.u.clear();
            stop.k_fb.clear();
            stop.x.truncate(1);
            return Ok(Replan {
                first_step: first,
                plan: stop,
                stitched_steps: 0,
                continued_reason: Some(with_seed_warnings(reason, &warnings)),
                warnings,
            });
        }
        self.last = Some((first, plan.clone()));
        Ok(Replan {
            first_step: first,
            plan,
            stitched_steps: stitched,
            warnings,
            continued_reason: None,
        })
    }
}

/// Why a planned touchdown (after the first, which is already on its way) leaves the next swing
/// over a gap: its foothold within `margin` of one (see [`SeedSettings::swing_margin`]).
fn swing_over_gap(x: &[DVector<f64>], gaps: &[[f64; 2]], margin: f64) -> Option<String> {
    if margin <= 0.0 {
        return None;
    }
    x.iter().skip(1).find_map(|xk| {
        let f = xk[0] + xk[1];
        gaps.iter()
            .find(|g| f > g[0] - margin && f < g[1] + margin)
            .map(|g| {
                format!(
                    "the planned foothold {f:.3} m is within {margin} m of the gap [{:.3}, {:.3}]: \
                     the next swing would pass its foot over it",
                    g[0], g[1]
                )
            })
    })
}

/// The reason, with why the seeder could not help (its warnings this cycle) first.
fn with_seed_warnings(reason: String, warnings: &[String]) -> String {
    let seeding: Vec<&str> = warnings
        .iter()
        .filter(|w| w.contains("reseeded") || w.contains("seeded with the gait"))
        .map(|w| w.as_str())
        .collect();
    if seeding.is_empty() {
        reason
    } else {
        format!("{reason} [{}]", seeding.join("; "))
    }
}

/// The terrain with every gap widened by `margin` on each side (merged where they meet).
pub fn widen_gaps(mut t: Terrain, margin: f64) -> Terrain {
    if margin <= 0.0 || t.gaps.is_empty() {
        return t;
    }
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(t.gaps.len());
    for g in &t.gaps {
        let w = [g[0] - margin, g[1] + margin];
        match out.last_mut() {
            Some(last) if w[0] <= last[1] => last[1] = last[1].max(w[1]),
            _ => out.push(w),
        }
    }
    t.gaps = out;
    t
}
