//! EKF SLAM (issue 14): the pose held against drifting odometry over courses of boxes, steps
//! and gaps, the map built from it, data association on look-alike boxes, bad scans, the
//! filter's consistency (NEES), the measurement Jacobian against finite differences.

use footfall_model::terrain::{Ground, Terrain};
use footfall_perception::slam::{
    extract, observation, FeatureConfig, FeatureKind, ScanRejection, Slam, SlamConfig,
};
use footfall_perception::{cast, Camera, ElevationMap, MapConfig, Scan, SensorPose, FLAG_GROUND};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Boxes, steps up and down and gaps, one every 1–1.5 m, over 20 m.
const COURSE: &str = r#"
profile = [[-2.0, 0.0], [1.5, 0.0], [1.5, 0.04], [1.8, 0.04], [1.8, 0.0],
           [4.5, 0.0], [4.5, 0.03], [6.0, 0.03], [6.0, 0.0],
           [7.5, 0.0], [7.5, 0.05], [7.9, 0.05], [7.9, 0.0],
           [10.5, 0.0], [10.5, 0.04], [10.8, 0.04], [10.8, 0.0],
           [12.0, 0.0], [12.0, 0.04], [13.5, 0.04], [13.5, 0.0],
           [15.0, 0.0], [15.0, 0.05], [15.3, 0.05], [15.3, 0.0], [22.0, 0.0]]
gaps = [[3.0, 3.15], [9.0, 9.12], [16.5, 16.62]]
"#;

/// The true camera pose at `x`: about 0.95 m above the ground under it, bobbing and pitching
/// as a walking body does.
fn true_pose(terrain: &Terrain, x: f64) -> SensorPose {
    let ground = terrain.height(x);
    SensorPose {
        x,
        z: ground + 0.95 + 0.015 * (2.0 * std::f64::consts::PI * x / 0.5).sin(),
        pitch_rad: 0.03 * (2.0 * std::f64::consts::PI * x / 0.5 + 1.0).sin(),
    }
}

/// Odometry errors: `scale` too long a step along x (the drift, a fraction of the distance),
/// white noise `white_per_m` per metre of each increment on x and z, `pitch_std` on each
/// pitch increment (a random walk, as the filter models it).
#[derive(Clone, Copy)]
struct Odometry {
    scale: f64,
    white_per_m: f64,
    pitch_std: f64,
}

const DRIFT_2_PERCENT: Odometry = Odometry {
    scale: 0.02,
    white_per_m: 0.005,
    pitch_std: 1e-4,
};

struct Run {
    /// |SLAM − true| and |odometry − true| sensor position at every scan, m.
    slam_err: Vec<f64>,
    odo_err: Vec<f64>,
    /// (error in x, z; its covariance) at every scan.
    errors: Vec<([f64; 2], [f64; 4])>,
    map: ElevationMap,
    slam: Slam,
    ambiguous: usize,
    /// Matched features whose true corner is more than 10 cm from the one most of their
    /// landmark's were at, and those at the other end of the same face.
    wrong: usize,
    confused: usize,
    matched: usize,
}

/// The true terrain feature nearest to world point `p` (box, step and gap corners), for
/// checking associations.
fn true_corners(terrain: &Terrain) -> Vec<[f64; 2]> {
    let mut c = Vec::new();
    let pts = &terrain.profile;
    for w in pts.windows(2) {
        if (w[0][0] - w[1][0]).abs() < 1e-9 {
            c.push(w[0]);
            c.push(w[1]);
        }
    }
    for g in &terrain.gaps {
        c.push([g[0], terrain.height(g[0] - 1e-6)]);
        c.push([g[1], terrain.height(g[1] + 1e-6)]);
    }
    c
}

fn nearest(c: &[[f64; 2]], p: [f64; 2]) -> usize {
    (0..c.len())
        .min_by(|&a, &b| {
            let da = (c[a][0] - p[0]).hypot(c[a][1] - p[1]);
            let db = (c[b][0] - p[0]).hypot(c[b][1] - p[1]);
            da.total_cmp(&db)
        })
        .unwrap()
}

/// Walk `terrain` from x = 0 to `x_end` at 0.5 m/s, a scan at 30 Hz, with odometry `odo`.
fn walk(terrain: &Terrain, x_end: f64, odo: Odometry, cfg: SlamConfig, seed: u64) -> Run {
    let cam = Camera::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut slam = Slam::new(cfg);
    let mut map = ElevationMap::new(MapConfig::default());
    let corners = true_corners(terrain);
    // the true corner of every feature each landmark took
    let mut landmark_corners = std::collections::HashMap::new();
    let dx = 0.5 / 30.0;
    let mut truth = true_pose(terrain, 0.0);
    let mut o = truth;
    let mut run = Run {
        slam_err: Vec::new(),
        odo_err: Vec::new(),
        errors: Vec::new(),
        map: ElevationMap::new(MapConfig::default()),
        slam: Slam::new(cfg),
        ambiguous: 0,
        wrong: 0,
        confused: 0,
        matched: 0,
    };
    let mut k = 0usize;
    loop {
        let x = k as f64 * dx;
        if x > x_end {
            break;
        }
        let t = true_pose(terrain, x);
        if k > 0 {
            let (ddx, ddz) = (t.x - truth.x, t.z - truth.z);
            let d = ddx.hypot(ddz);
            let g = |rng: &mut ChaCha8Rng| rng.sample::<f64, _>(StandardNormal);
            o.x += ddx * (1.0 + odo.scale) + odo.white_per_m * d * g(&mut rng);
            o.z += ddz + odo.white_per_m * d * g(&mut rng);
            o.pitch_rad += t.pitch_rad - truth.pitch_rad + odo.pitch_std * g(&mut rng);
        }
        truth = t;
        let scan = cast(terrain, &t, &cam, &mut rng);
        let out = slam.update(&scan, &o, &cam);
        assert_eq!(out.rejected, None, "scan {k}");
        run.ambiguous += out.ambiguous;
        // associations against the truth: a landmark keeps the true corner it started from
        let feats = extract(
            &scan.angles,
            &scan.ranges,
            cam.pitch_rad,
            cam.range_max_m,
            &slam.config().features,
        );
        let world = |m: [f64; 2]| {
            let (s, c) = t.pitch_rad.sin_cos();
            [t.x + c * m[0] + s * m[1], t.z - s * m[0] + c * m[1]]
        };
        for &(id, fi) in &out.matched {
            run.matched += 1;
            landmark_corners
                .entry(id)
                .or_insert_with(Vec::new)
                .push(nearest(&corners, world(feats[fi].m)));
        }
        let est = slam.pose();
        map.integrate_with_pose_std(&scan, &est, &slam.pose_std(), &cam);
        run.slam_err.push((est.x - t.x).hypot(est.z - t.z));
        run.odo_err.push((o.x - t.x).hypot(o.z - t.z));
        let c = slam.pose_covariance();
        run.errors
            .push(([est.x - t.x, est.z - t.z], [c[0], c[1], c[3], c[4]]));
        k += 1;
    }
    // a landmark is the corner most of its features were at; a feature at another box's
    // corner, or the other end of this box's top (more than 10 cm away), was a wrong
    // association; one at the other end of the same 4-5 cm face a confused one
    for took in landmark_corners.values() {
        let mut count = std::collections::HashMap::new();
        for c in took {
            *count.entry(*c).or_insert(0usize) += 1;
        }
        let (&major, _) = count
            .iter()
            .max_by_key(|(c, n)| (**n, std::cmp::Reverse(**c)))
            .unwrap();
        for c in took {
            let d = (corners[*c][0] - corners[major][0]).hypot(corners[*c][1] - corners[major][1]);
            if d > 0.1 {
                run.wrong += 1;
            } else if d > 0.0 {
                run.confused += 1;
            }
        }
    }
    run.map = map;
    run.slam = slam;
    run
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

/// RMS of mapped minus true height over the ground cells of `[x0, x1]` not within 3 cm of a
/// face or a gap's lip (where one cell straddles two heights).
fn map_rms(map: &ElevationMap, terrain: &Terrain, x0: f64, x1: f64) -> (f64, usize) {
    let (c0, dx, h, _) = map.cells();
    let edges: Vec<f64> = true_corners(terrain).iter().map(|c| c[0]).collect();
    let (mut s, mut n) = (0.0, 0);
    for (i, (&hi, &f)) in h.iter().zip(map.flags()).enumerate() {
        let x = c0 + i as f64 * dx;
        if f != FLAG_GROUND || x < x0 || x > x1 || edges.iter().any(|e| (x - e).abs() < 0.03) {
            continue;
        }
        if let Ground::Solid { z: t, .. } = terrain.ground(x) {
            s += (hi - t).powi(2);
            n += 1;
        }
    }
    ((s / n.max(1) as f64).sqrt(), n)
}

#[test]
fn slam_holds_the_pose_within_2_cm_over_15_m_where_odometry_drifts_past_10_cm() {
    let terrain = Terrain::from_toml_str(COURSE).unwrap();
    let run = walk(&terrain, 15.0, DRIFT_2_PERCENT, SlamConfig::default(), 1);
    let (slam_max, odo_max) = (max(&run.slam_err), max(&run.odo_err));
    let rms = (run.slam_err.iter().map(|e| e * e).sum::<f64>() / run.slam_err.len() as f64).sqrt();
    eprintln!(
        "pose error: SLAM max {slam_max:.4} m, rms {rms:.4} m; odometry max {odo_max:.4} m; \
         scale error {:?}; {} landmarks; {} matched, {} ambiguous",
        run.slam.scale_error(),
        run.slam.landmarks().len(),
        run.matched,
        run.ambiguous
    );
    assert!(odo_max > 0.10, "the odometry drifts: {odo_max}");
    assert!(slam_max <= 0.02, "SLAM pose error {slam_max} m");
    assert_eq!(run.wrong, 0, "wrong associations");
    // the odometry's scale error is learnt: its steps are 2 % too long, (1 + β) 1.02 = 1
    let (beta, var) = run.slam.scale_error();
    let want = 1.0 / 1.02 - 1.0;
    assert!(
        (beta - want).abs() < 3.0 * var.sqrt() + 2e-3,
        "β = {beta} ± {}",
        var.sqrt()
    );
    let (rms_map, cells) = map_rms(&run.map, &terrain, 0.5, 15.0);
    eprintln!("map height error rms {rms_map:.4} m over {cells} cells");
    assert!(cells > 500, "{cells}");
    assert!(rms_map <= 0.01, "map height error rms {rms_map} m");
}

#[test]
fn a_map_built_on_odometry_alone_is_off_where_the_slam_map_is_not() {
    let terrain = Terrain::from_toml_str(COURSE).unwrap();
    // the same scans, placed with the odometry pose
    let cam = Camera::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut map = ElevationMap::new(MapConfig::default());
    let dx = 0.5 / 30.0;
    let mut k = 0;
    let mut prev = true_pose(&terrain, 0.0);
    let mut o = prev;
    while k as f64 * dx <= 15.0 {
        let t = true_pose(&terrain, k as f64 * dx);
        o.x += (t.x - prev.x) * 1.02;
        o.z += t.z - prev.z;
        o.pitch_rad = t.pitch_rad;
        prev = t;
        let scan = cast(&terrain, &t, &cam, &mut rng);
        map.integrate(&scan, &o, &cam);
        k += 1;
    }
    let (odo_rms, _) = map_rms(&map, &terrain, 0.5, 15.0);
    let run = walk(&terrain, 15.0, DRIFT_2_PERCENT, SlamConfig::default(), 1);
    let (slam_rms, _) = map_rms(&run.map, &terrain, 0.5, 15.0);
    eprintln!("map rms: odometry {odo_rms:.4} m, SLAM {slam_rms:.4} m");
    assert!(
        odo_rms > 2.0 * slam_rms,
        "odometry {odo_rms}, SLAM {slam_rms}"
    );
}

#[test]
fn identical_regularly_spaced_boxes_never_take_a_wrong_landmark() {
    // 4 cm boxes 0.3 m long every 0.6 m: every corner has look-alikes 0.6 m away
    let mut profile = vec![[-2.0, 0.0]];
    let mut x = 1.2;
    while x < 14.0 {
        profile.extend([[x, 0.0], [x, 0.04], [x + 0.3, 0.04], [x + 0.3, 0.0]]);
        x += 0.6;
    }
    profile.push([20.0, 0.0]);
    let toml = format!("profile = {profile:?}");
    let terrain = Terrain::from_toml_str(&toml).unwrap();
    // a larger drift and noise than the course's: 4 % and 2 cm per metre
    let odo = Odometry {
        scale: 0.04,
        white_per_m: 0.02,
        pitch_std: 1e-4,
    };
    // the filter told the odometry's noise
    let cfg = SlamConfig {
        odometry_std_per_m: 0.02,
        ..SlamConfig::default()
    };
    for seed in 1..=3 {
        let run = walk(&terrain, 12.0, odo, cfg, seed);
        let slam_max = max(&run.slam_err);
        eprintln!(
            "seed {seed}: SLAM max {slam_max:.4} m, odometry max {:.4} m, {} matched, {} wrong, \
             {} at the face's other end, {} ambiguous",
            max(&run.odo_err),
            run.matched,
            run.wrong,
            run.confused,
            run.ambiguous
        );
        assert!(run.matched > 1000, "{}", run.matched);
        assert_eq!(run.wrong, 0, "seed {seed}: wrong associations");
        assert!(
            run.confused * 200 < run.matched,
            "seed {seed}: {} confused",
            run.confused
        );
        // no jump by a box spacing, nor by a tenth of one
        assert!(slam_max < 0.06, "seed {seed}: pose error {slam_max}");
    }
}

#[test]
fn bad_scans_are_rejected_with_a_reason_and_the_filter_stays_finite() {
    let terrain = Terrain::from_toml_str(COURSE).unwrap();
    let cam = Camera::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut slam = Slam::new(SlamConfig::default());
    let p0 = true_pose(&terrain, 0.0);
    let good = cast(&terrain, &p0, &cam, &mut rng);
    assert_eq!(slam.update(&good, &p0, &cam).rejected, None);
    let before = (slam.pose(), slam.pose_covariance(), slam.landmarks().len());

    let mut nan = good.clone();
    nan.ranges[17] = f64::NAN;
    let out = slam.update(&nan, &p0, &cam);
    assert!(
        matches!(
            out.rejected,
            Some(ScanRejection::BadRange { index: 17, .. })
        ),
        "{out:?}"
    );
    let mut short = good.clone();
    short.ranges.pop();
    assert!(matches!(
        slam.update(&short, &p0, &cam).rejected,
        Some(ScanRejection::Length { .. })
    ));
    let bad_pose = SensorPose {
        x: f64::INFINITY,
        ..p0
    };
    assert_eq!(
        slam.update(&good, &bad_pose, &cam).rejected,
        Some(ScanRejection::BadPose)
    );
    // 10 m away from the estimate
    let far = SensorPose {
        x: p0.x + 10.0,
        ..p0
    };
    let out = slam.update(&good, &far, &cam);
    let msg = out
        .rejected
        .as_ref()
        .map(|r| r.to_string())
        .unwrap_or_default();
    assert!(msg.contains("10.000 m"), "{msg}");
    assert_eq!(
        (slam.pose(), slam.pose_covariance(), slam.landmarks().len()),
        before,
        "a rejected scan changes nothing"
    );
    // zero returns: predicted only
    let empty = Scan {
        angles: good.angles.clone(),
        ranges: vec![f64::INFINITY; good.ranges.len()],
    };
    let out = slam.update(&empty, &p0, &cam);
    assert_eq!((out.rejected, out.features), (None, 0));
    assert!(slam.is_finite());
    // the odometry reset for good: after a few agreeing scans the filter goes on from it
    let mut reanchored = false;
    for _ in 0..5 {
        let out = slam.update(&good, &far, &cam);
        reanchored |= out.reanchored;
    }
    assert!(reanchored);
    assert!(slam.is_finite());
    assert!(
        (slam.pose().x - p0.x).abs() < 0.01,
        "the estimate kept its place"
    );
}

#[test]
fn landmarks_are_bounded_and_the_oldest_are_marginalized() {
    let terrain = Terrain::from_toml_str(COURSE).unwrap();
    let cfg = SlamConfig {
        max_landmarks: 4,
        ..SlamConfig::default()
    };
    let run = walk(&terrain, 15.0, DRIFT_2_PERCENT, cfg, 2);
    assert!(run.slam.landmarks().len() <= 4);
    // the landmarks held are the newest: ahead of the walk's first half
    assert!(
        run.slam.landmarks().iter().all(|l| l.x > 10.0),
        "{:?}",
        run.slam.landmarks()
    );
    let slam_max = max(&run.slam_err);
    assert!(slam_max <= 0.03, "pose error {slam_max}");
}

/// χ² quantile with `k` degrees of freedom (Wilson–Hilferty; good to a few 0.1 % at k ≥ 30).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

#[test]
fn the_pose_error_is_consistent_with_its_covariance_nees_within_95_percent_bounds() {
    // odometry as the filter models it: white noise on each increment, a pitch random walk,
    // no scale error (the filter's β off: its Gauss–Markov model is not a constant); 30 runs
    let terrain = Terrain::from_toml_str(COURSE).unwrap();
    let cfg = SlamConfig {
        odometry_std_per_m: 0.01,
        odometry_min_std_m: 0.0,
        pitch_std_rad: 1e-3,
        scale_prior_std: 0.0,
        start_std_m: 1e-3,
        start_pitch_std_rad: 1e-3,
        ..SlamConfig::default()
    };
    let runs = 30;
    let checkpoints = [60usize, 150, 240, 330, 420, 510];
    let mut nees = vec![0.0; checkpoints.len()];
    for seed in 0..runs {
        let odo = Odometry {
            scale: 0.0,
            white_per_m: cfg.odometry_std_per_m,
            pitch_std: cfg.pitch_std_rad,
        };
        let run = walk(&terrain, 9.0, odo, cfg, 100 + seed);
        for (c, &k) in checkpoints.iter().enumerate() {
            let (e, p) = run.errors[k];
            let det = p[0] * p[3] - p[1] * p[2];
            let q = (p[3] * e[0] * e[0] - (p[1] + p[2]) * e[0] * e[1] + p[0] * e[1] * e[1]) / det;
            nees[c] += q / runs as f64;
        }
    }
    let dof = 2.0 * runs as f64;
    let (lo, hi) = (
        chi2_quantile(dof, -1.959_964) / runs as f64,
        chi2_quantile(dof, 1.959_964) / runs as f64,
    );
    eprintln!("average NEES at scans {checkpoints:?}: {nees:.3?}, 95 % bounds [{lo:.3}, {hi:.3}]");
    let inside = nees.iter().filter(|&&v| v >= lo && v <= hi).count();
    // each checkpoint is inside with 95 %: all but at most one
    assert!(inside + 1 >= nees.len(), "{nees:?} vs [{lo}, {hi}]");
}

#[test]
fn the_observation_jacobians_match_finite_differences() {
    let (s, psi, l) = ([0.3, 0.9], 0.07, [2.1, 0.04]);
    let o = observation(s, psi, l);
    let (ds, dpsi, dl) = (o.ds, o.dpsi, o.dl);
    let h = 1e-6;
    for i in 0..2 {
        let mut a = s;
        let mut b = s;
        a[i] += h;
        b[i] -= h;
        let ha = observation(a, psi, l).h;
        let hb = observation(b, psi, l).h;
        for r in 0..2 {
            assert!(((ha[r] - hb[r]) / (2.0 * h) - ds[r][i]).abs() < 1e-8);
        }
        let mut a = l;
        let mut b = l;
        a[i] += h;
        b[i] -= h;
        let ha = observation(s, psi, a).h;
        let hb = observation(s, psi, b).h;
        for r in 0..2 {
            assert!(((ha[r] - hb[r]) / (2.0 * h) - dl[r][i]).abs() < 1e-8);
        }
    }
    let ha = observation(s, psi + h, l).h;
    let hb = observation(s, psi - h, l).h;
    for r in 0..2 {
        assert!(((ha[r] - hb[r]) / (2.0 * h) - dpsi[r]).abs() < 1e-8);
    }
    // and h is the body-frame point of a ray cast from s: a ray at body angle 0.5 rad
    let cam = Camera {
        noise_std_m: 0.0,
        ..Camera::default()
    };
    let pose = SensorPose {
        x: s[0],
        z: s[1],
        pitch_rad: psi,
    };
    let a = 0.5 + cam.pitch_rad;
    let (c, sn) = footfall_perception::ray_direction(&pose, &cam, a);
    let p = [s[0] + 1.3 * c, s[1] + 1.3 * sn];
    let hm = observation(s, psi, p).h;
    assert!(
        (hm[0] - 1.3 * 0.5f64.cos()).abs() < 1e-12 && (hm[1] - 1.3 * 0.5f64.sin()).abs() < 1e-12
    );
}

#[test]
fn a_box_seen_from_before_it_gives_its_corners_and_its_top_back_edge() {
    let terrain = Terrain::from_toml_str(
        "profile = [[-2.0, 0.0], [1.6, 0.0], [1.6, 0.05], [1.9, 0.05], [1.9, 0.0], [12.0, 0.0]]",
    )
    .unwrap();
    let cam = Camera {
        noise_std_m: 0.0,
        ..Camera::default()
    };
    let pose = SensorPose {
        x: 0.2,
        z: 0.95,
        pitch_rad: 0.02,
    };
    let scan = cast(&terrain, &pose, &cam, &mut ChaCha8Rng::seed_from_u64(0));
    let feats = extract(
        &scan.angles,
        &scan.ranges,
        cam.pitch_rad,
        cam.range_max_m,
        &FeatureConfig::default(),
    );
    let (s, c) = pose.pitch_rad.sin_cos();
    let world: Vec<(FeatureKind, [f64; 2])> = feats
        .iter()
        .map(|f| {
            (
                f.kind,
                [
                    pose.x + c * f.m[0] + s * f.m[1],
                    pose.z - s * f.m[0] + c * f.m[1],
                ],
            )
        })
        .collect();
    let near = |kind: FeatureKind, p: [f64; 2], tol: f64| {
        world
            .iter()
            .any(|(k, q)| *k == kind && (q[0] - p[0]).hypot(q[1] - p[1]) < tol)
    };
    assert!(near(FeatureKind::Corner, [1.6, 0.0], 0.005), "{world:?}");
    assert!(near(FeatureKind::Corner, [1.6, 0.05], 0.005), "{world:?}");
    assert!(
        near(FeatureKind::OccludingEdge, [1.9, 0.05], 0.01),
        "{world:?}"
    );
    assert_eq!(world.len(), 3, "nothing else on flat ground: {world:?}");
}

#[test]
#[ignore = "diagnostic: feature errors against their covariance"]
fn feature_error_statistics() {
    let terrain = Terrain::from_toml_str(COURSE).unwrap();
    let cam = Camera::default();
    let corners = true_corners(&terrain);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut stats = std::collections::BTreeMap::new();
    let mut k = 0;
    while k as f64 / 60.0 < 15.0 {
        let t = true_pose(&terrain, k as f64 / 60.0);
        let scan = cast(&terrain, &t, &cam, &mut rng);
        for f in extract(
            &scan.angles,
            &scan.ranges,
            cam.pitch_rad,
            cam.range_max_m,
            &FeatureConfig::default(),
        ) {
            let (s, c) = t.pitch_rad.sin_cos();
            let w = [t.x + c * f.m[0] + s * f.m[1], t.z - s * f.m[0] + c * f.m[1]];
            let tc = corners[nearest(&corners, w)];
            // error in the body frame
            let e = [w[0] - tc[0], w[1] - tc[1]];
            let eb = [c * e[0] - s * e[1], s * e[0] + c * e[1]];
            let p = f.cov;
            let det = p[0] * p[3] - p[1] * p[2];
            let q =
                (p[3] * eb[0] * eb[0] - (p[1] + p[2]) * eb[0] * eb[1] + p[0] * eb[1] * eb[1]) / det;
            let key = format!("{:?} z={:.2}", f.kind, tc[1]);
            let ent = stats
                .entry(key)
                .or_insert((0usize, Vec::new(), 0.0, 0.0, 0.0));
            ent.0 += 1;
            ent.1.push(q);
            ent.2 += e[0];
            ent.3 += e[1];
            ent.4 += (p[0] + p[3]).sqrt();
        }
        k += 1;
    }
    for (k, (n, q, ex, ez, sd)) in stats {
        let n_f = n as f64;
        let mut q = q;
        q.sort_by(f64::total_cmp);
        eprintln!("{k}: {n} features, NEES median {:.2} (chi2 1.39), 90 % {:.2} (4.61), mean error ({:.4}, {:.4}) m, mean std {:.4}", q[q.len() / 2], q[q.len() * 9 / 10], ex / n_f, ez / n_f, sd / n_f);
    }
}
