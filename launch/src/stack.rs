//! The whole stack on one machine. The simulated robot, perception and the planner run as
//! separate processes on zenoh in peer mode on loopback (multicast off, no router, a free port
//! each, every node connected to every other); [`run`] watches the topics, reports each step to
//! its caller as an [`Event`] and returns the summary of the walk.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use footfall_bridge::sim_node::{OdometryErrorConfig, SimConfig};
use footfall_model::actuator::{ActuatorUse, FiveLinkSpec};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::{free_port, Node};
use footfall_msgs::secure::{Role, Tls};
use footfall_msgs::{Clock, Impact, PlannerStatus, SimTruth, Topic};
use footfall_perception_node::PerceptionConfig;
use footfall_planner_node::PlannerConfig;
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
    /// Pushes at the hip: [time s, horizontal impulse N s].
    pub pushes: Vec<[f64; 2]>,
    /// An extra zenoh endpoint every node connects to (an outside monitor or recorder).
    pub peer: Option<String>,
    /// Fault injection: SIGKILL the planner when touchdown N is reported...
    pub kill_planner_at: Option<u64>,
    /// ... and start it again at touchdown M.
    pub restart_planner_at: Option<u64>,
    /// Fault injection: SIGSTOP the planner when touchdown N is reported (a frozen laptop, or a
    /// link down for less than zenoh's lease: its session still looks alive) ...
    pub pause_planner_at: Option<u64>,
    /// ... and SIGCONT it at touchdown M.
    pub resume_planner_at: Option<u64>,
    /// Record every topic to this MCAP file (None: no recording).
    pub record: Option<PathBuf>,
    /// Run the robot's side (the simulated robot, perception) and the laptop's (the planner)
    /// as a laptop + robot deployment does: between the sides mutual TLS with throw-away
    /// certificates (`footfall certs` into `<run_dir>/certs`) and the generated access control;
    /// within a side, plain TCP on loopback.
    pub secure: bool,
    /// The simulated robot's odometry errs as a real robot's does
    /// ([`OdometryErrorConfig::realistic`]: feet slipping back 2 % of each step, encoder and
    /// gyro biases); otherwise its odometry is only as wrong as its encoders' noise.
    pub odometry_error: bool,
    /// Perception places the scans with EKF SLAM's pose (otherwise with their odometry pose).
    pub slam: bool,
    /// Serve the live view (`footfall-view`) for Foxglove on this WebSocket `HOST:PORT`, and
    /// start the nodes only once a Foxglove client is connected, so that it sees the whole walk.
    pub view: Option<String>,
    /// The 5-link's actuators and inertias, for the simulated robot and the planner alike.
    pub five_link: FiveLinkSpec,
}

/// Seconds since the Unix epoch (0 if the clock is before it), to name runs by.
pub fn unix_time_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// Where a run keeps its node configs, logs and recording when no directory is given: a new
/// `<prefix>-<time>` folder under the system temp dir.
pub fn temp_run_dir(prefix: &str) -> PathBuf {
    std::env::temp_dir().join(format!("{prefix}-{}", unix_time_s()))
}

/// The recording of a run in `run_dir` when no file is given: `footfall-sim-<time>.mcap`.
pub fn default_recording(run_dir: &Path) -> PathBuf {
    run_dir.join(format!("footfall-sim-{}.mcap", unix_time_s()))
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
    /// Why the robot stopped safely, if it did (the sim's `stop_reason`).
    pub stop_reason: Option<String>,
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
    /// RMS over the scans of |estimated − true| camera position, m (the odometry's error in the
    /// pose the scans carry).
    pub odometry_error_rms_m: f64,
    /// The largest such error, m.
    pub odometry_error_max_m: f64,
    /// Whether perception ran EKF SLAM (`--slam`).
    pub slam: bool,
    /// RMS over the maps of |map pose − true| camera position: the pose perception built its
    /// map with (SLAM's, or the odometry's without it), m.
    pub pose_error_rms_m: f64,
    pub pose_error_max_m: f64,
    /// RMS of mapped minus true terrain height over the ground the walk stood on, m.
    pub map_rms_height_error_m: f64,
    /// The 5-link's joints against the thesis robot's modules (the sim summary's; `None` for
    /// the CGW).
    pub actuator: Option<ActuatorUse>,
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
        cmd: &NodeCommand,
        args: &[String],
        log: &Path,
    ) -> Result<NodeProcess> {
        let exe = &cmd.exe;
        let out =
            std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
        let child = Command::new(exe)
            .args(&cmd.args)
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

    /// Send `signal` (a name `kill` knows: STOP, CONT, INT, ...).
    pub fn signal(&self, signal: &str) {
        let _ = Command::new("kill")
            .args([&format!("-{signal}"), &self.child.id().to_string()])
            .status();
    }

    /// SIGINT, then SIGKILL if it does not exit within `grace` (a paused node is continued
    /// first, so that it can end cleanly).
    pub fn stop(&mut self, grace: Duration) -> Option<std::process::ExitStatus> {
        if let Some(s) = self.exited() {
            return Some(s);
        }
        self.signal("CONT");
        self.signal("INT");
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

/// How to start a node process: its own binary `footfall-<node>` when it sits next to the
/// running executable (a workspace build), else the running executable itself with `node <node>`
/// (`footfall` runs every node in-process, so `cargo install --path deploy` alone runs the
/// stack); the live view (`view`) with its own subcommand, `footfall view`.
#[derive(Debug, Clone)]
pub struct NodeCommand {
    pub exe: PathBuf,
    pub args: Vec<String>,
}

pub fn node_command(node: &str) -> Result<NodeCommand> {
    let me = std::env::current_exe().context("locating the footfall executable")?;
    let own = me.with_file_name(format!("footfall-{node}"));
    Ok(if own.exists() {
        NodeCommand {
            exe: own,
            args: Vec::new(),
        }
    } else {
        NodeCommand {
            exe: me,
            args: match node {
                "view" => vec!["view".into()],
                _ => vec!["node".into(), node.into()],
            },
        }
    })
}

/// Ports of one all-in-sim run.
#[derive(Debug, Clone, Copy)]
pub struct Ports {
    pub monitor: u16,
    pub recorder: u16,
    pub planner: u16,
    pub perception: u16,
    pub sim: u16,
    /// The live view's zenoh port (it connects to every node, like the monitor).
    pub view: u16,
    /// The TLS listeners of the planner, perception and the sim in a secure run.
    pub tls: [u16; 3],
}

/// The side of a secure run a node is on, and the TLS port of each node: the planner is the
/// laptop's, perception and the simulated robot the robot's.
const SIDES: [Role; 3] = [Role::Laptop, Role::Robot, Role::Robot];

impl Ports {
    pub fn free() -> Result<Ports> {
        Ok(Ports {
            monitor: free_port()?,
            recorder: free_port()?,
            planner: free_port()?,
            perception: free_port()?,
            sim: free_port()?,
            view: free_port()?,
            tls: [free_port()?, free_port()?, free_port()?],
        })
    }

    /// A node's network in a secure run (`own` its plain port, `certs` the certificates):
    /// listen on plain TCP for this machine's tools and its own side, and on TLS for the other
    /// side; connect to the tools and the own side's nodes over TCP, to the other side's over
    /// TLS. The monitor, the recorder and the view (not a side: `own` is theirs) connect over
    /// TCP only.
    pub fn secure_net(&self, robot: &str, own: u16, certs: &Path) -> NetConfig {
        let nodes = [self.planner, self.perception, self.sim];
        let me = nodes.iter().position(|p| *p == own);
        let tcp = |p: u16| format!("tcp/127.0.0.1:{p}");
        let tls = |p: u16| format!("tls/127.0.0.1:{p}");
        let mut n = NetConfig::loopback(robot, own, &[]);
        for p in [self.monitor, self.recorder] {
            if p != own {
                n.connect.push(tcp(p));
            }
        }
        let Some(me) = me else {
            n.connect.extend(nodes.iter().map(|p| tcp(*p)));
            return n;
        };
        n.listen.push(tls(self.tls[me]));
        for (i, p) in nodes.iter().enumerate() {
            if i == me {
                continue;
            }
            n.connect.push(if SIDES[i] == SIDES[me] {
                tcp(*p)
            } else {
                tls(self.tls[i])
            });
        }
        n.tls = Some(Tls {
            dir: certs.to_owned(),
            role: SIDES[me],
        });
        n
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
    let net = |own: u16| node_net(req, ports, robot, own);
    let sim = SimConfig {
        model: req.model.clone(),
        terrain: Some(terrain),
        steps: req.steps,
        clock,
        seed: req.seed,
        summary: Some(req.run_dir.join("sim-summary.json")),
        pushes: req.pushes.clone(),
        odometry: if req.odometry_error {
            OdometryErrorConfig::realistic()
        } else {
            OdometryErrorConfig::default()
        },
        net: net(ports.sim),
        five_link: req.five_link,
        ..SimConfig::default()
    };
    let planner = PlannerConfig {
        model: req.model.clone(),
        steps: req.horizon,
        clock,
        five_link: req.five_link,
        net: net(ports.planner),
        ..PlannerConfig::default()
    };
    let perception = PerceptionConfig {
        clock,
        use_slam: req.slam,
        net: net(ports.perception),
        ..PerceptionConfig::default()
    };
    Ok((sim, planner, perception))
}

/// Where a secure run keeps its throw-away certificates.
pub fn certs_dir(req: &SimRequest) -> PathBuf {
    req.run_dir.join("certs")
}

/// The network of the node (or the monitor, the recorder, the view) on `own`: plain or
/// secure. With the live view every other one connects to it too (plain TCP: it is a tool on
/// this machine), so that it sees each node from its first message.
fn node_net(req: &SimRequest, ports: &Ports, robot: &str, own: u16) -> NetConfig {
    let mut n = if req.secure {
        ports.secure_net(robot, own, &certs_dir(req))
    } else {
        ports.net(robot, own, req.peer.as_deref())
    };
    if req.view.is_some() && own != ports.view {
        n.connect.push(format!("tcp/127.0.0.1:{}", ports.view));
    }
    n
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

/// One attempt to start the stack on `ports`: the monitor and the recorder in this process, the
/// live view if asked for (until a Foxglove client connects), the three nodes as processes,
/// until every node's liveliness token is up (or a node exits).
fn start(
    req: &SimRequest,
    robot: &str,
    [planner_exe, perception_exe, sim_exe]: &[NodeCommand; 3],
    view_exe: Option<&NodeCommand>,
    ports: Ports,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<Started, StartError> {
    let [sim_cfg, planner_cfg, perception_cfg] =
        write_configs(req, &ports, robot).map_err(classify)?;
    let monitor =
        Node::open("monitor", &node_net(req, &ports, robot, ports.monitor)).map_err(classify)?;
    // the recorder subscribes before any node publishes, so the file holds the whole session
    let recorder = match &req.record {
        Some(out) => Some(
            footfall_recorder::Recorder::start(&footfall_recorder::RecordOptions::new(
                node_net(req, &ports, robot, ports.recorder),
                out.clone(),
            ))
            .with_context(|| format!("starting the recorder on {}", out.display()))
            .map_err(classify)?,
        ),
        None => None,
    };
    let view = match (&req.view, view_exe) {
        (Some(addr), Some(exe)) => Some(start_view(
            req, robot, &ports, &monitor, exe, addr, on_event,
        )?),
        _ => None,
    };
    let mut watch = [
        monitor.watch("planner").map_err(classify)?,
        monitor.watch("perception").map_err(classify)?,
        monitor.watch("sim").map_err(classify)?,
    ];
    let arg = |p: &Path| vec!["--config".to_string(), p.display().to_string()];
    let log = |n: &str| req.run_dir.join(format!("{n}.log"));
    let mut procs = [
        NodeProcess::spawn("planner", planner_exe, &arg(&planner_cfg), &log("planner"))
            .map_err(classify)?,
        NodeProcess::spawn(
            "perception",
            perception_exe,
            &arg(&perception_cfg),
            &log("perception"),
        )
        .map_err(classify)?,
        NodeProcess::spawn("sim", sim_exe, &arg(&sim_cfg), &log("sim")).map_err(classify)?,
    ];
    // a node that cannot bind its port exits at once; one that is slow to come up is the walk's
    // business (the sim waits for the others), so after the timeout the walk goes on
    // (and one that exits for another reason is reported by the caller's loop at once)
    let end = Instant::now() + Duration::from_secs(30);
    let mut exited = false;
    while !exited && Instant::now() < end && !watch.iter_mut().all(|w| w.alive()) {
        for p in &mut procs {
            if p.exited().is_some() {
                let text = std::fs::read_to_string(log(p.name)).unwrap_or_default();
                if let Some(line) = text.lines().find(|l| l.contains(PORT_IN_USE)) {
                    return Err(StartError::PortInUse(format!("{}: {line}", p.name)));
                }
                exited = true;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let [planner, perception, sim] = procs;
    Ok(Started {
        monitor,
        recorder,
        view,
        planner,
        perception,
        sim,
    })
}

/// The live view's words when its WebSocket address is taken (`footfall_view::ViewError`).
const VIEW_ADDRESS_TAKEN: &str = "is already in use (another footfall view";

/// Start the live view on the WebSocket address `addr` (its zenoh session connected to every
/// node), wait until it serves, report [`Event::View`] and wait for a Foxglove client.
fn start_view(
    req: &SimRequest,
    robot: &str,
    ports: &Ports,
    monitor: &Node,
    exe: &NodeCommand,
    addr: &str,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<NodeProcess, StartError> {
    let net = node_net(req, ports, robot, ports.view);
    let mut args = vec!["--listen".to_string(), addr.to_string()];
    args.extend(["--robot".to_string(), robot.to_string()]);
    for e in &net.listen {
        args.extend(["--zenoh-listen".to_string(), e.clone()]);
    }
    for e in &net.connect {
        args.extend(["--connect".to_string(), e.clone()]);
    }
    args.extend(["--terrain".to_string(), req.terrain.display().to_string()]);
    let log = req.run_dir.join("view.log");
    let mut ready = monitor.watch("view/ready").map_err(classify)?;
    let mut client = monitor.watch(VIEW_CLIENT).map_err(classify)?;
    let mut view = NodeProcess::spawn("view", exe, &args, &log).map_err(classify)?;
    let exited = |view: &mut NodeProcess| -> Option<StartError> {
        view.exited()?;
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let why = text
            .lines()
            .find(|l| l.starts_with("Error") || l.starts_with("error"))
            .or_else(|| text.lines().rev().find(|l| !l.trim().is_empty()))
            .unwrap_or("(its log is empty)")
            .to_string();
        Some(
            if text.contains(PORT_IN_USE) && !text.contains(VIEW_ADDRESS_TAKEN) {
                StartError::PortInUse(format!("view: {why}"))
            } else {
                StartError::Other(anyhow::anyhow!(
                    "the live view did not start: {why} (see {})",
                    log.display()
                ))
            },
        )
    };
    let end = Instant::now() + Duration::from_secs(30);
    while !ready.wait_alive(Duration::from_millis(50)) {
        if let Some(e) = exited(&mut view) {
            return Err(e);
        }
        if Instant::now() >= end {
            return Err(StartError::Other(anyhow::anyhow!(
                "the live view was not up after 30 s (see {})",
                log.display()
            )));
        }
    }
    on_event(Event::View {
        url: &format!("ws://{addr}"),
    });
    while !client.wait_alive(Duration::from_millis(100)) {
        if let Some(e) = exited(&mut view) {
            return Err(e);
        }
    }
    Ok(view)
}

/// The view's liveliness token while a Foxglove client is connected (`footfall_view::CLIENT_TOKEN`).
const VIEW_CLIENT: &str = "view/client";

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// What [`run`] reports while the walk goes on.
#[derive(Debug, Clone, Copy)]
pub enum Event<'a> {
    /// Every node is started; the walk begins.
    Started,
    /// Touchdown `step` at `foothold_m`, with the energy last reported by the sim and the
    /// planner's latest status.
    Step {
        step: u64,
        foothold_m: f64,
        energy_j: f64,
        plan: Option<&'a PlannerStatus>,
    },
    /// A fault was injected.
    Fault(&'a str),
    /// The live view serves at `url` (`ws://HOST:PORT`); the walk starts once a Foxglove client
    /// is connected to it.
    View { url: &'a str },
}

/// How often [`run`] starts the stack again on new ports when a port it chose was taken before
/// a node bound it (another stack started at the same moment chose it too).
pub const START_ATTEMPTS: u32 = 5;

/// zenoh's words when a listener's port is taken (`os error 98`).
const PORT_IN_USE: &str = "Address already in use";

/// Run the stack until the sim ends, reporting each touchdown to `on_event`.
pub fn run(req: &SimRequest, on_event: &mut dyn FnMut(Event<'_>)) -> Result<SimReport> {
    run_with(req, &node_command, &mut Ports::free, on_event)
}

/// The stack's processes while it runs.
struct Started {
    monitor: Node,
    recorder: Option<footfall_recorder::Recorder>,
    /// Stopped when the walk ends (dropped with the stack).
    view: Option<NodeProcess>,
    planner: NodeProcess,
    perception: NodeProcess,
    sim: NodeProcess,
}

/// Why a start failed: a port taken under us (try again on new ports), or anything else.
enum StartError {
    PortInUse(String),
    Other(anyhow::Error),
}

/// A port taken under us, or another error.
fn classify(e: impl Into<anyhow::Error>) -> StartError {
    let e = e.into();
    let text = format!("{e:#}");
    if text.contains(PORT_IN_USE) {
        StartError::PortInUse(text)
    } else {
        StartError::Other(e)
    }
}

/// [`run`] with the node commands (`nodes`) and the ports of each start attempt (`ports`) given.
/// Choosing a free port and binding it are two steps, so another process can take the port in
/// between: a node that fails to bind ends the attempt, and the stack starts again on new ports
/// (at most [`START_ATTEMPTS`] times). An attempt has started once every node's liveliness token
/// is up (each node declares it after its session has bound its port).
pub fn run_with(
    req: &SimRequest,
    nodes: &dyn Fn(&str) -> Result<NodeCommand>,
    ports: &mut dyn FnMut() -> Result<Ports>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<SimReport> {
    let robot = "sim";
    let exes = [nodes("planner")?, nodes("perception")?, nodes("sim")?];
    let view_exe = match &req.view {
        Some(_) => Some(nodes("view")?),
        None => None,
    };
    if !req.terrain.exists() {
        bail!("terrain file {} does not exist", req.terrain.display());
    }
    if req.secure {
        if req.peer.is_some() {
            bail!("--peer and --secure: an outside peer has no certificate of the run's throw-away CA");
        }
        crate::certs::make(&crate::certs::CertsArgs {
            out: certs_dir(req),
            robot_name: "footfall-robot".into(),
            laptop_name: "footfall-laptop".into(),
            robot_host: Vec::new(),
            force: true,
            days: 1,
        })
        .context("making the run's throw-away certificates")?;
    }
    let mut attempt = 0;
    let started = loop {
        attempt += 1;
        match start(req, robot, &exes, view_exe.as_ref(), ports()?, on_event) {
            Ok(s) => break s,
            Err(StartError::PortInUse(why)) if attempt < START_ATTEMPTS => {
                tracing::warn!(attempt, %why, "a port was taken before a node bound it; starting again on new ports");
            }
            Err(StartError::PortInUse(why)) => {
                bail!("{START_ATTEMPTS} starts of the stack each lost a port to another process: {why}")
            }
            Err(StartError::Other(e)) => return Err(e),
        }
    };
    let Started {
        monitor,
        recorder,
        view: _view,
        mut planner,
        mut perception,
        mut sim,
    } = started;
    let [planner_exe, _, _] = &exes;
    let planner_cfg = req.run_dir.join("planner.json5");
    let arg = |p: &Path| vec!["--config".to_string(), p.display().to_string()];
    let sub_impact = monitor.subscriber::<Impact>(Topic::Impact)?;
    let sub_status = monitor.subscriber::<PlannerStatus>(Topic::PlannerStatus)?;
    let sub_truth = monitor.subscriber::<SimTruth>(Topic::Truth)?;
    on_event(Event::Started);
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
                on_event(Event::Fault(faults.last().unwrap()));
            }
            if req.pause_planner_at == Some(i.step) {
                planner.signal("STOP");
                faults.push(format!("planner paused (SIGSTOP) at touchdown {}", i.step));
                on_event(Event::Fault(faults.last().unwrap()));
            }
            if req.resume_planner_at == Some(i.step) {
                planner.signal("CONT");
                faults.push(format!("planner resumed (SIGCONT) at touchdown {}", i.step));
                on_event(Event::Fault(faults.last().unwrap()));
            }
            if req.restart_planner_at == Some(i.step) {
                planner = NodeProcess::spawn(
                    "planner",
                    planner_exe,
                    &arg(&planner_cfg),
                    &req.run_dir.join("planner-restarted.log"),
                )?;
                faults.push(format!("planner restarted at touchdown {}", i.step));
                on_event(Event::Fault(faults.last().unwrap()));
            }
            if i.step > 0 {
                on_event(Event::Step {
                    step: i.step,
                    // a garbage impact may carry no state: never index the network's data
                    foothold_m: i.x.first().copied().unwrap_or(f64::NAN)
                        + i.x.get(1).copied().unwrap_or(0.0),
                    energy_j: energy,
                    plan: statuses.last(),
                });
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
        stop_reason: s["stop_reason"].as_str().map(str::to_string),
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
        odometry_error_rms_m: f("odometry_error_rms_m"),
        odometry_error_max_m: f("odometry_error_max_m"),
        slam: req.slam,
        pose_error_rms_m: f("pose_error_rms_m"),
        pose_error_max_m: f("pose_error_max_m"),
        map_rms_height_error_m: f("map_rms_height_error_m"),
        actuator: serde_json::from_value(s["actuator"].clone()).unwrap_or(None),
        faults,
        recording,
        run_dir: req.run_dir.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_named_by_prefix_and_time() {
        let t = unix_time_s();
        assert!(t > 1_600_000_000, "{t}");
        let dir = temp_run_dir("footfall-sim-7");
        assert_eq!(dir.parent(), Some(std::env::temp_dir().as_path()));
        let name = dir.file_name().unwrap().to_str().unwrap();
        let time: u64 = name
            .strip_prefix("footfall-sim-7-")
            .unwrap()
            .parse()
            .unwrap();
        assert!(time >= t);
        let rec = default_recording(&dir);
        assert_eq!(rec.parent(), Some(dir.as_path()));
        assert!(
            rec.extension().is_some_and(|e| e == "mcap"),
            "{}",
            rec.display()
        );
    }
}
