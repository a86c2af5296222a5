//! End-to-end tests of the `footfall` binary.

use std::process::{Command, Output};

/// The planner tests' checks of a plan apart from the solver (objective, projected gradient).
#[path = "../../planner/tests/common/mod.rs"]
mod plan_checks;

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
    let run = |method: &str| {
        json(&footfall(&[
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
            method,
            "--json",
        ]))
    };
    let (central, analytic) = (run("central"), run("analytic"));
    // the given state and control are the ones stepped
    assert_eq!(central["state_source"], "given");
    assert_eq!(numbers(&central["state"]), vec![0.0, 0.53, -1.49, -0.31]);
    assert_eq!(
        numbers(&central["control"]),
        vec![0.0, 0.3, 2.0, 1.0, 0.5, 0.2]
    );
    // the same step either way, and the new stance foot is the old swing foot: x_stance' =
    // x_stance + step
    let x_next = numbers(&central["x_next"]);
    assert_eq!(x_next, numbers(&analytic["x_next"]));
    assert!((x_next[0] - 0.53).abs() < 1e-12, "{x_next:?}");
    // central differences of P agree with the analytic Jacobians (App. B), an independent
    // computation, to the differences' truncation and rounding error (relative 1e-5 of the
    // largest entry), and are not trivially zero
    let mat = |v: &serde_json::Value| -> Vec<Vec<f64>> {
        v.as_array().unwrap().iter().map(numbers).collect()
    };
    for key in ["a", "b"] {
        let (c, a) = (mat(&central[key]), mat(&analytic[key]));
        let scale = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(scale > 1e-3, "{key} = {a:?}");
        for (rc, ra) in c.iter().zip(&a) {
            for (x, y) in rc.iter().zip(ra) {
                assert!(
                    (x - y).abs() <= 1e-5 * scale,
                    "{key}: central {x} vs analytic {y}"
                );
            }
        }
    }
    // the human output shows the same step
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
    assert!(text.contains(&format!("{:.6}", x_next[1])), "{text}");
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

/// A terrain file shipped with the crate, by absolute path.
fn terrain_file(name: &str) -> String {
    format!("{}/terrains/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder under the system temp dir, unique to this test and process.
fn temp_dir(tag: &str) -> std::path::PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let dir =
        std::env::temp_dir().join(format!("footfall-cli-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("create a temp dir");
    dir
}

/// A `footfall curves` fit rebuilt from its JSON and compared with the exact curve `exact`
/// (None where it has no root) on a held-out grid, the centres of an n × n grid's cells inside
/// the fit's domain: max and RMS error and the exact curve's span there, m.
fn held_out_errors(
    f: &serde_json::Value,
    n: usize,
    exact: impl Fn(f64, f64) -> Option<f64>,
) -> (f64, f64, f64) {
    use footfall_planner::energy::Regression;
    let c: Vec<Vec<f64>> = f["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .map(numbers)
        .collect();
    let (mu, sigma) = (numbers(&f["mu"]), numbers(&f["sigma"]));
    let r = Regression {
        order: c.len() - 1,
        mu_e: mu[0],
        sigma_e: sigma[0],
        mu_dz: mu[1],
        sigma_dz: sigma[1],
        c,
    };
    let (e, z) = (numbers(&f["domain_e_j"]), numbers(&f["domain_dz_m"]));
    let at = |lo: f64, hi: f64, i: usize| lo + (hi - lo) * (i as f64 + 0.5) / n as f64;
    let held: Vec<[f64; 3]> = (0..n * n)
        .filter_map(|k| {
            let (x, y) = (at(e[0], e[1], k / n), at(z[0], z[1], k % n));
            exact(x, y).map(|d| [x, y, d])
        })
        .collect();
    assert!(
        held.len() * 2 > n * n,
        "{} held-out points of {}",
        held.len(),
        n * n
    );
    let d: Vec<f64> = held
        .iter()
        .map(|p| (r.eval(p[0], p[1]) - p[2]).abs())
        .collect();
    let max = d.iter().copied().fold(0.0, f64::max);
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    let span = held.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max)
        - held.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    (max, rms, span)
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

#[test]
fn plan_cgw_over_the_cost_band_moves_the_footholds_off_it() {
    let band = terrain_file("cgw-cost-band.toml");
    let v = json(&footfall(&[
        "plan",
        "--model",
        "cgw",
        "--terrain",
        &band,
        "--steps",
        "10",
        "--json",
    ]));
    assert_eq!(v["status"], "converged", "{v}");
    assert!(v.get("status_reason").is_none(), "{v}");
    let footholds = numbers(&v["footholds_x"]);
    assert_eq!(footholds.len(), 10);
    assert_eq!(numbers(&v["nominal_footholds_x"]).len(), 10);
    let planned: f64 = numbers(&v["footstep_cost"]).iter().sum();
    let nominal: f64 = numbers(&v["nominal_footstep_cost"]).iter().sum();
    assert!(
        planned < nominal,
        "terrain cost at the footholds {nominal} -> {planned}"
    );
    let iterations = v["iterations"].as_u64().unwrap() as usize;
    assert!(iterations >= 1);
    let costs = numbers(&v["cost_per_iteration"]);
    assert_eq!(costs.len(), iterations + 1);
    assert!(costs.windows(2).all(|w| w[1] < w[0]), "{costs:?}");
    let per_iteration = v["iteration_footholds"].as_array().unwrap();
    assert_eq!(per_iteration.len(), iterations + 1);
    assert!(per_iteration
        .iter()
        .all(|f| f.as_array().unwrap().len() == 10));
    assert_eq!(numbers(&v["energy_j"]).len(), 10);
    assert_eq!(numbers(&v["energy_deviation_j"]).len(), 10);
    let controls = v["controls"].as_array().unwrap();
    assert_eq!(controls.len(), 10);
    assert!(controls.iter().all(|u| u.as_array().unwrap().len() == 6));
    assert_eq!(v["control_names"].as_array().unwrap().len(), 6);
    let period = v["step_period_s"].as_f64().unwrap();
    assert!((0.3..1.5).contains(&period), "step period {period}");
    assert!(v["solve_time_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn plan_moves_a_foothold_off_the_peak_of_a_narrow_cost_band() {
    // issue 11: a Gaussian band (peak 1, σ = 7 cm) centred, to the centimetre, on the fourth
    // nominal foothold of the CGW on its 3° slope; the plan leaves the band (|x - centre| > 2σ)
    // and the terrain cost at the footholds falls below 10 % of the nominal footholds'
    use footfall_model::gait::starting_gait;
    use footfall_model::poincare::Settings;
    use footfall_model::ModelKind;
    let slope = 3f64.to_radians();
    let (_, gait) = starting_gait(ModelKind::Cgw, slope, &Settings::default()).unwrap();
    let centre = (5.0 * gait.step_length_m * 100.0).round() / 100.0;
    let sigma = 0.07;
    let points: Vec<String> = (-100..=1200)
        .map(|i| {
            let x = i as f64 * 0.01;
            let c = (-(x - centre).powi(2) / (2.0 * sigma * sigma)).exp();
            format!("[{x:.2}, {c:.9}]")
        })
        .collect();
    let dir = temp_dir("narrow-band");
    let path = dir.join("band.toml");
    std::fs::write(
        &path,
        format!(
            "name = \"narrow band\"\nprofile = [[-5.0, 0.0], [30.0, 0.0]]\nslope = {slope}\n\
             cost = [{}]\n",
            points.join(", ")
        ),
    )
    .unwrap();
    let v = json(&footfall(&[
        "plan",
        "--model",
        "cgw",
        "--terrain",
        path.to_str().unwrap(),
        "--json",
    ]));
    assert_ne!(v["status"], "infeasible", "{v}");
    let nominal = numbers(&v["nominal_footholds_x"]);
    assert!(
        (nominal[3] - centre).abs() < 0.005,
        "{nominal:?} vs {centre}"
    );
    for f in numbers(&v["footholds_x"]) {
        assert!(
            (f - centre).abs() > 2.0 * sigma,
            "a foothold at {f} is in the band around {centre}: {}",
            v["footholds_x"]
        );
    }
    let planned: f64 = numbers(&v["footstep_cost"]).iter().sum();
    let before: f64 = numbers(&v["nominal_footstep_cost"]).iter().sum();
    assert!(before > 0.9, "{before}");
    assert!(
        planned < 0.1 * before,
        "terrain cost at the footholds {before} -> {planned}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_human_output_has_both_tables() {
    let band = terrain_file("cgw-cost-band.toml");
    let o = footfall(&["plan", "--model", "cgw", "--terrain", &band, "--steps", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for key in [
        "status: converged",
        "|u_ff|",
        "foothold (m)",
        "u_i1 (N s)",
        "period (s)",
    ] {
        assert!(text.contains(key), "{key} missing in\n{text}");
    }
}

#[test]
fn plan_plot_writes_an_svg() {
    let dir = temp_dir("plot");
    let svg = dir.join("plan.svg");
    let band = terrain_file("cgw-cost-band.toml");
    let o = footfall(&[
        "plan",
        "--model",
        "cgw",
        "--terrain",
        &band,
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("plan.svg"), "{}", stdout(&o));
    let text = std::fs::read_to_string(&svg).expect("the plot was written");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!text.is_empty() && text.contains("<svg"), "{text:.200}");
    for panel in [
        "(a)",
        "(b)",
        "(c)",
        "(d)",
        "(e) the walker at every planned touchdown",
    ] {
        assert!(text.contains(panel), "panel {panel} missing");
    }
    assert!(text.trim_end().ends_with("</svg>"), "the SVG is not closed");
}

#[test]
fn plan_and_gap_plots_write_pngs_with_the_walker() {
    let dir = temp_dir("png-plots");
    let (plan, gap) = (dir.join("plan.png"), dir.join("gap.png"));
    let box_course = terrain_file("box.toml");
    let o = footfall(&[
        "plan",
        "--model",
        "five-link",
        "--terrain",
        &box_course,
        "--steps",
        "4",
        "--plot",
        plan.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = footfall(&["gap", "--thesis", "--plot", gap.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (plan_png, gap_png) = (std::fs::read(&plan).unwrap(), std::fs::read(&gap).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
    // a page taller than before by the to-scale walker panel
    let (w, h) = footfall_plot::png_size(&plan_png).expect("plan.png is a PNG");
    assert!(w == 1400 && h > 1000, "plan.png is {w} x {h}");
    let (w, h) = footfall_plot::png_size(&gap_png).expect("gap.png is a PNG");
    assert!(w == 1400 && h > 780, "gap.png is {w} x {h}");
}

#[test]
fn plan_with_a_missing_terrain_file_names_it() {
    let missing = format!(
        "{}/terrains/no-such-terrain.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let o = footfall(&["plan", "--model", "cgw", "--terrain", &missing]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.starts_with("error: ") && err.contains(&missing) && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn plan_with_an_unknown_terrain_key_names_it() {
    let dir = temp_dir("badkey");
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        "name = \"bad\"\nprofile = [[-2.0, 0.0], [12.0, 0.0]]\nslopes = 0.05\n",
    )
    .unwrap();
    let o = footfall(&[
        "plan",
        "--model",
        "cgw",
        "--terrain",
        file.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.starts_with("error: ") && err.contains("`slopes`") && err.contains("bad.toml"),
        "{err}"
    );
}

#[test]
fn plan_rejects_bad_steps_and_start() {
    let flat = terrain_file("flat.toml");
    for (args, want) in [
        (vec!["--steps", "0"], "--steps"),
        (vec!["--steps", "51"], "--steps"),
        (vec!["--start-x", "nan"], "--start-x"),
        (vec!["--start-x", "inf"], "--start-x"),
    ] {
        let mut all = vec!["plan", "--model", "cgw", "--terrain", &flat];
        all.extend(args.iter().copied());
        let o = footfall(&all);
        assert_eq!(o.status.code(), Some(1), "{all:?}");
        let err = stderr(&o);
        assert!(
            err.starts_with("error: ") && err.contains(want) && !err.contains("panicked"),
            "{all:?}: {err}"
        );
    }
    let o = footfall(&["plan", "--model", "nip", "--terrain", &flat]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("slope"), "{}", stderr(&o));
}

#[test]
fn plan_five_link_over_the_box() {
    use footfall_model::gait::starting_gait;
    use footfall_model::poincare::{step, JacobianMethod, Settings, StepData};
    use footfall_model::{ModelKind, Terrain};
    use footfall_planner::foothold_problem::{foothold_problem, FootholdSettings};
    use footfall_planner::terrain_cost::{CostCloud, DeriveParams};
    use nalgebra::DVector;
    let boxed = terrain_file("box.toml");
    let v = json(&footfall(&[
        "plan",
        "--model",
        "five-link",
        "--terrain",
        &boxed,
        "--steps",
        "4",
        "--json",
    ]));
    assert_eq!(v["status"], "converged", "{v}");
    assert_eq!(v["control_names"].as_array().unwrap().len(), 6);
    let footholds = numbers(&v["footholds_x"]);
    assert_eq!(footholds.len(), 4);
    // The reported plan is what its controls do: stepping the model here from the reported x_0
    // with the reported controls gives the reported states (to the integrator's tolerance).
    let text = std::fs::read_to_string(&boxed).unwrap();
    let terrain = Terrain::from_toml_str(&text).unwrap();
    let (w, gait) =
        starting_gait(ModelKind::FiveLink, terrain.slope, &Settings::default()).unwrap();
    let w = w.on(terrain.clone());
    let states: Vec<Vec<f64>> = v["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(numbers)
        .collect();
    let controls: Vec<Vec<f64>> = v["controls"]
        .as_array()
        .unwrap()
        .iter()
        .map(numbers)
        .collect();
    let mut d = StepData::new(&w);
    let mut x = states[0].clone();
    for (k, u) in controls.iter().enumerate() {
        step(&w, &mut d, &x, u, None, &Settings::default()).unwrap();
        x.copy_from_slice(&d.x_next);
        let err = x
            .iter()
            .zip(&states[k + 1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-6, "step {k}: {x:?} vs {:?}", states[k + 1]);
        assert!((x[0] + x[1] - footholds[k]).abs() < 1e-6);
    }
    // SLQ did the work, checked apart from it: the same problem as `PlanSetup::new` builds
    // (its cost recomputed from the reported controls is the reported cost), the gait's controls
    // are not stationary in it and the reported controls are, to first order (projected
    // gradient by central differences at most a tenth of the seed's)
    let cloud = CostCloud::from_terrain_in(&terrain, -1.0, 8.0, &DeriveParams::default());
    let ws = FootholdSettings::for_model(ModelKind::FiveLink, 4, 0.0);
    let mut p = foothold_problem(w, &gait, &cloud, &ws, JacobianMethod::Analytic).unwrap();
    let u: Vec<DVector<f64>> = controls
        .iter()
        .map(|c| DVector::from_column_slice(c))
        .collect();
    let cost = v["cost"].as_f64().unwrap();
    let recomputed = plan_checks::objective(&mut p, &u).unwrap();
    assert!(
        (recomputed - cost).abs() <= 1e-9 * cost.abs().max(1.0),
        "{recomputed} vs {cost}"
    );
    let seed = p.seed.clone();
    let g_seed = plan_checks::projected_gradient(&mut p, &seed);
    let g_plan = plan_checks::projected_gradient(&mut p, &u);
    assert!(
        g_seed > 1e-2 && g_plan < 0.1 * g_seed,
        "gradient {g_seed} -> {g_plan}"
    );
    let costs = numbers(&v["cost_per_iteration"]);
    assert!(costs[costs.len() - 1] < costs[0], "{costs:?}");
}

#[test]
fn plan_and_bench_plan_help_have_examples() {
    for args in [vec!["plan", "--help"], vec!["bench", "plan", "--help"]] {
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
fn bench_plan_smoke() {
    let v = json(&footfall(&[
        "bench",
        "plan",
        "--model",
        "cgw",
        "--samples",
        "1",
        "--json",
    ]));
    for key in [
        "solve_s",
        "iteration_s",
        "step_period_s",
        "fd_solve_s",
        "warm_solve_s",
        "warm_fraction_of_step",
    ] {
        assert!(
            v[key].as_f64().is_some_and(|t| t > 0.0 && t.is_finite()),
            "key {key} in {v}"
        );
    }
    assert!(v["iterations"].as_u64().is_some_and(|n| n >= 1), "{v}");
    assert!(v["warm_iterations"].as_u64().is_some(), "{v}");
}

#[test]
fn gap_json_crosses_the_default_gap() {
    let v = json(&footfall(&["gap", "--json"]));
    for key in [
        "steps",
        "crossed",
        "fell",
        "crossing_step",
        "energy_after_j",
        "energy_lost_j",
        "reason",
        "gap",
        "nominal_step_m",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
    assert_eq!(v["crossed"], true, "{v}");
    assert_eq!(v["fell"], false, "{v}");
    let n = v["crossing_step"].as_u64().unwrap();
    assert!(n > 2, "crossing step {n}");
    assert_eq!(numbers(&v["gap"]), vec![3.0, 3.75]);
    let steps = v["steps"].as_array().unwrap();
    assert!(steps.len() as u64 > n);
    for s in steps {
        for key in ["step", "energy_j", "foothold_x", "phase"] {
            assert!(s.get(key).is_some(), "missing key {key} in {s}");
        }
    }
    // The energies, from physics rather than from a past run: the crossing step's energy minus
    // what the crossing lost is the energy after it; the walker still has more than mgl (it
    // vaults the next leg: a NIP below mgl falls back from any level step); and the nominal
    // steps after the crossing approach the nominal energy monotonically (the nominal step is
    // the steady step of that energy, a stable fixed point).
    let energy = |k: usize| steps[k]["energy_j"].as_f64().unwrap();
    let nominal = v["nominal_energy_j"].as_f64().unwrap();
    let mgl = v["mgl_j"].as_f64().unwrap();
    let after = v["energy_after_j"].as_f64().unwrap();
    let lost = v["energy_lost_j"].as_f64().unwrap();
    let k = n as usize - 1;
    assert_eq!(steps[k]["phase"], "cross", "{}", steps[k]);
    assert!(lost > 0.0, "{v}");
    assert!(
        (energy(k) - lost - after).abs() < 1e-6,
        "{} - {lost} vs {after}",
        energy(k)
    );
    assert!((energy(k + 1) - after).abs() < 1e-6, "{}", energy(k + 1));
    assert!(
        after > mgl,
        "energy after the crossing {after} <= mgl {mgl}"
    );
    for j in k + 1..steps.len() - 1 {
        assert!(
            (energy(j + 1) - nominal).abs() < (energy(j) - nominal).abs(),
            "step {j}: {} -> {} vs nominal {nominal}",
            energy(j),
            energy(j + 1)
        );
    }
    // the crossing touchdown lands beyond the far lip, the one before it short of the near lip
    let at = |k: u64| steps[(k - 1) as usize]["foothold_x"].as_f64().unwrap();
    assert!(
        at(n) > 3.75 && at(n - 1) < 3.0,
        "{} -> {}",
        at(n - 1),
        at(n)
    );
    assert_eq!(steps[(n - 1) as usize]["phase"], "cross");
    let nominal = v["nominal_step_m"].as_f64().unwrap();
    assert!((0.3..0.8).contains(&nominal), "nominal step {nominal}");
}

/// Renamed from `gap_human_output_has_the_steps_and_the_thesis_numbers`, which checked literals
/// that are always printed: footfall's default gap walk (3°) differs from the thesis' (10
/// accumulating steps vs 7, 0.85 J lost crossing vs ~4.5 J; `footfall gap --thesis` is the one
/// that matches, `gap_thesis_reproduces_fig_7_4`), so what the text is checked for
/// is that it shows this run's numbers, the JSON's, next to the thesis' in one table.
#[test]
fn gap_human_output_tabulates_the_run_beside_the_thesis() {
    let o = footfall(&["gap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let v = json(&footfall(&["gap", "--json"]));
    let row = |label: &str| -> Vec<f64> {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(label))
            .unwrap_or_else(|| panic!("no row {label:?} in\n{text}"));
        line[line.find(label).unwrap() + label.len()..]
            .split_whitespace()
            .filter_map(|w| w.trim_start_matches('~').parse().ok())
            .collect()
    };
    let t = &v["thesis"];
    let f = |x: &serde_json::Value| x.as_f64().unwrap();
    for (label, ours, thesis, tol) in [
        (
            "accumulating steps",
            &v["accumulate_steps"],
            &t["accumulate_steps"],
            0.0,
        ),
        (
            "crossing step",
            &v["crossing_step"],
            &t["crossing_step"],
            0.0,
        ),
        (
            "energy lost crossing",
            &v["energy_lost_j"],
            &t["energy_lost_j"],
            0.005,
        ),
        (
            "energy after crossing",
            &v["energy_after_j"],
            &t["energy_after_j"],
            0.005,
        ),
    ] {
        let r = row(label);
        assert_eq!(r.len(), 2, "{label}: {r:?} in\n{text}");
        assert!(
            (r[0] - f(ours)).abs() <= tol,
            "{label}: printed {} vs {}",
            r[0],
            f(ours)
        );
        assert!(
            (r[1] - f(thesis)).abs() <= tol,
            "{label}: printed {} vs thesis {}",
            r[1],
            f(thesis)
        );
    }
    // one table row per step of the walk
    let steps = v["steps"].as_array().unwrap();
    for s in steps {
        let (k, phase) = (s["step"].as_u64().unwrap(), s["phase"].as_str().unwrap());
        let prefix = format!("{k} ");
        assert!(
            text.lines()
                .any(|l| l.trim_start().starts_with(&prefix) && l.contains(phase)),
            "no row for step {k} ({phase}) in\n{text}"
        );
    }
}

/// `footfall gap --thesis` reproduces Fig 7.4's four numbers within ±1 step and ±0.5 J, and says
/// which terrain it walked (issue 17).
#[test]
fn gap_thesis_reproduces_fig_7_4() {
    let v = json(&footfall(&["gap", "--thesis", "--json"]));
    assert_eq!(v["case"], "thesis", "{v}");
    assert_eq!(v["crossed"], true, "{v}");
    let t = &v["thesis"];
    let f = |x: &serde_json::Value| x.as_f64().unwrap_or_else(|| panic!("{x} in {v}"));
    for (key, tol) in [
        ("accumulate_steps", 1.0),
        ("crossing_step", 1.0),
        ("energy_lost_j", 0.5),
        ("energy_after_j", 0.5),
    ] {
        assert!(
            (f(&v[key]) - f(&t[key])).abs() <= tol,
            "{key}: {} vs the thesis' {}",
            v[key],
            t[key]
        );
    }
    // the terrain differs from the default's, and the text says it is Fig 7.4's
    assert!(f(&v["slope_rad"]) > 0.2, "{v}");
    let o = footfall(&["gap", "--thesis"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("--thesis"), "{}", stdout(&o));
    // a terrain of its own: mixing in --slope is a usage error that names both
    let o = footfall(&["gap", "--thesis", "--slope", "0.1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("--thesis") && err.contains("--slope"), "{err}");
}

#[test]
fn gap_too_wide_is_a_result_not_an_error() {
    let o = footfall(&["gap", "--gap", "3,4.6"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("did not cross") && text.contains("curve of capture"),
        "{text}"
    );
    let v = json(&footfall(&["gap", "--gap", "3,4.6", "--json"]));
    assert_eq!(v["crossed"], false);
    assert!(v["reason"].as_str().is_some_and(|r| !r.is_empty()), "{v}");
    assert!(v["crossing_step"].is_null());
}

#[test]
fn gap_rejects_bad_gaps_and_energies() {
    for (args, want) in [
        (vec!["--gap", "3,2"], "--gap"),
        (vec!["--gap", "3,abc"], "abc"),
        (vec!["--gap", "3"], "2 values"),
        (vec!["--gap", "0.3,0.6"], "first touchdown"),
        (vec!["--energy", "9"], "mgl"),
        (vec!["--slope", "0"], "steady step"),
    ] {
        let mut all = vec!["gap"];
        all.extend(args.iter().copied());
        let o = footfall(&all);
        assert_eq!(o.status.code(), Some(1), "{all:?}");
        let err = stderr(&o);
        assert!(
            err.starts_with("error: ") && err.contains(want) && !err.contains("panicked"),
            "{all:?}: {err}"
        );
    }
}

#[test]
fn curves_nip_json_fits_and_finds_the_tables_transposed() {
    let v = json(&footfall(&["curves", "--model", "nip", "--json"]));
    for key in [
        "coefficients",
        "mu",
        "sigma",
        "max_fit_error_m",
        "table_c1_max_error_m",
        "table_c2_max_error_m",
        "table_c1_transposed_max_error_m",
        "table_c2_transposed_max_error_m",
        "equal_energy",
        "parameters",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
    // order 6: 7 rows, row n has 7 - n entries (App. C layout)
    let c = v["coefficients"].as_array().unwrap();
    assert_eq!(c.len(), 7);
    for (n, row) in c.iter().enumerate() {
        assert_eq!(numbers(row).len(), 7 - n, "row {n}");
    }
    assert_eq!(numbers(&v["mu"]).len(), 2);
    assert!(numbers(&v["sigma"]).iter().all(|s| *s > 0.0));
    let eq = &v["equal_energy"];
    for key in ["coefficients", "mu", "sigma", "max_fit_error_m"] {
        assert!(eq.get(key).is_some(), "missing equal_energy.{key} in {eq}");
    }
    assert_eq!(eq["coefficients"].as_array().unwrap().len(), 5);
    // The fits, judged off their training grid against the library's exact curves: between the
    // grid points no worse than twice the worst error at them (no overfitting), and an RMS
    // within 2 % of how far the curve itself varies over the domain.
    use footfall_model::models::InvertedPendulum;
    use footfall_model::Terrain;
    use footfall_planner::energy::{curve, Curve};
    let nip = InvertedPendulum::thesis(Terrain::flat()).unwrap();
    for (f, c) in [(&v, Curve::Capture), (eq, Curve::EqualEnergy)] {
        let (max, rms, span) = held_out_errors(f, 20, |e, z| curve(&nip, c, e, z).ok());
        let train = f["max_fit_error_m"].as_f64().unwrap();
        assert!(
            max <= 2.0 * train,
            "{c:?}: held-out max {max} vs training {train}"
        );
        assert!(
            rms < 0.02 * span,
            "{c:?}: held-out rms {rms} vs span {span}"
        );
    }
    assert_eq!(v["parameters"]["mgl_j"].as_f64(), Some(10.0));
    assert_eq!(v["parameters"]["leg_m"].as_f64(), Some(1.0));
    let err = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    assert!(
        err("table_c1_transposed_max_error_m") < err("table_c1_max_error_m"),
        "{v}"
    );
    assert!(
        err("table_c2_transposed_max_error_m") < err("table_c2_max_error_m"),
        "{v}"
    );
}

#[test]
fn curves_human_output_explains_the_transposition() {
    let o = footfall(&["curves", "--model", "nip", "--grid", "15"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for key in [
        "curve of capture",
        "curve of equal energy",
        "E*^0",
        "Δz*^6",
        "as printed",
        "transposed",
        "swapped",
        "Fig 5.4",
    ] {
        assert!(text.contains(key), "{key} missing in\n{text}");
    }
}

#[test]
fn curves_cgw_json_fits_the_curve_of_capture_under_policy_u() {
    let v = json(&footfall(&[
        "curves", "--model", "cgw", "--grid", "5", "--order", "3", "--json",
    ]));
    assert_eq!(v["model"], "cgw");
    for key in [
        "coefficients",
        "mu",
        "sigma",
        "max_fit_error_m",
        "table_c3_max_error_m",
        "table_c3_transposed_max_error_m",
        "policy",
        "energy_definition",
        "table_finding",
    ] {
        assert!(!v[key].is_null(), "{key} missing in {v}");
    }
    assert_eq!(v["coefficients"].as_array().unwrap().len(), 4);
    // the fit (10 coefficients on 25 points) between its training points, against the exact
    // curve under the reported policy: within 2 % of the curve's span there
    use footfall_model::models::cgw::PolicyU;
    use footfall_model::models::CompassGait;
    use footfall_model::Terrain;
    let policy = PolicyU {
        kp2: v["policy"]["kp2"].as_f64().unwrap(),
        kd2: v["policy"]["kd2"].as_f64().unwrap(),
        step_target: v["policy"]["step_target"].as_f64().unwrap(),
        law: Default::default(),
    };
    let w = CompassGait::thesis(Terrain::flat())
        .unwrap()
        .with_policy_u(policy);
    let (max, rms, span) = held_out_errors(&v, 4, |e, z| {
        footfall_planner::energy_cgw::cgw_curve_of_capture(&w, e, z).ok()
    });
    assert!(
        rms < 0.02 * span,
        "held-out rms {rms} (max {max}) vs span {span}"
    );
    for key in ["kp2", "kd2", "step_target"] {
        assert!(v["policy"][key].as_f64().is_some(), "policy.{key} in {v}");
    }
    assert_eq!(v["energy_definition"], "pre-impact kinetic energy, J");
    assert!(v["table_c3_max_error_m"].as_f64().unwrap() > 0.3);
    assert!(v["table_finding"]
        .as_str()
        .unwrap()
        .contains("Table C.3 is not reproduced"));
}

#[test]
fn curves_rejects_bad_orders() {
    for args in [vec!["--order", "0"], vec!["--order-equal", "11"]] {
        let mut all = vec!["curves", "--model", "nip"];
        all.extend(args.iter().copied());
        let o = footfall(&all);
        assert_eq!(o.status.code(), Some(1), "{all:?}");
        assert!(stderr(&o).contains(args[0]), "{all:?}: {}", stderr(&o));
    }
}

#[test]
fn curves_and_gap_plots_write_svgs() {
    let dir = temp_dir("energy-plots");
    let curves = dir.join("curves.svg");
    let gap = dir.join("gap.svg");
    let o = footfall(&[
        "curves",
        "--model",
        "nip",
        "--grid",
        "15",
        "--plot",
        curves.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("curves.svg"), "{}", stdout(&o));
    let o = footfall(&["gap", "--json", "--plot", gap.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // with --json the note goes to stderr and stdout stays one JSON object
    let _ = json(&o);
    let curves_svg = std::fs::read_to_string(&curves).expect("the curves plot was written");
    let gap_svg = std::fs::read_to_string(&gap).expect("the gap plot was written");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(curves_svg.contains("<svg"), "{curves_svg:.200}");
    assert!(gap_svg.contains("<svg"), "{gap_svg:.200}");
    for panel in ["(a)", "(b)", "(c)"] {
        assert!(curves_svg.contains(panel), "curves panel {panel} missing");
    }
    for panel in ["(a)", "(b)", "(c) the NIP at every touchdown"] {
        assert!(gap_svg.contains(panel), "gap panel {panel} missing");
    }
}

#[test]
fn curves_and_gap_help_have_examples() {
    for args in [vec!["curves", "--help"], vec!["gap", "--help"]] {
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
fn curves_five_link_json_fits_the_boundary_over_energy_and_leg_length() {
    let o = footfall(&[
        "curves",
        "--model",
        "five-link",
        "--grid",
        "3",
        "--order",
        "2",
        "--json",
    ]);
    let v = json(&o);
    assert_eq!(v["model"], "five-link");
    for key in [
        "coefficients",
        "mu",
        "sigma",
        "max_fit_error_m",
        "bent_vs_straight_m",
        "finding",
        "gait_kinetic_energy_j",
    ] {
        assert!(!v[key].is_null(), "{key} missing in {v}");
    }
    assert_eq!(v["coefficients"].as_array().unwrap().len(), 3);
    // the fit (6 coefficients on 9 points) between its training points: within 1 cm, a third
    // of the seeder's 3 cm edge margin
    let c = footfall_planner::energy_five_link::FiveLinkCapture::thesis().unwrap();
    let (max, _, _) = held_out_errors(&v, 2, |e, l| {
        footfall_planner::energy_five_link::five_link_curve_of_capture(&c, e, l).ok()
    });
    assert!(max < 0.01, "held-out max {max}");
    // the second input is the swing-leg length fraction, sampled over 0.85 .. 0.99
    let mu_l = v["mu"][1].as_f64().unwrap();
    assert!((mu_l - 0.92).abs() < 1e-9, "{mu_l}");
    let bs = &v["bent_vs_straight_m"];
    assert!(bs[0].as_f64().unwrap() > bs[1].as_f64().unwrap(), "{bs}");
}

#[test]
fn footfall_works_from_any_directory() {
    // a fresh folder with no deploy/terrains in it: the examples are built into the binary
    let dir = temp_dir("anywhere");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_footfall"))
            .current_dir(&dir)
            .args(args)
            .output()
            .expect("run footfall")
    };
    let v = json(&run(&[
        "plan",
        "--model",
        "cgw",
        "--terrain",
        "cgw-cost-band.toml",
        "--steps",
        "3",
        "--json",
    ]));
    assert_eq!(v["footholds_x"].as_array().map(Vec::len), Some(3), "{v}");
    // with or without .toml, and by its repository path
    for name in ["cgw-cost-band", "deploy/terrains/cgw-cost-band.toml"] {
        let o = run(&[
            "plan",
            "--model",
            "cgw",
            "--terrain",
            name,
            "--steps",
            "3",
            "--json",
        ]);
        assert_eq!(json(&o)["footholds_x"], v["footholds_x"], "{name}");
    }
    // a real file always wins over the built-in of the same name
    std::fs::write(
        dir.join("flat.toml"),
        "name = \"mine\"\nprofile = [[-2.0, 0.0], [1.0, 0.0]]\nslopes = 0.0\n",
    )
    .unwrap();
    let err = stderr(&run(&[
        "plan",
        "--model",
        "cgw",
        "--terrain",
        "flat.toml",
        "--steps",
        "3",
    ]));
    assert!(err.contains("`slopes`"), "{err}");
    // the default course needs no file; footfall sim finds its nodes next to the binary
    let o = run(&["sim", "--steps", "3", "--json", "--no-record"]);
    let _ = std::fs::remove_dir_all(&dir);
    let v = json(&o);
    assert!(v["steps"].as_u64().unwrap_or(0) >= 3, "{v}");
}

#[test]
fn bridge_over_the_simulated_robot_walks_the_nominal_gait_without_a_planner() {
    let v = json(&footfall(&[
        "bridge",
        "--hardware",
        "sim",
        // real time: on a loaded machine the loop gets fewer ticks (649 of 1500 at load 15,
        // one touchdown in 1.5 s), so give it time for two touchdowns at half the rate
        "--seconds",
        "4",
        "--no-planner",
        "--json",
    ]));
    assert_eq!(v["ending"], "duration", "{v:#}");
    let sources = v["step_sources"].as_array().unwrap();
    assert!(sources.len() >= 2, "{v:#}");
    assert!(sources.iter().all(|s| s == "nominal"), "{v:#}");
    assert_eq!(v["touchdowns"], sources.len(), "{v:#}");
}

#[test]
fn bridge_with_a_missing_libhebi_says_which_path_failed() {
    let o = footfall(&[
        "bridge",
        "--hardware",
        "imitation",
        "--libhebi",
        "/nonexistent/libhebi.so.2",
        "--seconds",
        "1",
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("/nonexistent/libhebi.so.2"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn robot_options_of_the_other_hardware_are_errors_naming_them() {
    const COURSE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/terrains/course.toml");
    let dir = std::env::temp_dir().join(format!("footfall-cli-robot-hw-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let certs = dir.join("certs");
    let o = footfall(&["certs", "--out", certs.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = certs.to_str().unwrap();
    let base = ["robot", "--tls", c, "--listen", "tls/127.0.0.1:1"];
    for (extra, flag) in [
        (
            &["--hardware", "imitation", "--terrain", COURSE][..],
            "--terrain",
        ),
        (&["--hardware", "hebi", "--model", "cgw"][..], "--model"),
        (&["--hardware", "imitation", "--realtime"][..], "--realtime"),
        (&["--hardware", "hebi", "--steps", "5"][..], "--steps"),
        (
            &["--config", "bridge/config/thesis-robot.json5"][..],
            "--config",
        ),
        (&["--seconds", "3"][..], "--seconds"),
        (
            &["--hardware", "imitation", "--odometry-error"][..],
            "--odometry-error",
        ),
    ] {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let o = footfall(&args);
        assert!(!o.status.success(), "{args:?} ran");
        let e = stderr(&o);
        assert!(e.contains(flag), "{args:?}: {e}");
        assert!(
            e.contains("is for the simulated robot") || e.contains("is for the HEBI robot"),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn certs_then_config_show_prints_the_roles_access_control() {
    let dir = std::env::temp_dir().join(format!("footfall-cli-certs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let o = footfall(&["certs", "--out", d, "--robot-host", "biped.local"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("CN footfall-robot"), "{}", stdout(&o));
    let again = footfall(&["certs", "--out", d]);
    assert!(!again.status.success());
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
    let o = footfall(&[
        "config", "show", "--role", "laptop", "--tls", d, "--robot", "biped",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = json(&o);
    let acl = &c["access_control"];
    assert_eq!(acl["enabled"], true);
    assert_eq!(acl["default_permission"], "deny");
    assert_eq!(acl["subjects"][0]["cert_common_names"][0], "footfall-robot");
    let puts = acl["rules"][1]["key_exprs"].to_string();
    assert!(
        puts.contains("footfall/biped/plan"),
        "the laptop sends plans: {puts}"
    );
    assert_eq!(c["transport"]["link"]["tls"]["enable_mtls"], true);
    let none = footfall(&["config", "show", "--role", "robot", "--tls", "/nonexistent"]);
    assert!(!none.status.success());
    assert!(
        stderr(&none).contains("footfall certs --out"),
        "{}",
        stderr(&none)
    );
}
