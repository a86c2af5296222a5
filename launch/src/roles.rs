//! `footfall robot` and `footfall laptop`: the two sides of a laptop + robot deployment, over
//! mutual TLS with the certificates of `footfall certs` and the access control generated for
//! each role ([`footfall_msgs::secure`]).
//!
//! The robot side is one process with one TLS endpoint: the simulated robot, or the bridge's
//! control loop over the HEBI modules or HEBI's imitation group (`--hardware`, the loop of
//! `footfall bridge --tls`). The laptop side runs the planner and
//! perception, each connecting to that endpoint and, over plain TCP on loopback, to each other:
//! zenoh peers do not route for one another, so every process that talks to the other side has
//! its own link to it.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use footfall_bridge::cli::HardwareKind;
use footfall_bridge::sim_node::{Clock, OdometryErrorConfig, SimConfig};
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::free_port;
use footfall_msgs::secure::{Role, Tls};
use footfall_perception_node::PerceptionConfig;
use footfall_planner_node::PlannerConfig;

/// The robot side of a laptop + robot deployment.
#[derive(Debug, clap::Args)]
#[command(
    long_about = "The robot side of a laptop + robot deployment, listening for the laptop on a TLS \
endpoint with the robot's certificate from DIR and the robot's access control (only the \
laptop's certificate may put plans).\n\n--hardware sim (the default): the simulated robot (its \
controller, sensors and physics); it waits for the laptop's planner and perception, walks, and \
prints the summary of `footfall sim`.\n--hardware hebi: the 5-link's controller at feedback rate \
over the robot's HEBI modules (the loop of `footfall bridge`, with its --config, --libhebi and \
--seconds); --hardware imitation: the same over HEBI's imitation group, without hardware. It \
waits up to 30 s for the laptop's planner before the loop starts and prints the bridge's summary. The HEBI robot is the 5-link: plan it with `footfall laptop --model \
five-link --realtime`.\n\nExamples:\n  footfall robot --tls certs --listen tls/0.0.0.0:7447 \
--terrain course.toml --json\n  footfall robot --hardware hebi --tls certs --listen \
tls/0.0.0.0:7447 --config biped.json5\n  footfall robot --tls certs --listen tls/0.0.0.0:7447 \
--perception   # perception on tls/0.0.0.0:7448"
)]
pub struct RobotArgs {
    /// The certificate folder (`footfall certs --out DIR`; the robot needs ca.pem, names.json,
    /// robot.pem and robot-key.pem).
    #[arg(long, value_name = "DIR")]
    pub tls: PathBuf,
    /// Where the laptop connects: a tls/HOST:PORT endpoint.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: String,
    /// What the robot side runs over.
    #[arg(long, value_enum, default_value = "sim")]
    pub hardware: RobotHardware,
    /// `cgw` or `five-link` (the simulated robot's, default cgw; the HEBI robot is the 5-link).
    #[arg(long)]
    pub model: Option<String>,
    /// The true terrain (TOML; default flat ground; the simulated robot's).
    #[arg(long)]
    pub terrain: Option<PathBuf>,
    /// Run perception on the robot too (the simulated robot's scans), on a TLS endpoint of its
    /// own for the laptop's planner to connect to (zenoh peers do not route for each other);
    /// the laptop then runs `footfall laptop --no-perception --connect <both endpoints>`.
    #[arg(long)]
    pub perception: bool,
    /// With --perception: perception's tls/HOST:PORT endpoint (default: --listen's port + 1).
    #[arg(long, value_name = "ENDPOINT", requires = "perception")]
    pub perception_listen: Option<String>,
    /// Over HEBI: the bridge configuration (JSON5; default the thesis' robot).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Over HEBI: libhebi's path (else FOOTFALL_LIBHEBI, else the system's loader).
    #[arg(long, value_name = "FILE")]
    pub libhebi: Option<PathBuf>,
    /// Over HEBI: stop after this many seconds (default: until Ctrl-C or a fault).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Stop after this many steps (the simulated robot; default 30).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Keep sim time on the wall clock (default: lockstep, waiting at each touchdown for the
    /// laptop's plan).
    #[arg(long)]
    pub realtime: bool,
    /// Seed of the simulated sensors' noise (default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The simulated robot has a real robot's odometry errors (foot slip at touchdown, encoder
    /// and gyro biases; as `footfall sim --odometry-error`).
    #[arg(long)]
    pub odometry_error: bool,
    /// With --perception: place the scans with EKF SLAM's pose (as `footfall sim --slam`).
    #[arg(long, requires = "perception")]
    pub slam: bool,
    /// Robot name: keys are footfall/<robot>/...
    #[arg(long, default_value = "sim")]
    pub robot: String,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// What `footfall robot` runs over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotHardware {
    /// The simulated robot: controller, sensors and physics, lockstep or real time.
    Sim,
    /// HEBI's imitation group: the bridge's loop through libhebi, without hardware.
    Imitation,
    /// The robot's HEBI modules.
    Hebi,
}

/// The laptop side: the planner and perception.
#[derive(Debug, clap::Args)]
#[command(
    long_about = "The laptop side of a laptop + robot deployment: the planner and perception, \
connecting to the robot's TLS endpoint with the laptop's certificate from DIR and the laptop's \
access control (only the robot's certificate may put robot/* and sensor/*). Runs until Ctrl-C. \
With perception on the robot (`footfall robot --perception`), --no-perception runs the planner \
alone, connecting to both of the robot's endpoints.\n\n\
Examples:\n  footfall laptop --tls certs --connect tls/biped.local:7447\n  footfall laptop --tls certs \
--no-perception --connect tls/biped.local:7447 --connect tls/biped.local:7448"
)]
pub struct LaptopArgs {
    /// The certificate folder (the laptop needs ca.pem, names.json, laptop.pem and
    /// laptop-key.pem).
    #[arg(long, value_name = "DIR")]
    pub tls: PathBuf,
    /// The robot's endpoint: tls/HOST:PORT; again for perception's when it runs on the robot
    /// (`footfall robot --perception`).
    #[arg(long, value_name = "ENDPOINT", required = true)]
    pub connect: Vec<String>,
    /// Perception runs on the robot: the laptop runs the planner alone.
    #[arg(long)]
    pub no_perception: bool,
    /// `cgw` or `five-link` (the robot's model).
    #[arg(long, default_value = "cgw")]
    pub model: String,
    /// Planner horizon, steps.
    #[arg(long, default_value_t = 5)]
    pub horizon: usize,
    /// Plan to deadlines on the wall clock (the robot runs --realtime).
    #[arg(long)]
    pub realtime: bool,
    /// Robot name: keys are footfall/<robot>/...
    #[arg(long, default_value = "sim")]
    pub robot: String,
    /// Perception places the scans with EKF SLAM's pose (as `footfall sim --slam`; not with
    /// --no-perception: then it is `footfall robot --perception --slam`).
    #[arg(long, conflicts_with = "no_perception")]
    pub slam: bool,
}

fn tls_endpoint(flag: &str, e: &str) -> Result<()> {
    if !e.starts_with("tls/") {
        bail!("{flag} {e}: the laptop and the robot talk over mutual TLS, so this is a tls/HOST:PORT endpoint");
    }
    Ok(())
}

fn clock(realtime: bool) -> Clock {
    if realtime {
        Clock::Realtime
    } else {
        Clock::Lockstep
    }
}

/// A node's network on `role`'s side: its TLS link(s) in `remote`, plain TCP on loopback for
/// this machine.
fn side_net(robot: &str, role: Role, dir: &std::path::Path, local: u16) -> NetConfig {
    NetConfig {
        robot: robot.into(),
        listen: vec![format!("tcp/127.0.0.1:{local}")],
        tls: Some(Tls {
            dir: dir.to_owned(),
            role,
        }),
        ..NetConfig::default()
    }
}

/// `footfall robot`.
pub fn run_robot(a: RobotArgs) -> Result<()> {
    tls_endpoint("--listen", &a.listen)?;
    let names = Tls {
        dir: a.tls.clone(),
        role: Role::Robot,
    }
    .names()?;
    if a.hardware != RobotHardware::Sim {
        return run_robot_over_hebi(a, &names);
    }
    if let Some(t) = &a.terrain {
        if !t.is_file() {
            bail!("--terrain {}: no such file", t.display());
        }
    }
    for (given, flag) in [
        (a.config.is_some(), "--config"),
        (a.libhebi.is_some(), "--libhebi"),
        (a.seconds.is_some(), "--seconds"),
    ] {
        if given {
            bail!("{flag} is for the HEBI robot (--hardware hebi or imitation), not the simulated one");
        }
    }
    let local = free_port()?;
    let mut net = side_net(&a.robot, Role::Robot, &a.tls, local);
    net.listen.insert(0, a.listen.clone());
    // perception on the robot: its own TLS endpoint for the laptop, loopback to the sim
    let perception = match a.perception {
        false => None,
        true => {
            let endpoint = match &a.perception_listen {
                Some(e) => e.clone(),
                None => next_port_endpoint(&a.listen)?,
            };
            tls_endpoint("--perception-listen", &endpoint)?;
            let mut pnet = side_net(&a.robot, Role::Robot, &a.tls, free_port()?);
            pnet.listen.insert(0, endpoint.clone());
            pnet.connect = vec![format!("tcp/127.0.0.1:{local}")];
            Some((
                endpoint,
                PerceptionConfig {
                    clock: clock(a.realtime),
                    net: pnet,
                    use_slam: a.slam,
                    ..PerceptionConfig::default()
                },
            ))
        }
    };
    let cfg = SimConfig {
        model: a.model.clone().unwrap_or_else(|| "cgw".into()),
        terrain: a.terrain.clone(),
        steps: a.steps.unwrap_or(30),
        clock: clock(a.realtime),
        seed: a.seed.unwrap_or(1),
        odometry: if a.odometry_error {
            OdometryErrorConfig::realistic()
        } else {
            OdometryErrorConfig::default()
        },
        net,
        ..SimConfig::default()
    };
    match &perception {
        None => eprintln!(
            "footfall robot: {} listening on {} for the laptop ({}); waiting for its planner and perception",
            names.robot, a.listen, names.laptop
        ),
        Some((endpoint, _)) => eprintln!(
            "footfall robot: {} listening on {} for the laptop ({}), perception on {}; waiting for its planner",
            names.robot, a.listen, names.laptop, endpoint
        ),
    }
    footfall_msgs::process::init_logging();
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    let perception_thread = perception
        .map(|(_, cfg)| spawn_perception(cfg, &stop))
        .transpose()?;
    let walked = footfall_bridge::sim_node::run(&cfg, &stop);
    stop.store(true, Ordering::Relaxed);
    join_perception(perception_thread)?;
    let summary = walked?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{:?} after {} steps, {:.2} m: {} falls, {} plans received ({} invalid){}",
            summary.ending,
            summary.steps,
            summary.distance_m,
            summary.falls,
            summary.plans_received,
            summary.plans_invalid,
            summary
                .stop_reason
                .as_ref()
                .map(|s| format!("; safe stop: {s}"))
                .unwrap_or_default()
        );
    }
    Ok(())
}

/// `footfall robot --hardware hebi|imitation`: the bridge's loop (`footfall bridge`) on the
/// robot's TLS endpoint, plus plain TCP on loopback for this machine's own processes (a
/// recorder).
fn run_robot_over_hebi(a: RobotArgs, names: &footfall_msgs::secure::Names) -> Result<()> {
    // the simulated robot's options (their defaults are not errors)
    let sim_only = [
        (a.perception, "--perception"),
        (
            a.model.as_deref().is_some_and(|m| m != "five-link"),
            "--model",
        ),
        (a.terrain.is_some(), "--terrain"),
        (a.steps.is_some(), "--steps"),
        (a.seed.is_some(), "--seed"),
        (a.realtime, "--realtime"),
        (a.odometry_error, "--odometry-error"),
        (a.slam, "--slam"),
    ];
    for (given, flag) in sim_only {
        if given {
            bail!(
                "{flag} is for the simulated robot; the HEBI robot is the 5-link on the real \
                 ground, in real time"
            );
        }
    }
    let hardware = match a.hardware {
        RobotHardware::Hebi => HardwareKind::Hebi,
        RobotHardware::Imitation => HardwareKind::Imitation,
        RobotHardware::Sim => unreachable!("the simulated robot runs in run_robot"),
    };
    eprintln!(
        "footfall robot: {} over {} listening on {} for the laptop ({})",
        names.robot,
        match a.hardware {
            RobotHardware::Hebi => "the HEBI modules",
            _ => "HEBI's imitation group",
        },
        a.listen,
        names.laptop
    );
    footfall_bridge::cli::run(footfall_bridge::cli::Args {
        hardware,
        config: a.config,
        libhebi: a.libhebi,
        seconds: a.seconds,
        json: a.json,
        robot: Some(a.robot),
        listen: vec![a.listen, format!("tcp/127.0.0.1:{}", free_port()?)],
        connect: Vec::new(),
        multicast: false,
        zenoh_config: None,
        tls: Some(a.tls),
        no_planner: false,
        state_hz: 100.0,
        // the laptop may start after the robot: its planner needs touchdown 0 (waited for as
        // long as the simulated robot waits for it)
        wait_planner_s: SimConfig::default().startup_timeout_s,
    })
}

/// `footfall laptop`: the planner and perception until Ctrl-C.
pub fn run_laptop(a: LaptopArgs) -> Result<()> {
    for e in &a.connect {
        tls_endpoint("--connect", e)?;
    }
    let names = Tls {
        dir: a.tls.clone(),
        role: Role::Laptop,
    }
    .names()?;
    let (p_port, q_port) = (free_port()?, free_port()?);
    let mut planner_net = side_net(&a.robot, Role::Laptop, &a.tls, p_port);
    planner_net.connect = a.connect.clone();
    if !a.no_perception {
        planner_net.connect.push(format!("tcp/127.0.0.1:{q_port}"));
    }
    let mut perception_net = side_net(&a.robot, Role::Laptop, &a.tls, q_port);
    perception_net.connect = a.connect[..1].to_vec();
    let planner = PlannerConfig {
        model: a.model.clone(),
        steps: a.horizon,
        clock: clock(a.realtime),
        net: planner_net,
        ..PlannerConfig::default()
    };
    let perception = PerceptionConfig {
        clock: clock(a.realtime),
        net: perception_net,
        use_slam: a.slam,
        ..PerceptionConfig::default()
    };
    eprintln!(
        "footfall laptop: {} connecting to the robot ({}) at {}: {}",
        names.laptop,
        names.robot,
        a.connect.join(" and "),
        if a.no_perception {
            "the planner (perception on the robot)"
        } else {
            "the planner and perception"
        }
    );
    footfall_msgs::process::init_logging();
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    let perception_thread = (!a.no_perception)
        .then(|| spawn_perception(perception, &stop))
        .transpose()?;
    let planned = footfall_planner_node::run(&planner, &stop);
    stop.store(true, Ordering::Relaxed);
    join_perception(perception_thread)?;
    planned.context("the planner")?;
    Ok(())
}

type PerceptionThread = std::thread::JoinHandle<Result<(), footfall_msgs::net::NetError>>;

/// Perception on a thread of this process, until `stop` is set.
fn spawn_perception(cfg: PerceptionConfig, stop: &Arc<AtomicBool>) -> Result<PerceptionThread> {
    let stop = stop.clone();
    std::thread::Builder::new()
        .name("perception".into())
        .spawn(move || footfall_perception_node::run(&cfg, &stop))
        .context("starting perception")
}

/// Wait for [`spawn_perception`]'s thread (after `stop` was set) and report how it ended.
fn join_perception(thread: Option<PerceptionThread>) -> Result<()> {
    if let Some(t) = thread {
        t.join()
            .map_err(|_| anyhow::anyhow!("perception panicked"))?
            .context("perception")?;
    }
    Ok(())
}

/// `tls/HOST:PORT` to `tls/HOST:PORT+1`: perception's default endpoint next to the robot's.
fn next_port_endpoint(e: &str) -> Result<String> {
    let (head, port) = e
        .rsplit_once(':')
        .and_then(|(h, p)| Some((h, p.parse::<u16>().ok()?.checked_add(1)?)))
        .with_context(|| {
            format!("--listen {e}: no port to put perception next to; give --perception-listen")
        })?;
    Ok(format!("{head}:{port}"))
}
