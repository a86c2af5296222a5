//! The simulated robot node: ground-truth physics of the CGW or the 5-link on a terrain file,
//! noisy sensors, and the robot's own control loop (`footfall-bridge`'s) over them, with the
//! topics the robot publishes.
//!
//! ```text
//! footfall-sim --config sim.json5
//! footfall-sim --model cgw --terrain deploy/terrains/course.toml --clock realtime
//! ```

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use footfall_bridge::sim_node::{run, SimConfig};
use footfall_msgs::NodeArgs;

/// The simulated robot of footfall: physics, sensors and the controller, on zenoh.
///
/// Publishes robot/feedback, robot/state, robot/impact, sensor/scan and sim/truth under
/// footfall/<robot>/ and executes the plans it receives on `plan`. Settings come from a JSON5
/// file (all optional); flags override it. In lockstep (the default) it waits at each touchdown
/// for the plan it needs, so results do not depend on the machine's speed.
#[derive(Parser, Debug)]
#[command(name = "footfall-sim", version)]
struct Args {
    #[command(flatten)]
    node: NodeArgs,
    /// cgw or five-link.
    #[arg(long)]
    model: Option<String>,
    /// The true terrain (TOML).
    #[arg(long)]
    terrain: Option<PathBuf>,
    /// Stop after this many steps.
    #[arg(long)]
    steps: Option<u64>,
    /// Seed of the sensor noise.
    #[arg(long)]
    seed: Option<u64>,
    /// Write the summary of the run here (JSON).
    #[arg(long)]
    summary: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    footfall_msgs::process::init_logging();
    let a = Args::parse();
    let mut cfg: SimConfig = a.node.load()?;
    if let Some(v) = a.model {
        cfg.model = v;
    }
    if let Some(v) = a.terrain {
        cfg.terrain = Some(v);
    }
    if let Some(v) = a.steps {
        cfg.steps = v;
    }
    if let Some(v) = a.seed {
        cfg.seed = v;
    }
    if let Some(v) = a.summary {
        cfg.summary = Some(v);
    }
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    let summary = run(&cfg, &stop)?;
    tracing::info!(
        steps = summary.steps,
        distance_m = summary.distance_m,
        falls = summary.falls,
        ending = ?summary.ending,
        rtf = summary.real_time_factor,
        "walk ended"
    );
    if let Some(p) = &cfg.summary {
        std::fs::write(p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing the summary {}", p.display()))?;
    }
    Ok(())
}
