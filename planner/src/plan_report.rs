//! What one solved foothold plan reports (thesis 4.2, 7.1, Fig 7.2 / 7.3): the footholds beside
//! the nominal ones, the terrain cost at both, the predicted energies and periods against the
//! seed's, the states and controls, the solver's log and the walker at each planned touchdown.
//! Plain data, ready to print or plot.

use footfall_model::figure::{section_figure, StickFigure};
use footfall_model::gait::Gait;
use footfall_model::poincare::JacobianMethod;
use footfall_model::{ModelKind, Terrain, Walker};
use nalgebra::DVector;
use serde::Serialize;

use crate::foothold_problem::FootholdProblem;
use crate::slq::SlqSolution;
use crate::terrain_cost::{CostCloud, DeriveParams};

/// A walker's plan, set up and ready to solve.
pub struct PlanSetup {
    pub kind: ModelKind,
    pub terrain: Terrain,
    pub gait: Gait,
    /// The terrain-cost cloud over the horizon (what the local fits were made on).
    pub cloud: CostCloud,
    pub problem: FootholdProblem,
    pub method: JacobianMethod,
}

/// The terrain-cost cloud an `steps`-step walk of `gait` from `start_x` needs: the horizon and a
/// margin on either side (a metre per step covers every model's step).
pub fn horizon_cloud(terrain: &Terrain, gait: &Gait, steps: usize, start_x: f64) -> CostCloud {
    let reach = (steps + 2) as f64 * gait.step_length_m.abs().max(1.0) + 2.0;
    CostCloud::from_terrain_in(
        terrain,
        start_x - 1.0,
        start_x + reach,
        &DeriveParams::default(),
    )
}

/// The energies J at x_1..N of the problem's seed, as the solver's iteration 0 sees them.
pub fn seed_energies(p: &mut FootholdProblem) -> Vec<f64> {
    crate::rollout::seed_energies(&mut p.model, &p.x0, &p.seed, p.options.bounds.as_ref())
}

/// One line of the solver's log, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct IterationLine {
    pub iteration: usize,
    pub cost: f64,
    /// max_n ‖u_ff,n‖ of the backward pass that led to this iterate (0 for the seed).
    pub uff_norm: f64,
    /// Accepted line-search step (0 for the seed).
    pub alpha: f64,
    pub mu: f64,
    /// Time since the start of the solve, s.
    pub time_s: f64,
}

/// Everything a solved plan reports. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    pub model: &'static str,
    pub terrain_file: String,
    pub terrain_name: String,
    pub slope_rad: f64,
    pub method: JacobianMethod,
    pub steps: usize,
    pub start_x_m: f64,
    /// "converged", "max_iterations", "line_search_failed" or "infeasible".
    pub status: String,
    /// Why the plan is infeasible (only then).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status_reason: Option<String>,
    /// Accepted SLQ iterations.
    pub iterations: usize,
    /// Final cost J.
    pub cost: f64,
    /// J of the seed and of every accepted iterate.
    pub cost_per_iteration: Vec<f64>,
    /// Planned footholds x_stance + step of x_1..N, m.
    pub footholds_x: Vec<f64>,
    /// The gait's nominal footholds, m (the plan starts from them; the terrain polynomials
    /// are fitted around the footholds of every iterate).
    pub nominal_footholds_x: Vec<f64>,
    /// Terrain cost (the cloud, interpolated) at the planned and at the nominal footholds.
    pub footstep_cost: Vec<f64>,
    pub nominal_footstep_cost: Vec<f64>,
    pub solve_time_s: f64,
    /// Mean predicted step period, s.
    pub step_period_s: f64,
    /// Period and step length of the starting gait the plan tracks.
    pub gait_period_s: f64,
    pub gait_step_length_m: f64,
    /// Predicted period of every step, s.
    pub step_periods_s: Vec<f64>,
    /// Predicted mechanical energy at x_1..N, J.
    pub energy_j: Vec<f64>,
    /// The same under the seed (the gait's controls), J.
    pub seed_energy_j: Vec<f64>,
    /// energy_j - seed_energy_j, J.
    pub energy_deviation_j: Vec<f64>,
    pub control_names: Vec<&'static str>,
    /// u*_0..N-1 (u_n drives the step that ends at foothold n + 1).
    pub controls: Vec<Vec<f64>>,
    pub state_names: Vec<&'static str>,
    /// x*_0..N.
    pub states: Vec<Vec<f64>>,
    /// The gait's states x_d,0..N the plan tracks.
    pub nominal_states: Vec<Vec<f64>>,
    /// Footholds of the seed and of every accepted iterate.
    pub iteration_footholds: Vec<Vec<f64>>,
    pub iteration_log: Vec<IterationLine>,
    /// The walker at each planned touchdown x*_0..N (D⁻¹ of the state on the terrain), for the
    /// figure; `None` where D⁻¹ fails (a state that is no touchdown). Not in the JSON.
    #[serde(skip)]
    pub touchdown_figures: Vec<Option<StickFigure>>,
}

fn vecs(v: &[DVector<f64>]) -> Vec<Vec<f64>> {
    v.iter().map(|x| x.iter().copied().collect()).collect()
}

/// The report of a solved plan; `terrain_file` only labels it.
pub fn plan_report(
    s: &PlanSetup,
    plan: &SlqSolution,
    seed_energy_j: Vec<f64>,
    terrain_file: &str,
) -> PlanReport {
    let p = &s.problem;
    let cloud = &s.cloud;
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let energy_deviation_j = plan
        .energy
        .iter()
        .zip(&seed_energy_j)
        .map(|(e, e0)| e - e0)
        .collect();
    PlanReport {
        model: s.kind.name(),
        terrain_file: terrain_file.to_string(),
        terrain_name: s.terrain.name.clone(),
        slope_rad: s.terrain.slope,
        method: s.method,
        steps: p.seed.len(),
        start_x_m: p.x0[0],
        status: plan.status.tag().to_string(),
        status_reason: plan.status.reason().map(str::to_string),
        iterations: plan.iterations(),
        cost: plan.cost,
        cost_per_iteration: plan.log.iter().map(|l| l.cost).collect(),
        footholds_x: plan.footholds.clone(),
        nominal_footholds_x: p.nominal_footholds.clone(),
        footstep_cost: plan.footholds.iter().map(|&f| cloud.at(f)).collect(),
        nominal_footstep_cost: p.nominal_footholds.iter().map(|&f| cloud.at(f)).collect(),
        solve_time_s: plan.solve_time_s,
        step_period_s: mean(&plan.step_period),
        gait_period_s: s.gait.period_s,
        gait_step_length_m: s.gait.step_length_m,
        step_periods_s: plan.step_period.clone(),
        energy_j: plan.energy.clone(),
        seed_energy_j,
        energy_deviation_j,
        control_names: p.model.walker.control_names().to_vec(),
        controls: vecs(&plan.u),
        state_names: p.model.walker.state_names().to_vec(),
        states: vecs(&plan.x),
        nominal_states: vecs(&p.cost.x_des),
        iteration_footholds: plan.log.iter().map(|l| l.footholds.clone()).collect(),
        iteration_log: plan
            .log
            .iter()
            .map(|l| IterationLine {
                iteration: l.iteration,
                cost: l.cost,
                uff_norm: l.uff_norm,
                alpha: l.alpha,
                mu: l.mu,
                time_s: l.time_s,
            })
            .collect(),
        touchdown_figures: plan
            .x
            .iter()
            .map(|x| section_figure(&p.model.walker, x.as_slice()).ok())
            .collect(),
    }
}
