//! The perception node binary: parse the flags, load the configuration, run.
//!
//! ```text
//! footfall-perception --config perception.json5
//! ```

use anyhow::Context;
use clap::Parser;
use footfall_msgs::NodeArgs;
use footfall_perception_node::{run, PerceptionConfig};

/// The perception node of footfall: an elevation map from range scans, and the terrain cost.
///
/// Subscribes to sensor/scan and publishes terrain/map, terrain/cost and its config under
/// footfall/<robot>/. Settings come from a JSON5 file (all optional;
/// deploy/config/perception.json5 lists them); flags override it.
#[derive(Parser, Debug)]
#[command(name = "footfall-perception", version)]
struct Args {
    #[command(flatten)]
    node: NodeArgs,
}

fn main() -> anyhow::Result<()> {
    footfall_msgs::process::init_logging();
    let args = Args::parse();
    let cfg: PerceptionConfig = args.node.load()?;
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    run(&cfg, &stop)?;
    Ok(())
}
