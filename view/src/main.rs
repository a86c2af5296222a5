//! `footfall-view`: the live view for Foxglove (see the crate docs and `--help`).

use clap::Parser;
use footfall_view::cli::{run, Args};

fn main() -> anyhow::Result<()> {
    run(Args::parse())
}
