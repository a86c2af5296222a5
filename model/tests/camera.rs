//! The range camera against closed-form geometry: flat and sloped planes, a box (front face, top,
//! shadow), a gap (far wall or nothing), the range limit and the field of view, the noise.

use footfall_model::camera::{cast, ray_direction, Camera, Scan, SensorPose};
use footfall_model::terrain::Terrain;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const BOX: &str = include_str!("../../deploy/terrains/box.toml");
const GAP: &str = include_str!("../../deploy/terrains/gap-course.toml");

fn exact(rays: usize, range_max_m: f64) -> Camera {
    Camera {
        range_max_m,
        rays,
        noise_std_m: 0.0,
        ..Camera::default()
    }
}

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(1)
}

/// Depression angle (below the horizontal) of every ray.
fn depressions(scan: &Scan, pose: &SensorPose, cam: &Camera) -> Vec<f64> {
    scan.angles
        .iter()
        .map(|&a| {
            let (c, s) = ray_direction(pose, cam, a);
            (-s).atan2(c)
        })
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn flat_plane_ranges_are_height_over_sine() {
    let cam = exact(101, 10.0);
    for pose in [
        SensorPose {
            x: 0.0,
            z: 1.0,
            pitch_rad: 0.0,
        },
        SensorPose {
            x: 3.7,
            z: 0.8,
            pitch_rad: 0.15,
        },
    ] {
        let scan = cast(&Terrain::flat(), &pose, &cam, &mut rng());
        assert_eq!(scan.angles.len(), 101);
        assert_eq!(scan.ranges.len(), 101);
        assert!(close(scan.angles[0], -0.4) && close(scan.angles[100], 0.4));
        for (d, r) in depressions(&scan, &pose, &cam).iter().zip(&scan.ranges) {
            let want = pose.z / d.sin();
            assert!(close(*r, want), "range {r}, closed form {want}");
        }
    }
}

#[test]
fn sloped_plane_ranges_match_closed_form() {
    let slope = 0.1_f64;
    let terrain = Terrain::sloped(slope);
    let cam = exact(61, 10.0);
    let pose = SensorPose {
        x: 2.0,
        z: 1.0,
        pitch_rad: -0.05,
    };
    let scan = cast(&terrain, &pose, &cam, &mut rng());
    let tan = slope.tan();
    for (&a, &r) in scan.angles.iter().zip(&scan.ranges) {
        let (c, s) = ray_direction(&pose, &cam, a);
        // pz + t s = -(px + t c) tan(slope)
        let want = -(pose.z + pose.x * tan) / (s + c * tan);
        assert!(close(r, want), "range {r}, closed form {want}");
    }
}

#[test]
fn box_front_face_top_and_shadow_match_closed_form() {
    let terrain = Terrain::from_toml_str(BOX).unwrap();
    // The box: x in [1.6, 1.9], top at 0.02.
    let (x0, x1, top) = (1.6, 1.9, 0.02);
    let cam = exact(4001, 10.0);
    let pose = SensorPose {
        x: 0.0,
        z: 1.0,
        pitch_rad: 0.0,
    };
    let scan = cast(&terrain, &pose, &cam, &mut rng());
    let mut cases = [0usize; 4];
    for (d, &r) in depressions(&scan, &pose, &cam).iter().zip(&scan.ranges) {
        let (s, c, t) = (d.sin(), d.cos(), d.tan());
        let x_ground = pose.z / t;
        let (want, case) = if x_ground < x0 {
            (pose.z / s, 0) // ground before the box
        } else if pose.z - x0 * t <= top {
            (x0 / c, 1) // the front face
        } else if (pose.z - top) / t <= x1 {
            ((pose.z - top) / s, 2) // the top
        } else {
            (pose.z / s, 3) // ground beyond the box (past its shadow)
        };
        cases[case] += 1;
        assert!(close(r, want), "case {case}: range {r}, closed form {want}");
    }
    assert!(cases.iter().all(|&n| n > 0), "every case seen: {cases:?}");
    // The shadow: no ray ends on the ground just behind the box.
    let shadow_end = x1 * pose.z / (pose.z - top);
    for (d, &r) in depressions(&scan, &pose, &cam).iter().zip(&scan.ranges) {
        let x = r * d.cos();
        assert!(
            !(x > x1 + 1e-9 && x < shadow_end - 1e-9),
            "hit at {x} in the shadow"
        );
    }
}

#[test]
fn gap_returns_far_wall_or_nothing() {
    let terrain = Terrain::from_toml_str(GAP).unwrap();
    let (g0, g1) = (terrain.gaps[0][0], terrain.gaps[0][1]);
    let pose = SensorPose {
        x: 1.0,
        z: 1.0,
        pitch_rad: 0.0,
    };
    for range_max in [10.0, 1.9] {
        let cam = exact(2001, range_max);
        let scan = cast(&terrain, &pose, &cam, &mut rng());
        let mut into_gap = 0;
        for (d, &r) in depressions(&scan, &pose, &cam).iter().zip(&scan.ranges) {
            let x_ground = pose.x + pose.z / d.tan();
            let want = if x_ground > g0 && x_ground < g1 {
                into_gap += 1;
                // The far wall at x = g1, below the lip.
                let t = (g1 - pose.x) / d.cos();
                assert!(pose.z - t * d.sin() < 0.0);
                t
            } else {
                pose.z / d.sin()
            };
            let want = if want <= range_max {
                want
            } else {
                f64::INFINITY
            };
            assert!(
                r == want || close(r, want),
                "range {r}, closed form {want} (range max {range_max})"
            );
        }
        assert!(into_gap > 10, "rays into the gap: {into_gap}");
    }
    // With the short range the wall is out of reach: the rays into the gap return nothing.
    let scan = cast(&terrain, &pose, &exact(2001, 1.9), &mut rng());
    assert!(scan.ranges.iter().any(|r| r.is_infinite()));
}

#[test]
fn nothing_is_seen_beyond_range_max() {
    let cam = exact(201, 2.0);
    let pose = SensorPose {
        x: 0.0,
        z: 1.0,
        pitch_rad: 0.0,
    };
    let scan = cast(&Terrain::flat(), &pose, &cam, &mut rng());
    let (mut near, mut far) = (0, 0);
    for (d, &r) in depressions(&scan, &pose, &cam).iter().zip(&scan.ranges) {
        if pose.z / d.sin() > cam.range_max_m {
            far += 1;
            assert_eq!(r, f64::INFINITY);
        } else {
            near += 1;
            assert!(r <= cam.range_max_m);
        }
    }
    assert!(near > 0 && far > 0, "{near} near, {far} far");
    // Looking up at the sky: nothing at all.
    let up = SensorPose {
        pitch_rad: -1.5,
        ..pose
    };
    let scan = cast(&Terrain::flat(), &up, &cam, &mut rng());
    assert!(scan.ranges.iter().all(|r| r.is_infinite()));
}

#[test]
fn nothing_is_seen_outside_the_fov() {
    let cam = exact(241, 10.0);
    let pose = SensorPose {
        x: 0.0,
        z: 1.0,
        pitch_rad: 0.0,
    };
    let flat = cast(&Terrain::flat(), &pose, &cam, &mut rng());
    // A high wall behind the camera and a 0.3 m block just below it, short of the lowest ray.
    let text = "profile = [[-5.0, 2.0], [-0.5, 2.0], [-0.5, 0.0], [0.1, 0.0], [0.1, 0.3], \
                [0.3, 0.3], [0.3, 0.0], [20.0, 0.0]]";
    let cluttered = Terrain::from_toml_str(text).unwrap();
    let scan = cast(&cluttered, &pose, &cam, &mut rng());
    for (r, f) in scan.ranges.iter().zip(&flat.ranges) {
        assert!(close(*r, *f), "{r} vs {f} on flat ground");
    }
    // Turned around, the same camera does see the wall (so the test above can fail).
    let back = SensorPose {
        pitch_rad: std::f64::consts::PI - 2.0 * cam.pitch_rad,
        ..pose
    };
    let seen = cast(&cluttered, &back, &cam, &mut rng());
    let flat_back = cast(&Terrain::flat(), &back, &cam, &mut rng());
    let differ = seen
        .ranges
        .iter()
        .zip(&flat_back.ranges)
        .filter(|(r, f)| !close(**r, **f))
        .count();
    assert!(differ > 10, "{differ} rays see the wall");
}

#[test]
fn noise_is_gaussian_and_seeded() {
    let cam = Camera {
        noise_std_m: 0.01,
        ..Camera::default()
    };
    let pose = SensorPose {
        x: 0.0,
        z: 1.0,
        pitch_rad: 0.0,
    };
    let truth = cast(
        &Terrain::flat(),
        &pose,
        &exact(cam.rays, cam.range_max_m),
        &mut rng(),
    );
    let mut r = ChaCha8Rng::seed_from_u64(42);
    let mut e = Vec::new();
    for _ in 0..40 {
        let scan = cast(&Terrain::flat(), &pose, &cam, &mut r);
        e.extend(scan.ranges.iter().zip(&truth.ranges).map(|(a, b)| a - b));
    }
    let n = e.len() as f64;
    let mean = e.iter().sum::<f64>() / n;
    let std = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 0.001, "mean {mean}");
    assert!((std - 0.01).abs() < 0.0005, "std {std}");
    let a = cast(
        &Terrain::flat(),
        &pose,
        &cam,
        &mut ChaCha8Rng::seed_from_u64(9),
    );
    let b = cast(
        &Terrain::flat(),
        &pose,
        &cam,
        &mut ChaCha8Rng::seed_from_u64(9),
    );
    let c = cast(
        &Terrain::flat(),
        &pose,
        &cam,
        &mut ChaCha8Rng::seed_from_u64(10),
    );
    assert_eq!(a, b);
    assert_ne!(a, c);
}
