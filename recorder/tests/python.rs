//! The recorded file decodes with Python's `mcap` and `mcap-ros2-support`, which know nothing of
//! footfall but the schema text: every channel, every field of every message.

mod common;

use common::*;
use serde_json::json;

#[test]
fn a_recording_decodes_field_for_field_with_python_mcap_ros2_support() {
    let robot = robot("py");
    let dir = temp_dir("py");
    let file = dir.join("py.mcap");
    let (rec, port) = start_recorder(&robot, &file);
    let node = publisher_node(&robot, port, "recorder");
    // one step and a half, feedback at 50 Hz: every topic, a few hundred messages
    let sent = publish_walk(&node, 1.1, 20);
    wait_for(sent.total() as u64, || rec.report().received);
    let report = rec.stop().unwrap();
    assert_eq!(report.received, sent.total() as u64);

    let mut channels = serde_json::Map::new();
    for (key, ty, _, _) in &sent.json {
        channels.insert(
            key.clone(),
            json!({"schema": ty, "count": sent.bytes[key].len()}),
        );
    }
    assert_eq!(channels.len(), 9, "every topic");
    let messages: Vec<_> = sent
        .json
        .iter()
        .map(|(key, _, stamp, fields)| json!({"topic": key, "publish_time": stamp, "fields": fields}))
        .collect();
    let expected = dir.join("expected.json");
    std::fs::write(
        &expected,
        serde_json::to_string(&json!({"channels": channels, "messages": messages})).unwrap(),
    )
    .unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../tools/check_mcap.py");
    let out = std::process::Command::new(python())
        .arg(script)
        .arg(&file)
        .arg(&expected)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "Python's reader disagrees:\n{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        text.lines().filter(|l| l.starts_with("ok ")).count(),
        9,
        "{text}"
    );

    // and the check itself can fail: a wrong expected value is reported
    let mut wrong = messages.clone();
    let i = wrong
        .iter()
        .position(|m| m["fields"]["imu_angle"].is_number())
        .unwrap();
    wrong[i]["fields"]["imu_angle"] = json!(12345.0);
    std::fs::write(
        &expected,
        serde_json::to_string(&json!({"channels": channels, "messages": wrong})).unwrap(),
    )
    .unwrap();
    let out = std::process::Command::new(python())
        .arg(script)
        .arg(&file)
        .arg(&expected)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("imu_angle"));
}
