//! Every node in-process: what `footfall node <name>` runs, so that one installed `footfall`
//! binary can start the whole stack (the node binaries `footfall-sim`, `footfall-planner` and
//! `footfall-perception` run the same library functions).

use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use footfall_msgs::NodeArgs;

/// `footfall node <name>` (hidden): one node of the stack in this process, as `footfall sim`
/// starts it when the node binaries are not installed next to `footfall`.
#[derive(Debug, clap::Args)]
pub struct NodeCmd {
    /// The node to run.
    #[arg(value_enum)]
    pub node: NodeName,
    #[command(flatten)]
    pub args: NodeArgs,
}

/// Run `footfall node <name>` until Ctrl-C (the sim: until its walk ends).
pub fn run_cmd(a: NodeCmd) -> Result<()> {
    footfall_msgs::process::init_logging();
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    run(a.node, &a.args, &stop)
}

/// The nodes `footfall` can run in-process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NodeName {
    Sim,
    Planner,
    Perception,
}

/// Run `node` with its configuration from `args` until `stop` is set (the sim: until its walk
/// ends, writing its summary where its configuration says).
pub fn run(node: NodeName, args: &NodeArgs, stop: &AtomicBool) -> Result<()> {
    match node {
        NodeName::Sim => {
            let cfg: footfall_bridge::sim_node::SimConfig = args.load()?;
            let summary = footfall_bridge::sim_node::run(&cfg, stop)?;
            if let Some(p) = &cfg.summary {
                std::fs::write(p, serde_json::to_string_pretty(&summary)?)
                    .with_context(|| format!("writing the summary {}", p.display()))?;
            }
        }
        NodeName::Planner => footfall_planner_node::run(&args.load()?, stop)?,
        NodeName::Perception => footfall_perception_node::run(&args.load()?, stop)?,
    }
    Ok(())
}
