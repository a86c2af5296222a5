//! `footfall sim`: the whole stack in simulation on one machine (`footfall_launch::stack`),
//! with a line per step and a summary.

use anyhow::{bail, Result};
use footfall_launch::stack::{self, default_recording, Event, SimReport, SimRequest};
use std::path::PathBuf;

/// A line per touchdown (and the header before the first), on stderr.
fn print_event(req: &SimRequest, e: Event<'_>) {
    match e {
        Event::Started => {
            eprintln!(
                "footfall sim: {} on {} ({}), logs in {}",
                req.model,
                req.terrain.display(),
                if req.realtime {
                    "real time"
                } else {
                    "lockstep"
                },
                req.run_dir.display()
            );
            eprintln!(
                "{:>5} {:>9} {:>10} {:>10}  plan status",
                "step", "x (m)", "energy (J)", "plan (ms)"
            );
        }
        Event::Step {
            step,
            foothold_m,
            energy_j,
            plan,
        } => eprintln!(
            "{:>5} {:>9.3} {:>10.2} {:>10.1}  {}",
            step,
            foothold_m,
            energy_j,
            plan.map_or(f64::NAN, |s| s.solve_time_s * 1e3),
            plan.map_or("-".to_string(), |s| format!(
                "{} ({} it)",
                s.status, s.iterations
            )),
        ),
        Event::Fault(f) => eprintln!("  -- {f}"),
        Event::View { url } => print_view(url),
    }
}

/// Where to point Foxglove (printed with `--json` too: it goes to stderr).
fn print_view(url: &str) {
    eprintln!("open {url} in Foxglove");
    eprintln!(
        "  (Open connection > Foxglove WebSocket; layout: import deploy/foxglove/footfall.json); \
         the walk starts when it connects"
    );
}

/// The human summary.
pub fn print_report(r: &SimReport) {
    println!("footfall sim: {} on {}", r.model, r.terrain);
    println!("  steps            {}", r.steps);
    println!("  distance         {:.3} m", r.distance_m);
    println!(
        "  falls            {}{}",
        r.falls,
        r.fall_reason
            .as_ref()
            .map(|s| format!(" ({s})"))
            .unwrap_or_default()
    );
    println!("  ending           {}", r.ending);
    if let Some(why) = &r.stop_reason {
        println!("  safe stop        {why}");
    }
    println!("  reached end      {}", r.reached_end);
    println!(
        "  plan time        p50 {:.1} ms, p99 {:.1} ms over {} plans",
        r.plan_time_p50_s * 1e3,
        r.plan_time_p99_s * 1e3,
        r.plans
    );
    println!("  deadline misses  {}", r.deadline_misses);
    println!(
        "  odometry error   rms {:.1} mm, max {:.1} mm (scans' camera position vs truth)",
        r.odometry_error_rms_m * 1e3,
        r.odometry_error_max_m * 1e3
    );
    println!(
        "  map pose error   rms {:.1} mm, max {:.1} mm ({} vs truth); map height error rms {:.1} mm",
        r.pose_error_rms_m * 1e3,
        r.pose_error_max_m * 1e3,
        if r.slam { "EKF SLAM's pose, --slam" } else { "the odometry pose" },
        r.map_rms_height_error_m * 1e3
    );
    println!(
        "  sim time         {:.2} s in {:.2} s wall",
        r.sim_time_s, r.wall_time_s
    );
    if let Some(rec) = &r.recording {
        for f in &rec.files {
            println!(
                "  recorded         {} ({} messages, {} missing)",
                f.display(),
                rec.messages,
                rec.missing
            );
        }
    }
    println!("  logs             {}", r.run_dir.display());
}

// ---- the command line: `footfall sim` ----

/// Run the whole stack in simulation: the simulated robot, perception and the planner as
/// separate processes on zenoh (loopback, peer mode), with a line per step and a summary.
#[derive(Debug, clap::Args)]
#[command(
    long_about = "Run the whole stack on this machine: footfall-sim (physics, sensors, the controller), \
                  footfall-perception (elevation map and terrain cost from the range camera) and \
                  footfall-planner (SLQ once per step within a deadline) as separate processes talking \
                  over zenoh in peer mode on 127.0.0.1 (multicast off, no router, a free port each). \
                  Prints a line per step (step, foothold, energy, plan time) and a summary, with the \
                  odometry error: how far the camera pose the scans carry (the robot's estimate) was \
                  from the true one, and the map's: how far the pose perception built its map with \
                  (the odometry's, or EKF SLAM's with --slam) was from it, and how far the map's \
                  heights are from the true terrain where the robot walked.\n\n\
                  The default course (deploy/terrains/course.toml) starts flat and has a gap and a box \
                  beyond the camera's first view. Lockstep (the default) runs as fast as possible and \
                  waits for each plan, so a seed always gives the same walk; --realtime runs on the wall \
                  clock with the planner's deadline.\n\n\
                  The node binaries sit next to `footfall`: build them all with `cargo build --release`.\n\n\
                  Examples:\n  \
                  footfall sim\n  \
                  footfall sim --model cgw --terrain deploy/terrains/course.toml --steps 30 --json\n  \
                  footfall sim --realtime\n  \
                  footfall sim --kill-planner-at 6            # the robot finishes its steps and stops safely\n  \
                  footfall sim --realtime --pause-planner-at 6   # a frozen laptop: old steps only onto mapped ground\n  \
                  footfall sim --odometry-error                  # the scans' pose drifts as a real robot's odometry does\n  \
                  footfall sim --odometry-error --slam           # ... and perception places the scans with EKF SLAM\n  \
                  footfall sim --view --realtime                 # watch it in Foxglove: open ws://127.0.0.1:8765"
)]
pub struct SimArgs {
    /// Walking model (cgw or five-link).
    #[arg(long, value_enum, default_value = "cgw")]
    pub model: crate::args::ModelArg,
    #[command(flatten)]
    pub five_link: crate::args::FiveLinkArgs,
    /// The true terrain the simulated robot walks on (TOML).
    #[arg(long, default_value = "deploy/terrains/course.toml")]
    pub terrain: PathBuf,
    /// Stop after this many steps.
    #[arg(long, default_value_t = 40)]
    pub steps: u64,
    /// Run on the wall clock (the planner gets a deadline) instead of lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Planner horizon, steps.
    #[arg(long, default_value_t = 5)]
    pub horizon: usize,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Where the node configs and logs go (default: a new directory under the system temp dir).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// An extra zenoh endpoint every node connects to (e.g. a recorder or monitor listening there).
    #[arg(long)]
    pub peer: Option<String>,
    /// Fault injection: SIGKILL the planner when touchdown N is reported.
    #[arg(long, value_name = "N")]
    pub kill_planner_at: Option<u64>,
    /// Fault injection: start the planner again at touchdown M.
    #[arg(long, value_name = "M")]
    pub restart_planner_at: Option<u64>,
    /// Fault injection: pause the planner (SIGSTOP) when touchdown N is reported, as a frozen
    /// laptop or a link down for less than zenoh's lease (its session still looks alive).
    #[arg(long, value_name = "N")]
    pub pause_planner_at: Option<u64>,
    /// Fault injection: continue the paused planner (SIGCONT) at touchdown M.
    #[arg(long, value_name = "M", requires = "pause_planner_at")]
    pub resume_planner_at: Option<u64>,
    /// A push at the hip: TIME,IMPULSE (s, N s); repeatable.
    #[arg(long, value_name = "T,P")]
    pub push: Vec<String>,
    /// Record every topic to this MCAP file [default: footfall-sim-<time>.mcap in the run directory].
    #[arg(long, value_name = "FILE", conflicts_with = "no_record")]
    pub record: Option<PathBuf>,
    /// Run it as a laptop + robot deployment does: mutual TLS between the robot's side (sim,
    /// perception) and the laptop's (planner) with throw-away certificates in the run directory,
    /// and the generated access control.
    #[arg(long, conflicts_with = "peer")]
    pub secure: bool,
    /// Do not record the session.
    #[arg(long)]
    pub no_record: bool,
    /// Give the simulated robot a real robot's odometry errors: each new stance foot slips back
    /// 2 % of the step (± 3 mm), the encoders carry a constant bias (σ 1 mrad per joint), the
    /// gyro 0.005 rad/s. The robot is not told, so the pose its scans carry drifts from the
    /// truth (about 2 % of the distance walked); the summary's odometry error says how far.
    #[arg(long)]
    pub odometry_error: bool,
    /// Perception places every scan with EKF SLAM's pose instead of the odometry pose it
    /// carries (off by default: in campaigns it has crossed no more courses than the odometry
    /// pose, with or without --odometry-error; see BENCHMARKS.md).
    #[arg(long)]
    pub slam: bool,
    /// Start the live view with the stack (footfall-view, `footfall view --help`) on this
    /// WebSocket address [default: 127.0.0.1:8765], print the address to open in Foxglove and
    /// start walking once Foxglove is connected (with --realtime the walk goes at its own pace;
    /// lockstep runs as fast as the machine can).
    #[arg(
        long,
        value_name = "HOST:PORT",
        num_args = 0..=1,
        default_missing_value = footfall_view::DEFAULT_LISTEN
    )]
    pub view: Option<String>,
}

/// `footfall sim`: resolve the arguments (a built-in terrain is written into the run
/// directory), run the stack and print its summary.
pub fn main(a: SimArgs) -> Result<()> {
    let kind = footfall_model::ModelKind::from(a.model);
    if kind == footfall_model::ModelKind::Nip {
        bail!("--model nip: the NIP has no controller to simulate; use cgw or five-link");
    }
    let mut pushes = Vec::new();
    for p in &a.push {
        let v = crate::args::parse_values("--push", p)?;
        if v.len() != 2 {
            bail!("--push {p}: expected TIME,IMPULSE (two numbers)");
        }
        pushes.push([v[0], v[1]]);
    }
    let run_dir = a
        .run_dir
        .clone()
        .unwrap_or_else(|| stack::temp_run_dir(&format!("footfall-sim-{}", std::process::id())));
    let record = match a.no_record {
        true => None,
        false => Some(
            a.record
                .clone()
                .unwrap_or_else(|| default_recording(&run_dir)),
        ),
    };
    let req = SimRequest {
        record,
        model: kind.name().to_string(),
        terrain: crate::examples::terrain_file(&a.terrain, &run_dir)?,
        steps: a.steps,
        realtime: a.realtime,
        seed: a.seed,
        horizon: a.horizon,
        run_dir,
        pushes,
        peer: a.peer.clone(),
        kill_planner_at: a.kill_planner_at,
        restart_planner_at: a.restart_planner_at,
        pause_planner_at: a.pause_planner_at,
        resume_planner_at: a.resume_planner_at,
        secure: a.secure,
        odometry_error: a.odometry_error,
        slam: a.slam,
        view: a.view.clone(),
        five_link: a.five_link.spec(),
    };
    let report = stack::run(&req, &mut |e| match e {
        Event::View { url } => print_view(url),
        e if !a.json => print_event(&req, e),
        _ => {}
    })?;
    if a.json {
        crate::output::print_json(&report)
    } else {
        print_report(&report);
        Ok(())
    }
}
