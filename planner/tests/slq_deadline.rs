//! SLQ with a deadline (issue 12): it returns the best linearized iterate it has, with its
//! gains, and never an iterate it did not log. What is asserted holds whatever the machine's
//! speed; how close to the deadline the solve ends is benchmarked, not tested.

use std::time::{Duration, Instant};

use footfall_planner::problem::{Cost, StepEval, StepModel, Weights};
use footfall_planner::{solve, PlanError, SlqOptions, Status};
use nalgebra::DVector;

/// x1 = x0 + sin(u) + u, one state and one control, each step taking `pause`: nonlinear, so SLQ
/// needs several iterations, and slow, so a deadline of a few steps' time comes mid-solve.
struct Slow {
    pause: Duration,
}

impl StepModel for Slow {
    fn nx(&self) -> usize {
        1
    }
    fn nu(&self) -> usize {
        1
    }
    fn step(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        jacobians: bool,
        out: &mut StepEval,
    ) -> Result<(), PlanError> {
        std::thread::sleep(self.pause);
        out.x_next[0] = x[0] + u[0].sin() + u[0];
        if jacobians {
            out.a[(0, 0)] = 1.0;
            out.b[(0, 0)] = u[0].cos() + 1.0;
        }
        Ok(())
    }
}

/// Three steps to x = 3.
fn cost() -> Cost {
    let n = 3;
    Cost {
        weights: Weights {
            q: DVector::zeros(1),
            r: DVector::from_element(1, 1e-3),
            q_final: DVector::from_element(1, 10.0),
            terrain: 0.0,
        },
        x_des: vec![DVector::from_element(1, 3.0); n + 1],
        u_des: vec![DVector::zeros(1); n],
        foothold: DVector::zeros(1),
        terrain: vec![None; n],
        terrain_fit: None,
    }
}

fn solve_by(deadline: Instant, pause_ms: u64) -> footfall_planner::SlqSolution {
    let mut model = Slow {
        pause: Duration::from_millis(pause_ms),
    };
    let opts = SlqOptions {
        deadline: Some(deadline),
        ..SlqOptions::default()
    };
    let seed = vec![DVector::from_element(1, 2.0); 3];
    solve(&mut model, &cost(), &DVector::zeros(1), &seed, &opts).unwrap()
}

/// What a plan returned at a deadline must be: a logged iterate, linearized along its own
/// rollout, with gains for every step.
fn is_a_linearized_logged_iterate(plan: &footfall_planner::SlqSolution) {
    assert_eq!(plan.status, Status::Deadline);
    let last = plan.log.last().expect("the seed's line at least");
    assert_eq!(plan.cost, last.cost);
    assert!(plan.cost <= plan.log[0].cost);
    assert_eq!(plan.a.len(), 3);
    assert_eq!(plan.k_fb.len(), 3);
    for (n, (x, u)) in plan.linearized_at.iter().enumerate() {
        assert_eq!(x, &plan.x[n]);
        assert_eq!(u, &plan.u[n]);
    }
    // the states are the rollout of the controls
    let mut x = 0.0;
    for (n, u) in plan.u.iter().enumerate() {
        x = x + u[0].sin() + u[0];
        assert_eq!(plan.x[n + 1][0], x);
    }
}

#[test]
fn a_deadline_already_past_returns_the_seed_linearized_with_its_gains() {
    let plan = solve_by(Instant::now(), 0);
    is_a_linearized_logged_iterate(&plan);
    assert_eq!(plan.iterations(), 0);
    assert!(plan.u.iter().all(|u| u[0] == 2.0));
    assert!(plan.k_fb.iter().all(|k| k[(0, 0)].is_finite()));
}

#[test]
fn a_deadline_mid_solve_returns_the_best_linearized_iterate_so_far() {
    // unhurried, the solve takes several iterations of several 10 ms steps each
    let free = {
        let mut model = Slow {
            pause: Duration::ZERO,
        };
        let seed = vec![DVector::from_element(1, 2.0); 3];
        solve(
            &mut model,
            &cost(),
            &DVector::zeros(1),
            &seed,
            &SlqOptions::default(),
        )
        .unwrap()
    };
    assert!(free.iterations() >= 2, "{}", free.iterations());
    // a deadline of about five steps' time: the seed's rollout (3) and part of an iteration
    let plan = solve_by(Instant::now() + Duration::from_millis(50), 10);
    is_a_linearized_logged_iterate(&plan);
    assert!(plan.iterations() < free.iterations());
}
