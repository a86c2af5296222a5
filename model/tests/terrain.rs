use footfall_model::terrain::*;

/// The example from the design doc.
const DESIGN: &str = r#"
name = "two boxes"
# polyline of [x, z] points with x non-decreasing; repeat an x for a vertical face
profile = [[-2.0, 0.0], [1.5, 0.0], [1.5, 0.06], [1.8, 0.06], [1.8, 0.0], [12.0, 0.0]]
# optional: intervals [x0, x1] with no ground at all (a foot there falls through)
gaps = [[4.0, 4.25]]
# optional: a constant slope in radians added to the profile, positive downhill in +x
slope = 0.0
# optional: an explicit terrain-cost point cloud [[x, cost], ...]; when absent the cost is
# derived from the profile (edges, corners, height changes and gaps cost more)
cost = [[0.0, 0.0], [2.0, 1.0]]
"#;

const EPS: f64 = 1e-9;

fn design() -> Terrain {
    Terrain::from_toml_str(DESIGN).expect("design example parses")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

/// Parse `text`, expecting an error; return it with its message.
fn err(text: &str) -> (TerrainError, String) {
    match Terrain::from_toml_str(text) {
        Ok(t) => panic!("expected an error, parsed {t:?}"),
        Err(e) => {
            let msg = e.to_string();
            (e, msg)
        }
    }
}

/// Parse `text`, expecting `Invalid` for `key`; return the message.
fn invalid_key(text: &str, key: &str) -> String {
    let (e, msg) = err(text);
    match e {
        TerrainError::Invalid { key: k, .. } => assert_eq!(k, key, "{msg}"),
        other => panic!("expected Invalid for `{key}`, got {other:?}"),
    }
    assert!(msg.contains(&format!("`{key}`")), "{msg}");
    msg
}

#[test]
fn design_example_parses() {
    let t = design();
    assert_eq!(t.name, "two boxes");
    assert_eq!(t.profile.len(), 6);
    assert_eq!(t.profile[2], [1.5, 0.06]);
    assert_eq!(t.gaps, vec![[4.0, 4.25]]);
    assert_eq!(t.slope, 0.0);
    assert_eq!(t.cost, Some(vec![[0.0, 0.0], [2.0, 1.0]]));
    assert_eq!(t.x_range(), (-2.0, 12.0));
    assert_eq!(t.kinks(), vec![1.5, 1.8]);
}

#[test]
fn optional_keys_default_and_integers_are_numbers() {
    let t = Terrain::from_toml_str("profile = [[0, 0], [3, 1]]").unwrap();
    assert_eq!(t.name, "unnamed");
    assert_eq!(t.profile, vec![[0.0, 0.0], [3.0, 1.0]]);
    assert!(t.gaps.is_empty());
    assert_eq!(t.slope, 0.0);
    assert_eq!(t.cost, None);
    assert!(t.kinks().is_empty());
}

#[test]
fn heights_on_and_around_the_box() {
    let t = design();
    assert_eq!(t.height(0.0), 0.0);
    assert_eq!(t.height(1.65), 0.06); // box top
    assert_eq!(t.height(1.5), 0.06); // exactly at the rising face: the higher side
    assert_eq!(t.height(1.8), 0.06); // exactly at the falling face: the higher side
    assert_eq!(t.height(1.5 - EPS), 0.0); // just left of the rising face
    assert_eq!(t.height(1.5 + EPS), 0.06); // just right of it
    assert_eq!(t.height(1.8 - EPS), 0.06);
    assert_eq!(t.height(1.8 + EPS), 0.0);
    // Beyond the ends the profile continues horizontally.
    assert_eq!(t.height(-50.0), 0.0);
    assert_eq!(t.height(50.0), 0.0);
    // height ignores gaps
    assert_eq!(t.height(4.1), 0.0);
}

#[test]
fn interpolation_and_ends_of_a_ramp() {
    let t = Terrain::from_toml_str("profile = [[0.0, 0.0], [2.0, 1.0], [4.0, 1.0]]").unwrap();
    assert!(close(t.height(1.0), 0.5));
    assert!(close(t.height(0.5), 0.25));
    assert_eq!(t.height(2.0), 1.0);
    assert_eq!(t.height(3.0), 1.0);
    assert_eq!(t.height(-1.0), 0.0); // left end height
    assert_eq!(t.height(9.0), 1.0); // right end height
    assert_eq!(t.kinks(), vec![2.0]);
    assert_eq!(t.x_range(), (0.0, 4.0));

    assert!(close(t.dzdx(1.0), 0.5));
    assert!(close(t.dzdx(0.0), 0.5)); // at a vertex: segment to the right
    assert_eq!(t.dzdx(2.0), 0.0); // at the break: segment to the right
    assert!(close(t.dzdx(2.0 - EPS), 0.5));
    assert_eq!(t.dzdx(-1.0), 0.0); // beyond the ends: horizontal
    assert_eq!(t.dzdx(4.0), 0.0);
    assert_eq!(t.dzdx(9.0), 0.0);
}

#[test]
fn dzdx_at_faces_uses_the_right_segment() {
    let t = Terrain::from_toml_str(
        "profile = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.5], [2.0, 1.0], [2.0, 0.0], [3.0, 0.0]]",
    )
    .unwrap();
    assert!(close(t.dzdx(1.0), 0.5)); // right of the rising face: ramp 0.5 -> 1.0
    assert_eq!(t.dzdx(1.0 - EPS), 0.0);
    assert_eq!(t.dzdx(2.0), 0.0); // right of the falling face: flat
    assert!(close(t.dzdx(2.0 - EPS), 0.5));
    assert_eq!(t.height(1.0), 0.5);
    assert_eq!(t.height(2.0), 1.0);
    assert!(close(t.height(1.5), 0.75));
    assert_eq!(t.kinks(), vec![1.0, 2.0]);
}

#[test]
fn positive_slope_is_downhill_in_plus_x() {
    let s: f64 = 0.1;
    let t = Terrain::sloped(s);
    assert_eq!(t.name, "slope");
    assert_eq!(t.slope, s);
    assert!(t.height(1.0) < t.height(0.0));
    assert_eq!(t.height(0.0), 0.0);
    assert!(close(t.height(1.0), -s.tan()));
    assert!(close(t.height(-2.0), 2.0 * s.tan()));
    assert!(close(t.dzdx(1.0), -s.tan()));
    // beyond the profile ends the slope term still applies
    assert!(close(t.height(2e6), -2e6 * s.tan()));
    assert!(close(t.dzdx(2e6), -s.tan()));

    // The slope key adds to a file's profile.
    let text = DESIGN.replace("slope = 0.0", "slope = 0.1");
    let t = Terrain::from_toml_str(&text).unwrap();
    assert!(close(t.height(1.65), 0.06 - 1.65 * s.tan()));
    assert!(close(t.dzdx(1.65), -s.tan()));
    assert!(close(t.height(1.5), 0.06 - 1.5 * s.tan()));
    match t.ground(3.0) {
        Ground::Solid { z, dzdx } => {
            assert!(close(z, -3.0 * s.tan()));
            assert!(close(dzdx, -s.tan()));
        }
        g => panic!("expected solid ground, got {g:?}"),
    }
}

#[test]
fn flat_is_flat() {
    let t = Terrain::flat();
    assert_eq!(t.name, "flat");
    assert_eq!(t.profile, vec![[-1e6, 0.0], [1e6, 0.0]]);
    assert!(t.gaps.is_empty());
    assert_eq!(t.slope, 0.0);
    assert_eq!(t.cost, None);
    for x in [-1e7, -3.0, 0.0, 0.7, 1e7] {
        assert_eq!(t.height(x), 0.0);
        assert_eq!(t.dzdx(x), 0.0);
        assert_eq!(t.ground(x), Ground::Solid { z: 0.0, dzdx: 0.0 });
    }
    assert_eq!(t.clearance(0.3, 0.2), 0.2);
    assert_eq!(t.x_range(), (-1e6, 1e6));
    assert!(t.kinks().is_empty());
}

#[test]
fn gaps_are_detected_strictly_inside() {
    let t = design();
    assert_eq!(
        t.ground(4.1),
        Ground::Gap {
            x0: 4.0,
            x1: 4.25,
            lip_z: 0.0
        }
    );
    assert_eq!(t.ground(4.0), Ground::Solid { z: 0.0, dzdx: 0.0 });
    assert_eq!(t.ground(4.25), Ground::Solid { z: 0.0, dzdx: 0.0 });
    assert_eq!(t.ground(3.99), Ground::Solid { z: 0.0, dzdx: 0.0 });
    assert_eq!(t.ground(1.65), Ground::Solid { z: 0.06, dzdx: 0.0 });
}

#[test]
fn gap_lip_is_the_lower_lip() {
    // Lips at different heights: the gap spans the step from 0.3 down to 0.1.
    let t = Terrain::from_toml_str(
        "profile = [[0.0, 0.3], [2.0, 0.3], [2.0, 0.1], [5.0, 0.1]]\n\
         gaps = [[1.0, 1.5], [1.8, 2.4]]",
    )
    .unwrap();
    assert_eq!(
        t.ground(2.2),
        Ground::Gap {
            x0: 1.8,
            x1: 2.4,
            lip_z: 0.1
        }
    );
    assert_eq!(
        t.ground(1.2),
        Ground::Gap {
            x0: 1.0,
            x1: 1.5,
            lip_z: 0.3
        }
    );
    assert_eq!(t.ground(1.6), Ground::Solid { z: 0.3, dzdx: 0.0 });

    // With a slope the far (downhill) lip is lower.
    let text = "profile = [[0.0, 0.0], [10.0, 0.0]]\ngaps = [[1.0, 1.5]]\nslope = 0.2";
    let t = Terrain::from_toml_str(text).unwrap();
    match t.ground(1.2) {
        Ground::Gap { x0, x1, lip_z } => {
            assert_eq!((x0, x1), (1.0, 1.5));
            assert!(close(lip_z, -1.5 * 0.2f64.tan()));
        }
        g => panic!("expected a gap, got {g:?}"),
    }
}

#[test]
fn clearance_is_height_above_ground_and_infinite_in_gaps() {
    let t = design();
    assert!(close(t.clearance(1.65, 0.1), 0.04));
    assert!(close(t.clearance(0.5, 0.1), 0.1));
    assert!(close(t.clearance(1.65, 0.0), -0.06)); // below the box top
    assert_eq!(t.clearance(4.1, -3.0), f64::INFINITY);
    assert_eq!(t.clearance(4.0, 0.0), 0.0);
    let t = Terrain::sloped(0.1);
    assert!(close(t.clearance(2.0, 0.0), 2.0 * 0.1f64.tan()));
}

#[test]
fn serializes_and_parses_back() {
    for t in [design(), Terrain::flat(), Terrain::sloped(-0.05)] {
        let text = toml::to_string(&t).unwrap();
        assert_eq!(Terrain::from_toml_str(&text).unwrap(), t, "{text}");
    }
}

// ---- errors ----

#[test]
fn unknown_key_is_named() {
    let (e, msg) = err("profile = [[0.0, 0.0], [1.0, 0.0]]\nslop = 0.1");
    assert!(
        matches!(&e, TerrainError::UnknownKey(k) if k == "slop"),
        "{e:?}"
    );
    assert_eq!(
        msg,
        "terrain file: unknown key `slop` (expected one of name, profile, gaps, slope, cost)"
    );
    // a table is a key too
    let (e, _) = err("profile = [[0.0, 0.0], [1.0, 0.0]]\n[meta]\nauthor = \"me\"");
    assert!(
        matches!(&e, TerrainError::UnknownKey(k) if k == "meta"),
        "{e:?}"
    );
}

#[test]
fn decreasing_profile_x_names_the_index() {
    let msg = invalid_key(
        "profile = [[0.0, 0.0], [1.0, 0.0], [1.5, 0.0], [1.2, 0.0]]",
        "profile[3]",
    );
    assert_eq!(
        msg,
        "terrain file: `profile[3]`: x decreases (1.2 after 1.5)"
    );
}

#[test]
fn at_most_one_face_per_x() {
    invalid_key(
        "profile = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.1], [1.0, 0.2], [2.0, 0.2]]",
        "profile[3]",
    );
}

#[test]
fn too_short_or_missing_profile() {
    let msg = invalid_key("profile = []", "profile");
    assert!(msg.contains("at least 2"), "{msg}");
    invalid_key("profile = [[0.0, 0.0]]", "profile");
    invalid_key("name = \"nothing\"", "profile");
    invalid_key("", "profile");
}

#[test]
fn bad_gaps() {
    let p = "profile = [[0.0, 0.0], [9.0, 0.0]]\n";
    let msg = invalid_key(&format!("{p}gaps = [[4.25, 4.0]]"), "gaps[0]");
    assert!(msg.contains("x0"), "{msg}");
    invalid_key(&format!("{p}gaps = [[1.0, 2.0], [4.0, 4.0]]"), "gaps[1]");
    invalid_key(&format!("{p}gaps = [[1.0, 2.0], [1.5, 3.0]]"), "gaps[1]"); // overlap
    invalid_key(&format!("{p}gaps = [[5.0, 6.0], [1.0, 2.0]]"), "gaps[1]"); // unsorted
                                                                            // touching gaps are allowed
    let t = Terrain::from_toml_str(&format!("{p}gaps = [[1.0, 2.0], [2.0, 3.0]]")).unwrap();
    assert!(matches!(t.ground(2.0), Ground::Solid { .. }));
    assert!(matches!(t.ground(2.5), Ground::Gap { x0, .. } if x0 == 2.0));
}

#[test]
fn non_finite_numbers_are_rejected_naming_the_key() {
    let p = "profile = [[0.0, 0.0], [9.0, 0.0]]\n";
    let msg = invalid_key("profile = [[0.0, 0.0], [nan, 0.0]]", "profile[1]");
    assert!(msg.contains("finite"), "{msg}");
    invalid_key("profile = [[0.0, inf], [1.0, 0.0]]", "profile[0]");
    invalid_key("profile = [[-inf, 0.0], [1.0, 0.0]]", "profile[0]");
    invalid_key(&format!("{p}gaps = [[1.0, +inf]]"), "gaps[0]");
    invalid_key(&format!("{p}slope = nan"), "slope");
    invalid_key(&format!("{p}slope = -inf"), "slope");
    invalid_key(&format!("{p}cost = [[0.0, 0.0], [1.0, nan]]"), "cost[1]");
}

#[test]
fn unreasonable_slope() {
    let p = "profile = [[0.0, 0.0], [9.0, 0.0]]\n";
    invalid_key(&format!("{p}slope = 1.0"), "slope");
    invalid_key(&format!("{p}slope = -1.2"), "slope");
    assert!(Terrain::from_toml_str(&format!("{p}slope = -0.99")).is_ok());
}

#[test]
fn bad_cost() {
    let p = "profile = [[0.0, 0.0], [9.0, 0.0]]\n";
    invalid_key(&format!("{p}cost = [[0.0, 0.0], [1.0, -0.5]]"), "cost[1]");
    invalid_key(&format!("{p}cost = [[1.0, 0.0], [0.5, 1.0]]"), "cost[1]");
    invalid_key(&format!("{p}cost = []"), "cost");
}

#[test]
fn bad_type_names_the_key_and_line() {
    let msg = invalid_key(
        "name = \"x\"\nprofile = [[0.0, 0.0], [9.0, 0.0]]\nslope = \"steep\"",
        "slope",
    );
    assert!(msg.contains("line 3"), "{msg}");
    assert!(msg.contains("steep"), "{msg}");

    let msg = invalid_key("name = 3\nprofile = [[0.0, 0.0], [9.0, 0.0]]", "name");
    assert!(msg.contains("line 1"), "{msg}");

    let msg = invalid_key(
        "profile = [\n  [0.0, 0.0],\n  [1.0, \"high\"],\n  [2.0, 0.0],\n]",
        "profile[1]",
    );
    assert!(msg.contains("line 3"), "{msg}");

    // wrong arity of a point
    invalid_key("profile = [[0.0, 0.0], [1.0, 0.0, 5.0]]", "profile[1]");
    invalid_key("profile = [[0.0, 0.0], [1.0]]", "profile[1]");
    invalid_key("profile = [0.0, 1.0]", "profile[0]");
    invalid_key("profile = 3", "profile");
    invalid_key(
        "profile = [[0.0, 0.0], [9.0, 0.0]]\ngaps = [[1.0, 2.0], \"x\"]",
        "gaps[1]",
    );
    invalid_key("profile = [[0.0, 0.0], [9.0, 0.0]]\ncost = 1.0", "cost");
}

#[test]
fn syntax_error_has_line() {
    let (e, msg) = err("name = \"x\"\nprofile = [[0.0, 0.0], [9.0, 0.0]\nslope = 0.0");
    assert!(matches!(e, TerrainError::Syntax(_)), "{e:?}");
    assert!(msg.starts_with("terrain file: "), "{msg}");
    assert!(msg.contains("line"), "{msg}");
    let (e, _) = err("profile = [[0.0, 0.0], [9.0, 0.0]]\nslope = 0.1\nslope = 0.2");
    assert!(matches!(e, TerrainError::Syntax(_)), "{e:?}");
}

#[test]
fn queries_do_not_panic_on_degenerate_terrain() {
    // Hand-built, unvalidated values must not make the hot-path queries panic.
    let mut t = Terrain::flat();
    t.profile.clear();
    assert_eq!(t.height(1.0), 0.0);
    assert_eq!(t.dzdx(1.0), 0.0);
    assert_eq!(t.x_range(), (0.0, 0.0));
    assert!(t.kinks().is_empty());
    t.profile = vec![[1.0, 2.0]];
    assert_eq!(t.height(0.0), 2.0);
    assert_eq!(t.height(5.0), 2.0);
    assert_eq!(t.dzdx(1.0), 0.0);
    let _ = design().ground(f64::NAN);
    let _ = design().clearance(f64::NAN, 0.0);
}

#[test]
fn the_outline_to_draw_breaks_at_gaps_and_keeps_faces_vertical() {
    let t = Terrain::from_toml_str(
        "profile = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.1], [3.0, 0.1]]\ngaps = [[2.0, 2.5]]\n",
    )
    .unwrap();
    let runs = t.outline(0.0, 3.0);
    assert_eq!(runs.len(), 2, "{runs:?}");
    // the face at 1.0 m drawn vertical: a point at its foot and one at its top at x = 1.0
    let face: Vec<&(f64, f64)> = runs[0]
        .iter()
        .filter(|p| (p.0 - 1.0).abs() < 1e-6)
        .collect();
    assert!(
        face.iter().any(|p| p.1 == 0.0) && face.iter().any(|p| p.1 == 0.1),
        "{face:?}"
    );
    assert!(runs[0].last().unwrap().0 <= 2.0 && runs[1][0].0 >= 2.5);
    assert!(runs.iter().flatten().all(|p| p.1 == t.height(p.0)));
}
