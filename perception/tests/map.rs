//! The elevation map from scans taken while walking along the box and gap courses: heights,
//! extent, faces and gaps of the walkable terrain, the cost cloud, variance, change detection,
//! the message round trip and its validation, determinism.

use footfall_model::terrain::{Ground, Terrain};
use footfall_model::terrain_cost::DeriveParams;
use footfall_perception::{
    cast, Camera, ElevationMap, MapConfig, PerceptionError, PoseStd, Scan, SensorPose, FLAG_GAP,
    FLAG_GROUND, FLAG_UNKNOWN,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const BOX: &str = include_str!("../../deploy/terrains/box.toml");
const GAP: &str = include_str!("../../deploy/terrains/gap-course.toml");
const FLAT: &str = include_str!("../../deploy/terrains/flat.toml");

fn exact_cam() -> Camera {
    Camera {
        noise_std_m: 0.0,
        ..Camera::default()
    }
}

fn pose(x: f64) -> SensorPose {
    // A little pitch wobble, as a walking body has.
    SensorPose {
        x,
        z: 1.0 + 0.01 * (7.0 * x).sin(),
        pitch_rad: 0.03 * (5.0 * x).sin(),
    }
}

/// Walk from x = -0.5 to `x_end` in 5 cm steps, one scan per step; the extent after each scan.
fn walk(
    terrain: &Terrain,
    cam: &Camera,
    cfg: MapConfig,
    x_end: f64,
    seed: u64,
) -> (ElevationMap, Vec<(f64, f64)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut map = ElevationMap::new(cfg);
    let mut extents = Vec::new();
    let mut k = 0;
    loop {
        let x = -0.5 + 0.05 * k as f64;
        if x > x_end + 1e-9 {
            break;
        }
        let p = pose(x);
        let scan = cast(terrain, &p, cam, &mut rng);
        map.integrate(&scan, &p, cam);
        extents.push(map.extent().expect("something seen"));
        k += 1;
    }
    (map, extents)
}

/// Cells within `margin` of one of `edges` are skipped.
fn check_heights(map: &ElevationMap, truth: &Terrain, edges: &[f64], tol: f64) -> usize {
    let (x0, dx, h, _) = map.cells();
    let flags = map.flags();
    let mut checked = 0;
    for (i, &hi) in h.iter().enumerate() {
        let x = x0 + i as f64 * dx;
        if flags[i] != FLAG_GROUND || edges.iter().any(|e| (x - e).abs() < 1.5 * dx) {
            continue;
        }
        let want = truth.height(x);
        assert!(
            (hi - want).abs() <= tol,
            "cell at x = {x}: height {hi}, truth {want}"
        );
        checked += 1;
    }
    checked
}

/// Vertical faces of a profile: (x, z below, z above).
fn faces(t: &Terrain) -> Vec<(f64, f64, f64)> {
    t.profile
        .windows(2)
        .filter(|w| w[0][0] == w[1][0] && (w[0][1] - w[1][1]).abs() > 0.005)
        .map(|w| (w[0][0], w[0][1], w[1][1]))
        .collect()
}

#[test]
fn box_walk_maps_heights_extent_and_faces() {
    let truth = Terrain::from_toml_str(BOX).unwrap();
    let (map, extents) = walk(&truth, &exact_cam(), MapConfig::default(), 2.0, 1);
    let dx = map.cells().1;
    assert_eq!(dx, 0.02);

    // Heights within 2 mm wherever seen (away from the faces themselves).
    let checked = check_heights(&map, &truth, &[1.6, 1.9], 0.002);
    assert!(checked > 150, "only {checked} cells checked");

    // The extent grows as the walker walks: never shrinks, and its far end moves with it.
    for w in extents.windows(2) {
        assert!(w[1].0 <= w[0].0 && w[1].1 >= w[0].1, "{w:?}");
    }
    let (first, last) = (extents[0], *extents.last().unwrap());
    assert!(first.1 < 3.0 && last.1 > 4.4, "{first:?} -> {last:?}");
    assert!(last.0 < 0.1, "{last:?}");

    // The walkable terrain: a face up at 1.6 and one down at 1.9, each within a cell.
    let t = map.to_terrain(&Terrain::flat());
    let f = faces(&t);
    assert_eq!(f.len(), 2, "faces {f:?}");
    assert!(
        (f[0].0 - 1.6).abs() <= 1.01 * dx && f[0].2 > f[0].1,
        "{f:?}"
    );
    assert!(
        (f[1].0 - 1.9).abs() <= 1.01 * dx && f[1].2 < f[1].1,
        "{f:?}"
    );
    for x in [-1.0, 0.5, 1.0, 1.5, 1.66, 1.75, 1.84, 2.0, 3.0, 4.0, 8.0] {
        let want = truth.height(x);
        assert!((t.height(x) - want).abs() < 0.002, "x = {x}");
    }
    assert!(t.gaps.is_empty() && map.gaps().is_empty());
    // Flat ground simplifies to a handful of points, not one per cell.
    assert!(t.profile.len() < 20, "{} profile points", t.profile.len());
}

#[test]
fn gap_walk_detects_the_gap() {
    let truth = Terrain::from_toml_str(GAP).unwrap();
    let (g0, g1) = (2.5, 2.75);
    let (map, _) = walk(&truth, &exact_cam(), MapConfig::default(), 2.0, 1);
    let dx = map.cells().1;
    let gaps = map.gaps();
    assert_eq!(gaps.len(), 1, "{gaps:?}");
    assert!(
        (gaps[0][0] - g0).abs() <= 1.01 * dx && (gaps[0][1] - g1).abs() <= 1.01 * dx,
        "{gaps:?}"
    );
    // No ground is reported inside the gap, and ground everywhere else matches.
    let (x0, _, _, _) = map.cells();
    for (i, &f) in map.flags().iter().enumerate() {
        let x = x0 + i as f64 * dx;
        if x > g0 + dx && x < g1 - dx {
            assert_eq!(f, FLAG_GAP, "x = {x}");
        }
    }
    assert!(check_heights(&map, &truth, &[g0, g1], 0.002) > 150);

    let t = map.to_terrain(&Terrain::flat());
    assert_eq!(t.gaps, gaps);
    assert!(matches!(t.ground(2.6), Ground::Gap { .. }));
    assert!(matches!(t.ground(2.45), Ground::Solid { .. }));
    assert!(matches!(t.ground(2.8), Ground::Solid { .. }));
    // The gap costs the most.
    let cost = map.cost_cloud(&DeriveParams::default());
    assert!(cost.at(2.62) >= 5.0 && cost.at(1.0) < 0.05);

    // With range noise too.
    let (noisy, _) = walk(&truth, &Camera::default(), MapConfig::default(), 2.0, 2);
    let gaps = noisy.gaps();
    assert_eq!(gaps.len(), 1, "{gaps:?}");
    assert!(
        (gaps[0][0] - g0).abs() <= 1.01 * dx && (gaps[0][1] - g1).abs() <= 1.01 * dx,
        "{gaps:?}"
    );
    assert!(check_heights(&noisy, &truth, &[g0, g1], 0.006) > 150);

    // Without a gap the same walk finds none.
    let flat = Terrain::from_toml_str(FLAT).unwrap();
    let (plain, _) = walk(&flat, &exact_cam(), MapConfig::default(), 2.0, 1);
    assert!(plain.gaps().is_empty());
}

#[test]
fn cost_is_higher_at_the_box_edges() {
    let truth = Terrain::from_toml_str(BOX).unwrap();
    let (map, _) = walk(&truth, &exact_cam(), MapConfig::default(), 2.0, 1);
    let cloud = map.cost_cloud(&DeriveParams::default());
    let (e0, e1) = map.extent().unwrap();
    assert!(cloud.points.first().unwrap()[0] >= e0 && cloud.points.last().unwrap()[0] <= e1);
    let flat = cloud.at(1.0).max(cloud.at(3.0));
    assert!(flat < 0.05, "flat ground cost {flat}");
    for edge in [1.6, 1.9] {
        let c = cloud.at(edge);
        assert!(
            c > flat + 0.8,
            "cost {c} at the edge {edge}, {flat} on flat ground"
        );
    }
    // Near the truth's own derived cost.
    let want = footfall_model::terrain_cost::CostCloud::from_terrain_in(
        &truth,
        1.0,
        2.5,
        &DeriveParams::default(),
    );
    // The map knows an edge to one cell, so its cost at x is the truth's cost somewhere within
    // a cell of x: between the truth's least and greatest cost over [x - cell, x + cell], up to
    // the 0.05 the map may differ by on flat ground (above). Near an edge that is a band as wide
    // as the cost's slope allows, edge / edge_width × cell = 0.4; elsewhere a tight one.
    let cell = MapConfig::default().cell_m;
    for p in &want.points {
        let near: Vec<f64> = want
            .points
            .iter()
            .filter(|q| (q[0] - p[0]).abs() <= cell + 1e-9)
            .map(|q| q[1])
            .collect();
        let lo = near.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = near.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let c = cloud.at(p[0]);
        assert!(
            c >= lo - 0.05 && c <= hi + 0.05,
            "x = {}: map cost {c}, truth within a cell {lo}..{hi}",
            p[0]
        );
    }
}

/// The published map, bit for bit (cells and flags).
fn bits(m: &ElevationMap) -> Vec<u64> {
    let (x0, dx, h, v) = m.cells();
    [x0, dx]
        .iter()
        .chain(h)
        .chain(v)
        .map(|x| x.to_bits())
        .chain(m.flags().iter().map(|&f| f as u64))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ground_stats(map: &ElevationMap, truth: &Terrain) -> (f64, f64) {
    let (x0, dx, h, var) = map.cells();
    let mut vars = Vec::new();
    let mut err = Vec::new();
    for i in 0..h.len() {
        if map.flags()[i] == FLAG_GROUND {
            vars.push(var[i]);
            err.push((h[i] - truth.height(x0 + i as f64 * dx)).abs());
        }
    }
    (median(vars), err.iter().sum::<f64>() / err.len() as f64)
}

#[test]
fn noisy_scans_reduce_variance() {
    let truth = Terrain::from_toml_str(FLAT).unwrap();
    let cam = Camera::default();
    assert!(cam.noise_std_m > 0.0);
    let p = pose(0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut map = ElevationMap::new(MapConfig::default());
    let mut stats = Vec::new();
    for k in 1..=40 {
        let scan = cast(&truth, &p, &cam, &mut rng);
        map.integrate(&scan, &p, &cam);
        if [2, 10, 40].contains(&k) {
            stats.push(ground_stats(&map, &truth));
        }
    }
    assert!(
        stats[0].0 > stats[1].0 && stats[1].0 > stats[2].0,
        "median variances {stats:?}"
    );
    assert!(stats[2].0 > 0.0);
    assert!(stats[2].1 < stats[0].1, "mean errors {stats:?}");
    assert!(stats[2].1 < 0.0015, "mean error {}", stats[2].1);

    // Pose uncertainty inflates the variance of the same scans.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cfg = MapConfig {
        pose_std: PoseStd {
            x_m: 0.01,
            z_m: 0.01,
            pitch_rad: 0.01,
        },
        ..MapConfig::default()
    };
    let mut uncertain = ElevationMap::new(cfg);
    for _ in 0..40 {
        let scan = cast(&truth, &p, &cam, &mut rng);
        uncertain.integrate(&scan, &p, &cam);
    }
    let inflated = ground_stats(&uncertain, &truth).0;
    assert!(inflated > 4.0 * stats[2].0, "{inflated} vs {}", stats[2].0);
}

#[test]
fn integrate_reports_noticeable_changes_only() {
    let truth = Terrain::from_toml_str(BOX).unwrap();
    let cam = exact_cam();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut map = ElevationMap::new(MapConfig::default());
    let p = pose(0.0);
    let scan = cast(&truth, &p, &cam, &mut rng);
    assert!(map.integrate(&scan, &p, &cam), "first scan");
    assert!(!map.integrate(&scan, &p, &cam), "the same scan again");
    let q = pose(0.5);
    let scan = cast(&truth, &q, &cam, &mut rng);
    assert!(map.integrate(&scan, &q, &cam), "new ground ahead");

    // Garbage is skipped without a panic and changes nothing.
    let before = bits(&map);
    let garbage = Scan {
        angles: vec![0.0, f64::NAN, 0.1, 0.2],
        ranges: vec![f64::NAN, 1.0, -1.0, 1e9],
    };
    assert!(!map.integrate(&garbage, &q, &cam));
    let bad_pose = SensorPose { x: f64::NAN, ..q };
    assert!(!map.integrate(&scan, &bad_pose, &cam));
    assert_eq!(bits(&map), before);
}

#[test]
fn from_cells_round_trips_the_map() {
    let truth = Terrain::from_toml_str(GAP).unwrap();
    let (map, _) = walk(&truth, &Camera::default(), MapConfig::default(), 2.0, 5);
    let (x0, dx, h, v) = map.cells();
    let back = ElevationMap::from_cells(
        MapConfig::default(),
        x0,
        dx,
        h,
        v,
        map.flags(),
        map.extent(),
    )
    .unwrap();
    let (y0, dy, h2, v2) = back.cells();
    assert_eq!((x0, dx), (y0, dy));
    let same = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
    };
    assert!(same(h, h2) && same(v, v2));
    assert_eq!(map.flags(), back.flags());
    assert_eq!(map.extent(), back.extent());
    assert_eq!(
        map.to_terrain(&Terrain::flat()),
        back.to_terrain(&Terrain::flat())
    );
    assert_eq!(map.gaps().len(), 1);
}

#[test]
fn from_cells_rejects_bad_input() {
    let cfg = MapConfig::default();
    let h = [0.0, 0.01, 0.0];
    let v = [1e-6, 1e-6, 1e-6];
    let f = [FLAG_GROUND, FLAG_GROUND, FLAG_UNKNOWN];
    let ok = ElevationMap::from_cells(cfg, 0.01, 0.02, &h, &v, &f, Some((0.0, 0.06)));
    assert!(ok.is_ok());
    let err = |r: Result<ElevationMap, PerceptionError>| r.unwrap_err();

    for dx in [0.0, -0.02, f64::NAN, f64::INFINITY] {
        let e = err(ElevationMap::from_cells(cfg, 0.0, dx, &h, &v, &f, None));
        assert!(matches!(e, PerceptionError::CellSize(_)), "{e}");
        assert!(e.to_string().contains("cell size dx"), "{e}");
    }
    let e = err(ElevationMap::from_cells(
        cfg,
        f64::NAN,
        0.02,
        &h,
        &v,
        &f,
        None,
    ));
    assert!(matches!(e, PerceptionError::Origin(_)), "{e}");
    let e = err(ElevationMap::from_cells(
        cfg,
        0.0,
        0.02,
        &h,
        &v[..2],
        &f,
        None,
    ));
    assert!(
        matches!(
            e,
            PerceptionError::Length {
                field: "variances",
                got: 2,
                expected: 3
            }
        ),
        "{e}"
    );
    let e = err(ElevationMap::from_cells(
        cfg,
        0.0,
        0.02,
        &h,
        &v,
        &f[..1],
        None,
    ));
    assert!(
        matches!(e, PerceptionError::Length { field: "flags", .. }),
        "{e}"
    );
    let small = MapConfig {
        max_cells: 2,
        ..cfg
    };
    let e = err(ElevationMap::from_cells(small, 0.0, 0.02, &h, &v, &f, None));
    assert!(
        matches!(e, PerceptionError::TooManyCells { got: 3, max: 2 }),
        "{e}"
    );

    let bad_h = [0.0, f64::NAN, 0.0];
    let e = err(ElevationMap::from_cells(
        cfg, 0.0, 0.02, &bad_h, &v, &f, None,
    ));
    assert!(
        matches!(e, PerceptionError::BadCell { index: 1, .. }),
        "{e}"
    );
    assert!(
        e.to_string().contains("ground height must be finite"),
        "{e}"
    );
    let bad_v = [1e-6, -1.0, 1e-6];
    let e = err(ElevationMap::from_cells(
        cfg, 0.0, 0.02, &h, &bad_v, &f, None,
    ));
    assert!(e.to_string().contains("cell 1: ground variance"), "{e}");
    let bad_f = [FLAG_GROUND, 7, FLAG_GAP];
    let e = err(ElevationMap::from_cells(
        cfg, 0.0, 0.02, &h, &v, &bad_f, None,
    ));
    assert!(e.to_string().contains("unknown flag 7"), "{e}");
    // Unknown cells may carry anything (the message's NaN or negative variance).
    let loose_v = [1e-6, 1e-6, -1.0];
    let loose_h = [0.0, 0.01, f64::NAN];
    assert!(ElevationMap::from_cells(cfg, 0.0, 0.02, &loose_h, &loose_v, &f, None).is_ok());

    for extent in [(0.06, 0.0), (f64::NAN, 0.0), (-1.0, 0.06), (0.0, 5.0)] {
        let e = err(ElevationMap::from_cells(
            cfg,
            0.01,
            0.02,
            &h,
            &v,
            &f,
            Some(extent),
        ));
        assert!(
            matches!(e, PerceptionError::BadExtent { .. }),
            "{extent:?}: {e}"
        );
    }
}

#[test]
fn same_seed_gives_the_same_map() {
    let truth = Terrain::from_toml_str(BOX).unwrap();
    let cam = Camera::default();
    let (a, _) = walk(&truth, &cam, MapConfig::default(), 1.0, 11);
    let (b, _) = walk(&truth, &cam, MapConfig::default(), 1.0, 11);
    let (c, _) = walk(&truth, &cam, MapConfig::default(), 1.0, 12);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.flags(), b.flags());
    assert_eq!(
        a.to_terrain(&Terrain::flat()),
        b.to_terrain(&Terrain::flat())
    );
    assert_ne!(bits(&a), bits(&c));
    // Noisy, the box still shows: its edges within a cell, and no other faces.
    for m in [&a, &c] {
        let f = faces(&m.to_terrain(&Terrain::flat()));
        assert_eq!(f.len(), 2, "{f:?}");
        assert!((f[0].0 - 1.6).abs() <= 0.0201 && f[0].2 > f[0].1, "{f:?}");
        assert!((f[1].0 - 1.9).abs() <= 0.0201 && f[1].2 < f[1].1, "{f:?}");
    }
}

/// Walk from x = -0.5 to `x_end` in 1.5 cm steps (a scan per 1.5 cm, as a walker at 0.5 m/s with
/// a 30 Hz camera), the camera 1 m above the ground under it; `each` sees the map after every
/// scan.
fn dense_walk(
    truth: &Terrain,
    x_end: f64,
    seed: u64,
    cfg: MapConfig,
    mut each: impl FnMut(&ElevationMap, f64),
) -> ElevationMap {
    let cam = Camera::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut map = ElevationMap::new(cfg);
    let mut k = 0;
    loop {
        let x = -0.5 + 0.015 * k as f64;
        if x > x_end + 1e-9 {
            return map;
        }
        let p = pose(x);
        let p = SensorPose {
            z: p.z + truth.height(x),
            ..p
        };
        map.integrate(&cast(truth, &p, &cam, &mut rng), &p, &cam);
        each(&map, x);
        k += 1;
    }
}

/// Slanted rays reach only a centimetre or two into a gap 3-5 cm wide before they meet its far
/// wall, never the 5 cm below the lips a measured height needs (issue 11: 5-link courses 5 and
/// 21 planned over 3.5 and 3.7 cm gaps the map did not hold). The free rays find them, with
/// range noise, from 0.8 m away (the 5-link's next footholds but one).
#[test]
fn narrow_gaps_are_mapped_from_most_of_a_metre_away() {
    for (k, w) in [0.03, 0.035, 0.04, 0.05].into_iter().enumerate() {
        let g0 = 2.0 + 0.007 * k as f64;
        let truth = Terrain::new(
            "narrow gap",
            vec![[-2.0, 0.0], [10.0, 0.0]],
            vec![[g0, g0 + w]],
            0.0,
        )
        .unwrap();
        for seed in 1..=3 {
            // the camera at x = 1.2: the gap 0.8 m ahead, rays 50 degrees down
            let map = dense_walk(&truth, 1.2, seed, MapConfig::default(), |_, _| {});
            let dx = map.cells().1;
            let gaps = map.gaps();
            // (the far lip within two cells: a cell the far wall's hits pulled down stays a
            // gap until it is seen back at the ground's height)
            assert_eq!(gaps.len(), 1, "{w} m gap, seed {seed}: {gaps:?}");
            assert!(
                gaps[0][0] <= g0 + 1.01 * dx
                    && gaps[0][0] >= g0 - 1.01 * dx
                    && gaps[0][1] >= g0 + w - 1.01 * dx
                    && gaps[0][1] <= g0 + w + 2.01 * dx,
                "{w} m gap at {g0}, seed {seed}: {gaps:?}"
            );
            // with the measured heights' 5 cm for free rays too (and no dip), the gap is not
            // there
            let old = MapConfig {
                free_gap_depth_m: 0.05,
                dip_gap_depth_m: 1.0,
                ..MapConfig::default()
            };
            let map = dense_walk(&truth, 1.2, seed, old, |_, _| {});
            assert!(map.gaps().is_empty(), "{w} m gap, seed {seed}");
        }
    }
}

/// The free rays' 1 cm gap depth carves no gap into solid ground under range noise: ramps,
/// steps up and down and boxes of the generated courses' sizes, walked over with 5 mm noise.
#[test]
fn noisy_scans_of_solid_ground_map_no_gap() {
    let courses = [
        vec![[-2.0, 0.0], [1.0, 0.0], [2.0, -0.07], [10.0, -0.07]],
        vec![[-2.0, 0.0], [1.5, 0.0], [1.5, -0.05], [10.0, -0.05]],
        vec![[-2.0, 0.0], [1.5, 0.0], [1.5, 0.03], [10.0, 0.03]],
        vec![
            [-2.0, 0.0],
            [1.5, 0.0],
            [1.5, 0.05],
            [1.7, 0.05],
            [1.7, 0.0],
            [2.3, 0.0],
            [2.3, -0.04],
            [10.0, -0.04],
        ],
    ];
    for (c, profile) in courses.into_iter().enumerate() {
        let truth = Terrain::new("solid", profile, vec![], 0.0).unwrap();
        for seed in 1..=4 {
            // after every scan, not only at the end: the far end of what is seen and the
            // shadows behind edges are where free rays pass below the last ground seen
            dense_walk(&truth, 3.0, seed, MapConfig::default(), |map, x| {
                assert!(
                    map.gaps().is_empty(),
                    "course {c}, seed {seed}, camera at {x} m: {:?}",
                    map.gaps()
                )
            });
        }
    }
}

/// From further than the free rays reach, the rays that fall into a narrow gap meet its far
/// wall millimetres below the lips: the cell is lower than the ground on both sides (issue 11:
/// CGW courses 44, 22, 93 of the 100-course campaign saw 3-5 cm gaps 1.1-1.3 m ahead, after
/// the foothold next to them was committed). With the dip, every gap is mapped from more than
/// 2.4 m away and stays mapped on every later scan (the map's hysteresis) (5-link course 5 lost a 3.5 cm gap whose far
/// wall pulled two cells down together while each was measured against the lowest of its
/// neighbours, the other); with the free rays alone, later.
#[test]
fn narrow_gaps_are_mapped_as_they_come_into_view() {
    for w in [0.03, 0.035, 0.04, 0.05] {
        let g0 = 3.0;
        let truth = Terrain::new(
            "narrow gap",
            vec![[-2.0, 0.0], [10.0, 0.0]],
            vec![[g0, g0 + w]],
            0.0,
        )
        .unwrap();
        for seed in 1..=3 {
            // where the gap is first mapped, and where it is lost again after that
            let first_seen = |cfg: MapConfig| {
                let (mut first, mut lost) = (None, None);
                dense_walk(&truth, 2.5, seed, cfg, |m, x| {
                    if first.is_none() && !m.gaps().is_empty() {
                        first = Some((g0 - x, m.gaps()));
                    } else if first.is_some() && lost.is_none() && m.gaps().is_empty() {
                        lost = Some(g0 - x);
                    }
                });
                (first, lost)
            };
            let (first, lost) = first_seen(MapConfig::default());
            let (ahead, gaps) = first.expect("the gap is mapped");
            assert!(ahead > 2.4, "{w} m gap, seed {seed}: seen {ahead} m ahead");
            assert_eq!(
                lost, None,
                "{w} m gap, seed {seed}: seen {ahead} m ahead, then lost"
            );
            assert_eq!(gaps.len(), 1, "{w} m gap, seed {seed}: {gaps:?}");
            assert!(
                gaps[0][0] >= g0 - 0.0201 && gaps[0][1] <= g0 + w + 0.0201,
                "{w} m gap, seed {seed}: {gaps:?}"
            );
            let no_dip = MapConfig {
                dip_gap_depth_m: 1.0,
                ..MapConfig::default()
            };
            let later = first_seen(no_dip).0.map_or(0.0, |(a, _)| a);
            // (a 5 cm gap's free rays show it as soon as the dip does)
            assert!(
                later < ahead || (w >= 0.05 && later <= ahead),
                "{w} m gap, seed {seed}: {later} vs {ahead}"
            );
        }
    }
}
