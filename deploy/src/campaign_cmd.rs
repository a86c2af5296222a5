//! `footfall campaign`: walk N generated courses in the full stack and print how they ended
//! (`footfall_launch::campaign`), with a progress bar, a table and a plot
//! (`footfall_launch::campaign_figure`).

use std::path::PathBuf;

use anyhow::{bail, Result};
use footfall_launch::campaign::{self, CampaignReport, CampaignSpec, Rate, Walk};
use footfall_launch::campaign_figure::campaign_figure;
use footfall_model::ModelKind;

use crate::output::{check_plot_path, print_json, progress_bar, wrote_plot};

/// Walk many generated courses in the full stack and count what happened.
#[derive(Debug, clap::Args)]
#[command(
    long_about = "Generate N courses (seeds S .. S+N-1, as `footfall course` draws them within the model's \
                  envelope) and walk each in the full stack, as `footfall sim` does: footfall-sim, \
                  footfall-perception and footfall-planner as separate processes on zenoh, lockstep unless \
                  --realtime, --jobs walks at a time. Ends with a table: crossed / stood (the safe stop) / \
                  fell / out of steps / error, the success rate with its 95 % Wilson interval, obstacles \
                  passed by kind and size, plan times and deadline misses. Every walk that did not cross, \
                  or whose planner missed a deadline, keeps its course file, logs and MCAP recording in \
                  --out (every walk with --keep-all), for `footfall report FILE --terrain \
                  COURSE` and `footfall replay`.\n\n\
                  Examples:\n  \
                  footfall campaign --model cgw --courses 30\n  \
                  footfall campaign --model five-link --courses 10 --seed 100 --jobs 1 --plot five.png\n  \
                  footfall campaign --model cgw --courses 30 --realtime --json\n  \
                  footfall campaign --model cgw --courses 30 --odometry-error   # and again with --slam"
)]
pub struct CampaignArgs {
    /// Walking model (cgw or five-link).
    #[arg(long, value_enum)]
    pub model: crate::args::ModelArg,
    #[command(flatten)]
    pub five_link: crate::args::FiveLinkArgs,
    /// How many courses.
    #[arg(long, default_value_t = 10)]
    pub courses: u64,
    /// The first course's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run on the wall clock (the planner gets a deadline) instead of lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Walks at a time [default: the number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Plot the rate of obstacles passed by obstacle size (.svg or .png).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Where failed walks keep their run directories, and campaign.json [default: a new folder
    /// under the system temp dir].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Keep every walk's run directory in --out, the crossings too (by default only the walks
    /// that did not cross and those whose planner missed a deadline).
    #[arg(long)]
    pub keep_all: bool,
    /// Walk with a real robot's odometry errors (as `footfall sim --odometry-error`).
    #[arg(long)]
    pub odometry_error: bool,
    /// Perception places the scans with EKF SLAM's pose (as `footfall sim --slam`).
    #[arg(long)]
    pub slam: bool,
}

pub fn run(a: CampaignArgs) -> Result<()> {
    let model = ModelKind::from(a.model);
    if model == ModelKind::Nip {
        bail!("--model nip: the NIP has no controller to walk a course");
    }
    if let Some(p) = &a.plot {
        check_plot_path(p)?;
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let out = a.out.clone().unwrap_or_else(|| {
        footfall_launch::stack::temp_run_dir(&format!("footfall-campaign-{}", model.name()))
    });
    let spec = CampaignSpec {
        model,
        courses: a.courses,
        seed: a.seed,
        realtime: a.realtime,
        jobs,
        out,
        keep_all: a.keep_all,
        odometry_error: a.odometry_error,
        slam: a.slam,
        five_link: a.five_link.spec(),
    };
    let pb = progress_bar(a.courses);
    let report = campaign::run(&spec, campaign::walk_in_stack, |w, t| {
        let line = walk_line(w);
        if pb.is_hidden() {
            eprintln!("{line}");
        } else {
            pb.println(line);
        }
        pb.set_position(t.done);
        pb.set_message(format!(
            "crossed {}/{} ({:.0} %), fell {}",
            t.crossed,
            t.done,
            100.0 * t.crossed as f64 / t.done as f64,
            t.fell
        ));
    })?;
    pb.finish_and_clear();
    if let Some(p) = &a.plot {
        campaign_figure(&report).write(p)?;
        wrote_plot(p, a.json);
    }
    if a.json {
        print_json(&report)
    } else {
        print_table(&report);
        Ok(())
    }
}

fn walk_line(w: &Walk) -> String {
    format!(
        "  seed {:>4}  {:<12} {}",
        w.seed,
        w.outcome.name(),
        w.reason
    )
}

fn pct(r: &Rate) -> String {
    if r.trials == 0 {
        return "-".into();
    }
    format!(
        "{:>3}/{:<3} {:5.1} % [{:5.1}, {:5.1}]",
        r.successes,
        r.trials,
        100.0 * r.rate,
        100.0 * r.lo,
        100.0 * r.hi
    )
}

fn print_table(r: &CampaignReport) {
    let s = &r.spec;
    println!(
        "footfall campaign: {} courses of {} from seed {} ({}, {} jobs), {:.0} s",
        s.courses,
        s.model.name(),
        s.seed,
        if s.realtime { "real time" } else { "lockstep" },
        s.jobs,
        r.wall_time_s
    );
    let counts: Vec<String> = r
        .outcomes
        .iter()
        .map(|(o, n)| format!("{} {n}", o.name()))
        .collect();
    println!("  walks            {}", counts.join(", "));
    println!("  crossed          {}  (95 % Wilson)", pct(&r.success));
    println!(
        "  plan time        p50 {:.1} ms (median of walks), p99 {:.1} ms (worst walk)",
        r.plan_time_p50_s * 1e3,
        r.plan_time_p99_s * 1e3
    );
    println!("  deadline misses  {}", r.deadline_misses);
    println!("  continued_plan   {} steps", r.continued_plan_steps);
    println!(
        "  pose             map pose error {:.1} mm, odometry error {:.1} mm (median of the walks' worst{}); map height error {:.2} mm rms (median)",
        r.pose_error_max_median_m * 1e3,
        r.odometry_error_max_median_m * 1e3,
        if s.slam { ", EKF SLAM" } else { "" },
        r.map_rms_height_error_median_m * 1e3
    );
    if let Some(a) = &r.actuator_worst {
        println!(
            "  actuators        {} (measured against X5-4 hips, X8-3 knees): joint-ticks near the peak torque at most {:.1} % of a walk's; the walk longest at a limit, seed {}: {:.1} % of a joint's ticks; {} ticks above a peak; peak |torque| {} N m",
            a.walk.actuators.name(),
            a.near_peak_fraction_max * 100.0,
            a.seed,
            a.fraction_at_limit * 100.0,
            a.ticks_above_peak,
            a.peak_torque_nm
                .iter()
                .map(|t| format!("{t:.1}"))
                .collect::<Vec<_>>()
                .join(" / ")
        );
    }
    println!("  obstacles passed of those attempted, by kind and size:");
    for k in &r.by_kind {
        let (what, unit, f) = k.kind.size_display();
        println!(
            "    {:<10} {}   ({} not reached)",
            k.kind.name(),
            pct(&k.passed),
            k.not_reached
        );
        for b in &k.bins {
            println!(
                "      {what} {:>5.2}-{:<5.2} {unit:<3} {}",
                b.size[0] * f,
                b.size[1] * f,
                pct(&b.passed)
            );
        }
    }
    let kept: Vec<&Walk> = r.walks.iter().filter(|w| w.kept.is_some()).collect();
    if kept.len() > 30 {
        println!("  walks kept       {} in {}", kept.len(), s.out.display());
    } else if !kept.is_empty() {
        println!("  walks kept (course, logs and recording):");
        for w in kept {
            println!("{}", walk_line(w));
            if let Some(d) = &w.kept {
                println!("              {}", d.display());
            }
        }
    }
    println!(
        "  report           {}",
        s.out.join("campaign.json").display()
    );
}
