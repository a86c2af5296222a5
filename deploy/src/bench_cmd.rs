//! `footfall bench`: the Jacobian, planner, stack and recorder benchmarks.

use std::path::Path;

use anyhow::Result;
use clap::{Args, Subcommand};

use crate::output::print_json;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    Jacobians(crate::bench_jacobians::BenchArgs),
    Plan(crate::plan_bench::BenchPlanArgs),
    Stack(BenchStackArgs),
    /// Sustained recording throughput with zero loss (runs `footfall-recorder bench`).
    #[command(disable_help_flag = true)]
    Record(crate::recorder_cmd::PassArgs),
}

/// The networked stack: plan delivery latency, the sim's real-time factor, replan time.
#[derive(Debug, Args)]
#[command(
    long_about = "Benchmark the networked stack: one-way delivery latency of a 5-step plan from one zenoh \
                  session to another over TCP on 127.0.0.1 (p50, p99), the simulated robot's real-time \
                  factor (physics, sensors and the controller at 1 kHz, no network) for the CGW and the \
                  5-link, and the planner's replan time as a fraction of the step period from a lockstep \
                  `footfall sim` run on the default course.\n\n\
                  Examples:\n  \
                  footfall bench stack\n  \
                  footfall bench stack --json"
)]
pub struct BenchStackArgs {
    /// Plan messages timed for the latency.
    #[arg(long, default_value_t = 500)]
    pub messages: usize,
    /// Simulated seconds per model for the real-time factor.
    #[arg(long, default_value_t = 10.0)]
    pub sim_seconds: f64,
    /// Skip the `footfall sim` run (replan fraction).
    #[arg(long)]
    pub no_walk: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Run one benchmark.
pub fn run(c: BenchCommand) -> Result<()> {
    match c {
        BenchCommand::Jacobians(a) => crate::bench_jacobians::run(a),
        BenchCommand::Plan(a) => crate::plan_bench::run(a),
        BenchCommand::Record(a) => crate::recorder_cmd::pass_through("bench", &a.args),
        BenchCommand::Stack(a) => {
            let dir = std::env::temp_dir().join(format!("footfall-bench-{}", std::process::id()));
            let course = match a.no_walk {
                true => None,
                false => Some(crate::examples::terrain_file(
                    Path::new("course.toml"),
                    &dir,
                )?),
            };
            let report = footfall_launch::bench::run(a.messages, a.sim_seconds, course.as_deref())?;
            if a.json {
                print_json(&report)
            } else {
                print!("{}", crate::stack_bench::render(&report));
                Ok(())
            }
        }
    }
}
