//! The line search's choice of α, tried on trials whose costs are known in closed form.

use nalgebra::{DMatrix, DVector};

use super::{line_search, linearize::Counting, rollout, Gains, SectionConstraint, SlqOptions};
use crate::problem::{Cost, LinearModel, StepEval, Weights};

/// One step of x1 = x0 + u towards x1 = 1: J(u) = ½ (u - 1)² from x0 = 0.
fn one_step() -> (LinearModel, Cost) {
    let model = LinearModel {
        a: DMatrix::from_element(1, 1, 1.0),
        b: DMatrix::from_element(1, 1, 1.0),
        c: DVector::zeros(1),
    };
    let cost = Cost {
        weights: Weights {
            q: DVector::zeros(1),
            r: DVector::zeros(1),
            q_final: DVector::from_element(1, 1.0),
            terrain: 0.0,
        },
        x_des: vec![DVector::zeros(1), DVector::from_element(1, 1.0)],
        u_des: vec![DVector::zeros(1)],
        foothold: DVector::zeros(1),
        terrain: vec![None],
        terrain_fit: None,
    };
    (model, cost)
}

/// A feedforward of 3.5 from u = 0: the trials α = 1, ½, ¼, ⅛ land at u = 3.5, 1.75, 0.875,
/// 0.4375, of cost 3.125, 0.28125, 0.0078, 0.158 against 0.5 at u = 0.
fn overshooting_gains() -> Gains {
    Gains {
        expected: -0.5,
        uff: vec![DVector::from_element(1, 3.5)],
        k: vec![DMatrix::zeros(1, 1)],
        uff_norm: 3.5,
    }
}

fn search(constraints: &[&dyn SectionConstraint]) -> Option<(f64, f64)> {
    let (mut linear, cost) = one_step();
    let opts = SlqOptions::default();
    let mut model = Counting::new(&mut linear, 1, 1);
    let mut eval = StepEval::new(1, 1);
    let x0 = DVector::zeros(1);
    let u = vec![DVector::zeros(1)];
    let cur = rollout(
        &mut model, &cost, &x0, &u, None, 1.0, &opts, true, &mut eval,
    )
    .unwrap();
    assert_eq!(cur.cost, 0.5);
    let gains = overshooting_gains();
    line_search(
        &mut model,
        &cost,
        &x0,
        &cur,
        &gains,
        &opts,
        constraints,
        &mut eval,
    )
    .unwrap()
    .0
    .map(|(next, alpha)| {
        // the accepted trial comes linearized, whichever α it is
        assert_eq!(next.a.len(), 1);
        assert_eq!(next.b.len(), 1);
        (alpha, next.u[0][0])
    })
}

#[test]
fn the_line_search_takes_the_alpha_of_least_cost_not_the_first_that_lowers_it() {
    // α = ½ is the first trial below J = 0.5; α = ¼ is the least of them all
    let (alpha, u) = search(&[]).unwrap();
    assert_eq!(alpha, 0.25);
    assert_eq!(u, 0.875);
}

/// x1 <= 0.8.
struct AtMost;

impl SectionConstraint for AtMost {
    fn eval(&self, _n: usize, x: &DVector<f64>) -> Option<(f64, DVector<f64>)> {
        Some((x[0] - 0.8, DVector::from_element(1, 1.0)))
    }
}

#[test]
fn the_least_cost_step_still_never_worsens_the_section_constraints() {
    // α = ½ and ¼ cost less but end above 0.8; of the trials that keep x1 <= 0.8, α = ⅛ is the
    // least costly (α = 1/16 costs more again)
    let (alpha, u) = search(&[&AtMost]).unwrap();
    assert_eq!(alpha, 0.125);
    assert_eq!(u, 0.4375);
}
