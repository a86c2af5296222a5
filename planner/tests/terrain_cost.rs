//! Terrain-cost cloud and local convex fits (thesis §4.2, Fig 4.6, §7.3.2).

use footfall_model::terrain::Terrain;
use footfall_planner::qp::QpError;
use footfall_planner::terrain_cost::*;

const BOX: &str = r#"
name = "box"
profile = [[-2.0, 0.0], [1.5, 0.0], [1.5, 0.06], [1.8, 0.06], [1.8, 0.0], [12.0, 0.0]]
"#;

fn cloud_of(f: impl Fn(f64) -> f64, center: f64, dx: f64, k: i32) -> CostCloud {
    let points = (-k..=k)
        .map(|i| {
            let x = center + i as f64 * dx;
            [x, f(x)]
        })
        .collect();
    CostCloud::from_points(points).unwrap()
}

/// Unconstrained least-squares slope of y on [1, x] (the straight-line fit), computed directly.
fn ls_slope(points: &[[f64; 2]]) -> f64 {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let my = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let sxy: f64 = points.iter().map(|p| (p[0] - mx) * (p[1] - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p[0] - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn flat_terrain_costs_base_and_fit_sits_on_the_curvature_bound() {
    for base in [0.0, 0.7] {
        let params = DeriveParams {
            base,
            ..DeriveParams::default()
        };
        let cloud = CostCloud::from_terrain_in(&Terrain::flat(), -1.0, 3.0, &params);
        assert_eq!(cloud.points.len(), 401);
        assert!(cloud.points.iter().all(|p| p[1] == base), "{cloud:?}");

        // Window [0.895, 1.105] lies midway between grid points: 21 points, symmetric.
        let fit = FitParams::default();
        let poly = fit_local(&cloud, 1.0, 0.525, &fit).unwrap();
        assert!((poly.half_window - 0.105).abs() < 1e-12);
        assert!(poly.c[1].abs() < 1e-6, "{poly:?}");
        assert!((poly.c[2] - fit.eps).abs() < 1e-6, "{poly:?}");
        assert!(poly.c[2] >= fit.eps);
        assert!((poly.hessian() - 2.0 * fit.eps).abs() < 1e-6);
        // The best convex fit to a constant: c0 + eps · mean(d²) = base.
        let mean_d2 = cloud
            .window(0.895, 1.105)
            .iter()
            .map(|p| (p[0] - 1.0).powi(2))
            .sum::<f64>()
            / 21.0;
        assert!(
            (poly.c[0] + fit.eps * mean_d2 - base).abs() < 1e-9,
            "{poly:?}"
        );
    }

    // The whole ±1e6 m range is capped in size, still constant.
    let cloud = CostCloud::from_terrain(&Terrain::flat(), &DeriveParams::default());
    assert_eq!(cloud.points.len(), MAX_DERIVED_SAMPLES);
    assert_eq!(cloud.points[0][0], -1e6);
    assert_eq!(cloud.points.last().unwrap()[0], 1e6);
    assert!(cloud.points.iter().all(|p| p[1] == 0.0));
}

#[test]
fn derived_grid_ends_exactly_and_accepts_reversed_bounds() {
    let params = DeriveParams {
        spacing: 0.3,
        ..DeriveParams::default()
    };
    let xs = |c: &CostCloud| c.points.iter().map(|p| p[0]).collect::<Vec<_>>();
    let a = CostCloud::from_terrain_in(&Terrain::flat(), 0.0, 1.0, &params);
    let want = [0.0, 0.3, 0.6, 0.9, 1.0];
    assert_eq!(a.points.len(), want.len(), "{a:?}");
    for (x, w) in xs(&a).iter().zip(want) {
        assert!((x - w).abs() < 1e-12, "{a:?}");
    }
    assert_eq!(xs(&a).last(), Some(&1.0));
    let b = CostCloud::from_terrain_in(&Terrain::flat(), 1.0, 0.0, &params);
    assert_eq!(a, b);
    // A multiple of the spacing gives no sliver interval at the end.
    let c = CostCloud::from_terrain_in(&Terrain::flat(), 0.0, 0.9, &params);
    assert_eq!(c.points.len(), 4, "{c:?}");
    assert!(
        CostCloud::from_terrain_in(&Terrain::flat(), 0.0, f64::NAN, &params)
            .points
            .is_empty()
    );
}

#[test]
fn box_edges_and_height_change_cost_more() {
    let terrain = Terrain::from_toml_str(BOX).unwrap();
    let params = DeriveParams::default();
    let cloud = CostCloud::from_terrain(&terrain, &params);
    assert_eq!(cloud.points.first().unwrap()[0], -2.0);
    assert_eq!(cloud.points.last().unwrap()[0], 12.0);
    assert!(cloud.points.windows(2).all(|w| w[0][0] <= w[1][0]));
    assert!(cloud.points.iter().all(|p| p[1].is_finite() && p[1] >= 0.0));

    let (corner, flat, top) = (cloud.at(1.5), cloud.at(0.5), cloud.at(1.65));
    assert!(corner > flat && corner > top, "{corner} {flat} {top}");
    // Closed forms: the corner has an edge peak plus 5 · 0.06 of height change; the box top sits
    // 3 e-folding distances from both edges; 0.5 m is 20 e-folds from any edge.
    assert!(
        (corner - (1.0 + (-6.0f64).exp() + 0.3)).abs() < 1e-9,
        "{corner}"
    );
    assert!((top - 2.0 * (-3.0f64).exp()).abs() < 1e-9, "{top}");
    assert!(flat < 1e-8, "{flat}");
    // Stepping off the far side costs the same as stepping up.
    assert!((cloud.at(1.8) - corner).abs() < 1e-9);
}

#[test]
fn gaps_cost_most_and_slopes_cost_their_height_change() {
    let terrain =
        Terrain::from_toml_str("profile = [[0.0, 0.0], [10.0, 0.0]]\ngaps = [[4.0, 4.25]]\n")
            .unwrap();
    let p = DeriveParams::default();
    let cloud = CostCloud::from_terrain(&terrain, &p);
    // A sample inside: the gap cost plus both lips' edge terms.
    let inside = cloud.at(4.12);
    let want = p.gap + (-0.12f64 / 0.05).exp() + (-0.13f64 / 0.05).exp();
    assert!((inside - want).abs() < 1e-9, "{inside} vs {want}");
    // The lip itself is solid ground: edge cost only.
    assert!((cloud.at(4.0) - (1.0 + (-5.0f64).exp())).abs() < 1e-9);
    assert!(cloud.at(3.0) < 1e-8);
    assert!(inside > cloud.at(4.0) && cloud.at(4.0) > cloud.at(3.9));

    let slope = 0.1;
    let cloud = CostCloud::from_terrain_in(&Terrain::sloped(slope), -1.0, 1.0, &p);
    let want = p.height_change * 2.0 * p.edge_width * slope.tan();
    assert!(cloud.points.iter().all(|q| (q[1] - want).abs() < 1e-12));
}

#[test]
fn explicit_cost_points_are_used_as_given() {
    let terrain = Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [1.5, 0.0], [1.5, 0.06], [12.0, 0.06]]\n\
         cost = [[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]]\n",
    )
    .unwrap();
    let want = vec![[0.0, 0.0], [1.0, 2.0], [2.0, 0.0]];
    let cloud = CostCloud::from_terrain(&terrain, &DeriveParams::default());
    assert_eq!(cloud.points, want);
    let part = CostCloud::from_terrain_in(&terrain, 0.5, 5.0, &DeriveParams::default());
    assert_eq!(part.points, want[1..].to_vec());

    // Unsorted (hand-built) points come back sorted.
    let hand = Terrain {
        cost: Some(vec![[2.0, 0.0], [0.0, 0.0], [1.0, 2.0]]),
        ..Terrain::flat()
    };
    assert_eq!(
        CostCloud::from_terrain(&hand, &DeriveParams::default()).points,
        want
    );
    let sorted = CostCloud::from_points(vec![[2.0, 0.0], [0.0, 0.0], [1.0, 2.0]]).unwrap();
    assert_eq!(sorted.points, want);

    assert_eq!(cloud.at(0.5), 1.0);
    assert_eq!(cloud.at(1.0), 2.0);
    assert_eq!(cloud.at(-3.0), 0.0);
    assert_eq!(cloud.at(7.0), 0.0);
    assert!(CostCloud { points: vec![] }.at(0.0).is_nan());
}

#[test]
fn fit_recovers_an_exact_convex_quadratic() {
    let f = |x: f64| 3.0 + 2.0 * (x - 1.0) + 4.0 * (x - 1.0).powi(2);
    let cloud = cloud_of(f, 1.0, 0.01, 30);
    let fit = FitParams::default();
    let poly = fit_local(&cloud, 1.0, 1.0, &fit).unwrap();
    for (got, want) in poly.c.iter().zip([3.0, 2.0, 4.0]) {
        assert!((got - want).abs() < 1e-6, "{poly:?}");
    }
    assert!(
        poly.c[2] > fit.eps + 1.0,
        "bound should be inactive: {poly:?}"
    );
    assert_eq!(poly.center, 1.0);
    assert!((poly.half_window - 0.2).abs() < 1e-15);

    // Off-centre: the same parabola re-expanded about 1.05; a negative step gives the same window.
    let poly = fit_local(&cloud, 1.05, -1.0, &fit).unwrap();
    let want = [3.0 + 2.0 * 0.05 + 4.0 * 0.0025, 2.0 + 8.0 * 0.05, 4.0];
    for (got, want) in poly.c.iter().zip(want) {
        assert!((got - want).abs() < 1e-6, "{poly:?}");
    }
    assert!((poly.argmin() - 0.75).abs() < 1e-6, "{}", poly.argmin());
    assert!((poly.value(1.1) - f(1.1)).abs() < 1e-6);
    assert!((poly.gradient(1.1) - (2.0 + 8.0 * 0.1)).abs() < 1e-6);
    assert!((poly.hessian() - 8.0).abs() < 1e-6);
}

#[test]
fn fit_to_concave_data_is_held_at_eps_with_the_right_slope() {
    // 1 - (x - 1)² on a symmetric grid about 0.8: rising through the window.
    let center = 0.8;
    let cloud = cloud_of(|x| 1.0 - (x - 1.0).powi(2), center, 0.01, 20);
    assert!(cloud.points.iter().all(|p| p[1] >= 0.0));
    let fit = FitParams::default();
    // Half-window 0.205: all 41 points, none on the boundary.
    let poly = fit_local(&cloud, center, 1.025, &fit).unwrap();
    assert!(
        (poly.c[2] - fit.eps).abs() < 1e-6,
        "bound should be active: {poly:?}"
    );
    assert!(poly.c[2] >= fit.eps);

    let slope = ls_slope(cloud.window(center - 0.205, center + 0.205));
    assert_eq!(cloud.window(center - 0.205, center + 0.205).len(), 41);
    assert!((slope - 0.4).abs() < 1e-9, "{slope}");
    assert!(poly.gradient(center) > 0.0 && slope > 0.0);
    // With c2 fixed and symmetric abscissae, c1 is exactly the straight-line slope.
    assert!((poly.c[1] - slope).abs() < 1e-6, "{} vs {slope}", poly.c[1]);
}

#[test]
fn fit_near_a_high_cost_band_pushes_away_from_it() {
    let points = (0..=2000)
        .map(|i| {
            let x = i as f64 * 1e-3;
            [x, if (1.0..=1.2).contains(&x) { 1.0 } else { 0.0 }]
        })
        .collect();
    let cloud = CostCloud::from_points(points).unwrap();
    let fit = FitParams::default();
    let before = fit_local(&cloud, 0.9, 1.0, &fit).unwrap(); // window [0.7, 1.1]
    let inside = fit_local(&cloud, 1.1, 1.0, &fit).unwrap(); // window [0.9, 1.3]
    let after = fit_local(&cloud, 1.3, 1.0, &fit).unwrap(); // window [1.1, 1.5]

    // Gradient descent on the foothold moves it away from the band on both sides.
    assert!(before.gradient(0.9) > 0.5, "{before:?}");
    assert!(after.gradient(1.3) < -0.5, "{after:?}");
    assert!(before.argmin() < 0.9 && after.argmin() > 1.3);
    // On the band the cost is high and (a symmetric bump) the fit is held at eps, flat-ish.
    assert!(
        inside.value(1.1) > before.value(0.9) + 0.3,
        "{inside:?} {before:?}"
    );
    assert!((inside.c[2] - fit.eps).abs() < 1e-6, "{inside:?}");
    assert!(inside.c[1].abs() < 0.05 * before.c[1].abs(), "{inside:?}");
}

#[test]
fn too_few_points_bad_points_and_bad_windows_are_errors() {
    let cloud = CostCloud::from_points(vec![[0.0, 0.0], [0.05, 1.0], [1.0, 0.0]]).unwrap();
    match fit_local(&cloud, 0.0, 0.5, &FitParams::default()) {
        Err(CostError::TooFewPoints { center, found }) => {
            assert_eq!((center, found), (0.0, 2));
        }
        other => panic!("expected TooFewPoints, got {other:?}"),
    }
    let two = FitParams {
        min_points: 2,
        ..FitParams::default()
    };
    let poly = fit_local(&cloud, 0.0, 0.5, &two).unwrap();
    assert!(poly.c[2] >= two.eps && poly.c.iter().all(|c| c.is_finite()));
    // Both points are interpolated (the ridge only picks among the exact fits).
    assert!((poly.value(0.0) - 0.0).abs() < 1e-6 && (poly.value(0.05) - 1.0).abs() < 1e-6);

    for (points, index) in [
        (vec![[0.0, 0.0], [1.0, f64::NAN]], 1),
        (vec![[0.0, 0.0], [1.0, 1.0], [2.0, -0.5]], 2),
        (vec![[f64::NAN, 0.0]], 0),
        (vec![[0.0, 0.0], [f64::INFINITY, 1.0]], 1),
    ] {
        match CostCloud::from_points(points) {
            Err(e) => {
                let CloudError::BadPoint { index: got, .. } = &e;
                assert_eq!(*got, index);
                assert!(e.to_string().contains(&format!("point {index}")), "{e}");
            }
            other => panic!("expected BadPoint, got {other:?}"),
        }
    }

    let cloud = cloud_of(|_| 1.0, 0.0, 0.01, 50);
    for (center, step, eps) in [(0.0, 0.0, 1e-3), (f64::NAN, 1.0, 1e-3), (0.0, 1.0, -1.0)] {
        let fit = FitParams {
            eps,
            ..FitParams::default()
        };
        let r = fit_local(&cloud, center, step, &fit);
        assert!(matches!(r, Err(CostError::Qp(QpError::Data(_)))), "{r:?}");
    }
}

#[test]
fn window_returns_exactly_the_points_in_range() {
    let cloud = CostCloud::from_points(vec![
        [1.5, 4.0],
        [0.0, 0.0],
        [1.0, 2.0],
        [0.5, 1.0],
        [1.0, 3.0],
        [2.0, 5.0],
    ])
    .unwrap();
    // Stable sort keeps the two x = 1 points in input order.
    assert_eq!(cloud.points[2], [1.0, 2.0]);
    assert_eq!(cloud.points[3], [1.0, 3.0]);
    assert_eq!(
        cloud.window(0.5, 1.0),
        &[[0.5, 1.0], [1.0, 2.0], [1.0, 3.0]]
    );
    let grid = [-1.0, 0.0, 0.25, 0.5, 1.0, 1.2, 1.5, 2.0, 3.0];
    for &a in &grid {
        for &b in &grid {
            let want: Vec<[f64; 2]> = cloud
                .points
                .iter()
                .copied()
                .filter(|p| a <= p[0] && p[0] <= b)
                .collect();
            assert_eq!(cloud.window(a, b), want.as_slice(), "[{a}, {b}]");
        }
    }
    assert_eq!(cloud.window(f64::NEG_INFINITY, f64::INFINITY).len(), 6);
    assert!(cloud.window(f64::NAN, 2.0).is_empty());
    assert!(cloud.window(0.0, f64::NAN).is_empty());
}

#[test]
fn a_window_of_tiny_costs_still_fits() {
    // the far tail of an edge cost: every cost in the window is ~1e-12
    let pts: Vec<[f64; 2]> = (0..200)
        .map(|i| [i as f64 * 0.01, 1e-12 * (1.0 + (i as f64 * 0.01))])
        .collect();
    let cloud = CostCloud::from_points(pts).unwrap();
    let p = fit_local(
        &cloud,
        1.0,
        0.5,
        &FitParams {
            eps: 10.0,
            ..FitParams::default()
        },
    )
    .unwrap();
    // it used to be "QP infeasible": the bound must be active and the slope nil
    assert!(
        (p.c[2] - 10.0).abs() < 1e-9 && p.c[1].abs() < 1e-6 && p.c[0].is_finite(),
        "{p:?}"
    );
}
