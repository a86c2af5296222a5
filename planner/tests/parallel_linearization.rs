//! Parallel linearization (`SlqOptions::threads`) changes nothing but the time: the plans of the
//! CGW and the 5-link, cold and warm, are bit-identical on one thread and on several.

use footfall_model::gait::starting_gait;
use footfall_model::poincare::{JacobianMethod, Settings};
use footfall_model::{AnyWalker, ModelKind, Terrain};
use footfall_planner::foothold_problem::{foothold_problem, FootholdProblem, FootholdSettings};
use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
use footfall_planner::{
    solve, solve_warm, LinearModel, SlqOptions, SlqSolution, StepEval, StepModel,
};
use nalgebra::{DMatrix, DVector};

const BAND: &str = include_str!("../../deploy/terrains/cgw-cost-band.toml");
const BOX: &str = include_str!("../../deploy/terrains/box.toml");

fn problem(kind: ModelKind, text: &str, steps: usize, start_x: f64) -> FootholdProblem {
    let terrain = Terrain::from_toml_str(text).unwrap();
    let (w, gait): (AnyWalker, _) =
        starting_gait(kind, terrain.slope, &Settings::default()).unwrap();
    let cloud = CostCloud::from_terrain_in(
        &terrain,
        start_x - 1.0,
        start_x + 10.0,
        &DeriveParams::default(),
    );
    let s = FootholdSettings::for_model(kind, steps, start_x);
    foothold_problem(w.on(terrain), &gait, &cloud, &s, JacobianMethod::Analytic).unwrap()
}

/// Everything a plan says, bit for bit, but the clock.
fn assert_same_plan(serial: &SlqSolution, parallel: &SlqSolution, what: &str) {
    assert_eq!(serial.x, parallel.x, "{what}: states");
    assert_eq!(serial.u, parallel.u, "{what}: controls");
    assert_eq!(serial.k_fb, parallel.k_fb, "{what}: gains");
    assert_eq!(serial.a, parallel.a, "{what}: A");
    assert_eq!(serial.b, parallel.b, "{what}: B");
    assert_eq!(serial.footholds, parallel.footholds, "{what}: footholds");
    assert_eq!(serial.energy, parallel.energy, "{what}: energy");
    assert_eq!(serial.step_period, parallel.step_period, "{what}: periods");
    assert_eq!(
        serial.cost.to_bits(),
        parallel.cost.to_bits(),
        "{what}: cost"
    );
    assert_eq!(serial.status, parallel.status, "{what}: status");
    assert_eq!(serial.log.len(), parallel.log.len(), "{what}: iterations");
    for (s, p) in serial.log.iter().zip(&parallel.log) {
        assert_eq!(
            (s.cost.to_bits(), s.uff_norm.to_bits(), s.alpha, s.mu),
            (p.cost.to_bits(), p.uff_norm.to_bits(), p.alpha, p.mu),
            "{what}: iteration {}",
            s.iteration
        );
        assert_eq!(
            s.footholds, p.footholds,
            "{what}: iteration {}",
            s.iteration
        );
    }
}

/// A cold plan and the warm replan one step later, on `threads` threads.
fn cold_and_warm(p: &FootholdProblem, threads: usize) -> (SlqSolution, SlqSolution) {
    let opts = SlqOptions {
        threads,
        ..p.options.clone()
    };
    let mut model = p.model.clone();
    let cold = solve(&mut model, &p.cost, &p.x0, &p.seed, &opts).unwrap();
    let mut shifted = p.cost.clone();
    shifted.shift(None);
    let warm = solve_warm(&mut model, &shifted, &cold, &opts, &[]).unwrap();
    (cold, warm)
}

fn check_model(kind: ModelKind, text: &str, steps: usize, start_x: f64, max_iterations: usize) {
    let mut p = problem(kind, text, steps, start_x);
    p.options.max_iterations = max_iterations;
    let (cold1, warm1) = cold_and_warm(&p, 1);
    // the plans did work: iterations beyond the seed, and every step linearized
    assert!(cold1.iterations() >= 1, "{kind:?}: {:?}", cold1.log);
    assert_eq!(cold1.a.len(), steps);
    assert_eq!(cold1.log[0].linearizations, steps);
    for threads in [2, 3, steps + 5] {
        let (cold, warm) = cold_and_warm(&p, threads);
        assert_same_plan(&cold1, &cold, &format!("{kind:?} cold, {threads} threads"));
        assert_same_plan(&warm1, &warm, &format!("{kind:?} warm, {threads} threads"));
        assert_eq!(cold.log[0].linearizations, steps);
        assert_eq!(warm.log[0].linearizations, 1, "the warm seed reuses N-1");
    }
}

#[test]
fn cgw_plans_are_bit_identical_on_one_and_several_threads() {
    check_model(ModelKind::Cgw, BAND, 10, 0.0, 30);
}

#[test]
fn five_link_plans_are_bit_identical_on_one_and_several_threads() {
    // 4 steps towards the box and a few iterations, to keep the test short: every iteration
    // linearizes the accepted iterate
    check_model(ModelKind::FiveLink, BOX, 4, 0.1, 4);
}

/// x[n+1] = x[n] + 1, whose Jacobians fail from x[0] = `fail_from` on: which error does a
/// parallel linearization report?
struct FailsAt {
    inner: LinearModel,
    fail_from: f64,
}

impl StepModel for FailsAt {
    fn nx(&self) -> usize {
        self.inner.nx()
    }
    fn nu(&self) -> usize {
        self.inner.nu()
    }
    fn step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), footfall_planner::PlanError> {
        if jacobians && x[0] >= self.fail_from {
            return Err(footfall_planner::PlanError::Input(format!(
                "no Jacobian at x0 = {}",
                x[0]
            )));
        }
        self.inner.step(x, u, jacobians, out)
    }
    fn fork(&self) -> Option<Box<dyn StepModel + Send>> {
        Some(Box::new(FailsAt {
            inner: self.inner.clone(),
            fail_from: self.fail_from,
        }))
    }
}

#[test]
fn a_failing_linearization_is_an_error_on_any_number_of_threads() {
    // x[0] counts the steps (x + 1 per step): the seed's cold rollout fails from step 3 on,
    // and every thread count reports the same, first, failing step as the serial loop
    let n = 8;
    let cost = footfall_planner::Cost {
        weights: footfall_planner::Weights {
            q: DVector::from_vec(vec![1.0]),
            r: DVector::from_vec(vec![1.0]),
            q_final: DVector::from_vec(vec![1.0]),
            terrain: 0.0,
        },
        x_des: vec![DVector::zeros(1); n + 1],
        u_des: vec![DVector::zeros(1); n],
        foothold: DVector::zeros(1),
        terrain: vec![None; n],
        terrain_fit: None,
    };
    let mut errors = vec![];
    for threads in [1, 2, 4] {
        let mut model = FailsAt {
            inner: LinearModel {
                a: DMatrix::identity(1, 1),
                b: DMatrix::zeros(1, 1),
                c: DVector::from_vec(vec![1.0]),
            },
            fail_from: 3.0,
        };
        let opts = SlqOptions {
            threads,
            ..SlqOptions::default()
        };
        let seed = vec![DVector::zeros(1); n];
        let err = solve(&mut model, &cost, &DVector::zeros(1), &seed, &opts).unwrap_err();
        errors.push(err.to_string());
    }
    assert_eq!(errors[0], "bad planner input: no Jacobian at x0 = 3");
    assert!(errors.iter().all(|e| e == &errors[0]), "{errors:?}");
}
