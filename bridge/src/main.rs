//! `footfall-bridge`: the robot-side process (see the crate docs and `--help`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context};
use clap::{Parser, ValueEnum};
use footfall_bridge::config::{BridgeConfig, THESIS_ROBOT};
use footfall_bridge::control_loop::{run, LoopOptions};
use footfall_bridge::hardware::{Hardware, HebiHardware};
use footfall_bridge::sim_hardware::SimHardware;
use footfall_bridge::{initial_pose, Hebi};
use footfall_model::gait::starting_gait;
use footfall_model::poincare::Settings;
use footfall_model::ModelKind;
use footfall_sim::{SensorNoise, World};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum HardwareKind {
    /// The robot's HEBI modules, found by family and name.
    Hebi,
    /// HEBI's imitation group: the same code path through libhebi, without hardware.
    Imitation,
    /// The simulated 5-link on flat ground, in real time (`footfall sim` still runs its own loop).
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
hebi-py wheel). The command lifetime is always set, efforts are clamped to the configured limits, \
and lost feedback, a bad reading, a non-finite estimate or Ctrl-C end the loop with zero effort \
commanded.\n\nNot yet: the planner's topics (the controller walks its nominal gait).\n\nExample: footfall-bridge --hardware imitation --seconds 3 --json"
)]
struct Args {
    /// What to run over.
    #[arg(long, value_enum)]
    hardware: HardwareKind,
    /// The bridge configuration (JSON5); default: the thesis' robot (bridge/config/thesis-robot.json5).
    #[arg(long)]
    config: Option<PathBuf>,
    /// libhebi's path (else FOOTFALL_LIBHEBI, else the system's loader).
    #[arg(long)]
    libhebi: Option<PathBuf>,
    /// Stop after this many seconds (default: until Ctrl-C or a fault).
    #[arg(long)]
    seconds: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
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
    let (mut controller, q0) =
        footfall_bridge::thesis_controller().context("setting up the 5-link controller")?;
    let hebi = || Hebi::load(args.libhebi.as_deref());
    let mut hardware: Box<dyn Hardware> = match args.hardware {
        HardwareKind::Hebi => Box::new(HebiHardware::connect(&hebi()?, &config)?),
        HardwareKind::Imitation => Box::new(HebiHardware::imitation(
            &hebi()?,
            &config,
            initial_pose(&q0, config.initial_stance),
        )?),
        HardwareKind::Sim => {
            let (walker, gait) = starting_gait(ModelKind::FiveLink, 0.0, &Settings::default())?;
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
    let summary = run(&mut *hardware, &mut controller, &options, &stop);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{:?} after {:.2} s: {}\n{} ticks at {:.0} Hz (median), {} overruns, {} commands sent, {} feedback received, {} clamped, {} touchdowns",
            summary.ending, summary.seconds, summary.reason, summary.ticks, summary.loop_hz_p50,
            summary.overruns, summary.commands_sent, summary.feedback_received, summary.clamped_commands, summary.touchdowns
        );
    }
    Ok(())
}
