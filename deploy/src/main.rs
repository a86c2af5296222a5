//! The `footfall` command-line tool: gaits, single steps of the Poincaré map, SLQ foothold
//! plans over terrain files, and the Jacobian and planner benchmarks of the walking models in
//! `footfall-model` and `footfall-planner`; the NIP's energy curves and its gap crossing by
//! energy management.

mod bench;
mod common;
mod curves_cmd;
mod energy_plot;
mod gait_cmd;
mod gap_cmd;
mod plan_bench;
mod plan_cmd;
mod plot;
mod replay_check;
mod sim_cmd;
mod stack_bench;
mod step_cmd;

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand, ValueEnum};
use footfall_model::poincare::JacobianMethod;
use footfall_model::ModelKind;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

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
    /// Find the model's starting period-one gait and its stability.
    #[command(
        allow_negative_numbers = true,
        long_about = "Find the model's starting period-one gait: the pre-impact fixed point of P (section \
                      coordinates and the absolute link angles from the vertical), the eigenvalues of A at it \
                      (the translation mode removed), period, step length, speed and the controls that produce it.\n\n\
                      The CGW walks passively downhill and on flat ground is driven by the rear-toe impulse; the \
                      5-link uses its default controller; the NIP is passive and has no gait on level ground, so \
                      without --slope it is put on a 3° (0.05236 rad) downhill slope.\n\n\
                      Example:\n  \
                      footfall gait --model cgw --slope 0.0523599\n  \
                      footfall gait --model five-link --json"
    )]
    Gait(GaitArgs),
    /// Take one step of the Poincaré map P and print A = ∂P/∂x, B = ∂P/∂u.
    #[command(
        allow_negative_numbers = true,
        long_about = "Take one step of the Poincaré map from a pre-impact section state x under the once-per-step \
                      controls u: print x_next = P(x, u), the swing duration t_c, the Jacobians A = ∂P/∂x and \
                      B = ∂P/∂u, and the mechanical energy before and after.\n\n\
                      Without --state or --control the starting gait's are used (see `footfall gait`). The starting \
                      gait is found in any case when it exists: the CGW's hip PD acts about its swing trajectory.\n\n\
                      Example:\n  \
                      footfall step --model cgw --state 0,0.5,-1.2,1.0 --control 0,0.3,2,1,0.5,0.2 --method central\n  \
                      footfall step --model cgw --json"
    )]
    Step(StepArgs),
    /// Plan N steps over a terrain file with SLQ: footholds, motion and feedback gains at once.
    #[command(
        allow_negative_numbers = true,
        long_about = "Plan N steps of a walker over a terrain file with SLQ between Poincaré maps (thesis 4.2, 7.1): \
                      one optimization picks the footholds, shapes the motion between them and returns the feedback \
                      gains. The walk starts from the model's starting gait on the terrain's slope (see `footfall \
                      gait`) with the stance foot at --start-x; the terrain cost is the file's `cost` cloud or, \
                      without one, derived from its profile (corners, faces, height changes and gaps cost more), and \
                      is fitted by a convex quadratic around each nominal foothold (costs below \
                      1e-9 count as 0). The cost tracks the gait, pushes the footholds off costly terrain and \
                      weights the last step heavily so that the gait returns.\n\n\
                      Prints the status, the iteration log (cost, max ‖u_ff‖, line-search step α, regularization μ, \
                      time) and per step the planned and nominal foothold, the terrain cost at both, the predicted \
                      energy and step period and the controls. --plot writes an SVG after the thesis' Fig 7.2 / 7.3: \
                      (a) the terrain cost with the footholds of every iteration, (b) the cost per iteration, (c) the \
                      state deviation from the nominal gait per step, scaled by its max, (d) the energy deviation \
                      from the seed per step. The seed's energies are those of the gait's controls rolled out from \
                      the start (the solver's iteration 0).\n\n\
                      Models: cgw and five-link on any terrain; the NIP only on a downhill slope. The exit status is \
                      0 whenever a plan was computed, whatever its status (converged, max_iterations, \
                      line_search_failed, infeasible); bad input exits 1.\n\n\
                      Examples:\n  \
                      footfall plan --model cgw --terrain deploy/terrains/cgw-cost-band.toml --plot plan.svg\n  \
                      footfall plan --model five-link --terrain deploy/terrains/box.toml --steps 6 --json"
    )]
    Plan(PlanArgs),
    /// Curves of capture (NIP, CGW under policy U, 5-link over the swing-leg length), their App. C regressions and the thesis tables' error.
    #[command(
        long_about = "The energy method's curves for the NIP (thesis Ch. 5, App. C; mgl = 10 J, l = 1 m): the curve \
                      of capture (the step Δx after which the walker comes to rest upright, E⁺ = mgl) and the curve \
                      of equal energy (E⁺ = E⁻), both exact on the model's impact map, sampled on a 41 × 41 grid of \
                      (pre-impact energy E, step height Δz) over the domains of Tables C.1 and C.2 (μ ± 1.5σ of each \
                      table's inputs).\n\n\
                      Fits App. C's polynomial Δx = Σ c[n][m] E*^m Δz*^n (E* = (E - μ_E)/σ_E, Δz* = (Δz - μ_Δz)/σ_Δz, \
                      total degree ≤ order) to each by least squares and prints the coefficients in the App. C \
                      layout (row n = power of Δz*, entry m = power of E*), μ, σ and the max fit error over the \
                      samples. The curve of capture is fitted at --order (default 6, Table C.1's), the curve of \
                      equal energy at --order-equal (default --order minus 2, i.e. 4, Table C.2's).\n\n\
                      Then measures the thesis' Tables C.1 and C.2 against the exact curves (max |table - exact| \
                      over their own μ ± 1.5σ), as printed and read transposed (rows as powers of E*): only \
                      transposed do they match. Also prints the five steps of Fig 5.4 from E⁻ = 12 J, 0.1 m down \
                      (on level ground every impact loses energy, so no step keeps it): (a) beyond the curve of \
                      capture, (b) on it, (c) between the curves, (d) on the curve of equal energy, (e) shorter.\n\n\
                      --plot writes an SVG: (a) the curve of capture Δx over E for several Δz, exact solid and \
                      regression dashed, (b) the curve of equal energy likewise, (c) the phase portrait of Fig 5.6 \
                      (energy contours, the separatrix E = mgl, the five steps of Fig 5.4 through their impacts). \
                      Progress goes to stderr.\n\n\
                      --model cgw: the compass gait walker's curve of capture under policy U (thesis 6.1.1, Fig 6.4, \
                      Table C.3; K_p2 = 100 1/s², K_d2 = 20 1/s, x_step^d = 0.5 m; E_[n-1] = the pre-impact kinetic \
                      energy), the step Δx between walking on and falling back, sampled on a 9 × 9 grid over Table \
                      C.3's μ ± 1σ, fitted at --order (default 5, Table C.3's) and compared with Table C.3 as printed \
                      and transposed (neither reproduces it). --plot draws Δx over E for a few Δz, exact and fit.\n\n\
                      --model five-link: the 5-link's capture boundary with the swing-leg length at touchdown as \
                      an input (thesis 6.1.2, Fig 6.5; planner::energy_five_link): the rigid walker at pre-impact \
                      kinetic energy E touching down with its swing leg at l_swing of its length, simulated under the \
                      5-link controller, sampled on a 7 × 7 grid of E (0.5 to 2 times the gait's) and l_swing \
                      (0.85 .. 0.99), fitted at --order (default 3) with l_swing as the second input. --plot draws Δx \
                      over E per l_swing, simulated and fit.\n\n\
                      Example:\n  \
                      footfall curves --model nip\n  \
                      footfall curves --model cgw --json\n  \
                      footfall curves --model five-link --json\n  \
                      footfall curves --model nip --order 5 --json\n  \
                      footfall curves --model nip --plot curves.svg"
    )]
    Curves(CurvesArgs),
    /// Walk the NIP over a gap by energy management (thesis Fig 7.4).
    #[command(
        allow_negative_numbers = true,
        long_about = "Gap crossing by energy management (thesis 5.1, 5.2, 7.2, Fig 7.4): the NIP (mgl = 10 J, l = 1 m) \
                      walks steadily down a slope at --energy, pre-impact local energy, from x = 0. Ahead lies a \
                      gap too wide for that energy: from the last foothold before it the far lip is beyond the \
                      curve of capture. So it steps short (left of the curve of equal energy) to gain energy \
                      until the curve of capture clears the far lip, crosses with one long step, losing energy, \
                      and sheds the surplus with long steps back to the nominal energy. The footholds come from \
                      the exact curves; every step is taken on the model, so a fall is the walker's.\n\n\
                      Prints per step the phase (nominal, accumulate, cross, shed), the pre-impact energy, the \
                      foothold and the curve-of-capture reach from it, and a summary beside the thesis' numbers \
                      (7 steps of accumulation, crossing at step 9, ~4.5 J lost crossing, 10.05 J after). --plot \
                      writes an SVG: (a) the energy per step by phase, (b) the footholds and reaches per step \
                      over the gap and the terrain.\n\n\
                      Not crossing is a result, not an error: the exit status is 0 and the reason is printed. \
                      Bad input (a --gap with x0 ≥ x1, an --energy not above mgl) exits 1.\n\n\
                      Example:\n  \
                      footfall gap\n  \
                      footfall gap --gap 4,4.8 --json\n  \
                      footfall gap --plot gap.svg"
    )]
    Gap(GapArgs),
    /// Run the whole stack in simulation: the simulated robot, perception and the planner as
    /// separate processes on zenoh (loopback, peer mode), with a line per step and a summary.
    #[command(
        long_about = "Run the whole stack on this machine: footfall-sim (physics, sensors, the controller), \
                      footfall-perception (elevation map and terrain cost from the range camera) and \
                      footfall-planner (SLQ once per step within a deadline) as separate processes talking \
                      over zenoh in peer mode on 127.0.0.1 (multicast off, no router, a free port each). \
                      Prints a line per step (step, foothold, energy, plan time) and a summary.\n\n\
                      The default course (deploy/terrains/course.toml) starts flat and has a gap and a box \
                      beyond the camera's first view. Lockstep (the default) runs as fast as possible and \
                      waits for each plan, so a seed always gives the same walk; --realtime runs on the wall \
                      clock with the planner's deadline.\n\n\
                      The node binaries sit next to `footfall`: build them all with `cargo build --release`.\n\n\
                      Examples:\n  \
                      footfall sim\n  \
                      footfall sim --model cgw --terrain deploy/terrains/course.toml --steps 30 --json\n  \
                      footfall sim --realtime\n  \
                      footfall sim --kill-planner-at 6            # the robot finishes its steps and stops safely"
    )]
    Sim(SimArgs),
    /// Record footfall's topics to MCAP (runs `footfall-recorder record`; --help for its options).
    #[command(
        disable_help_flag = true,
        long_about = "Record every footfall topic (footfall/**) or the given \
        key expressions to an MCAP file: one channel per key, CDR messages with ros2msg schemas, zstd \
        chunks flushed at least every second; Ctrl-C or SIGTERM finishes the file with its summary and \
        index and prints per-topic counts and sequence gaps. Runs footfall-recorder record with these \
        arguments.\n\nExamples:\n  footfall record --out walk.mcap --peer 7447\n  footfall record --help"
    )]
    Record(PassArgs),
    /// Replay an MCAP recording onto the topics (runs `footfall-recorder replay`).
    #[command(
        disable_help_flag = true,
        long_about = "Republish a recording with its recorded timing scaled \
        by --rate; a truncated file replays what it holds and says where it ends. Runs footfall-recorder \
        replay with these arguments.\n\nExamples:\n  footfall replay walk.mcap --rate 2\n  footfall replay --help"
    )]
    Replay(PassArgs),
    /// Plots and a summary of a recorded walk (runs `footfall-recorder report`).
    #[command(
        disable_help_flag = true,
        long_about = "PNG and SVG plots from a recording: terrain truth vs \
        mapped, planned vs executed footholds, energy per step, position error, planning time per step, \
        deadline misses, and summary.txt. Runs footfall-recorder report with these arguments.\n\n\
        Examples:\n  footfall report walk.mcap --out report/ --terrain deploy/terrains/course.toml"
    )]
    Report(PassArgs),
    /// Benchmarks.
    #[command(
        subcommand,
        long_about = "Benchmarks of the model and planner libraries.\n\n\
                      Examples:\n  \
                      footfall bench jacobians --model cgw\n  \
                      footfall bench plan --model cgw\n  \
                      footfall bench stack"
    )]
    Bench(BenchCommand),
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Time analytic Jacobians of P against forward and central differences (thesis Table 7.1).
    #[command(
        allow_negative_numbers = true,
        long_about = "Time one evaluation of P without Jacobians, with analytic A, B, and with forward and central \
                      differences (median over --samples runs, after a warm-up), and measure each method's error \
                      against a reference (central differences at rtol 1e-13). Finite differences use the step \
                      with the smallest error from a sweep over 1e-3 ... 1e-8. The CGW runs at its passive 3° gait \
                      with u = [0.2, 0.3, 2, 1, 0.5, 0.2] so that every column of B is nontrivial; the thesis' \
                      Table 7.1 is shown beside. Progress goes to stderr.\n\n\
                      Example:\n  \
                      footfall bench jacobians --model cgw\n  \
                      footfall bench jacobians --model cgw --samples 50 --json"
    )]
    Jacobians(BenchArgs),
    /// Time a 10-step SLQ plan: cold, warm-started one step later, and with finite differences.
    #[command(
        long_about = "Time a 10-step (--steps) SLQ plan, median over --samples solves each: a cold solve from the gait's \
                      controls with analytic Jacobians, a warm replan one step later (the horizon shifted by one \
                      step with no terrain term on the new last step, from the plan's x_1, seeded with its shifted \
                      controls), and the cold solve with forward-difference Jacobians. Reports the iterations, the \
                      time per iteration, the mean predicted step period and the warm replan as a fraction of one \
                      step (targets: < 1% for the CGW, < 5% for the 5-link; reported, not enforced). The CGW plans \
                      over the cost band of Fig 7.2 / 7.3 (deploy/terrains/cgw-cost-band.toml) from x = 0, the \
                      5-link over deploy/terrains/box.toml from x = 0.1 m (from 0 the seed, its gait's open-loop \
                      controls, falls on the box at the 7th step); both files are built in. Progress goes to \
                      stderr.\n\n\
                      Examples:\n  \
                      footfall bench plan --model cgw\n  \
                      footfall bench plan --model five-link --samples 3 --json"
    )]
    Plan(BenchPlanArgs),
    /// The networked stack: plan delivery latency, the sim's real-time factor, replan time.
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
    Stack(BenchStackArgs),
    /// Sustained recording throughput with zero loss (runs `footfall-recorder bench`).
    #[command(disable_help_flag = true)]
    Record(PassArgs),
}

#[derive(Debug, Args)]
struct BenchStackArgs {
    /// Plan messages timed for the latency.
    #[arg(long, default_value_t = 500)]
    messages: usize,
    /// Simulated seconds per model for the real-time factor.
    #[arg(long, default_value_t = 10.0)]
    sim_seconds: f64,
    /// Skip the `footfall sim` run (replan fraction).
    #[arg(long)]
    no_walk: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct SimArgs {
    /// Walking model (cgw or five-link).
    #[arg(long, value_enum, default_value = "cgw")]
    model: ModelArg,
    /// The true terrain the simulated robot walks on (TOML).
    #[arg(long, default_value = "deploy/terrains/course.toml")]
    terrain: PathBuf,
    /// Stop after this many steps.
    #[arg(long, default_value_t = 40)]
    steps: u64,
    /// Run on the wall clock (the planner gets a deadline) instead of lockstep.
    #[arg(long)]
    realtime: bool,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Planner horizon, steps.
    #[arg(long, default_value_t = 5)]
    horizon: usize,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Where the node configs and logs go (default: a new directory under the system temp dir).
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// An extra zenoh endpoint every node connects to (e.g. a recorder or monitor listening there).
    #[arg(long)]
    peer: Option<String>,
    /// Fault injection: SIGKILL the planner when touchdown N is reported.
    #[arg(long, value_name = "N")]
    kill_planner_at: Option<u64>,
    /// Fault injection: start the planner again at touchdown M.
    #[arg(long, value_name = "M")]
    restart_planner_at: Option<u64>,
    /// A push at the hip: TIME,IMPULSE (s, N s); repeatable.
    #[arg(long, value_name = "T,P")]
    push: Vec<String>,
    /// Record every topic to this MCAP file [default: footfall-sim-<time>.mcap in the run directory].
    #[arg(long, value_name = "FILE", conflicts_with = "no_record")]
    record: Option<PathBuf>,
    /// Do not record the session.
    #[arg(long)]
    no_record: bool,
}

/// Arguments handed to footfall-recorder as they are.
#[derive(Debug, Args)]
struct PassArgs {
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "ARGS"
    )]
    args: Vec<String>,
}

/// The walking models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModelArg {
    /// Nonlinear inverted pendulum (point mass, massless legs, foot placement only)
    Nip,
    /// Compass gait walker (hip torque, two toe impulses)
    Cgw,
    /// 5-link biped (hip and knee torques)
    #[value(alias = "5-link")]
    FiveLink,
}

impl From<ModelArg> for ModelKind {
    fn from(m: ModelArg) -> ModelKind {
        match m {
            ModelArg::Nip => ModelKind::Nip,
            ModelArg::Cgw => ModelKind::Cgw,
            ModelArg::FiveLink => ModelKind::FiveLink,
        }
    }
}

/// How to compute A and B.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Forward sensitivities and the impact-time gradient, from one integration
    Analytic,
    /// Forward differences (P(x + h e_j) - P(x)) / h
    Forward,
    /// Central differences (P(x + h e_j) - P(x - h e_j)) / 2h
    Central,
}

impl From<MethodArg> for JacobianMethod {
    fn from(m: MethodArg) -> JacobianMethod {
        match m {
            MethodArg::Analytic => JacobianMethod::Analytic,
            MethodArg::Forward => JacobianMethod::Forward,
            MethodArg::Central => JacobianMethod::Central,
        }
    }
}

#[derive(Debug, Args)]
struct GaitArgs {
    /// Walking model.
    #[arg(long, value_enum)]
    model: ModelArg,
    /// Terrain slope, rad, positive downhill in +x [default: 0 for cgw and five-link, 0.05236 (3°) for nip].
    #[arg(long, value_name = "RAD")]
    slope: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct StepArgs {
    /// Walking model.
    #[arg(long, value_enum)]
    model: ModelArg,
    /// Terrain slope, rad, positive downhill in +x [default: 0 for cgw and five-link, 0.05236 (3°) for nip].
    #[arg(long, value_name = "RAD")]
    slope: Option<f64>,
    /// Pre-impact section state x, comma-separated: cgw x_stance,step (m), dtheta1,dtheta2 (rad/s); nip
    /// x_stance,step (m), dtheta1 (rad/s); five-link x_stance,step (m), knee_stance,knee_swing,torso (rad),
    /// dtheta1..dtheta5 (rad/s) [default: the starting gait's].
    #[arg(long, value_name = "X1,X2,...", allow_hyphen_values = true)]
    state: Option<String>,
    /// Once-per-step controls u, comma-separated: cgw u_i1,u_i2 (N s), kp1,kp2 (N m/rad), kd1,kd2 (N m s/rad);
    /// nip next_step (m); five-link kp3,kp4 (N m/rad), kd3,kd4 (N m s/rad), l_step (m), l_swing (fraction of
    /// leg length) [default: the starting gait's].
    #[arg(long, value_name = "U1,U2,...", allow_hyphen_values = true)]
    control: Option<String>,
    /// How to compute A and B.
    #[arg(long, value_enum, default_value = "analytic")]
    method: MethodArg,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct BenchArgs {
    /// Walking model.
    #[arg(long, value_enum, default_value = "cgw")]
    model: ModelArg,
    /// Terrain slope, rad, positive downhill in +x [default: 0.05236 (3°) for cgw and nip, 0 for five-link].
    #[arg(long, value_name = "RAD")]
    slope: Option<f64>,
    /// Timed runs per method (each a full evaluation of P); the median is reported.
    #[arg(long, value_name = "N", default_value_t = 200)]
    samples: usize,
    /// Print one JSON object instead of the table (progress still goes to stderr).
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct PlanArgs {
    /// Walking model.
    #[arg(long, value_enum)]
    model: ModelArg,
    /// Terrain file, TOML: profile, gaps, slope (rad, positive downhill), cost (see deploy/terrains/).
    #[arg(long, value_name = "FILE")]
    terrain: PathBuf,
    /// Steps in the horizon, 1 to 50.
    #[arg(long, value_name = "N", default_value_t = 10)]
    steps: usize,
    /// Stance-foot position at the start, m (x in the walking direction).
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    start_x: f64,
    /// How to compute the Jacobians A, B of every step.
    #[arg(long, value_enum, default_value = "analytic")]
    method: MethodArg,
    /// Write the Fig 7.2 / 7.3-style figure (four panels) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct CurvesArgs {
    /// Walking model: nip, cgw or five-link (the 5-link's boundary over E and the swing-leg length, Fig 6.5).
    #[arg(long, value_enum)]
    model: ModelArg,
    /// Regression order (max total degree in E*, Δz*) of the curve of capture, 1 to 10
    /// [default: 6 for nip (Table C.1's), 5 for cgw (Table C.3's)].
    #[arg(long, value_name = "O")]
    order: Option<usize>,
    /// Regression order of the curve of equal energy, 1 to 10 [default: --order minus 2, at least 1].
    #[arg(long, value_name = "O")]
    order_equal: Option<usize>,
    /// Grid points per input (E and Δz) for the samples and the table errors [default: 41 for
    /// nip, 9 for cgw, 7 for five-link (E and l_swing)].
    #[arg(long, value_name = "N", hide = true)]
    grid: Option<usize>,
    /// Write the figure (curves, regressions, phase portrait) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Print one JSON object instead of text (progress still goes to stderr).
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct GapArgs {
    /// Terrain slope, rad, positive downhill in +x [default: 0.05236 (3°)].
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = common::NIP_DEFAULT_SLOPE,
        hide_default_value = true
    )]
    slope: f64,
    /// The gap's near and far lip, m, comma-separated (x0 < x1; the walk starts at x = 0) [default: 3.0,3.75].
    #[arg(long, value_name = "X0,X1", allow_hyphen_values = true)]
    gap: Option<String>,
    /// Nominal pre-impact local energy of the steady gait, J (above mgl = 10 J).
    #[arg(long, value_name = "J", default_value_t = gap_cmd::DEFAULT_ENERGY)]
    energy: f64,
    /// Write the figure (energy per step, footholds over the gap) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct BenchPlanArgs {
    /// Walking model: cgw (cost band) or five-link (box).
    #[arg(long, value_enum, default_value = "cgw")]
    model: ModelArg,
    /// Timed solves of each kind (cold, warm, finite differences); the median is reported.
    #[arg(long, value_name = "N", default_value_t = 5)]
    samples: usize,
    /// Steps in the horizon, 1 to 50.
    #[arg(long, value_name = "N", default_value_t = plan_bench::STEPS)]
    steps: usize,
    /// Stance-foot position at the start, m [default: 0 for cgw, 0.1 for five-link].
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    start_x: Option<f64>,
    /// Print one JSON object instead of the table (progress still goes to stderr).
    #[arg(long)]
    json: bool,
}

fn print_json<T: Serialize>(v: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

fn progress_bar(total: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let style =
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb
}

/// Say where the plot went: on stdout with text output, on stderr with --json.
fn wrote_plot(path: &std::path::Path, json: bool) {
    let msg = format!("wrote the plot to {}", path.display());
    if json {
        eprintln!("{msg}");
    } else {
        println!("{msg}");
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Gait(a) => {
            let kind = ModelKind::from(a.model);
            let (slope, note) = common::resolve_slope(kind, a.slope)?;
            let report = gait_cmd::compute(kind, slope, note)?;
            if a.json {
                print_json(&report)
            } else {
                print!("{}", gait_cmd::render(&report));
                Ok(())
            }
        }
        Command::Step(a) => {
            let kind = ModelKind::from(a.model);
            let (slope, note) = common::resolve_slope(kind, a.slope)?;
            let req = step_cmd::StepRequest {
                kind,
                slope,
                state: a.state,
                control: a.control,
                method: a.method.into(),
            };
            let mut report = step_cmd::compute(&req)?;
            if a.json {
                for n in &report.notes {
                    eprintln!("warning: {n}");
                }
                print_json(&report)
            } else {
                if let Some(n) = note {
                    report.notes.insert(0, n);
                }
                print!("{}", step_cmd::render(&report));
                Ok(())
            }
        }
        Command::Bench(BenchCommand::Jacobians(a)) => {
            let kind = ModelKind::from(a.model);
            let slope = a.slope.unwrap_or_else(|| bench::default_slope(kind));
            common::check_slope(slope)?;
            let req = bench::BenchRequest {
                kind,
                slope,
                samples: a.samples,
            };
            let pb = progress_bar(bench::total_ticks(a.samples));
            let report = bench::run(&req, &pb);
            pb.finish_and_clear();
            let report = report?;
            if a.json {
                print_json(&report)
            } else {
                print!("{}", bench::render(&report));
                Ok(())
            }
        }
        Command::Plan(a) => {
            if let Some(path) = &a.plot {
                plan_cmd::check_plot_path(path)?;
            }
            let req = plan_cmd::PlanRequest {
                kind: a.model.into(),
                terrain_path: a.terrain,
                steps: a.steps,
                start_x: a.start_x,
                method: a.method.into(),
            };
            let (report, cloud) = plan_cmd::compute(&req)?;
            if a.json {
                print_json(&report)?;
            } else {
                print!("{}", plan_cmd::render(&report));
            }
            if a.json && report.status != "converged" {
                match &report.status_reason {
                    Some(why) => eprintln!("warning: the plan is {}: {why}", report.status),
                    None => eprintln!("warning: the plan did not converge ({})", report.status),
                }
            }
            if let Some(path) = &a.plot {
                if report.iteration_log.is_empty() {
                    eprintln!(
                        "warning: not writing {}: the plan is {} and has no iterations to draw",
                        path.display(),
                        report.status
                    );
                    return Ok(());
                }
                plot::plan_figure(path, &report, &cloud)?;
                let msg = format!("wrote the plot to {}", path.display());
                if a.json {
                    eprintln!("{msg}");
                } else {
                    println!("{msg}");
                }
            }
            Ok(())
        }
        Command::Curves(a) => {
            if a.model == ModelArg::FiveLink {
                if a.order_equal.is_some() {
                    anyhow::bail!("--order-equal is for --model nip only (the 5-link has no curve of equal energy here)");
                }
                if let Some(path) = &a.plot {
                    plan_cmd::check_plot_path(path)?;
                }
                let order = a.order.unwrap_or(curves_cmd::FIVE_LINK_DEFAULT_ORDER);
                let grid = a.grid.unwrap_or(curves_cmd::FIVE_LINK_DEFAULT_GRID);
                curves_cmd::check_cgw_request(order, grid)?;
                let pb = progress_bar(curves_cmd::five_link_total_ticks(grid));
                let report = curves_cmd::compute_five_link(order, grid, &pb);
                pb.finish_and_clear();
                let report = report?;
                if a.json {
                    print_json(&report)?;
                } else {
                    print!("{}", curves_cmd::render_five_link(&report));
                }
                if let Some(path) = &a.plot {
                    curves_cmd::five_link_curves_figure(path, &report)?;
                    wrote_plot(path, a.json);
                }
                return Ok(());
            }
            if let Some(path) = &a.plot {
                plan_cmd::check_plot_path(path)?;
            }
            if a.model == ModelArg::Cgw {
                if a.order_equal.is_some() {
                    anyhow::bail!("--order-equal is for --model nip only (the CGW has no curve of equal energy here)");
                }
                let order = a.order.unwrap_or(curves_cmd::CGW_DEFAULT_ORDER);
                let grid = a.grid.unwrap_or(curves_cmd::CGW_DEFAULT_GRID);
                curves_cmd::check_cgw_request(order, grid)?;
                let pb = progress_bar(curves_cmd::cgw_total_ticks(grid));
                let report = curves_cmd::compute_cgw(order, grid, &pb);
                pb.finish_and_clear();
                let report = report?;
                if a.json {
                    print_json(&report)?;
                } else {
                    print!("{}", curves_cmd::render_cgw(&report));
                }
                if let Some(path) = &a.plot {
                    energy_plot::cgw_curves_figure(path, &report)?;
                    wrote_plot(path, a.json);
                }
                return Ok(());
            }
            let order = a.order.unwrap_or(curves_cmd::DEFAULT_ORDER);
            if let Some(path) = &a.plot {
                plan_cmd::check_plot_path(path)?;
            }
            let req = curves_cmd::CurvesRequest {
                order,
                order_equal: a.order_equal.unwrap_or(order.saturating_sub(2).max(1)),
                grid: a.grid.unwrap_or(curves_cmd::DEFAULT_GRID),
            };
            curves_cmd::check_request(&req)?;
            let pb = progress_bar(curves_cmd::total_ticks(req.grid));
            let report = curves_cmd::compute(&req, &pb);
            pb.finish_and_clear();
            let report = report?;
            if a.json {
                print_json(&report)?;
            } else {
                print!("{}", curves_cmd::render(&report));
            }
            if let Some(path) = &a.plot {
                energy_plot::curves_figure(path, &report)?;
                wrote_plot(path, a.json);
            }
            Ok(())
        }
        Command::Gap(a) => {
            let gap = match &a.gap {
                Some(text) => gap_cmd::parse_gap(text)?,
                None => gap_cmd::DEFAULT_GAP,
            };
            if let Some(path) = &a.plot {
                plan_cmd::check_plot_path(path)?;
            }
            let report = gap_cmd::compute(a.slope, gap, a.energy)?;
            if a.json {
                print_json(&report)?;
                if !report.crossed {
                    eprintln!("warning: {}", gap_cmd::outcome(&report));
                }
            } else {
                print!("{}", gap_cmd::render(&report));
            }
            if let Some(path) = &a.plot {
                energy_plot::gap_figure(path, &report)?;
                wrote_plot(path, a.json);
            }
            Ok(())
        }
        Command::Sim(a) => {
            let kind = ModelKind::from(a.model);
            if kind == ModelKind::Nip {
                anyhow::bail!(
                    "--model nip: the NIP has no controller to simulate; use cgw or five-link"
                );
            }
            let mut extra = Vec::new();
            if !a.push.is_empty() {
                let mut pushes = Vec::new();
                for p in &a.push {
                    let v = common::parse_values("--push", p)?;
                    if v.len() != 2 {
                        anyhow::bail!("--push {p}: expected TIME,IMPULSE (two numbers)");
                    }
                    pushes.push(format!("[{}, {}]", v[0], v[1]));
                }
                extra.push(("pushes".to_string(), format!("[{}]", pushes.join(", "))));
            }
            let run_dir = a.run_dir.clone().unwrap_or_else(|| {
                std::env::temp_dir().join(format!(
                    "footfall-sim-{}-{}",
                    std::process::id(),
                    std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map(|d| d.as_secs())
                        .unwrap_or(0)
                ))
            });
            let record = if a.no_record {
                None
            } else {
                Some(a.record.clone().unwrap_or_else(|| {
                    run_dir.join(format!(
                        "footfall-sim-{}.mcap",
                        std::time::SystemTime::now()
                            .duration_since(std::time::UNIX_EPOCH)
                            .map(|d| d.as_secs())
                            .unwrap_or(0)
                    ))
                }))
            };
            let req = sim_cmd::SimRequest {
                record,
                model: kind.name().to_string(),
                terrain: a.terrain.clone(),
                steps: a.steps,
                realtime: a.realtime,
                seed: a.seed,
                horizon: a.horizon,
                run_dir,
                quiet: a.json,
                sim_extra: extra,
                peer: a.peer.clone(),
                kill_planner_at: a.kill_planner_at,
                restart_planner_at: a.restart_planner_at,
            };
            let report = sim_cmd::run(&req)?;
            if a.json {
                print_json(&report)
            } else {
                sim_cmd::print_report(&report);
                Ok(())
            }
        }
        Command::Record(a) => sim_cmd::pass_through("record", &a.args),
        Command::Replay(a) if a.args.iter().any(|x| x == "--check-planner") => {
            let files: Vec<&String> = a.args.iter().filter(|x| !x.starts_with("--")).collect();
            let [file] = files.as_slice() else {
                anyhow::bail!("--check-planner takes one recording: footfall replay FILE --check-planner [--json]");
            };
            let report = replay_check::run(std::path::Path::new(file.as_str()))?;
            if a.args.iter().any(|x| x == "--json") {
                print_json(&report)?;
            } else {
                print!("{}", replay_check::render(&report));
            }
            if report.identical != report.compared || report.compared == 0 {
                std::process::exit(2);
            }
            Ok(())
        }
        Command::Replay(a) => sim_cmd::pass_through("replay", &a.args),
        Command::Report(a) => sim_cmd::pass_through("report", &a.args),
        Command::Bench(BenchCommand::Record(a)) => sim_cmd::pass_through("bench", &a.args),
        Command::Bench(BenchCommand::Stack(a)) => {
            let report = stack_bench::run(a.messages, a.sim_seconds, !a.no_walk)?;
            if a.json {
                print_json(&report)
            } else {
                print!("{}", stack_bench::render(&report));
                Ok(())
            }
        }
        Command::Bench(BenchCommand::Plan(a)) => {
            let kind = ModelKind::from(a.model);
            let req = plan_bench::PlanBenchRequest {
                kind,
                samples: a.samples,
                steps: a.steps,
                start_x: a
                    .start_x
                    .unwrap_or_else(|| plan_bench::default_start_x(kind)),
            };
            let pb = progress_bar(plan_bench::total_ticks(a.samples));
            let report = plan_bench::run(&req, &pb);
            pb.finish_and_clear();
            let report = report?;
            if a.json {
                print_json(&report)
            } else {
                print!("{}", plan_bench::render(&report));
                Ok(())
            }
        }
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
                assert_eq!(a.method, MethodArg::Analytic);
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
                assert_eq!(a.model, ModelArg::FiveLink);
                assert_eq!(a.start_x, -1.5);
                assert_eq!(a.steps, 10);
                assert_eq!(a.method, MethodArg::Analytic);
                assert!(a.plot.is_none() && !a.json);
            }
            other => panic!("{other:?}"),
        }
        let cli = Cli::try_parse_from(["footfall", "bench", "plan"]).unwrap();
        match cli.command {
            Command::Bench(BenchCommand::Plan(a)) => {
                assert_eq!(a.model, ModelArg::Cgw);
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
                assert_eq!(a.slope, common::NIP_DEFAULT_SLOPE);
            }
            other => panic!("{other:?}"),
        }
        let cli = Cli::try_parse_from(["footfall", "bench", "jacobians"]).unwrap();
        match cli.command {
            Command::Bench(BenchCommand::Jacobians(a)) => {
                assert_eq!(a.model, ModelArg::Cgw);
                assert_eq!(a.samples, 200);
            }
            other => panic!("{other:?}"),
        }
    }
}
