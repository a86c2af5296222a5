#![allow(clippy::needless_range_loop)]
//! SLQ on a linear system with quadratic cost: one iteration reaches the optimum, which is
//! computed here independently as one batch least-squares problem over the whole horizon.

use footfall_planner::problem::{Cost, FootholdCost, LinearModel, Weights};
use footfall_planner::{solve, Bounds, PlanError, SlqOptions, Status};
use nalgebra::{DMatrix, DVector};

fn setup(n: usize) -> (LinearModel, Cost, DVector<f64>, Vec<DVector<f64>>) {
    let model = LinearModel {
        a: DMatrix::from_row_slice(3, 3, &[1.0, 0.1, 0.0, 0.0, 0.95, 0.1, 0.0, -0.2, 0.9]),
        b: DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 0.1, 0.0, 0.05, 0.2]),
        c: DVector::from_vec(vec![0.3, 0.0, 0.01]),
    };
    let weights = Weights {
        q: DVector::from_vec(vec![0.0, 1.0, 0.5]),
        r: DVector::from_vec(vec![0.1, 0.2]),
        q_final: DVector::from_vec(vec![0.0, 100.0, 100.0]),
        terrain: 2.0,
    };
    let x_des = (0..=n)
        .map(|i| DVector::from_vec(vec![0.3 * i as f64, 0.2, 0.0]))
        .collect();
    let u_des = vec![DVector::from_vec(vec![0.0, 0.1]); n];
    // a foothold cost on x[0] + x[1] at every step, pulling towards 0.25 + 0.3 n
    let terrain = (1..=n)
        .map(|i| {
            Some(FootholdCost {
                center: 0.3 * i as f64,
                c: [0.5, -0.4, 3.0],
            })
        })
        .collect();
    let cost = Cost {
        weights,
        x_des,
        u_des,
        foothold: DVector::from_vec(vec![1.0, 1.0, 0.0]),
        terrain,
        terrain_fit: None,
    };
    let x0 = DVector::from_vec(vec![0.0, 0.5, -0.3]);
    let u0 = vec![DVector::from_vec(vec![0.4, -0.2]); n];
    (model, cost, x0, u0)
}

/// The optimum by stacking X = Sx x0 + Su U + Sc and minimizing the quadratic in U.
fn batch_optimum(m: &LinearModel, cost: &Cost, x0: &DVector<f64>) -> Vec<DVector<f64>> {
    let (nx, nu, n) = (m.a.nrows(), m.b.ncols(), cost.horizon());
    // X = [x1; ...; xN] = F x0 + G U + h
    let mut f = DMatrix::zeros(n * nx, nx);
    let mut g = DMatrix::zeros(n * nx, n * nu);
    let mut h = DVector::zeros(n * nx);
    let mut ap = DMatrix::identity(nx, nx);
    let mut hp = DVector::zeros(nx);
    for i in 0..n {
        ap = &m.a * &ap;
        hp = &m.a * &hp + &m.c;
        f.view_mut((i * nx, 0), (nx, nx)).copy_from(&ap);
        h.rows_mut(i * nx, nx).copy_from(&hp);
        for j in 0..=i {
            let mut blk = m.b.clone();
            for _ in j..i {
                blk = &m.a * blk;
            }
            g.view_mut((i * nx, j * nu), (nx, nu)).copy_from(&blk);
        }
    }
    // cost in X and U: ½ Xᵀ W X - wᵀ X + ½ Uᵀ R U - rᵀ U (+ const)
    let mut w = DMatrix::zeros(n * nx, n * nx);
    let mut wl = DVector::zeros(n * nx);
    let s = &cost.foothold;
    for i in 1..=n {
        let q = if i == n {
            &cost.weights.q_final
        } else {
            &cost.weights.q
        };
        let p = cost.terrain[i - 1].unwrap();
        let blk =
            DMatrix::from_diagonal(q) + s * s.transpose() * (cost.weights.terrain * 2.0 * p.c[2]);
        let o = (i - 1) * nx;
        w.view_mut((o, o), (nx, nx)).copy_from(&blk);
        // linear term: -Q x_d + w (c1 - 2 c2 center) s
        let lin = -(q.component_mul(&cost.x_des[i]))
            + s * (cost.weights.terrain * (p.c[1] - 2.0 * p.c[2] * p.center));
        wl.rows_mut(o, nx).copy_from(&lin);
    }
    let mut r = DMatrix::zeros(n * nu, n * nu);
    let mut rl = DVector::zeros(n * nu);
    for i in 0..n {
        r.view_mut((i * nu, i * nu), (nu, nu))
            .copy_from(&DMatrix::from_diagonal(&cost.weights.r));
        rl.rows_mut(i * nu, nu)
            .copy_from(&-(cost.weights.r.component_mul(&cost.u_des[i])));
    }
    let hess = g.transpose() * &w * &g + r;
    let grad = g.transpose() * (&w * (&f * x0 + &h) + wl) + rl;
    let u = hess.cholesky().unwrap().solve(&(-grad));
    (0..n).map(|i| u.rows(i * nu, nu).into_owned()).collect()
}

#[test]
fn one_iteration_reaches_the_lqr_optimum() {
    let (mut m, cost, x0, u0) = setup(8);
    let opts = SlqOptions {
        mu_init: 0.0,
        mu_min: 0.0,
        ..SlqOptions::default()
    };
    let plan = solve(&mut m, &cost, &x0, &u0, &opts).unwrap();
    assert_eq!(plan.status, Status::Converged);
    assert_eq!(plan.iterations(), 1, "log {:?}", plan.log);
    assert_eq!(plan.log[1].alpha, 1.0);
    let u_star = batch_optimum(&m, &cost, &x0);
    for (a, b) in plan.u.iter().zip(&u_star) {
        assert!((a - b).amax() < 1e-9, "{a} vs {b}");
    }
    // and the gains are the LQR gains: a perturbed start under u* + K (x - x*) is optimal too
    let dx = DVector::from_vec(vec![0.0, 0.05, -0.02]);
    let x0p = &x0 + &dx;
    let u_opt = batch_optimum(&m, &cost, &x0p);
    let mut x = x0p.clone();
    for i in 0..cost.horizon() {
        let u = &plan.u[i] + &plan.k_fb[i] * (&x - &plan.x[i]);
        assert!(
            (&u - &u_opt[i]).amax() < 1e-9,
            "step {i}: {u} vs {}",
            u_opt[i]
        );
        x = &m.a * &x + &m.b * &u + &m.c;
    }
}

#[test]
fn bounds_hold_and_inactive_bounds_change_nothing() {
    let (mut m, cost, x0, u0) = setup(6);
    let free = solve(&mut m, &cost, &x0, &u0, &SlqOptions::default()).unwrap();
    let loose = SlqOptions {
        bounds: Some(Bounds {
            lower: DVector::from_element(2, -1e3),
            upper: DVector::from_element(2, 1e3),
        }),
        ..SlqOptions::default()
    };
    let same = solve(&mut m, &cost, &x0, &u0, &loose).unwrap();
    assert_eq!(free.u, same.u, "inactive bounds changed the plan");
    assert_eq!(free.k_fb, same.k_fb);
    // tight bounds bind
    let lower = DVector::from_vec(vec![-0.05, -0.05]);
    let upper = DVector::from_vec(vec![0.05, 0.05]);
    let tight = SlqOptions {
        bounds: Some(Bounds {
            lower: lower.clone(),
            upper: upper.clone(),
        }),
        ..SlqOptions::default()
    };
    let plan = solve(&mut m, &cost, &x0, &u0, &tight).unwrap();
    let binds = free.u.iter().any(|u| u.iter().any(|v| v.abs() > 0.05));
    assert!(binds, "the test bounds must be active for the free plan");
    for u in &plan.u {
        for j in 0..2 {
            assert!(u[j] >= lower[j] && u[j] <= upper[j], "bound violated: {u}");
        }
    }
    assert!(plan.cost >= free.cost - 1e-12 && plan.cost.is_finite());
}

#[test]
fn nan_inputs_are_rejected() {
    let (mut m, cost, mut x0, u0) = setup(3);
    x0[1] = f64::NAN;
    assert!(matches!(
        solve(&mut m, &cost, &x0, &u0, &SlqOptions::default()),
        Err(PlanError::Input(_))
    ));
    let (mut m, cost, x0, mut u0) = setup(3);
    u0[2][0] = f64::INFINITY;
    let e = solve(&mut m, &cost, &x0, &u0, &SlqOptions::default()).unwrap_err();
    assert!(e.to_string().contains("step 2"), "{e}");
}

/// x_n[2] ≤ limit for every step: a state constraint on the section through the hook.
struct Cap(f64);
impl footfall_planner::SectionConstraint for Cap {
    fn eval(&self, _n: usize, x: &DVector<f64>) -> Option<(f64, DVector<f64>)> {
        Some((x[2] - self.0, DVector::from_vec(vec![0.0, 0.0, 1.0])))
    }
}

#[test]
fn section_constraints_hold_through_the_hook() {
    let (mut m, cost, x0, u0) = setup(8);
    let free = solve(&mut m, &cost, &x0, &u0, &SlqOptions::default()).unwrap();
    let worst = free.x.iter().skip(1).map(|x| x[2]).fold(f64::MIN, f64::max);
    let limit = worst - 0.05;
    let cap = Cap(limit);
    let plan = footfall_planner::solve_constrained(
        &mut m,
        &cost,
        &x0,
        &u0,
        &SlqOptions::default(),
        &[&cap],
    )
    .unwrap();
    for (n, x) in plan.x.iter().enumerate().skip(1) {
        assert!(x[2] <= limit + 1e-6, "x_{n}[2] = {} > {limit}", x[2]);
    }
    assert!(plan.constraint_violation <= 1e-6);
    assert!(
        plan.cost > free.cost,
        "the constraint must cost something: {} vs {}",
        plan.cost,
        free.cost
    );
    assert_ne!(plan.status, Status::LineSearchFailed);
    // and a constraint that never binds changes nothing
    let loose = Cap(worst + 1.0);
    let same = footfall_planner::solve_constrained(
        &mut m,
        &cost,
        &x0,
        &u0,
        &SlqOptions::default(),
        &[&loose],
    )
    .unwrap();
    assert_eq!(same.u, free.u);
}
