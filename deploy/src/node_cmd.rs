//! `footfall node <name>` (hidden): one node of the stack in this process, as `footfall sim`
//! starts it when the node binaries are not installed next to `footfall`.

use anyhow::{Context, Result};
use footfall_launch::nodes::{self, NodeName};
use footfall_msgs::NodeArgs;

/// Run one node of the stack (sim, planner or perception) in this process.
#[derive(Debug, clap::Args)]
pub struct NodeArgsCmd {
    /// The node to run.
    #[arg(value_enum)]
    pub node: NodeName,
    #[command(flatten)]
    pub args: NodeArgs,
}

pub fn run(a: NodeArgsCmd) -> Result<()> {
    footfall_msgs::process::init_logging();
    let stop = footfall_msgs::process::stop_on_signal().context("installing the Ctrl-C handler")?;
    nodes::run(a.node, &a.args, &stop)
}
