//! The `footfall` command-line tool: gaits, single steps of the Poincaré map, SLQ foothold
//! plans over terrain files, and the Jacobian and planner benchmarks of the walking models in
//! `footfall-model` and `footfall-planner`; the NIP's energy curves and its gap crossing by
//! energy management; the whole stack in simulation and its recordings.
//!
//! Each subcommand is a module that owns its arguments (help text included) and renders what
//! the libraries compute; this file only dispatches.

mod args;
mod bench_cmd;
mod bench_jacobians;
mod campaign_cmd;
mod course_cmd;
mod curves_cmd;
mod examples;
mod gait_cmd;
mod gap_cmd;
mod output;
mod plan_bench;
mod plan_cmd;
mod recorder_cmd;
mod replay_check;
mod sim_cmd;
mod stack_bench;
mod step_cmd;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "footfall",
    version,
    about = "Planar walking models: gaits, the once-per-step Poincaré map and its Jacobians, SLQ foothold plans",
    long_about = "Planar walking models: gaits, the once-per-step Poincaré map x[n+1] = P(x[n], u[n]) \
                  and its Jacobians A = ∂P/∂x, B = ∂P/∂u, and N-step SLQ plans of footholds, motion and \
                  feedback gains over a terrain file; the energy method's curves of capture and equal energy \
                  and the NIP's gap crossing by energy management.\n\n\
                  Models: nip (nonlinear inverted pendulum), cgw (compass gait walker), five-link (5-link biped). \
                  Angles are in radians, lengths in metres, times in seconds; slopes are positive downhill in +x.\n\n\
                  Examples:\n  \
                  footfall gait --model cgw --slope 0.0523599\n  \
                  footfall step --model cgw --json\n  \
                  footfall plan --model cgw --terrain deploy/terrains/cgw-cost-band.toml --plot plan.svg\n  \
                  footfall curves --model nip --plot curves.svg\n  \
                  footfall gap --plot gap.svg\n  \
                  footfall bench jacobians --model cgw\n  \
                  footfall bench plan --model cgw"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Gait(gait_cmd::GaitArgs),
    Step(step_cmd::StepArgs),
    Plan(plan_cmd::PlanArgs),
    Curves(curves_cmd::CurvesArgs),
    Gap(gap_cmd::GapArgs),
    Sim(sim_cmd::SimArgs),
    Course(course_cmd::CourseArgs),
    Campaign(campaign_cmd::CampaignArgs),
    /// Record footfall's topics to MCAP (runs `footfall-recorder record`; --help for its options).
    #[command(
        disable_help_flag = true,
        long_about = "Record every footfall topic (footfall/**) or the given \
        key expressions to an MCAP file: one channel per key, CDR messages with ros2msg schemas, zstd \
        chunks flushed at least every second; Ctrl-C or SIGTERM finishes the file with its summary and \
        index and prints per-topic counts and sequence gaps. Runs footfall-recorder record with these \
        arguments.\n\nExamples:\n  footfall record --out walk.mcap --peer 7447\n  footfall record --help"
    )]
    Record(recorder_cmd::PassArgs),
    /// Replay an MCAP recording onto the topics (runs `footfall-recorder replay`).
    #[command(
        disable_help_flag = true,
        long_about = "Republish a recording with its recorded timing scaled \
        by --rate; a truncated file replays what it holds and says where it ends. Runs footfall-recorder \
        replay with these arguments.\n\nExamples:\n  footfall replay walk.mcap --rate 2\n  footfall replay --help"
    )]
    Replay(recorder_cmd::PassArgs),
    /// Plots and a summary of a recorded walk (runs `footfall-recorder report`).
    #[command(
        disable_help_flag = true,
        long_about = "PNG and SVG plots from a recording: the walk (walk.png: the robot \
        at every touchdown over the true and mapped terrain with the planned and executed footholds, and per \
        step the executed - planned foothold, the energy and the planning time against its deadline), terrain \
        truth vs mapped, energy per step, position error, planning time per step, deadline misses, and \
        summary.txt. Runs footfall-recorder report with these arguments.\n\n\
        Examples:\n  footfall report walk.mcap --out report/ --terrain deploy/terrains/course.toml"
    )]
    Report(recorder_cmd::PassArgs),
    /// Benchmarks.
    #[command(
        subcommand,
        long_about = "Benchmarks of the model and planner libraries.\n\n\
                      Examples:\n  \
                      footfall bench jacobians --model cgw\n  \
                      footfall bench plan --model cgw\n  \
                      footfall bench stack"
    )]
    Bench(bench_cmd::BenchCommand),
    /// The robot-side process: the controller over HEBI modules, their imitation, or the sim.
    Bridge(footfall_bridge::cli::Args),
    /// Make a laptop + robot deployment's certificates (a CA, one certificate per role).
    Certs(footfall_launch::certs::CertsArgs),
    /// The robot side of a laptop + robot deployment (mutual TLS): the simulated robot or the HEBI robot.
    Robot(footfall_launch::roles::RobotArgs),
    /// The laptop side of a laptop + robot deployment (mutual TLS): planner and perception.
    Laptop(footfall_launch::roles::LaptopArgs),
    /// Configurations: `config show` prints a role's effective zenoh configuration.
    #[command(subcommand)]
    Config(footfall_launch::certs::ConfigCmd),
    /// The live view for Foxglove: every topic and a 3D scene of the walk (as footfall-view).
    View(footfall_view::cli::Args),
    /// One node of the stack in this process (what `footfall sim` starts when the node binaries
    /// are not installed next to `footfall`).
    #[command(hide = true)]
    Node(footfall_launch::nodes::NodeCmd),
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Gait(a) => gait_cmd::run(a),
        Command::Step(a) => step_cmd::run(a),
        Command::Plan(a) => plan_cmd::run(a),
        Command::Curves(a) => curves_cmd::run(a),
        Command::Gap(a) => gap_cmd::run(a),
        Command::Sim(a) => sim_cmd::main(a),
        Command::Course(a) => course_cmd::run(a),
        Command::Campaign(a) => campaign_cmd::run(a),
        Command::Record(a) => recorder_cmd::record(a),
        Command::Replay(a) => recorder_cmd::replay(a),
        Command::Report(a) => recorder_cmd::report(a),
        Command::Bench(c) => bench_cmd::run(c),
        Command::Bridge(a) => footfall_bridge::cli::run(a),
        Command::Certs(a) => footfall_launch::certs::run(a),
        Command::Robot(a) => footfall_launch::roles::run_robot(a),
        Command::Laptop(a) => footfall_launch::roles::run_laptop(a),
        Command::Config(c) => footfall_launch::certs::run_config(c),
        Command::View(a) => footfall_view::cli::run(a),
        Command::Node(a) => footfall_launch::nodes::run_cmd(a),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn negative_slopes_and_states_parse() {
        let cli = Cli::try_parse_from([
            "footfall",
            "step",
            "--model",
            "cgw",
            "--slope",
            "-0.01",
            "--state",
            "-1,0.5,-1.2,1",
        ])
        .unwrap();
        match cli.command {
            Command::Step(a) => {
                assert_eq!(a.slope, Some(-0.01));
                assert_eq!(a.state.as_deref(), Some("-1,0.5,-1.2,1"));
                assert_eq!(a.method, args::MethodArg::Analytic);
            }
            other => panic!("{other:?}"),
        }
        let cli = Cli::try_parse_from([
            "footfall",
            "plan",
            "--model",
            "5-link",
            "--terrain",
            "t.toml",
            "--start-x",
            "-1.5",
        ])
        .unwrap();
        match cli.command {
            Command::Plan(a) => {
                assert_eq!(a.model, args::ModelArg::FiveLink);
                assert_eq!(a.start_x, -1.5);
                assert_eq!(a.steps, 10);
                assert_eq!(a.method, args::MethodArg::Analytic);
                assert!(a.plot.is_none() && !a.json);
            }
            other => panic!("{other:?}"),
        }
        let cli = Cli::try_parse_from(["footfall", "bench", "plan"]).unwrap();
        match cli.command {
            Command::Bench(bench_cmd::BenchCommand::Plan(a)) => {
                assert_eq!(a.model, args::ModelArg::Cgw);
                assert_eq!((a.samples, a.steps, a.start_x), (5, 10, None));
            }
            other => panic!("{other:?}"),
        }
        let cli = Cli::try_parse_from(["footfall", "curves", "--model", "nip"]).unwrap();
        match cli.command {
            Command::Curves(a) => {
                assert_eq!((a.order, a.order_equal, a.grid), (None, None, None));
                assert!(a.plot.is_none() && !a.json);
            }
            other => panic!("{other:?}"),
        }
        let cli =
            Cli::try_parse_from(["footfall", "gap", "--gap", "-1,0", "--slope", "-0.01"]).unwrap();
        match cli.command {
            Command::Gap(a) => {
                assert_eq!(a.gap.as_deref(), Some("-1,0"));
                assert_eq!((a.slope, a.energy), (-0.01, 10.5));
            }
            other => panic!("{other:?}"),
        }
        let cli = Cli::try_parse_from(["footfall", "gap"]).unwrap();
        match cli.command {
            Command::Gap(a) => {
                assert!(a.gap.is_none());
                assert_eq!(a.slope, args::NIP_DEFAULT_SLOPE);
                assert!(!a.thesis);
            }
            other => panic!("{other:?}"),
        }
        match Cli::try_parse_from(["footfall", "gap", "--thesis", "--json"])
            .unwrap()
            .command
        {
            Command::Gap(a) => assert!(a.thesis && a.json),
            other => panic!("{other:?}"),
        }
        // --thesis is a terrain of its own: the walk's other settings cannot be mixed in
        for other in [["--slope", "0.1"], ["--gap", "3,4"], ["--energy", "11"]] {
            let mut argv = vec!["footfall", "gap", "--thesis"];
            argv.extend(other);
            let e = Cli::try_parse_from(&argv).unwrap_err();
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::ArgumentConflict,
                "{argv:?}"
            );
        }
        let cli = Cli::try_parse_from(["footfall", "bench", "jacobians"]).unwrap();
        match cli.command {
            Command::Bench(bench_cmd::BenchCommand::Jacobians(a)) => {
                assert_eq!(a.model, args::ModelArg::Cgw);
                assert_eq!(a.samples, 200);
            }
            other => panic!("{other:?}"),
        }
    }
}
