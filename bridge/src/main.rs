//! `footfall-bridge`: the robot-side process (see the crate docs and `--help`).

use clap::Parser;
use footfall_bridge::cli::{run, Args};

fn main() -> anyhow::Result<()> {
    run(Args::parse())
}
