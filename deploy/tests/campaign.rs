//! `footfall course` and a small `footfall campaign` end to end: the campaign walks generated
//! courses in the full stack (real processes on zenoh, as in `stack.rs`), lockstep.

use std::path::PathBuf;
use std::process::Command;

use footfall_model::Terrain;
use serde_json::Value;

fn footfall() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_footfall"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("footfall-campaign-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn footfall_course_writes_the_same_parsable_course_for_a_seed_and_prints_the_envelope() {
    let run = |args: &[&str]| {
        let o = footfall().arg("course").args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    for model in ["cgw", "five-link"] {
        let a = run(&["--model", model, "--seed", "9"]);
        assert_eq!(a, run(&["--model", model, "--seed", "9"]));
        assert_ne!(a, run(&["--model", model, "--seed", "10"]));
        Terrain::from_toml_str(&a).unwrap_or_else(|e| panic!("{model}: {e}\n{a}"));
    }
    let env = run(&["--envelope"]);
    assert!(
        env.contains("cgw envelope") && env.contains("five-link envelope"),
        "{env}"
    );
    assert!(
        env.contains("gap") && env.contains("box") && env.contains("ramp"),
        "{env}"
    );
    let bad = footfall()
        .args(["course", "--model", "nip"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

/// `footfall campaign --courses 2 --jobs 2 --json` of `model`, lockstep.
fn campaign(model: &str) -> (Value, PathBuf) {
    let out = out_dir(model);
    let o = footfall()
        .args([
            "campaign",
            "--model",
            model,
            "--courses",
            "2",
            "--jobs",
            "2",
            "--json",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (serde_json::from_slice(&o.stdout).unwrap(), out)
}

#[test]
fn a_small_campaign_reports_every_walk_with_a_reason_keeps_the_failed_ones_and_has_no_falls() {
    for model in ["cgw", "five-link"] {
        let (r, out) = campaign(model);
        let walks = r["walks"].as_array().unwrap();
        assert_eq!(walks.len(), 2, "{r:#}");
        let total: u64 = r["outcomes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p[1].as_u64().unwrap())
            .sum();
        assert_eq!(total, 2, "{r:#}");
        for w in walks {
            let outcome = w["outcome"].as_str().unwrap();
            assert_ne!(
                outcome, "error",
                "{model} seed {}: {}",
                w["seed"], w["reason"]
            );
            assert!(!w["reason"].as_str().unwrap().is_empty(), "{w:#}");
            // issue 11's bar: no fall, every walk crosses or stops safely (the baseline fell on
            // these courses, BENCHMARKS.md "Generated courses"; the stop-23 merge's 100-course
            // campaigns fell 3 (CGW) and 1 (5-link) times, none on these two seeds per model)
            assert!(
                outcome == "crossed" || outcome == "stood",
                "{model} seed {}: {outcome}: {}",
                w["seed"],
                w["reason"]
            );
            let dir = out.join(format!("{model}-{}", w["seed"]));
            if outcome == "crossed" {
                assert!(!dir.exists(), "{}", dir.display());
            } else {
                // a walk that did not cross keeps its course and recording for `footfall report`
                assert_eq!(w["kept"].as_str().map(PathBuf::from), Some(dir.clone()));
                let course = std::fs::read_to_string(dir.join("course.toml")).unwrap();
                Terrain::from_toml_str(&course).unwrap();
                assert!(dir.join("walk.mcap").is_file(), "{}", dir.display());
            }
        }
        assert!(out.join("campaign.json").is_file());
    }
}
