//! The command line of the robot-side process: `footfall-bridge` and `footfall bridge` run
//! [`run`] with [`Args`] (see the crate docs and `--help`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::config::{BridgeConfig, THESIS_ROBOT};
use crate::control_loop::{run_with, LoopOptions, LoopSummary};
use crate::hardware::{Hardware, HebiHardware};
use crate::sim_hardware::SimHardware;
use crate::topics::{BridgeHooks, PlanRecord, RobotTopics};
use crate::{initial_pose, Hebi};
use anyhow::{bail, Context};
use clap::{Parser, ValueEnum};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::ModelKind;
use footfall_msgs::config::NetConfig;
use footfall_msgs::net::Node;
use footfall_sim::{SensorNoise, World};
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum HardwareKind {
    /// The robot's HEBI modules, found by family and name.
    Hebi,
    /// HEBI's imitation group: the same code path through libhebi, without hardware.
    Imitation,
    /// The simulated 5-link on flat ground, in real time (`footfall sim` runs this loop too, in
    /// the footfall-sim node, with the sim's scans and lockstep).
    Sim,
}

/// The robot-side process: the controller at feedback rate over the robot's HEBI actuators,
/// HEBI's imitation group or the simulated robot.
#[derive(Parser, Debug)]
#[command(
    name = "footfall-bridge",
    long_about = "The robot-side process: the footfall controller (EKF, step state machine, plan \
execution, safe stop) at feedback rate over the 5-link robot's HEBI actuators, over HEBI's \
imitation group to run the same code without hardware, or over the simulated 5-link on flat \
ground in real time. libhebi is loaded at run time from \
--libhebi, else FOOTFALL_LIBHEBI, else the system's loader (tools/libhebi.sh fetches it from the \
hebi-py wheel). The hips take efforts, the knees position references on the modules' own \
position loops (knee_control in the config; set the modules' position gains first). The command \
lifetime is always set, efforts and positions are clamped to the configured limits, and lost \
feedback, a bad reading, a joint read or estimated out of its range (the configured limits \
widened by range_margin_rad, max_joint_rate_rad_s), a non-finite estimate or Ctrl-C end the loop \
with zero effort commanded.\n\nOn zenoh (peer mode; multicast scouting off unless --multicast) it publishes \
robot/feedback every tick, robot/state at --state-hz and robot/impact at every touchdown under \
footfall/<robot>/, executes the plans it receives on `plan`, and watches the planner's liveliness: \
while the planner is gone the controller finishes the steps it has, then takes the capture step \
(the safe stop), also when no planner is up at the start; --no-planner walks the nominal gait \
without one.\n\nExample: footfall-bridge --hardware imitation --seconds 3 --json\n\
Laptop + robot: footfall certs --out certs, then footfall-bridge --hardware hebi --robot biped \
--tls certs --listen tls/0.0.0.0:7447 on the robot, the planner with the laptop's role of the same \
certificates (its config's net.tls: { dir: \"certs\", role: \"laptop\" }) and --connect \
tls/<robot>:7447 on the laptop."
)]
pub struct Args {
    /// What to run over.
    #[arg(long, value_enum)]
    pub hardware: HardwareKind,
    /// The bridge configuration (JSON5); default: the thesis' robot (bridge/config/thesis-robot.json5).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// libhebi's path (else FOOTFALL_LIBHEBI, else the system's loader).
    #[arg(long)]
    pub libhebi: Option<PathBuf>,
    /// Stop after this many seconds (default: until Ctrl-C or a fault).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Robot name: every key is footfall/<robot>/... (default `sim`, as the simulated robot).
    #[arg(long)]
    pub robot: Option<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeat for several).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/192.168.1.20:7447 (repeat for several).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Multicast scouting (off by default).
    #[arg(long)]
    pub multicast: bool,
    /// A full zenoh configuration (JSON5) to start from; the flags above override it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Mutual TLS and the robot's access control with the certificates of `footfall certs
    /// --out DIR` (listen on a tls/ endpoint): only the laptop's certificate may put plans.
    #[arg(long, value_name = "DIR")]
    pub tls: Option<PathBuf>,
    /// Walk the nominal gait whatever the planner does: its liveliness is not the controller's
    /// (bring-up, benchmarks). By default a planner that is not up means the safe stop.
    #[arg(long)]
    pub no_planner: bool,
    /// Rate of robot/state, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub state_hz: f64,
    /// Before the loop starts, wait up to this many seconds for the planner to come up and
    /// subscribe to robot/impact, so that it gets touchdown 0 and plans the first steps (a
    /// laptop started after the robot); 0: start at once (a planner not up means the safe stop).
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub wait_planner_s: f64,
}

/// What `--json` prints: the loop's summary and what became of the plans.
#[derive(Serialize)]
struct Report {
    #[serde(flatten)]
    run: LoopSummary,
    #[serde(flatten)]
    plans: PlanRecord,
    plans_invalid: u64,
}

/// Run the bridge as `args` say until its loop ends; prints the summary.
pub fn run(args: Args) -> anyhow::Result<()> {
    // the loop's warnings (planner outages, rejected plans, invalid messages) on stderr
    footfall_msgs::process::init_logging();
    let config = match &args.config {
        Some(p) => BridgeConfig::load(p)?,
        None => BridgeConfig::parse(THESIS_ROBOT, "the bundled thesis-robot.json5")?,
    };
    let duration = match args.seconds {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            bail!("--seconds must be a positive number, not {s}")
        }
        s => s.map(Duration::from_secs_f64),
    };
    if !(args.state_hz.is_finite() && args.state_hz > 0.0) {
        bail!(
            "--state-hz must be a positive number, not {}",
            args.state_hz
        );
    }
    let mut net = NetConfig {
        multicast: args.multicast,
        zenoh_config: args.zenoh_config.clone(),
        ..NetConfig::default()
    };
    if let Some(r) = &args.robot {
        net.robot.clone_from(r);
    }
    net.override_endpoints(args.listen.clone(), args.connect.clone());
    net.tls = args.tls.clone().map(|dir| footfall_msgs::secure::Tls {
        dir,
        role: footfall_msgs::secure::Role::Robot,
    });
    let (mut controller, q0) =
        crate::thesis_controller().context("setting up the 5-link controller")?;
    let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default())?;
    let hebi = || Hebi::load(args.libhebi.as_deref());
    let mut hardware: Box<dyn Hardware> = match args.hardware {
        HardwareKind::Hebi => Box::new(HebiHardware::connect(&hebi()?, &config)?),
        HardwareKind::Imitation => Box::new(HebiHardware::imitation(
            &hebi()?,
            &config,
            initial_pose(&q0, config.initial_stance),
        )?),
        HardwareKind::Sim => {
            let world = World::new(walker, &gait.x, &gait.u)?;
            Box::new(SimHardware::new(
                world,
                SensorNoise::default(),
                1,
                1.0 / config.loop_hz,
            ))
        }
    };
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let options = LoopOptions {
        period: Duration::from_secs_f64(1.0 / config.loop_hz),
        lost_feedback_periods: config.lost_feedback_periods,
        duration,
        ..LoopOptions::default()
    };
    if !(args.wait_planner_s.is_finite() && args.wait_planner_s >= 0.0) {
        bail!(
            "--wait-planner-s must be a number of seconds, 0 or more, not {}",
            args.wait_planner_s
        );
    }
    let node = Node::open("bridge", &net).context("opening the zenoh session")?;
    let topics = RobotTopics::declare(&node, ModelKind::FiveLink.name())?;
    if args.wait_planner_s > 0.0 && !args.no_planner {
        let wait = Duration::from_secs_f64(args.wait_planner_s);
        tracing::info!("waiting up to {:.0} s for the planner", args.wait_planner_s);
        // ready: its subscribers are declared; then they have reached this session
        let up = node.watch("planner/ready")?.wait_alive(wait)
            && topics.wait_for_planner_subscription(wait);
        if up {
            tracing::info!("the planner is up: starting the loop");
        } else {
            tracing::warn!(
                "no planner after {:.0} s: starting the loop without one (the safe stop)",
                args.wait_planner_s
            );
        }
    }
    let state_every = (config.loop_hz / args.state_hz).round().max(1.0) as u64;
    let mut hooks = BridgeHooks::new(topics, state_every);
    hooks.watch_planner = !args.no_planner;
    // touchdown 0: the start, so a planner can plan the first steps
    hooks.topics.publish_impact(
        0,
        &gait.x,
        controller.controls(),
        footfall_controller::StepSource::Nominal,
        0,
        0.0,
    )?;
    let summary = run_with(&mut *hardware, &mut controller, &options, &stop, &mut hooks);
    if args.json {
        let report = Report {
            plans: hooks.topics.record.clone(),
            plans_invalid: hooks.topics.plans_invalid(),
            run: summary,
        };
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{:?} after {:.2} s: {}\n{} ticks at {:.0} Hz (median), {} overruns, {} commands sent, {} feedback received, {} clamped, {} touchdowns",
            summary.ending, summary.seconds, summary.reason, summary.ticks, summary.loop_hz_p50,
            summary.overruns, summary.commands_sent, summary.feedback_received, summary.clamped_commands, summary.touchdowns
        );
        let r = &hooks.topics.record;
        println!(
            "{} plans received, {} rejected, {} invalid; the planner came up {} times and went away {} times{}",
            r.plans_received, r.plans_rejected, hooks.topics.plans_invalid(), r.planner_up, r.planner_lost,
            r.stop_reason.as_ref().map(|s| format!("; safe stop: {s}")).unwrap_or_default()
        );
    }
    Ok(())
}
