//! End-to-end tests of the `footfall` binary.

use std::process::{Command, Output};

fn footfall(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_footfall"))
        .args(args)
        .output()
        .expect("run footfall")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "failed: {}", stderr(o));
    serde_json::from_str(&stdout(o))
        .unwrap_or_else(|e| panic!("not one JSON object ({e}):\n{}", stdout(o)))
}

#[test]
fn gait_json_for_the_cgw_on_three_degrees() {
    let v = json(&footfall(&[
        "gait",
        "--model",
        "cgw",
        "--slope",
        "0.0523599",
        "--json",
    ]));
    for key in [
        "model",
        "slope_rad",
        "section_names",
        "section",
        "absolute_angles_rad",
        "eigenvalues",
        "period_s",
        "step_length_m",
        "speed_mps",
        "control_names",
        "controls",
        "stable",
        "residual",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
    assert_eq!(v["model"], "cgw");
    assert_eq!(v["section"].as_array().unwrap().len(), 4);
    assert_eq!(v["section_names"].as_array().unwrap().len(), 4);
    assert_eq!(v["absolute_angles_rad"].as_array().unwrap().len(), 2);
    assert_eq!(v["controls"].as_array().unwrap().len(), 6);
    let eig = v["eigenvalues"].as_array().unwrap();
    assert!(!eig.is_empty());
    for e in eig {
        let (re, im) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
        assert!(
            re.hypot(im) < 1.0,
            "eigenvalue {re} + {im}i is not inside the unit circle"
        );
    }
    assert_eq!(v["stable"], true);
    let step = v["step_length_m"].as_f64().unwrap();
    assert!((0.3..0.8).contains(&step), "step length {step}");
    let (t, speed) = (
        v["period_s"].as_f64().unwrap(),
        v["speed_mps"].as_f64().unwrap(),
    );
    assert!((speed - step / t).abs() < 1e-9);
}

#[test]
fn gait_human_output() {
    let o = footfall(&["gait", "--model", "nip"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for key in [
        "no --slope given",
        "pre-impact fixed point",
        "φ = 0 up",
        "period",
        "stable",
    ] {
        assert!(text.contains(key), "{key} missing in\n{text}");
    }
}

#[test]
fn nip_on_flat_ground_is_a_clear_error() {
    let o = footfall(&["gait", "--model", "nip", "--slope", "0"]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains("slope"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn step_with_a_short_state_names_the_expected_values() {
    let o = footfall(&[
        "step",
        "--model",
        "cgw",
        "--state",
        "0,0.5",
        "--control",
        "0,0,0,0,0,0",
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("--state needs 4 values (x_stance, step, dtheta1, dtheta2), got 2"),
        "{err}"
    );
}

#[test]
fn step_parse_errors_name_option_and_token() {
    let o = footfall(&["step", "--model", "cgw", "--control", "0,0,abc,0,0,0"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("--control") && err.contains("abc"), "{err}");
}

#[test]
fn step_falls_are_errors_not_panics() {
    let o = footfall(&[
        "step",
        "--model",
        "cgw",
        "--state",
        "0,0.5,1,1",
        "--control",
        "0,0,0,0,0,0",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.starts_with("error: ") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn step_json_from_the_starting_gait() {
    let v = json(&footfall(&["step", "--model", "cgw", "--json"]));
    for key in [
        "x_next",
        "t_c",
        "a",
        "b",
        "energy_before_j",
        "energy_after_j",
        "state_names",
        "control_names",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
    let a = v["a"].as_array().unwrap();
    assert_eq!(a.len(), 4);
    assert!(a.iter().all(|row| row.as_array().unwrap().len() == 4));
    let b = v["b"].as_array().unwrap();
    assert_eq!(b.len(), 4);
    assert!(b.iter().all(|row| row.as_array().unwrap().len() == 6));
}

#[test]
fn step_with_given_state_and_central_differences() {
    let o = footfall(&[
        "step",
        "--model",
        "cgw",
        "--slope",
        "0.0523599",
        "--state",
        "0,0.53,-1.49,-0.31",
        "--control",
        "0,0.3,2,1,0.5,0.2",
        "--method",
        "central",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("central differences") && text.contains("A = ") && text.contains("(given)"),
        "{text}"
    );
}

#[test]
fn every_subcommand_help_has_an_example() {
    for args in [
        vec!["--help"],
        vec!["gait", "--help"],
        vec!["step", "--help"],
        vec!["bench", "--help"],
        vec!["bench", "jacobians", "--help"],
    ] {
        let o = footfall(&args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(
            stdout(&o).contains("Example"),
            "{args:?} help has no example:\n{}",
            stdout(&o)
        );
    }
}

#[test]
fn bench_smoke() {
    let v = json(&footfall(&[
        "bench",
        "jacobians",
        "--samples",
        "3",
        "--json",
    ]));
    for key in [
        "rollout_s",
        "analytic_s",
        "forward_s",
        "central_s",
        "forward_over_analytic",
        "central_over_analytic",
        "analytic_error",
        "forward_error",
        "central_error",
        "forward_step",
        "central_step",
        "reference_check",
        "rhs_evals",
    ] {
        assert!(
            v[key].as_f64().is_some_and(f64::is_finite),
            "key {key} in {v}"
        );
    }
    assert!(v["analytic_error"].as_f64().unwrap() < 1e-5);
}
