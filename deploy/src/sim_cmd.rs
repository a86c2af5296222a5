//! `footfall sim`: the whole stack on one machine. The simulated robot, perception and the
//! planner run as separate processes on zenoh in peer mode on loopback (multicast off, no
//! router, a free port each, every node connected to every other); this process watches the
//! topics, prints a line per step and a summary at the end.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::{Clock, Impact, PlannerStatus, SimTruth, Topic};
use footfall_perception_node::PerceptionConfig;
use footfall_planner_node::PlannerConfig;
use footfall_sim::node::SimConfig;
use serde::Serialize;

/// What `footfall sim` was asked to run.
#[derive(Debug, Clone)]
pub struct SimRequest {
    pub model: String,
    pub terrain: PathBuf,
    pub steps: u64,
    pub realtime: bool,
    pub seed: u64,
    /// Planner horizon, steps.
    pub horizon: usize,
    /// Where the node logs and configs go.
    pub run_dir: PathBuf,
    pub quiet: bool,
    /// Extra sim config (JSON5 object fields), e.g. pushes.
    pub sim_extra: Vec<(String, String)>,
    /// An extra zenoh endpoint every node connects to (an outside monitor or recorder).
    pub peer: Option<String>,
    /// Fault injection: SIGKILL the planner when touchdown N is reported...
    pub kill_planner_at: Option<u64>,
    /// ... and start it again at touchdown M.
    pub restart_planner_at: Option<u64>,
    /// Record every topic to this MCAP file (None: no recording).
    pub record: Option<PathBuf>,
}

/// The summary of a run (`--json` prints this).
#[derive(Debug, Clone, Serialize)]
pub struct SimReport {
    pub model: String,
    pub terrain: String,
    pub steps: u64,
    pub distance_m: f64,
    pub falls: u64,
    pub fall_reason: Option<String>,
    pub ending: String,
    pub reached_end: bool,
    pub plans: usize,
    /// Plans the robot dropped as invalid on receipt.
    pub plans_invalid: u64,
    pub plan_time_p50_s: f64,
    pub plan_time_p99_s: f64,
    pub deadline_misses: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    pub footholds: Vec<f64>,
    pub step_sources: Vec<String>,
    /// Faults injected during the run.
    pub faults: Vec<String>,
    /// Where the session was recorded.
    pub recording: Option<RecordingSummary>,
    pub run_dir: PathBuf,
}

/// The session's MCAP recording.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingSummary {
    pub files: Vec<PathBuf>,
    pub messages: u64,
    /// Messages missing by the publishers' sequence numbers.
    pub missing: u64,
}

/// A child process that is interrupted (then killed) when dropped.
pub struct NodeProcess {
    pub name: &'static str,
    child: Child,
}

impl NodeProcess {
    pub fn spawn(
        name: &'static str,
        exe: &Path,
        args: &[String],
        log: &Path,
    ) -> Result<NodeProcess> {
        let out =
            std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
        let child = Command::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(out.try_clone()?)
            .stderr(out)
            .spawn()
            .with_context(|| format!("starting {}", exe.display()))?;
        Ok(NodeProcess { name, child })
    }

    /// Whether it has exited (and how).
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// SIGINT, then SIGKILL if it does not exit within `grace`.
    pub fn stop(&mut self, grace: Duration) -> Option<std::process::ExitStatus> {
        if let Some(s) = self.exited() {
            return Some(s);
        }
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        let end = Instant::now() + grace;
        while Instant::now() < end {
            if let Some(s) = self.exited() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        self.child.wait().ok()
    }

    /// SIGKILL at once (fault injection).
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(3));
    }
}

/// The node binaries sit next to `footfall` (one `cargo build --release` builds them all).
pub fn node_exe(name: &str) -> Result<PathBuf> {
    let me = std::env::current_exe().context("locating the footfall executable")?;
    let dir = me
        .parent()
        .context("the footfall executable has no directory")?;
    let exe = dir.join(name);
    if !exe.exists() {
        bail!(
            "{name} not found next to footfall in {}: build the whole workspace with `cargo build --release`",
            dir.display()
        );
    }
    Ok(exe)
}

/// Ports of one all-in-sim run.
#[derive(Debug, Clone, Copy)]
pub struct Ports {
    pub monitor: u16,
    pub recorder: u16,
    pub planner: u16,
    pub perception: u16,
    pub sim: u16,
}

impl Ports {
    pub fn free() -> Result<Ports> {
        Ok(Ports {
            monitor: free_port()?,
            recorder: free_port()?,
            planner: free_port()?,
            perception: free_port()?,
            sim: free_port()?,
        })
    }
    fn all(&self) -> [u16; 5] {
        [
            self.monitor,
            self.recorder,
            self.planner,
            self.perception,
            self.sim,
        ]
    }
    /// Listen on `own`, connect to every other node (and to `peer`).
    pub fn net(&self, robot: &str, own: u16, peer: Option<&str>) -> NetConfig {
        let others: Vec<u16> = self.all().into_iter().filter(|p| *p != own).collect();
        let mut n = NetConfig::loopback(robot, own, &others);
        n.connect.extend(peer.map(str::to_string));
        n
    }
}

/// The three nodes' configurations of a run: every default from the nodes' own `Config`s.
pub fn node_configs(
    req: &SimRequest,
    ports: &Ports,
    robot: &str,
) -> Result<(SimConfig, PlannerConfig, PerceptionConfig)> {
    let clock = if req.realtime {
        Clock::Realtime
    } else {
        Clock::Lockstep
    };
    let terrain = std::fs::canonicalize(&req.terrain)
        .with_context(|| format!("terrain file {}", req.terrain.display()))?;
    let mut sim = SimConfig {
        model: req.model.clone(),
        terrain: Some(terrain),
        steps: req.steps,
        clock,
        seed: req.seed,
        summary: Some(req.run_dir.join("sim-summary.json")),
        net: ports.net(robot, ports.sim, req.peer.as_deref()),
        ..SimConfig::default()
    };
    if !req.sim_extra.is_empty() {
        // extra fields as JSON5 values over the typed config, checked by deserializing it back
        let mut v = serde_json::to_value(&sim)?;
        for (k, text) in &req.sim_extra {
            let value: serde_json::Value =
                json5::from_str(text).with_context(|| format!("sim config field {k}: {text}"))?;
            v[k.as_str()] = value;
        }
        sim = serde_json::from_value(v).context("sim config with the extra fields")?;
    }
    let planner = PlannerConfig {
        model: req.model.clone(),
        steps: req.horizon,
        clock,
        net: ports.net(robot, ports.planner, req.peer.as_deref()),
        ..PlannerConfig::default()
    };
    let perception = PerceptionConfig {
        clock,
        net: ports.net(robot, ports.perception, req.peer.as_deref()),
        ..PerceptionConfig::default()
    };
    Ok((sim, planner, perception))
}

/// Write the three nodes' configs into the run directory; returns their paths.
pub fn write_configs(req: &SimRequest, ports: &Ports, robot: &str) -> Result<[PathBuf; 3]> {
    std::fs::create_dir_all(&req.run_dir)
        .with_context(|| format!("creating {}", req.run_dir.display()))?;
    let (sim, planner, perception) = node_configs(req, ports, robot)?;
    let paths = [
        req.run_dir.join("sim.json5"),
        req.run_dir.join("planner.json5"),
        req.run_dir.join("perception.json5"),
    ];
    let texts = [
        serde_json::to_string_pretty(&sim)?,
        serde_json::to_string_pretty(&planner)?,
        serde_json::to_string_pretty(&perception)?,
    ];
    for (p, text) in paths.iter().zip(texts) {
        std::fs::write(p, text).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(paths)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Run the stack until the sim ends; print a line per step unless quiet.
pub fn run(req: &SimRequest) -> Result<SimReport> {
    let robot = "sim";
    let sim_exe = node_exe("footfall-sim")?;
    let planner_exe = node_exe("footfall-planner")?;
    let perception_exe = node_exe("footfall-perception")?;
    if !req.terrain.exists() {
        bail!("terrain file {} does not exist", req.terrain.display());
    }
    let ports = Ports::free()?;
    let [sim_cfg, planner_cfg, perception_cfg] = write_configs(req, &ports, robot)?;
    let monitor = Node::open(
        "monitor",
        &ports.net(robot, ports.monitor, req.peer.as_deref()),
    )?;
    // the recorder subscribes before any node publishes, so the file holds the whole session
    let recorder = match &req.record {
        Some(out) => Some(
            footfall_recorder::Recorder::start(&footfall_recorder::RecordOptions::new(
                ports.net(robot, ports.recorder, req.peer.as_deref()),
                out.clone(),
            ))
            .with_context(|| format!("starting the recorder on {}", out.display()))?,
        ),
        None => None,
    };
    let sub_impact = monitor.subscriber::<Impact>(Topic::Impact)?;
    let sub_status = monitor.subscriber::<PlannerStatus>(Topic::PlannerStatus)?;
    let sub_truth = monitor.subscriber::<SimTruth>(Topic::Truth)?;
    let arg = |p: &Path| vec!["--config".to_string(), p.display().to_string()];
    let mut planner = NodeProcess::spawn(
        "planner",
        &planner_exe,
        &arg(&planner_cfg),
        &req.run_dir.join("planner.log"),
    )?;
    let mut perception = NodeProcess::spawn(
        "perception",
        &perception_exe,
        &arg(&perception_cfg),
        &req.run_dir.join("perception.log"),
    )?;
    let mut sim = NodeProcess::spawn(
        "sim",
        &sim_exe,
        &arg(&sim_cfg),
        &req.run_dir.join("sim.log"),
    )?;
    if !req.quiet {
        eprintln!(
            "footfall sim: {} on {} ({}), logs in {}",
            req.model,
            req.terrain.display(),
            if req.realtime {
                "real time"
            } else {
                "lockstep"
            },
            req.run_dir.display()
        );
        eprintln!(
            "{:>5} {:>9} {:>10} {:>10}  plan status",
            "step", "x (m)", "energy (J)", "plan (ms)"
        );
    }
    let mut statuses: Vec<PlannerStatus> = Vec::new();
    let mut faults: Vec<String> = Vec::new();
    let mut energy = f64::NAN;
    let start = Instant::now();
    let sim_status = loop {
        while let Some(t) = sub_truth.try_recv() {
            energy = t.energy_j;
        }
        while let Some(s) = sub_status.try_recv() {
            statuses.push(s);
        }
        while let Some(i) = sub_impact.try_recv() {
            if req.kill_planner_at == Some(i.step) {
                planner.kill();
                faults.push(format!("planner killed at touchdown {}", i.step));
                if !req.quiet {
                    eprintln!("  -- planner killed (SIGKILL) at touchdown {}", i.step);
                }
            }
            if req.restart_planner_at == Some(i.step) {
                planner = NodeProcess::spawn(
                    "planner",
                    &planner_exe,
                    &arg(&planner_cfg),
                    &req.run_dir.join("planner-restarted.log"),
                )?;
                faults.push(format!("planner restarted at touchdown {}", i.step));
                if !req.quiet {
                    eprintln!("  -- planner restarted at touchdown {}", i.step);
                }
            }
            if !req.quiet && i.step > 0 {
                let last = statuses.last();
                eprintln!(
                    "{:>5} {:>9.3} {:>10.2} {:>10.1}  {}",
                    i.step,
                    i.x[0] + i.x.get(1).copied().unwrap_or(0.0),
                    energy,
                    last.map_or(f64::NAN, |s| s.solve_time_s * 1e3),
                    last.map_or("-".to_string(), |s| format!(
                        "{} ({} it)",
                        s.status, s.iterations
                    )),
                );
            }
        }
        if let Some(s) = sim.exited() {
            break s;
        }
        for p in [&mut planner, &mut perception] {
            if let Some(s) = p.exited() {
                tracing::warn!(node = p.name, status = %s, "node exited early");
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    std::thread::sleep(Duration::from_millis(200));
    while let Some(s) = sub_status.try_recv() {
        statuses.push(s);
    }
    planner.stop(Duration::from_secs(5));
    perception.stop(Duration::from_secs(5));
    let _ = monitor.close();
    let recording = match recorder {
        Some(r) => {
            let rep = r.stop().context("finishing the recording")?;
            Some(RecordingSummary {
                files: rep.files.clone(),
                messages: rep.written,
                missing: rep.missing(),
            })
        }
        None => None,
    };
    if !sim_status.success() {
        bail!(
            "the sim exited with {sim_status}; see {}",
            req.run_dir.join("sim.log").display()
        );
    }
    let summary_path = req.run_dir.join("sim-summary.json");
    let text = std::fs::read_to_string(&summary_path)
        .with_context(|| format!("reading the sim's summary {}", summary_path.display()))?;
    let s: serde_json::Value = serde_json::from_str(&text).context("the sim's summary")?;
    let mut times: Vec<f64> = statuses.iter().map(|s| s.solve_time_s).collect();
    times.sort_by(f64::total_cmp);
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    Ok(SimReport {
        model: req.model.clone(),
        terrain: req.terrain.display().to_string(),
        steps: s["steps"].as_u64().unwrap_or(0),
        distance_m: f("distance_m"),
        falls: s["falls"].as_u64().unwrap_or(0),
        fall_reason: s["fall_reason"].as_str().map(str::to_string),
        ending: s["ending"].as_str().unwrap_or("unknown").to_string(),
        reached_end: s["reached_end"].as_bool().unwrap_or(false),
        plans: statuses.len(),
        plans_invalid: s["plans_invalid"].as_u64().unwrap_or(0),
        plan_time_p50_s: percentile(&times, 0.5),
        plan_time_p99_s: percentile(&times, 0.99),
        deadline_misses: statuses.iter().filter(|s| s.deadline_missed).count() as u64,
        sim_time_s: f("sim_time_s"),
        wall_time_s: start.elapsed().as_secs_f64(),
        real_time_factor: f("real_time_factor"),
        footholds: s["footholds"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
            .unwrap_or_default(),
        step_sources: s["step_sources"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|v| v.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default(),
        faults,
        recording,
        run_dir: req.run_dir.clone(),
    })
}

/// The human summary.
pub fn print_report(r: &SimReport) {
    println!("footfall sim: {} on {}", r.model, r.terrain);
    println!("  steps            {}", r.steps);
    println!("  distance         {:.3} m", r.distance_m);
    println!(
        "  falls            {}{}",
        r.falls,
        r.fall_reason
            .as_ref()
            .map(|s| format!(" ({s})"))
            .unwrap_or_default()
    );
    println!("  ending           {}", r.ending);
    println!("  reached end      {}", r.reached_end);
    println!(
        "  plan time        p50 {:.1} ms, p99 {:.1} ms over {} plans",
        r.plan_time_p50_s * 1e3,
        r.plan_time_p99_s * 1e3,
        r.plans
    );
    println!("  deadline misses  {}", r.deadline_misses);
    println!(
        "  sim time         {:.2} s in {:.2} s wall",
        r.sim_time_s, r.wall_time_s
    );
    if let Some(rec) = &r.recording {
        for f in &rec.files {
            println!(
                "  recorded         {} ({} messages, {} missing)",
                f.display(),
                rec.messages,
                rec.missing
            );
        }
    }
    println!("  logs             {}", r.run_dir.display());
}

/// Run `footfall-recorder <sub> <args>` in the foreground and exit with its status.
pub fn pass_through(sub: &str, args: &[String]) -> Result<()> {
    let exe = node_exe("footfall-recorder")?;
    let status = Command::new(&exe)
        .arg(sub)
        .args(args)
        .status()
        .with_context(|| format!("running {}", exe.display()))?;
    if !status.success() {
        std::process::exit(status.code().unwrap_or(1));
    }
    Ok(())
}

// ---- the command line: `footfall sim` ----

/// The arguments of `footfall sim`.
/// Run the whole stack in simulation: the simulated robot, perception and the planner as
/// separate processes on zenoh (loopback, peer mode), with a line per step and a summary.
#[derive(Debug, clap::Args)]
#[command(
    long_about = "Run the whole stack on this machine: footfall-sim (physics, sensors, the controller), \
                  footfall-perception (elevation map and terrain cost from the range camera) and \
                  footfall-planner (SLQ once per step within a deadline) as separate processes talking \
                  over zenoh in peer mode on 127.0.0.1 (multicast off, no router, a free port each). \
                  Prints a line per step (step, foothold, energy, plan time) and a summary.\n\n\
                  The default course (deploy/terrains/course.toml) starts flat and has a gap and a box \
                  beyond the camera's first view. Lockstep (the default) runs as fast as possible and \
                  waits for each plan, so a seed always gives the same walk; --realtime runs on the wall \
                  clock with the planner's deadline.\n\n\
                  The node binaries sit next to `footfall`: build them all with `cargo build --release`.\n\n\
                  Examples:\n  \
                  footfall sim\n  \
                  footfall sim --model cgw --terrain deploy/terrains/course.toml --steps 30 --json\n  \
                  footfall sim --realtime\n  \
                  footfall sim --kill-planner-at 6            # the robot finishes its steps and stops safely"
)]
pub struct SimArgs {
    /// Walking model (cgw or five-link).
    #[arg(long, value_enum, default_value = "cgw")]
    pub model: crate::args::ModelArg,
    /// The true terrain the simulated robot walks on (TOML).
    #[arg(long, default_value = "deploy/terrains/course.toml")]
    pub terrain: PathBuf,
    /// Stop after this many steps.
    #[arg(long, default_value_t = 40)]
    pub steps: u64,
    /// Run on the wall clock (the planner gets a deadline) instead of lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Planner horizon, steps.
    #[arg(long, default_value_t = 5)]
    pub horizon: usize,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Where the node configs and logs go (default: a new directory under the system temp dir).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// An extra zenoh endpoint every node connects to (e.g. a recorder or monitor listening there).
    #[arg(long)]
    pub peer: Option<String>,
    /// Fault injection: SIGKILL the planner when touchdown N is reported.
    #[arg(long, value_name = "N")]
    pub kill_planner_at: Option<u64>,
    /// Fault injection: start the planner again at touchdown M.
    #[arg(long, value_name = "M")]
    pub restart_planner_at: Option<u64>,
    /// A push at the hip: TIME,IMPULSE (s, N s); repeatable.
    #[arg(long, value_name = "T,P")]
    pub push: Vec<String>,
    /// Record every topic to this MCAP file [default: footfall-sim-<time>.mcap in the run directory].
    #[arg(long, value_name = "FILE", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Do not record the session.
    #[arg(long)]
    pub no_record: bool,
}

/// `footfall sim`: resolve the arguments (a built-in terrain is written into the run
/// directory), run the stack and print its summary.
pub fn main(a: SimArgs) -> Result<()> {
    let kind = footfall_model::ModelKind::from(a.model);
    if kind == footfall_model::ModelKind::Nip {
        bail!("--model nip: the NIP has no controller to simulate; use cgw or five-link");
    }
    let mut extra = Vec::new();
    if !a.push.is_empty() {
        let mut pushes = Vec::new();
        for p in &a.push {
            let v = crate::args::parse_values("--push", p)?;
            if v.len() != 2 {
                bail!("--push {p}: expected TIME,IMPULSE (two numbers)");
            }
            pushes.push(format!("[{}, {}]", v[0], v[1]));
        }
        extra.push(("pushes".to_string(), format!("[{}]", pushes.join(", "))));
    }
    let now = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0)
    };
    let run_dir = a.run_dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("footfall-sim-{}-{}", std::process::id(), now()))
    });
    let record = if a.no_record {
        None
    } else {
        Some(
            a.record
                .clone()
                .unwrap_or_else(|| run_dir.join(format!("footfall-sim-{}.mcap", now()))),
        )
    };
    let req = SimRequest {
        record,
        model: kind.name().to_string(),
        terrain: crate::examples::terrain_file(&a.terrain, &run_dir)?,
        steps: a.steps,
        realtime: a.realtime,
        seed: a.seed,
        horizon: a.horizon,
        run_dir,
        quiet: a.json,
        sim_extra: extra,
        peer: a.peer.clone(),
        kill_planner_at: a.kill_planner_at,
        restart_planner_at: a.restart_planner_at,
    };
    let report = run(&req)?;
    if a.json {
        crate::output::print_json(&report)
    } else {
        print_report(&report);
        Ok(())
    }
}
