//! The terrain polynomials SLQ fits around its iterate's footholds (thesis §4.2): any curvature,
//! refitted as the footholds move, with the foothold cost's derivatives checked against finite
//! differences.

use std::sync::Arc;

use footfall_planner::problem::{Cost, Weights};
use footfall_planner::qp::QpError;
use footfall_planner::terrain_cost::{fit_free, CostCloud, CostError, IterateFit};
use nalgebra::DVector;

/// A 1 cm cloud of f over [x0, x1].
fn cloud_of(f: impl Fn(f64) -> f64, x0: f64, x1: f64) -> CostCloud {
    let n = ((x1 - x0) / 0.01).round() as usize;
    let points = (0..=n)
        .map(|i| {
            let x = x0 + i as f64 * 0.01;
            [x, f(x)]
        })
        .collect();
    CostCloud::from_points(points).unwrap()
}

fn bump(center: f64, sigma: f64) -> impl Fn(f64) -> f64 {
    move |x: f64| (-(x - center).powi(2) / (2.0 * sigma * sigma)).exp()
}

#[test]
fn quadratic_data_is_fitted_exactly_whatever_its_curvature() {
    for (c0, c1, c2) in [(0.4, 0.3, 2.0), (12.0, -0.5, -20.0), (0.0, 0.0, 0.0)] {
        let at = 1.3;
        // p(x) about x = 1.0, refitted about 1.3: p(1.3 + d) = c0' + c1' d + c2 d²
        let cloud = cloud_of(|x| c0 + c1 * (x - 1.0) + c2 * (x - 1.0).powi(2), 0.9, 1.7);
        let fit = fit_free(&cloud, at, 0.1, 3).unwrap();
        let want = [c0 + c1 * 0.3 + c2 * 0.09, c1 + 2.0 * c2 * 0.3, c2];
        for i in 0..3 {
            assert!(
                // exact but for the fit's 1e-10 ridge on its scaled normal equations
                (fit.poly.c[i] - want[i]).abs() < 1e-6 * (1.0 + want[i].abs()),
                "c{i}: {:?} vs {want:?}",
                fit.poly.c
            );
        }
        // the value of the fit about f at f is p(f): its derivative along f is p'(f)
        assert!(
            (fit.value_gradient - want[1]).abs() < 1e-6 * (1.0 + want[1].abs()),
            "{fit:?}"
        );
    }
}

#[test]
fn on_a_bump_the_fit_curves_down_and_its_slope_points_off_the_peak() {
    let cloud = cloud_of(bump(2.0, 0.07), 0.0, 4.0);
    let peak = fit_free(&cloud, 2.0, 0.107, 3).unwrap();
    assert!(peak.poly.c[2] < -10.0, "{peak:?}");
    for (f, sign) in [(2.02, -1.0), (1.97, 1.0), (2.12, -1.0), (1.9, 1.0)] {
        let fit = fit_free(&cloud, f, 0.107, 3).unwrap();
        assert!(
            sign * fit.value_gradient > 0.05,
            "at {f}: the cost should fall away from the peak, {fit:?}"
        );
        assert!(sign * fit.poly.c[1] > 0.0, "at {f}: {fit:?}");
    }
}

#[test]
fn the_moving_fit_gradient_matches_finite_differences_of_its_value() {
    // c0(f) of the fit about f, on a bump, a cost edge and a mix, at places where points enter
    // and leave the window
    let clouds = [
        cloud_of(bump(2.0, 0.07), 0.0, 4.0),
        cloud_of(|x| 0.3 * (-(x - 2.0f64).abs() / 0.05).exp(), 0.0, 4.0),
        cloud_of(|x| bump(1.8, 0.05)(x) + 0.5 * bump(2.1, 0.1)(x), 0.0, 4.0),
    ];
    for (k, cloud) in clouds.iter().enumerate() {
        for i in 0..40 {
            let f = 1.7 + 0.0137 * i as f64;
            let d = 1e-6;
            let c0 = |x: f64| fit_free(cloud, x, 0.107, 3).unwrap().poly.c[0];
            let fd = (c0(f + d) - c0(f - d)) / (2.0 * d);
            let g = fit_free(cloud, f, 0.107, 3).unwrap().value_gradient;
            assert!(
                (g - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                "cloud {k} at {f}: analytic {g} vs finite differences {fd}"
            );
        }
    }
}

#[test]
fn a_fit_needs_points_and_a_window() {
    let cloud = cloud_of(|_| 1.0, 0.0, 1.0);
    match fit_free(&cloud, 5.0, 0.1, 3) {
        Err(CostError::TooFewPoints { found: 0, .. }) => {}
        r => panic!("expected TooFewPoints, got {r:?}"),
    }
    for h in [0.0, -0.1, f64::NAN] {
        assert!(matches!(
            fit_free(&cloud, 0.5, h, 3),
            Err(CostError::Qp(QpError::Data(_)))
        ));
    }
    assert!(matches!(
        fit_free(&cloud, f64::INFINITY, 0.1, 3),
        Err(CostError::Qp(QpError::Data(_)))
    ));
    // a flat window of zero cost is the zero polynomial
    let zero = cloud_of(|_| 0.0, 0.0, 1.0);
    let fit = fit_free(&zero, 0.5, 0.1, 3).unwrap();
    assert_eq!(fit.poly.c, [0.0; 3]);
    assert_eq!(fit.value_gradient, 0.0);
}

/// A two-step cost over x = [x_stance, step] with the cloud fitted around each foothold.
fn refitting_cost(cloud: CostCloud) -> Cost {
    Cost {
        weights: Weights {
            q: DVector::from_vec(vec![0.0, 0.1]),
            r: DVector::from_vec(vec![0.01]),
            q_final: DVector::from_vec(vec![0.0, 10.0]),
            terrain: 10.0,
        },
        x_des: vec![DVector::from_vec(vec![0.0, 0.5]); 3],
        u_des: vec![DVector::zeros(1); 2],
        foothold: DVector::from_vec(vec![1.0, 1.0]),
        terrain: vec![None; 2],
        terrain_fit: Some(IterateFit {
            cloud: Arc::new(cloud),
            half_window: 0.107,
            min_points: 3,
        }),
    }
}

#[test]
fn the_terrain_term_derivatives_match_finite_differences() {
    let u = DVector::from_vec(vec![0.1]);
    // gradient: exact on any cloud; Hessian: the fit's curvature, exact on quadratic data
    let bumpy = refitting_cost(cloud_of(bump(2.0, 0.07), 0.0, 4.0));
    let quad = refitting_cost(cloud_of(|x| 5.0 - 3.0 * (x - 2.0).powi(2), 1.0, 3.0));
    for (name, cost, hess_tol) in [("bump", &bumpy, None), ("quadratic", &quad, Some(1e-4))] {
        for xs in [[1.45, 0.52], [1.5, 0.47], [1.6, 0.55]] {
            let x = DVector::from_vec(xs.to_vec());
            let d = cost.stage_derivatives(1, &x, &u);
            let (tx, txx) = cost.terminal_derivatives(&x);
            let h = 1e-6;
            for j in 0..2 {
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[j] += h;
                xm[j] -= h;
                let fd = (cost.stage(1, &xp, &u) - cost.stage(1, &xm, &u)) / (2.0 * h);
                assert!(
                    (d.lx[j] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{name} {xs:?}: L_x[{j}] {} vs {fd}",
                    d.lx[j]
                );
                let fd = (cost.terminal(&xp) - cost.terminal(&xm)) / (2.0 * h);
                assert!(
                    (tx[j] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{name} {xs:?}: Φ_x[{j}] {} vs {fd}",
                    tx[j]
                );
                if let Some(tol) = hess_tol {
                    let gp = cost.stage_derivatives(1, &xp, &u).lx;
                    let gm = cost.stage_derivatives(1, &xm, &u).lx;
                    let tp = cost.terminal_derivatives(&xp).0;
                    let tm = cost.terminal_derivatives(&xm).0;
                    for i in 0..2 {
                        let fd = (gp[i] - gm[i]) / (2.0 * h);
                        assert!(
                            (d.lxx[(i, j)] - fd).abs() < tol * (1.0 + fd.abs()),
                            "{name} {xs:?}: L_xx[{i},{j}] {} vs {fd}",
                            d.lxx[(i, j)]
                        );
                        let fd = (tp[i] - tm[i]) / (2.0 * h);
                        assert!(
                            (txx[(i, j)] - fd).abs() < tol * (1.0 + fd.abs()),
                            "{name} {xs:?}: Φ_xx[{i},{j}] {} vs {fd}",
                            txx[(i, j)]
                        );
                    }
                }
            }
        }
    }
    // the non-convex fit reaches the Hessian: negative curvature along the foothold
    let x = DVector::from_vec(vec![1.5, 0.5]);
    let d = quad.stage_derivatives(1, &x, &u);
    let s = DVector::from_vec(vec![1.0, 1.0]);
    let along =
        s.dot(&(&d.lxx * &s)) - s.dot(&(DVector::from_vec(vec![0.0, 0.1]).component_mul(&s)));
    assert!((along - 10.0 * 2.0 * -3.0 * 4.0).abs() < 1e-3, "{along}");
}

#[test]
fn the_polynomials_follow_the_footholds() {
    // the same cost, two iterates: each sees the fit around its own foothold, so a foothold on
    // the bump's flank is pushed down the flank, wherever it is
    let cost = refitting_cost(cloud_of(bump(2.0, 0.07), 0.0, 4.0));
    let u = DVector::zeros(1);
    let left = cost.stage_derivatives(1, &DVector::from_vec(vec![1.45, 0.5]), &u);
    let right = cost.stage_derivatives(1, &DVector::from_vec(vec![1.55, 0.5]), &u);
    // the foothold term alone: L_x = Q (x - x_des) + w p'(f) s
    let terrain = |lx: &DVector<f64>, x1: f64| lx[1] - 0.1 * (x1 - 0.5);
    assert!(terrain(&left.lx, 0.5) > 1.0, "{}", left.lx);
    assert!(terrain(&right.lx, 0.5) < -1.0, "{}", right.lx);
    // and the cost charged is the fit's value at the foothold, close to the cloud's
    let x = DVector::from_vec(vec![1.5, 0.5]);
    let charged = cost.terrain_value(1, &x) / 10.0;
    assert!((charged - 1.0).abs() < 0.1, "{charged}");
}
