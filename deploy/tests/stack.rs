//! The networked stack end to end: `footfall sim` runs footfall-sim, footfall-perception and
//! footfall-planner as separate processes on real zenoh sessions on 127.0.0.1 (multicast off, free
//! ports). These tests need the node binaries, which `cargo test --workspace` builds next to
//! `footfall`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::{encode, Impact, PlanMsg, Scan, TerrainCost, TerrainMap, Topic, TOPICS};
use serde_json::Value;

fn footfall() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_footfall"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

fn run_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("footfall-stack-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Where each touchdown's controls came from, from a `footfall sim --json` summary.
fn step_sources(summary: &Value) -> Vec<&str> {
    summary["step_sources"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect()
}

fn sim(args: &[&str], dir: &Path) -> Value {
    let out = footfall()
        .arg("sim")
        .args(args)
        .args(["--json", "--run-dir"])
        .arg(dir)
        .output()
        .unwrap();
    let logs: String = ["sim.log", "planner.log", "perception.log"]
        .iter()
        .map(|f| {
            format!(
                "--- {f}\n{}\n",
                std::fs::read_to_string(dir.join(f)).unwrap_or_default()
            )
        })
        .collect();
    assert!(
        out.status.success(),
        "footfall sim {args:?} failed:\n{}\n{logs}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}):\n{}\n{logs}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

fn footholds(v: &Value) -> Vec<f64> {
    v["footholds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_f64().unwrap())
        .collect()
}

#[test]
fn the_walker_crosses_a_course_seen_only_online_and_the_plan_adapts() {
    let course = sim(
        &["--terrain", "deploy/terrains/course.toml"],
        &run_dir("course"),
    );
    assert_eq!(course["falls"], 0, "{course:#}");
    assert_eq!(course["reached_end"], true, "{course:#}");
    let f = footholds(&course);
    assert!(
        f.iter().all(|x| !(6.35..=6.45).contains(x)),
        "a foothold in the gap: {f:?}"
    );
    // the same walk on flat ground: the footholds near the gap differ, so the plan changed when
    // the gap came into view
    let flat = sim(
        &[
            "--terrain",
            "deploy/terrains/flat.toml",
            "--steps",
            &f.len().to_string(),
        ],
        &run_dir("flat"),
    );
    let g = footholds(&flat);
    let near = |v: &[f64]| -> f64 {
        v.iter()
            .copied()
            .filter(|x| (5.5..7.0).contains(x))
            .fold(f64::NAN, f64::min)
    };
    let shift = f
        .iter()
        .zip(&g)
        .filter(|(a, _)| (5.5..7.0).contains(*a))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        shift > 0.01,
        "footholds near the gap did not change: course {:?} vs flat {:?} (first near {})",
        f,
        g,
        near(&f)
    );
    assert!(course["plans"].as_u64().unwrap() > 5);

    // the same walk as recorded in the fixture with the same command, bit for bit: first at
    // 9f33709 before the issue-10 restructuring (which could not change a number), re-recorded
    // when the SLQ terrain cost changed the plans (issue 11; the walk still crosses, no fall)
    let before: Value =
        serde_json::from_str(include_str!("fixtures/course-footholds.json")).unwrap();
    let b = footholds(&before);
    assert_eq!(f.len(), b.len(), "steps: now {f:?}, before {b:?}");
    for (i, (now, was)) in f.iter().zip(&b).enumerate() {
        assert!(
            now.to_bits() == was.to_bits(),
            "foothold {i}: {now} now, {was} in the fixture\nnow {f:?}\nfixture {b:?}"
        );
    }
    assert_eq!(course["step_sources"], before["step_sources"]);
    assert_eq!(course["sim_time_s"], before["sim_time_s"]);
}

/// `footfall sim --secure`: the robot's side and the laptop's over mutual TLS with the
/// generated access control walk the default course exactly as the plain stack does (the
/// fixture above), so nothing the walk needs is denied.
#[test]
fn the_stack_over_mutual_tls_and_access_control_walks_the_course_bit_for_bit() {
    let dir = run_dir("secure");
    let secure = sim(&["--secure", "--no-record"], &dir);
    assert_eq!(secure["reached_end"], true, "{secure:#}");
    assert_eq!(secure["plans_invalid"], 0, "{secure:#}");
    let before: Value =
        serde_json::from_str(include_str!("fixtures/course-footholds.json")).unwrap();
    let (f, b) = (footholds(&secure), footholds(&before));
    assert_eq!(f.len(), b.len(), "steps: secure {f:?}, plain {b:?}");
    assert!(
        f.iter().zip(&b).all(|(s, p)| s.to_bits() == p.to_bits()),
        "secure {f:?}\nplain {b:?}"
    );
    // the planner reached the robot over TLS only: its config listens and connects on tls/
    // for the robot's side, with the laptop's certificate
    let planner = std::fs::read_to_string(dir.join("planner.json5")).unwrap();
    for want in ["\"role\": \"laptop\"", "tls/127.0.0.1:"] {
        assert!(planner.contains(want), "{want} not in {planner}");
    }
}

#[test]
fn the_five_link_walks_on_flat_ground_and_over_the_box_course() {
    use footfall_model::gait::starting_gait;
    use footfall_model::poincare::Settings;
    use footfall_model::ModelKind;
    let (_, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default()).unwrap();
    let step = gait.step_length_m;
    // Level ground, 12 steps: no fall, every step forward and short of a lunge, and on average
    // the gait's own step (the planner tracks the gait where there is nothing to avoid).
    let flat = sim(
        &[
            "--model",
            "five-link",
            "--terrain",
            "deploy/terrains/flat.toml",
            "--steps",
            "12",
        ],
        &run_dir("five-flat"),
    );
    assert_eq!(flat["falls"], 0, "{flat:#}");
    assert_eq!(flat["ending"], "steps_done", "{flat:#}");
    assert_eq!(flat["steps"], 12, "{flat:#}");
    let f = footholds(&flat);
    assert!(
        f.windows(2)
            .all(|w| w[1] - w[0] > 0.0 && w[1] - w[0] < 2.0 * step),
        "{f:?}"
    );
    let mean = (f[f.len() - 1] - f[0]) / (f.len() - 1) as f64;
    assert!(
        (mean - step).abs() < 0.02 * step,
        "mean step {mean} vs the gait's {step}: {f:?}"
    );
    // The box course (a 3 cm box from 1.6 to 1.9 m): it walks to the end without a fall, puts
    // a foot on the box or beyond it, and no foot within the seeder's 3 cm edge margin of the
    // box's faces.
    let boxed = sim(
        &[
            "--model",
            "five-link",
            "--terrain",
            "deploy/terrains/box.toml",
        ],
        &run_dir("five-box"),
    );
    assert_eq!(boxed["falls"], 0, "{boxed:#}");
    assert_eq!(boxed["reached_end"], true, "{boxed:#}");
    assert_eq!(boxed["plans_invalid"], 0, "{boxed:#}");
    let f = footholds(&boxed);
    assert!(f.iter().any(|&x| x > 1.9), "{f:?}");
    for x in &f {
        for edge in [1.6, 1.9] {
            assert!(
                (x - edge).abs() >= 0.03,
                "foothold {x} at the box's edge {edge}: {f:?}"
            );
        }
    }
    assert!(boxed["distance_m"].as_f64().unwrap() > 1.9, "{boxed:#}");
}

/// The 5-link on the thesis robot's modules (X5-4 hips, X8-3 knees; inertias read as bars):
/// the box course to the end with no fall, no commanded joint torque above a module's peak, the
/// summary's actuator figures consistent, and few joint-ticks near the peak.
#[test]
fn the_five_link_on_its_actuators_walks_the_box_course_within_their_limits() {
    let dir = run_dir("five-box-actuators");
    let r = sim(
        &[
            "--model",
            "five-link",
            "--terrain",
            "deploy/terrains/box.toml",
            "--steps",
            "60",
            "--actuators",
            "thesis",
            "--inertia",
            "bars",
        ],
        &dir,
    );
    assert_eq!(r["falls"], 0, "{r:#}");
    assert_eq!(r["reached_end"], true, "{r:#}");
    let a = &r["actuator"];
    assert_eq!(a["actuators"], "thesis", "{a:#}");
    let ticks = a["ticks"].as_u64().unwrap();
    assert!(ticks > 10_000, "{a:#}");
    let joints = a["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 4);
    for j in joints {
        assert_eq!(j["ticks_above_peak"], 0, "{j:#}");
        let peak = j["peak_torque_nm"].as_f64().unwrap();
        assert!(peak <= 7.0 + 1e-9 && peak > 1.0, "{j:#}");
        let module = j["actuator"].as_str().unwrap();
        let top = if module == "X5-4" { 3.351 } else { 8.796 };
        assert!(j["peak_rate_rad_s"].as_f64().unwrap() < 2.0 * top, "{j:#}");
    }
    // measured 1.3 % (the stance knee 5 %, as it straightens after each impact)
    assert!(a["near_peak_fraction"].as_f64().unwrap() < 0.05, "{a:#}");
    // the planner plans on the same robot as the simulated one walks
    for node in ["sim.json5", "planner.json5"] {
        let text = std::fs::read_to_string(dir.join(node)).unwrap();
        let cfg: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(cfg["five_link"]["actuators"], "thesis", "{node}: {cfg:#}");
        assert_eq!(cfg["five_link"]["inertia"], "bars", "{node}: {cfg:#}");
    }
}

#[test]
fn lockstep_runs_are_deterministic() {
    let a = sim(&["--steps", "8", "--seed", "7"], &run_dir("det-a"));
    let b = sim(&["--steps", "8", "--seed", "7"], &run_dir("det-b"));
    assert_eq!(footholds(&a), footholds(&b));
    assert_eq!(a["steps"], b["steps"]);
    let c = sim(&["--steps", "8", "--seed", "8"], &run_dir("det-c"));
    assert_ne!(
        footholds(&a),
        footholds(&c),
        "another seed, other sensor noise"
    );
}

/// What a `footfall robot` + `footfall laptop` run gave: the robot's output, the laptop's log,
/// and how the laptop ended on Ctrl-C after the robot (`None`: it did not within 20 s).
struct Deployment {
    robot: std::process::Output,
    laptop_log: String,
    laptop_ended: Option<std::process::ExitStatus>,
}

impl Deployment {
    /// The robot's `--json` summary, after checking it ran.
    fn summary(&self) -> Value {
        assert!(
            self.robot.status.success(),
            "footfall robot failed:\n{}\nlaptop:\n{}",
            String::from_utf8_lossy(&self.robot.stderr),
            self.laptop_log
        );
        serde_json::from_slice(&self.robot.stdout).unwrap()
    }

    fn robot_said(&self) -> String {
        String::from_utf8_lossy(&self.robot.stderr).into_owned()
    }
}

/// `footfall certs` into `<dir>/certs`, then `footfall laptop --tls certs LAPTOP...` in the
/// background and `footfall robot --tls certs --listen <endpoint> ROBOT... --json`; the laptop
/// is interrupted once the robot has ended. `endpoint` (a free port on loopback) is passed to
/// both arg lists as the string `ENDPOINT`, and a second free port as `ENDPOINT2`.
fn deploy(name: &str, robot_args: &[&str], laptop_args: &[&str]) -> Deployment {
    let dir = run_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    let certs = dir.join("certs");
    let o = footfall()
        .arg("certs")
        .arg("--out")
        .arg(&certs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let endpoints = [
        format!("tls/127.0.0.1:{}", free_port().unwrap()),
        format!("tls/127.0.0.1:{}", free_port().unwrap()),
    ];
    let fill = |args: &[&str]| -> Vec<String> {
        args.iter()
            .map(|a| match *a {
                "ENDPOINT" => endpoints[0].clone(),
                "ENDPOINT2" => endpoints[1].clone(),
                a => a.to_string(),
            })
            .collect()
    };
    let laptop_log = std::fs::File::create(dir.join("laptop.log")).unwrap();
    let mut laptop = footfall()
        .arg("laptop")
        .arg("--tls")
        .arg(&certs)
        .args(fill(laptop_args))
        .stdout(std::process::Stdio::null())
        .stderr(laptop_log)
        .spawn()
        .unwrap();
    let robot = footfall()
        .arg("robot")
        .arg("--tls")
        .arg(&certs)
        .args(["--listen", &endpoints[0]])
        .args(fill(robot_args))
        .arg("--json")
        .output()
        .unwrap();
    let _ = Command::new("kill")
        .args(["-INT", &laptop.id().to_string()])
        .status();
    let end = std::time::Instant::now() + Duration::from_secs(20);
    let laptop_ended = loop {
        if let Some(s) = laptop.try_wait().unwrap() {
            break Some(s);
        }
        if std::time::Instant::now() > end {
            let _ = laptop.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Deployment {
        robot,
        laptop_log: std::fs::read_to_string(dir.join("laptop.log")).unwrap_or_default(),
        laptop_ended,
    }
}

/// The walk over the default course reached its end on the laptop's plans, none in the gap (on
/// an idle machine the walk is the fixture's bit for bit; with a campaign beside it, it once
/// parted from it after the gap: the planner and perception share the laptop process and its
/// timing), and the laptop stopped cleanly on Ctrl-C.
fn assert_the_course_walked(d: &Deployment) {
    let (v, log) = (d.summary(), &d.laptop_log);
    assert_eq!(v["reached_end"], true, "{v:#}\nlaptop:\n{log}");
    assert_eq!(v["falls"], 0, "{v:#}");
    assert_eq!(v["plans_invalid"], 0, "{v:#}");
    let f = footholds(&v);
    assert!(
        f.iter().all(|x| !(6.35..=6.45).contains(x)),
        "a foothold in the gap: {f:?}"
    );
    // every step from a plan: a fresh one, or (since the scans carry the odometry's pose, issue
    // 14, the walk's touchdown 10 before the gap) the held plan's next step where the planner
    // found no feasible plan, with its reason; never the nominal gait or the capture step
    let sources = step_sources(&v);
    assert!(
        sources
            .iter()
            .all(|s| *s == "plan" || *s == "continued_plan"),
        "every step from a plan: {v:#}"
    );
    let continued = sources.iter().filter(|s| **s == "continued_plan").count();
    assert_eq!(
        v["continued_plan_reasons"].as_array().map_or(0, Vec::len),
        continued,
        "a reason for each continued step: {v:#}"
    );
    assert!(continued <= 1, "more than one step on an older plan: {v:#}");
    assert!(
        d.laptop_ended.is_some_and(|s| s.success()),
        "the laptop did not end cleanly on Ctrl-C ({:?}):\n{log}",
        d.laptop_ended
    );
}

/// `footfall robot` and `footfall laptop`, two processes over mutual TLS with the certificates
/// of `footfall certs`, walk the default course.
#[test]
fn footfall_robot_and_footfall_laptop_walk_the_course_over_mutual_tls() {
    let d = deploy(
        "robot-laptop",
        &["--terrain", "deploy/terrains/course.toml"],
        &["--connect", "ENDPOINT"],
    );
    assert_the_course_walked(&d);
    let said = d.robot_said();
    assert!(
        said.contains("footfall-robot listening on tls/127.0.0.1:"),
        "{said}"
    );
}

/// Perception on the robot (`footfall robot --perception`, on its own TLS endpoint) and the
/// planner alone on the laptop (`--no-perception`, connecting to both endpoints): the same walk.
#[test]
fn with_perception_on_the_robot_the_laptops_planner_walks_the_course() {
    let d = deploy(
        "robot-perception",
        &[
            "--terrain",
            "deploy/terrains/course.toml",
            "--perception",
            "--perception-listen",
            "ENDPOINT2",
        ],
        &[
            "--no-perception",
            "--connect",
            "ENDPOINT",
            "--connect",
            "ENDPOINT2",
        ],
    );
    assert_the_course_walked(&d);
    let said = d.robot_said();
    assert!(said.contains(", perception on tls/127.0.0.1:"), "{said}");
    assert!(
        d.laptop_log
            .contains("the planner (perception on the robot)")
            && !d.laptop_log.contains("perception up"),
        "the laptop ran perception too:\n{}",
        d.laptop_log
    );
}

/// `footfall robot --hardware imitation`: the bridge's loop over HEBI's imitation group (the
/// real libhebi, fetched by tools/libhebi.sh) on the robot's TLS endpoint takes the plans of
/// `footfall laptop` over mutual TLS with the generated access control. The imitation group's
/// robot does not move, so no touchdown follows the start: the laptop's one plan, for the first
/// step, is what can arrive.
#[test]
fn footfall_robot_over_the_imitation_group_takes_the_laptops_plans_over_mutual_tls() {
    let lib = Command::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../tools/libhebi.sh"))
        .output()
        .unwrap();
    assert!(
        lib.status.success(),
        "{}",
        String::from_utf8_lossy(&lib.stderr)
    );
    let lib = String::from_utf8(lib.stdout).unwrap().trim().to_string();
    let d = deploy(
        "robot-imitation",
        &[
            "--hardware",
            "imitation",
            "--libhebi",
            &lib,
            "--seconds",
            "8",
        ],
        &[
            "--connect",
            "ENDPOINT",
            "--model",
            "five-link",
            "--realtime",
        ],
    );
    let (v, said, log) = (d.summary(), d.robot_said(), &d.laptop_log);
    assert_eq!(v["ending"], "duration", "{v:#}\n{said}\nlaptop:\n{log}");
    assert!(
        v["planner_up"].as_u64().unwrap() >= 1,
        "{v:#}\nlaptop:\n{log}"
    );
    assert_eq!(v["plans_received"], 1, "{v:#}\nlaptop:\n{log}");
    assert_eq!(v["plans_invalid"], 0, "{v:#}");
    assert!(
        said.contains("footfall-robot over HEBI's imitation group listening on tls/127.0.0.1:"),
        "{said}"
    );
}

/// A planner frozen (SIGSTOP) looks alive for zenoh's 10 s lease, as a laptop whose link is
/// down does: the robot's plans stop coming, its liveliness does not go. In real time the robot
/// walks a step of an older plan only onto ground that perception's map shows as the plan saw
/// it (as for any late plan), never the plan's last; frozen at touchdown 6 of the default
/// course, before the gap is in its plan, it must not walk into the gap. Continued one touchdown
/// later, the planner answers again and the walk goes on on its plans.
#[test]
fn a_frozen_planner_never_walks_the_robot_into_the_gap_and_once_continued_it_plans_again() {
    for k in [4, 6] {
        let dir = run_dir(&format!("pause-{k}"));
        let v = sim(&["--realtime", "--pause-planner-at", &k.to_string()], &dir);
        assert_eq!(v["falls"], 0, "frozen at touchdown {k}: {v:#}");
        let f = footholds(&v);
        assert!(
            f.iter().all(|&x| !(6.35..=6.45).contains(&x)),
            "frozen at touchdown {k}: a foothold in the gap: {f:?}"
        );
        assert_eq!(v["ending"], "stood", "frozen at touchdown {k}: {v:#}");
        let why = v["stop_reason"].as_str().unwrap_or_default();
        assert!(
            why.starts_with("the planner has not answered touchdown") && why.contains("step"),
            "frozen at touchdown {k}: {why}"
        );
    }
    let dir = run_dir("pause-resume");
    let v = sim(
        &[
            "--realtime",
            "--pause-planner-at",
            "3",
            "--resume-planner-at",
            "4",
        ],
        &dir,
    );
    assert_eq!(v["falls"], 0, "{v:#}");
    let sources = step_sources(&v);
    assert!(
        sources.iter().skip(6).any(|s| *s == "plan"),
        "fresh plans after the planner was continued: {sources:?}\n{v:#}"
    );
}

#[test]
fn a_killed_planner_stops_the_five_link_standing() {
    // the 5-link's capture step used to vault it over its stance foot: a fall 2 steps later
    let stop = sim(
        &[
            "--model",
            "five-link",
            "--terrain",
            "deploy/terrains/flat.toml",
            "--steps",
            "30",
            "--kill-planner-at",
            "5",
        ],
        &run_dir("kill-five"),
    );
    assert_eq!(stop["falls"], 0, "{stop:#}");
    assert_eq!(stop["ending"], "stood", "{stop:#}");
    let sources = step_sources(&stop);
    assert_eq!(sources.last(), Some(&"capture_step"), "{sources:?}");
}

/// A walk of `steps` on flat ground (on its own thread, its summary from the handle) whose nodes
/// all connect to the returned injector's session; and the walk's run directory.
fn walk_beside_an_injector(
    name: &str,
    steps: u64,
    extra: &[&str],
) -> (Node, std::thread::JoinHandle<Value>, PathBuf) {
    let port = free_port().unwrap();
    let injector = Node::open("injector", &NetConfig::loopback("sim", port, &[])).unwrap();
    let dir = run_dir(name);
    let d2 = dir.clone();
    let mut args: Vec<String> = ["--terrain", "deploy/terrains/flat.toml", "--steps"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(steps.to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    args.extend(["--peer".to_string(), format!("tcp/127.0.0.1:{port}")]);
    let walk = std::thread::spawn(move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        sim(&a, &d2)
    });
    (injector, walk, dir)
}

/// Issue 15's flood: 10,000 garbage messages on every topic from a peer that may publish
/// there, and more until the walk ends. It once crowded the real plans out of the robot's
/// queue (a safe stop after 8 of 16 steps). This walk also completed on the subscriber that
/// queued before validating (at 93317d9, in lockstep and in real time): the eviction itself is
/// shown in `msgs/tests/zenoh.rs`; this test holds the walk to completing under the flood.
#[test]
fn a_flood_of_garbage_on_every_topic_does_not_stop_the_walk() {
    let (injector, walk, _) = walk_beside_an_injector("flood", 16, &["--no-record"]);
    let mut simw = injector.watch("sim").unwrap();
    assert!(simw.wait_alive(Duration::from_secs(30)));
    std::thread::sleep(Duration::from_millis(500));
    // 10,000 per topic as fast as they go, then on until the walk ends
    let mut sent = 0u64;
    let mut i = 0u32;
    while i < 10_000 || !walk.is_finished() {
        for (t, _, _) in TOPICS {
            injector
                .put_raw(&t.key("sim"), i.to_le_bytes().to_vec())
                .unwrap();
            sent += 1;
        }
        i += 1;
        if i >= 10_000 {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    let r = walk.join().unwrap();
    assert!(sent >= 90_000, "{sent}");
    assert_eq!(r["falls"], 0, "{r:#}");
    assert_eq!(r["ending"], "steps_done", "all 16 steps: {r:#}");
    assert_eq!(r["steps"], 16, "{r:#}");
    let invalid = r["plans_invalid"].as_u64().unwrap();
    assert!(
        invalid >= 1000,
        "the flood reached the robot: {invalid} invalid plans"
    );
}

#[test]
fn garbage_on_every_topic_is_counted_and_every_node_keeps_running() {
    // 60 steps (about 3 s of lockstep wall time here) outlast the five rounds (about 1 s): a
    // 12-step walk once ended before round 4 and its nodes' normal exit read as a death
    let (injector, walk, dir) = walk_beside_an_injector("garbage", 60, &[]);
    let mut planner = injector.watch("planner").unwrap();
    let mut perception = injector.watch("perception").unwrap();
    let mut simw = injector.watch("sim").unwrap();
    assert!(planner.wait_alive(Duration::from_secs(30)));
    assert!(perception.wait_alive(Duration::from_secs(30)));
    assert!(simw.wait_alive(Duration::from_secs(30)));
    let huge = TerrainCost {
        x: vec![0.0; footfall_msgs::MAX_ARRAY + 1],
        cost: vec![0.0; footfall_msgs::MAX_ARRAY + 1],
        ..Default::default()
    };
    let nan_plan = PlanMsg {
        nx: 4,
        nu: 6,
        u_min: vec![f64::NAN; 6],
        u_max: vec![1.0; 6],
        ..Default::default()
    };
    let nan_scan = Scan {
        sensor_x: f64::NAN,
        ..Default::default()
    };
    let nan_impact = Impact {
        x: vec![f64::NAN; 4],
        model: "cgw".into(),
        ..Default::default()
    };
    let bad_map = TerrainMap {
        dx: -1.0,
        ..Default::default()
    };
    for round in 0..5 {
        for (t, _, _) in TOPICS {
            let key = t.key("sim");
            injector
                .put_raw(&key, b"\x00\x01\x00\x00garbage".to_vec())
                .unwrap();
            injector.put_raw(&key, vec![0xff; 3]).unwrap();
            let good = encode(&nan_plan);
            injector
                .put_raw(&key, good[..good.len() / 2].to_vec())
                .unwrap();
            injector.put_raw(&key, encode(&huge)).unwrap();
        }
        injector
            .put_raw(&Topic::Plan.key("sim"), encode(&nan_plan))
            .unwrap();
        injector
            .put_raw(&Topic::Scan.key("sim"), encode(&nan_scan))
            .unwrap();
        injector
            .put_raw(&Topic::Impact.key("sim"), encode(&nan_impact))
            .unwrap();
        injector
            .put_raw(&Topic::Map.key("sim"), encode(&bad_map))
            .unwrap();
        std::thread::sleep(Duration::from_millis(100 + 50 * round));
        assert!(
            !walk.is_finished(),
            "the walk ended before round {round}: the test needs a longer walk"
        );
        assert!(
            planner.alive() && perception.alive(),
            "a node died in round {round}"
        );
    }
    let r = walk.join().unwrap();
    assert_eq!(r["falls"], 0, "{r:#}");
    assert_eq!(r["ending"], "steps_done", "{r:#}");
    let log = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    let counted = |text: &str, field: &str| -> u64 {
        text.lines()
            .filter_map(|l| l.split(&format!("{field}=")).nth(1))
            .filter_map(|rest| rest.split_whitespace().next()?.parse().ok())
            .max()
            .unwrap_or(0)
    };
    let planner_log = log("planner.log");
    assert!(
        counted(&planner_log, "invalid_impacts") >= 5,
        "{planner_log}"
    );
    assert!(counted(&planner_log, "invalid_maps") >= 5, "{planner_log}");
    assert!(counted(&log("perception.log"), "invalid_scans") >= 5);
    assert!(r["plans_invalid"].as_u64().unwrap() >= 5, "{r:#}");
}

#[test]
fn a_lockstep_session_is_recorded_without_loss_and_its_plans_replay_bit_for_bit() {
    let dir = run_dir("record");
    let file = dir.join("walk.mcap");
    // a horizon other than the planner's default: the replay must take it from the recording
    let r = sim(
        &[
            "--steps",
            "6",
            "--horizon",
            "4",
            "--record",
            file.to_str().unwrap(),
        ],
        &dir,
    );
    assert_eq!(r["falls"], 0, "{r:#}");
    assert_eq!(r["recording"]["missing"], 0, "{r:#}");
    assert!(r["recording"]["messages"].as_u64().unwrap() > 1000, "{r:#}");
    let out = footfall()
        .args([
            "replay",
            file.to_str().unwrap(),
            "--check-planner",
            "--json",
        ])
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(out.status.success(), "{v:#}");
    assert!(v["compared"].as_u64().unwrap() >= 6, "{v:#}");
    assert_eq!(v["identical"], v["compared"], "{v:#}");
    assert_eq!(v["config_source"], "recorded", "{v:#}");
    assert_eq!(v["horizon"], 4, "{v:#}");
}

#[test]
fn a_recorded_sim_session_replays_byte_for_byte() {
    let dir = run_dir("replay");
    let first = dir.join("first.mcap");
    let r = sim(&["--steps", "4", "--record", first.to_str().unwrap()], &dir);
    assert_eq!(r["recording"]["missing"], 0, "{r:#}");
    // a second recorder listens; the replay connects to it
    let port = free_port().unwrap();
    let second = dir.join("second.mcap");
    let recorder_exe =
        Path::new(env!("CARGO_BIN_EXE_footfall")).with_file_name("footfall-recorder");
    let mut rec = Command::new(&recorder_exe)
        .args([
            "record",
            "--out",
            second.to_str().unwrap(),
            "--listen",
            &format!("tcp/127.0.0.1:{port}"),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let watcher = Node::open(
        "watcher",
        &NetConfig::loopback("sim", free_port().unwrap(), &[port]),
    )
    .unwrap();
    let mut ready = watcher.watch("recorder/ready").unwrap();
    assert!(
        ready.wait_alive(Duration::from_secs(20)),
        "the recorder never got ready"
    );
    let out = footfall()
        .args([
            "replay",
            first.to_str().unwrap(),
            "--rate",
            "20",
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::thread::sleep(Duration::from_millis(500));
    let _ = Command::new("kill")
        .args(["-INT", &rec.id().to_string()])
        .status();
    assert!(rec.wait().unwrap().success());
    let a = footfall_recorder::read_recording(&first).unwrap();
    let b = footfall_recorder::read_recording(&second).unwrap();
    assert!(b.complete);
    let by_key = |r: &footfall_recorder::Recording| {
        let mut m: std::collections::BTreeMap<String, Vec<Vec<u8>>> = Default::default();
        for msg in &r.messages {
            m.entry(msg.topic.to_string())
                .or_default()
                .push(msg.data.clone());
        }
        m
    };
    let (ka, kb) = (by_key(&a), by_key(&b));
    assert_eq!(ka.keys().collect::<Vec<_>>(), kb.keys().collect::<Vec<_>>());
    for (k, msgs) in &ka {
        assert_eq!(msgs.len(), kb[k].len(), "{k}: message count");
        assert!(msgs == &kb[k], "{k}: bytes differ");
    }
    assert!(ka.values().map(Vec::len).sum::<usize>() > 1000);
}

#[test]
fn an_installed_footfall_alone_runs_the_stack() {
    // what `cargo install --path deploy` gives: the footfall binary and no node binaries beside
    // it; footfall sim then starts each node as `footfall node <name>`
    let dir = run_dir("installed");
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let exe = bin.join("footfall");
    std::fs::copy(env!("CARGO_BIN_EXE_footfall"), &exe).unwrap();
    let out = Command::new(&exe)
        .current_dir(&dir)
        .args(["sim", "--steps", "3", "--json", "--no-record", "--run-dir"])
        .arg(dir.join("run"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stderr),
        std::fs::read_to_string(dir.join("run/planner.log")).unwrap_or_default()
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"], 3, "{v:#}");
    assert_eq!(v["falls"], 0, "{v:#}");
    assert!(v["plans"].as_u64().unwrap() >= 2, "the planner ran: {v:#}");
    let log = std::fs::read_to_string(dir.join("run/planner.log")).unwrap();
    assert!(log.contains("planner up"), "{log}");
}

/// `footfall report` on a recorded walk of the default course draws the walk (issue 16):
/// walk.png and walk.svg are valid, and the robot it draws at each touchdown stands where the
/// walk put it. The drawn pose is the first sim/truth sample after the touchdown, so its stance
/// foot is the sim's own foothold exactly (the sim's summary, another path than the
/// recording); the footholds the robot measured (robot/impact) are its estimate and differ from
/// the truth by the estimate's error.
#[test]
fn a_recorded_walk_is_drawn_with_the_robot_at_every_touchdown() {
    let dir = run_dir("walk-picture");
    let file = dir.join("walk.mcap");
    let terrain = "deploy/terrains/course.toml";
    let r = sim(
        &["--terrain", terrain, "--record", file.to_str().unwrap()],
        &dir,
    );
    assert_eq!(r["falls"], 0, "{r:#}");
    let truth_footholds = footholds(&r);
    let n = truth_footholds.len();
    assert!(n >= 15, "{r:#}");

    let out = footfall()
        .arg("report")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("report"))
        .args(["--terrain", terrain, "--animate", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "footfall report failed: {stderr}");
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let png = std::fs::read(dir.join("report/walk.png")).unwrap();
    let (w, h) = footfall_plot::png_size(&png).expect("walk.png is a PNG");
    assert!(w >= 1000 && h >= 500 && w > h, "walk.png is {w} x {h}");
    let svg = std::fs::read_to_string(dir.join("report/walk.svg")).unwrap();
    let root = svg.trim_start().trim_start_matches(|c| c != '<');
    assert!(
        root.starts_with("<svg") || root.starts_with("<?xml"),
        "{:.100}",
        svg
    );
    assert!(svg.trim_end().ends_with("</svg>"), "the SVG is not closed");
    for panel in [
        "(a) the walk",
        "(b) executed - planned",
        "(c) pre-impact energy",
        "(d) planning time",
    ] {
        assert!(svg.contains(panel), "no panel {panel} in walk.svg");
    }
    // --animate: a looping GIF, a frame every 0.1 s of the walk
    let gif = std::fs::read(dir.join("report/walk.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    let note = summary["animation"].as_str().unwrap();
    let frames: f64 = note.split_whitespace().nth(1).unwrap().parse().unwrap();
    let walked_s = r["sim_time_s"].as_f64().unwrap();
    assert!(
        (frames - walked_s / 0.1).abs() < 3.0,
        "{note} for {walked_s} s"
    );

    // the drawing data: one pose per touchdown 0..=n, from the truth
    let rec = footfall_recorder::read_recording(&file).unwrap();
    let drawn = footfall_recorder::touchdown_poses(&rec, "sim");
    assert!(drawn.notes.is_empty(), "{:?}", drawn.notes);
    assert_eq!(drawn.model, Some("cgw"));
    let steps: Vec<u64> = drawn.poses.iter().map(|p| p.step).collect();
    assert_eq!(steps, (0..=n as u64).collect::<Vec<_>>());
    assert_eq!(summary["poses"].as_array().unwrap().len(), n + 1);
    let course = footfall_model::Terrain::from_toml_str(
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/terrains/course.toml"))
            .unwrap(),
    )
    .unwrap();
    let executed: Vec<f64> = summary["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["executed_foothold"].as_f64().unwrap())
        .collect();
    // robot/impact n (n = 0 the start) measures touchdown n's foothold
    assert_eq!(executed.len(), n + 1);
    let mut worst = 0.0_f64;
    for p in &drawn.poses[1..] {
        assert_eq!(p.source, footfall_recorder::PoseSource::Truth);
        let f = &p.figure;
        let k = p.step as usize - 1;
        // the foot that touched down is the sim's foothold, bit for bit, on the true ground
        assert_eq!(f.stance_foot[0], truth_footholds[k], "touchdown {}", p.step);
        assert!((f.stance_foot[1] - course.height(f.stance_foot[0])).abs() < 1e-9);
        // the trailing foot has just left the previous foothold (within a state period)
        let behind = if k == 0 {
            drawn.poses[0].figure.stance_foot[0]
        } else {
            truth_footholds[k - 1]
        };
        assert!(
            (f.swing_foot[0] - behind).abs() < 0.02,
            "touchdown {}: {f:?} vs {behind}",
            p.step
        );
        assert!(f.swing_foot[1] - course.height(f.swing_foot[0]) > -1e-3);
        worst = worst.max((f.stance_foot[0] - executed[p.step as usize]).abs());
    }
    // the robot's measured footholds (robot/impact, its estimate) within 2 mm of the drawn, true
    // ones (0.7 mm at most on this walk when written)
    assert!(
        worst < 0.002,
        "drawn vs measured footholds differ by up to {worst} m"
    );
    // the hips drawn are the recorded true hips (the model's kinematics are the sim's)
    let truth_key = footfall_msgs::Topic::Truth.key("sim");
    let mut first_of_step = std::collections::BTreeMap::new();
    for m in rec.messages.iter().filter(|m| *m.topic == truth_key) {
        let t: footfall_msgs::SimTruth = footfall_msgs::decode(&m.data).unwrap();
        first_of_step.entry(t.step).or_insert(t);
    }
    for p in &drawn.poses {
        let t = &first_of_step[&p.step];
        assert_eq!(p.stamp_ns, t.header.stamp_ns);
        let d = (p.figure.hip[0] - t.hip_x).hypot(p.figure.hip[1] - t.hip_z);
        assert!(
            d < 1e-9,
            "touchdown {}: hip {:?} vs recorded ({}, {})",
            p.step,
            p.figure.hip,
            t.hip_x,
            t.hip_z
        );
    }
    eprintln!(
        "walk picture: {w} x {h} px, {} poses, drawn vs measured footholds within {:.2} mm",
        drawn.poses.len(),
        worst * 1e3
    );

    // panel (c): the curve of capture at every touchdown the energy method placed, as the
    // recorded plan of that touchdown carries it (the newest plan received before its impact
    // that covers it), and none elsewhere
    let (plan_key, impact_key) = (Topic::Plan.key("sim"), Topic::Impact.key("sim"));
    let plans: Vec<(u64, PlanMsg)> = rec
        .messages
        .iter()
        .filter(|m| *m.topic == plan_key)
        .map(|m| (m.log_time, footfall_msgs::decode(&m.data).unwrap()))
        .collect();
    let impacts: Vec<(u64, Impact)> = rec
        .messages
        .iter()
        .filter(|m| *m.topic == impact_key)
        .map(|m| (m.log_time, footfall_msgs::decode(&m.data).unwrap()))
        .collect();
    let rows = summary["steps"].as_array().unwrap();
    assert_eq!(rows.len(), impacts.len());
    let (mut placed, mut left_of_curve) = (0, 0);
    for (row, (t, imp)) in rows.iter().zip(&impacts) {
        assert_eq!(row["step"].as_u64(), Some(imp.step));
        let plan = plans.iter().rev().filter(|(tp, _)| tp <= t).find(|(_, p)| {
            imp.step >= p.first_step && imp.step - p.first_step < p.footholds.len() as u64
        });
        let want = plan.and_then(|(_, p)| {
            let i = (imp.step - p.first_step) as usize;
            assert_eq!(
                p.placement.len(),
                p.footholds.len(),
                "a plan without placement"
            );
            (p.placement[i] >= PlanMsg::PLACED_ACCUMULATE)
                .then(|| (p.capture_energy[i], p.energy[i]))
        });
        let drawn = row["energy_capture"].as_f64();
        assert_eq!(drawn, want.map(|w| w.0), "step {}", imp.step);
        if let Some((cc, planned)) = want {
            placed += 1;
            left_of_curve += usize::from(planned > cc);
            eprintln!(
                "step {:>2}: planned {planned:.3} J, curve of capture {cc:.3} J (margin \
                 {:.3} J), truth {}",
                imp.step,
                planned - cc,
                row["energy_truth"]
            );
        }
    }
    assert!(placed > 0, "no touchdown placed by the energy method");
    let note = summary["capture_note"].as_str().unwrap();
    assert_eq!(
        note,
        format!(
            "curve of capture at the {placed} step{} the energy method placed",
            if placed == 1 { "" } else { "s" }
        )
    );
    assert!(svg.contains(note), "panel (c) says {note}");
    eprintln!(
        "energy panel: the curve of capture at {placed} of {} touchdowns, the plan's energy \
         above it at {left_of_curve}",
        rows.len()
    );
}
