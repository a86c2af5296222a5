//! The line search's choice of α, tried on trials whose costs are known in closed form.

use nalgebra::{DMatrix, DVector};

use super::{
    line_search, linearize::Counting, rollout, Gains, Rollout, Scratch, SectionConstraint,
    SlqOptions,
};
use crate::problem::{Cost, LinearModel, Weights};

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
    let mut s = Scratch::new(1, 1);
    let x0 = DVector::zeros(1);
    let u = vec![DVector::zeros(1)];
    let mut cur = Rollout::zeros(1, 1, 1);
    rollout(
        &mut model, &cost, &x0, &u, None, 1.0, &opts, true, &mut cur, &mut s,
    )
    .unwrap();
    assert_eq!(cur.cost, 0.5);
    let gains = overshooting_gains();
    let (mut trial, mut best) = (Rollout::zeros(1, 1, 1), Rollout::zeros(1, 1, 1));
    line_search(
        &mut model,
        &cost,
        &x0,
        &cur,
        &gains,
        &opts,
        constraints,
        (&mut trial, &mut best),
        &mut s,
    )
    .unwrap()
    .0
    .map(|alpha| {
        // the accepted trial comes linearized (A = B = 1, made as zeros), at its own (x, u),
        // whichever α it is
        assert_eq!((best.a[0][(0, 0)], best.b[0][(0, 0)]), (1.0, 1.0));
        assert_eq!(best.at[0].1, best.u[0]);
        (alpha, best.u[0][0])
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

/// A reproducible stream of numbers in [-1, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.next())
    }
    fn vector(&mut self, n: usize) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.next())
    }
}

/// The backward pass as (4.25)-(4.31) write it, each product a new matrix (the code before the
/// allocation-free workspace of stop 37), without bounds or section constraints.
fn reference_backward_pass(cost: &Cost, r: &Rollout, mu: f64) -> Option<Gains> {
    let n = r.u.len();
    let (mut s_vec, mut s_mat) = cost.terminal_derivatives(&r.x[n]);
    let mut uff = vec![DVector::zeros(0); n];
    let mut k = vec![DMatrix::zeros(0, 0); n];
    let (mut uff_norm, mut expected) = (0.0f64, 0.0);
    for i in (0..n).rev() {
        let d = cost.stage_derivatives(i, &r.x[i], &r.u[i]);
        let (a, b) = (&r.a[i], &r.b[i]);
        let sa = &s_mat * a;
        let sb = &s_mat * b;
        let qx = &d.lx + a.transpose() * &s_vec;
        let qu = &d.lu + b.transpose() * &s_vec;
        let qxx = &d.lxx + a.transpose() * &sa;
        let quu = &d.luu + b.transpose() * &sb;
        let qux = &d.lux + b.transpose() * &sa;
        let mut h = quu.clone();
        for j in 0..h.nrows() {
            h[(j, j)] += mu;
        }
        let h = 0.5 * (&h + h.transpose());
        let chol = h.clone().cholesky()?;
        let kff = -chol.solve(&qu);
        let kfb = -chol.solve(&qux);
        let kt = kfb.transpose();
        s_mat = &qxx + &kt * &quu * &kfb + &kt * &qux + qux.transpose() * &kfb;
        s_mat = 0.5 * (&s_mat + s_mat.transpose());
        s_vec = &qx + &kt * &quu * &kff + &kt * &qu + qux.transpose() * &kff;
        uff_norm = uff_norm.max(kff.norm());
        expected += kff.dot(&qu) + 0.5 * kff.dot(&(&quu * &kff));
        uff[i] = kff;
        k[i] = kfb;
    }
    Some(Gains {
        expected,
        uff,
        k,
        uff_norm,
    })
}

/// A random linearized rollout of `n` steps and a tracking cost with a convex terrain term.
fn random_problem(rng: &mut Lcg, nx: usize, nu: usize, n: usize) -> (Cost, Rollout) {
    let mut r = Rollout::zeros(nx, nu, n);
    for x in &mut r.x {
        *x = rng.vector(nx);
    }
    for i in 0..n {
        r.u[i] = rng.vector(nu);
        r.a[i] = DMatrix::identity(nx, nx) + 0.3 * rng.matrix(nx, nx);
        r.b[i] = rng.matrix(nx, nu);
    }
    let positive = |rng: &mut Lcg, m: usize| DVector::from_fn(m, |_, _| 1.5 + rng.next());
    let mut foothold = DVector::zeros(nx);
    foothold[0] = 1.0;
    foothold[1] = 1.0;
    let cost = Cost {
        weights: Weights {
            q: positive(rng, nx),
            r: positive(rng, nu),
            q_final: positive(rng, nx) * 10.0,
            terrain: 2.0,
        },
        x_des: (0..=n).map(|_| rng.vector(nx)).collect(),
        u_des: (0..n).map(|_| rng.vector(nu)).collect(),
        foothold,
        terrain: (0..n)
            .map(|_| {
                Some(crate::FootholdCost {
                    center: rng.next(),
                    c: [rng.next(), rng.next(), rng.next().abs()],
                })
            })
            .collect(),
        terrain_fit: None,
    };
    (cost, r)
}

#[test]
fn the_allocation_free_backward_pass_is_the_expressions_bit_for_bit_up_to_five_states() {
    // up to 5 rows and columns nalgebra multiplies column by column as the workspace does (the
    // CGW: bit-identical); beyond, it hands the products to matrixmultiply, whose sums are
    // ordered otherwise (the 5-link: rounding)
    let mut rng = Lcg(7);
    for (nx, nu, identical) in [(4, 2, true), (5, 3, true), (5, 5, true), (10, 8, false)] {
        let mut compared = 0;
        for trial in 0..5 {
            let (cost, r) = random_problem(&mut rng, nx, nu, 6);
            let opts = SlqOptions::default();
            let mut g = Gains::zeros(nx, nu, 6);
            let mut w = super::BackwardScratch::new(nx, nu);
            let passed = super::backward_pass(&cost, &r, 1.0, &opts, &[], &mut g, &mut w).unwrap();
            let want = reference_backward_pass(&cost, &r, 1.0);
            assert_eq!(passed, want.is_some(), "{nx}x{nu} #{trial}");
            let Some(want) = want else { continue };
            compared += 1;
            let worst =
                g.k.iter()
                    .zip(&want.k)
                    .map(|(a, b)| (a - b).amax() / b.amax().max(1.0))
                    .chain(
                        g.uff
                            .iter()
                            .zip(&want.uff)
                            .map(|(a, b)| (a - b).amax() / b.amax().max(1.0)),
                    )
                    .fold(0.0f64, f64::max);
            if identical {
                assert_eq!(g.k, want.k, "{nx}x{nu} #{trial}");
                assert_eq!(g.uff, want.uff, "{nx}x{nu} #{trial}");
                assert_eq!(g.expected.to_bits(), want.expected.to_bits());
            } else {
                assert!(worst < 1e-10, "{nx}x{nu} #{trial}: {worst:e}");
                assert!((g.expected - want.expected).abs() <= 1e-10 * want.expected.abs());
            }
        }
        assert!(
            compared >= 3,
            "{nx}x{nu}: {compared} positive definite problems of 5"
        );
    }
}

#[test]
fn a_pass_where_h_is_not_positive_definite_fails_as_nalgebras_cholesky_does() {
    // μ = -1e3 makes every H indefinite: the pass reports it, and the next one (its matrix
    // kept) passes again as the expressions do
    let mut rng = Lcg(11);
    let (cost, r) = random_problem(&mut rng, 10, 8, 4);
    let opts = SlqOptions::default();
    let mut g = Gains::zeros(10, 8, 4);
    let mut w = super::BackwardScratch::new(10, 8);
    assert!(reference_backward_pass(&cost, &r, -1e3).is_none());
    assert!(!super::backward_pass(&cost, &r, -1e3, &opts, &[], &mut g, &mut w).unwrap());
    let mu = [1.0, 10.0, 100.0, 1e3]
        .into_iter()
        .find(|&mu| reference_backward_pass(&cost, &r, mu).is_some())
        .unwrap();
    assert!(super::backward_pass(&cost, &r, mu, &opts, &[], &mut g, &mut w).unwrap());
    let want = reference_backward_pass(&cost, &r, mu).unwrap();
    let worst =
        g.k.iter()
            .zip(&want.k)
            .map(|(a, b)| (a - b).amax() / b.amax().max(1.0))
            .fold(0.0f64, f64::max);
    assert!(worst < 1e-10, "{worst:e}");
}

#[test]
fn the_active_set_box_qp_is_clarabels_answer_exactly_at_its_bounds() {
    // random strictly convex box QPs, most with bounds active: the exact active set and
    // clarabel (which solved every stage QP before stop 37) agree to clarabel's tolerance, the
    // active set's objective is never worse, and its bounded controls lie exactly on the bound
    let mut rng = Lcg(3);
    let (mut active_somewhere, mut compared) = (0, 0);
    for m in 1..=9 {
        for _ in 0..40 {
            let l = rng.matrix(m, m);
            let h = &l * l.transpose() + DMatrix::identity(m, m) * 0.05;
            let h = 0.5 * (&h + h.transpose());
            let g = rng.vector(m) * 3.0;
            let lo = DVector::from_fn(m, |_, _| -0.2 - rng.next().abs());
            let hi = DVector::from_fn(m, |_, _| 0.2 + rng.next().abs());
            let mut ours = super::backward::BoxScratch::new(1, m);
            super::backward::box_qp(&h, &g, &lo, &hi, &mut ours).unwrap();
            let mut theirs = super::backward::BoxScratch::new(1, m);
            super::backward::box_qp_clarabel(&h, &g, &lo, &hi, &mut theirs).unwrap();
            let (x, y) = (&ours.delta, &theirs.delta);
            let f = |z: &DVector<f64>| 0.5 * z.dot(&(&h * z)) + g.dot(z);
            assert!(f(x) <= f(y) + 1e-9 * (1.0 + f(y).abs()), "m = {m}");
            let diff = (x - y).amax();
            assert!(diff < 1e-5, "m = {m}: {diff:e}");
            let grad = &h * x + &g;
            for j in 0..m {
                assert!(x[j] >= lo[j] && x[j] <= hi[j]);
                let at_bound = x[j] == lo[j] || x[j] == hi[j];
                if !at_bound {
                    assert!(grad[j].abs() < 1e-9 * (1.0 + g.amax()), "m = {m}: free {j}");
                } else {
                    active_somewhere += 1;
                    // the multiplier's sign: pushing against the bound it is at
                    assert!(if x[j] == lo[j] {
                        grad[j] >= -1e-9
                    } else {
                        grad[j] <= 1e-9
                    });
                }
            }
            compared += 1;
        }
    }
    assert!(
        active_somewhere > compared,
        "{active_somewhere} bounds active in {compared}"
    );
}
