//! CDR encoding: round trips, field-for-field agreement with an independent decoder (Python's
//! mcap-ros2-support reading only the schema text), and rejection of bad bytes.

use footfall_msgs::*;
use serde_json::json;

fn h(seq: u64) -> Header {
    Header {
        stamp_ns: 1_234_567_890_123 + seq,
        seq,
        source: "test-node".into(),
    }
}

fn plan() -> PlanMsg {
    PlanMsg {
        header: h(6),
        first_step: 12,
        based_on_impact: 11,
        nx: 2,
        nu: 1,
        x: vec![0.1, 0.2, 0.3, 0.4],
        u: vec![5.0, 6.0],
        k: vec![-1.0, -2.0, -3.0, -4.0],
        u_min: vec![0.0],
        u_max: vec![10.0],
        footholds: vec![1.5, 2.0],
        energy: vec![10.5, 10.4],
        step_period_s: 0.7,
        iterations: 4,
        cost: 1.25,
        solve_time_s: 0.031,
        status: "converged".into(),
        continued_reason: String::new(),
        placement: vec![PlanMsg::PLACED_UNKNOWN, PlanMsg::PLACED_SHED],
        capture_energy: vec![9.75, 9.5],
    }
}

/// One populated value of every message type, as (type, schema, CDR, JSON of the fields).
fn cases() -> Vec<serde_json::Value> {
    fn case<M: Message>(m: M) -> serde_json::Value {
        let bytes = encode(&m);
        // a round trip through our own decoder first
        let back: M = decode(&bytes).unwrap();
        assert_eq!(format!("{back:?}"), format!("{m:?}"));
        let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
        json!({"type": M::TYPE_NAME, "schema": M::SCHEMA, "cdr": hex,
               "expected": serde_json::to_value(&m).unwrap()})
    }
    vec![
        case(Feedback {
            header: h(0),
            position: vec![0.1, -0.2],
            velocity: vec![1.5, -2.5],
            effort: vec![3.0, 0.0],
            imu_angle: 0.11,
            imu_rate: -1.4,
            contact: [true, false],
        }),
        case(RobotState {
            header: h(1),
            step: 3,
            time_in_step_s: 0.25,
            mode: 1,
            stance_x: 1.2,
            stance_z: 0.03,
            hip_x: 1.4,
            hip_z: 0.98,
            phi: vec![0.2, -0.3, 0.1],
            dphi: vec![-1.0, 2.0, 0.5],
            energy_j: 141.5,
        }),
        case(Impact {
            header: h(2),
            step: 4,
            model: "cgw".into(),
            x: vec![2.0, 0.53, -1.1, 0.3],
            u: vec![0.0, 6.9, 1.0, 2.0, 0.1, 0.2],
            source: 2,
            last_scan_seq: 77,
        }),
        case(Scan {
            header: h(3),
            sensor_x: 0.5,
            sensor_z: 1.0,
            sensor_pitch: 0.05,
            pose_variance: 1e-4,
            range_max: 3.0,
            fov: 1.0,
            mount_pitch: 0.6,
            noise_std: 0.002,
            angles: vec![-0.5, 0.0, 0.5],
            ranges: vec![1.1, 2.2, 2.9],
        }),
        case(TerrainMap {
            header: h(4),
            x0: -1.0,
            dx: 0.02,
            heights: vec![0.0, 0.06, 0.0],
            variances: vec![1e-6, 2e-6, -1.0],
            flags: vec![1, 2, 0],
            extent_min: -1.0,
            extent_max: -0.96,
            last_scan_seq: 9,
            profile_x: vec![-1.0, 0.0, 0.0, 1.0],
            profile_z: vec![0.0, 0.0, 0.06, 0.06],
            gaps: vec![0.4, 0.5],
            pose_x: 0.31,
            pose_z: 0.97,
            pose_pitch: -0.02,
            pose_cov: vec![1e-6, 0.0, 0.0, 0.0, 2e-6, 0.0, 0.0, 0.0, 3e-7],
            odom_x: 0.3,
            odom_z: 0.98,
        }),
        case(TerrainCost {
            header: h(5),
            x: vec![0.0, 0.5],
            cost: vec![0.1, 0.9],
            last_scan_seq: 9,
        }),
        case(plan()),
        case(PlannerStatus {
            header: h(7),
            step: 12,
            iterations: 5,
            cost: 2.5,
            solve_time_s: 0.04,
            deadline_s: 0.35,
            deadline_missed: false,
            status: "converged".into(),
            warnings: vec!["map stale".into(), "seeded 1 step".into()],
            continued_reason: "no feasible plan".into(),
        }),
        case(SimTruth {
            header: h(8),
            step: 2,
            stance_x: 1.0,
            stance_z: 0.0,
            hip_x: 1.2,
            hip_z: 0.97,
            phi: vec![0.1, 0.2],
            dphi: vec![-1.0, 1.0],
            energy_j: 140.0,
            fallen: false,
            stood: true,
        }),
        case(NodeConfig {
            header: h(9),
            node: "planner".into(),
            json: r#"{"model":"cgw","steps":5}"#.into(),
        }),
    ]
}

#[test]
fn every_message_decodes_field_for_field_with_mcap_ros2_support() {
    let cases = cases();
    assert_eq!(cases.len(), TOPICS.len(), "a case per topic type");
    let text = testing::check_cdr(&json!(cases))
        .unwrap_or_else(|report| panic!("independent decoder disagrees:\n{report}"));
    assert_eq!(
        text.lines().filter(|l| l.starts_with("ok ")).count(),
        TOPICS.len()
    );
}

#[test]
fn the_independent_decoder_catches_a_wrong_schema() {
    // the check itself can fail: a schema with two fields swapped must be reported
    let mut cases = cases();
    let c = &mut cases[0];
    let schema = c["schema"].as_str().unwrap().replace(
        "float64 imu_angle\nfloat64 imu_rate",
        "float64 imu_rate\nfloat64 imu_angle",
    );
    c["schema"] = json!(schema);
    let report = testing::check_cdr(&json!(cases[..1])).unwrap_err();
    assert!(report.contains("imu_angle"), "{report}");
}

#[test]
fn encoding_is_little_endian_cdr_with_the_encapsulation_header() {
    let b = encode(&plan());
    assert_eq!(&b[..4], &CDR_LE);
    // header.stamp_ns is the first field, 8-byte aligned right after the encapsulation header
    assert_eq!(
        u64::from_le_bytes(b[4..12].try_into().unwrap()),
        1_234_567_890_129
    );
}

#[test]
fn bad_bytes_are_rejected_with_a_reason() {
    let good = encode(&plan());
    assert!(matches!(decode::<PlanMsg>(&[]), Err(Invalid::Decode(_))));
    assert!(matches!(
        decode::<PlanMsg>(&[0, 0, 0, 0, 1, 2, 3]),
        Err(Invalid::Encapsulation(_))
    ));
    for cut in [5, 20, good.len() / 2, good.len() - 1] {
        assert!(
            decode::<PlanMsg>(&good[..cut]).is_err(),
            "truncated at {cut}"
        );
    }
    let garbage: Vec<u8> = CDR_LE
        .iter()
        .copied()
        .chain((0..400).map(|i| (i * 37 % 251) as u8))
        .collect();
    assert!(decode::<PlanMsg>(&garbage).is_err());

    let mut nan = plan();
    nan.k[2] = f64::NAN;
    let e = decode::<PlanMsg>(&encode(&nan)).unwrap_err();
    assert!(matches!(e, Invalid::NotFinite { field: "k", .. }), "{e}");
    assert!(e.to_string().contains("`k`"), "{e}");

    let mut short = plan();
    short.u.pop();
    let e = decode::<PlanMsg>(&encode(&short)).unwrap_err();
    assert!(e.to_string().contains("`u`"), "{e}");

    // a map's pose: finite, and a covariance of 9 entries or none
    let map = TerrainMap {
        dx: 0.02,
        pose_cov: vec![0.0; 4],
        ..Default::default()
    };
    let e = decode::<TerrainMap>(&encode(&map)).unwrap_err();
    assert!(e.to_string().contains("`pose_cov`"), "{e}");
    let map = TerrainMap {
        dx: 0.02,
        pose_x: f64::NAN,
        ..Default::default()
    };
    let e = decode::<TerrainMap>(&encode(&map)).unwrap_err();
    assert!(
        matches!(
            e,
            Invalid::NotFinite {
                field: "pose_x",
                ..
            }
        ),
        "{e}"
    );

    let mut huge = TerrainCost::default();
    huge.x = vec![0.0; MAX_ARRAY + 1];
    huge.cost = huge.x.clone();
    let e = decode::<TerrainCost>(&encode(&huge)).unwrap_err();
    assert!(matches!(e, Invalid::TooLong { field: "x", .. }), "{e}");

    // a sequence length far beyond the bytes present
    let one = TerrainCost {
        x: vec![1.0],
        cost: vec![2.0],
        ..Default::default()
    };
    let mut lie = encode(&one);
    // the length of `x`: the first u32 of value 1 after the header's two u64
    let at = (20..lie.len() - 4)
        .find(|&i| lie[i..i + 4] == 1u32.to_le_bytes())
        .unwrap();
    lie[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(decode::<TerrainCost>(&lie).is_err());
}

#[test]
fn keys_name_their_topics() {
    for (t, _, _) in TOPICS {
        assert_eq!(Topic::from_key(&t.key("robot7")), Some(*t));
    }
    assert_eq!(Topic::Plan.key("sim"), "footfall/sim/plan");
    assert_eq!(Topic::from_key("footfall/sim/nope"), None);
}
