//! A recording an earlier footfall made, its plans written with the schema of before `placement`
//! and `capture_energy` ([`footfall_msgs::PLAN_MSG_SCHEMA_V1`]): it is still read, its plans
//! decode (upgraded, with no curve of capture), and its report's energy panel says the plans
//! carry none.

use std::collections::BTreeMap;
use std::path::Path;

use footfall_msgs::*;
use footfall_recorder::*;

const ROBOT: &str = "old";

fn plan(n: u64) -> PlanMsg {
    let steps = 3;
    PlanMsg {
        header: Header {
            stamp_ns: n * 700_000_000 + 1,
            seq: n,
            source: "planner".into(),
        },
        first_step: n + 1,
        based_on_impact: n,
        nx: 4,
        nu: 1,
        x: vec![0.1; steps * 4],
        u: vec![5.0; steps],
        k: vec![-1.0; steps * 4],
        u_min: vec![0.0],
        u_max: vec![10.0],
        footholds: (0..steps)
            .map(|i| (n + 1 + i as u64) as f64 * 0.4)
            .collect(),
        energy: (0..steps).map(|i| 140.0 + (n + i as u64) as f64).collect(),
        step_period_s: 0.7,
        iterations: 3,
        cost: 1.0,
        solve_time_s: 0.02,
        // strings of several lengths: the legacy message ends at every alignment
        status: "converged".chars().take(n as usize + 6).collect(),
        continued_reason: String::new(),
        ..Default::default()
    }
}

/// Impacts 0..=3 and the plan made from each, the plans with the legacy schema.
fn write_legacy_recording(path: &Path) -> Vec<PlanMsg> {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().create(f).unwrap();
    let plan_schema = w
        .add_schema(
            PlanMsg::TYPE_NAME,
            SCHEMA_ENCODING,
            PLAN_MSG_SCHEMA_V1.as_bytes(),
        )
        .unwrap();
    let impact_schema = w
        .add_schema(
            Impact::TYPE_NAME,
            SCHEMA_ENCODING,
            Impact::SCHEMA.as_bytes(),
        )
        .unwrap();
    let none = BTreeMap::new();
    let plan_ch = w
        .add_channel(
            plan_schema,
            &Topic::Plan.key(ROBOT),
            MESSAGE_ENCODING,
            &none,
        )
        .unwrap();
    let impact_ch = w
        .add_channel(
            impact_schema,
            &Topic::Impact.key(ROBOT),
            MESSAGE_ENCODING,
            &none,
        )
        .unwrap();
    let mut plans = Vec::new();
    for n in 0..4u64 {
        let t = n * 700_000_000;
        let mut imp = Impact {
            step: n,
            model: "cgw".into(),
            x: vec![n as f64 * 0.4 - 0.3, 0.3 + 0.001 * n as f64, 0.0, 0.0],
            u: vec![5.0],
            ..Default::default()
        };
        imp.header.stamp_ns = t;
        let header = |channel_id, sequence, log_time| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time: log_time,
        };
        w.write_to_known_channel(&header(impact_ch, n as u32, t), &encode(&imp))
            .unwrap();
        let p = plan(n);
        w.write_to_known_channel(
            &header(plan_ch, n as u32, t + 1),
            &testing::encode_plan_v1(&p),
        )
        .unwrap();
        plans.push(p);
    }
    w.finish().unwrap();
    plans
}

#[test]
fn a_recording_from_before_the_curve_of_capture_is_still_reported() {
    let dir = std::env::temp_dir().join(format!("footfall-legacy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("old.mcap");
    let sent = write_legacy_recording(&file);

    let rec = read_recording(&file).unwrap();
    rec.check_schemas(|_| true).unwrap();
    // today's decoder reads the upgraded payloads, field for field what was sent
    let plan_key = Topic::Plan.key(ROBOT);
    let plans: Vec<PlanMsg> = rec
        .messages
        .iter()
        .filter(|m| *m.topic == plan_key)
        .map(|m| {
            assert!(decode::<PlanMsg>(&m.data).is_err(), "stored as recorded");
            decode(&rec.payload(m)).unwrap()
        })
        .collect();
    assert_eq!(plans, sent);
    assert!(plans
        .iter()
        .all(|p| p.placement.is_empty() && p.capture_energy.is_empty()));

    let s = report(&ReportOptions::new(&file, dir.join("report"))).unwrap();
    assert_eq!(s.undecodable, 0);
    assert_eq!(
        s.steps.iter().map(|r| r.step).collect::<Vec<_>>(),
        vec![0, 1, 2, 3]
    );
    // steps 1..=3 were planned at the impact before: the legacy plans are used
    for r in &s.steps[1..] {
        assert!(
            (r.planned_foothold.unwrap() - r.step as f64 * 0.4).abs() < 1e-12,
            "{r:?}"
        );
        assert!((r.energy_planned.unwrap() - (139.0 + r.step as f64)).abs() < 1e-12);
        assert_eq!((r.energy_capture, r.placement), (None, None));
    }
    assert_eq!(s.capture_note, "the plans carry no curve of capture");
    let svg = std::fs::read_to_string(dir.join("report/walk.svg")).unwrap();
    assert!(
        svg.contains("the plans carry no curve of capture"),
        "panel (c) says so"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
