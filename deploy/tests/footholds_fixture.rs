//! A lockstep `footfall sim` of the default course takes the same footholds, bit for bit, as
//! before issue 10 moved the libraries around (`fixtures/course_footholds.json`, recorded at
//! 9f33709). A change that means to move the footholds re-records the fixture and says why.

use std::process::Command;

use serde_json::Value;

#[test]
fn the_default_course_gives_the_footholds_recorded_before_the_moves() {
    let dir = std::env::temp_dir().join(format!("footfall-fixture-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_footfall"))
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .args(["sim", "--json", "--no-record", "--run-dir"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "footfall sim failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run: Value = serde_json::from_slice(&out.stdout).unwrap();
    let fixture: Value =
        serde_json::from_str(include_str!("fixtures/course_footholds.json")).unwrap();
    for key in ["footholds", "step_sources", "sim_time_s"] {
        assert_eq!(run[key], fixture[key], "{key} differs from the fixture");
    }
}
