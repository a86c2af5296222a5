//! The planner node binary: parse the flags, load the configuration, run.
//!
//! ```text
//! footfall-planner --config planner.json5
//! footfall-planner --model five-link --clock realtime --connect tcp/192.168.1.20:7447
//! ```

use anyhow::Context;
use clap::Parser;
use footfall_msgs::NodeArgs;
use footfall_planner_node::{run, PlannerConfig};

/// The planner node of footfall: SLQ over Poincaré maps, once per step, over the terrain
/// perception has mapped so far.
///
/// It subscribes to `robot/impact`, `terrain/map` and `terrain/cost` and publishes `plan`,
/// `planner/status` and its `config` under `footfall/<robot>/`. Settings come from a JSON5 file
/// (all optional; deploy/config/planner.json5 lists them); flags override it.
#[derive(Parser, Debug)]
#[command(name = "footfall-planner", version)]
struct Args {
    #[command(flatten)]
    node: NodeArgs,
    /// Model to plan for: cgw or five-link.
    #[arg(long)]
    model: Option<String>,
}

fn main() -> anyhow::Result<()> {
    footfall_msgs::process::init_logging();
    let args = Args::parse();
    let mut cfg: PlannerConfig = args.node.load()?;
    if let Some(m) = args.model {
        cfg.model = m;
    }
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    run(&cfg, &stop)?;
    Ok(())
}
