//! The campaign (issue 11): walk N generated courses in the full stack and count what happened.
//!
//! [`run`] draws courses `seed .. seed + N` with `footfall_model::course::generate`, writes each
//! as a terrain file, walks it with the `walk` function it is given (the all-in-sim launcher: the
//! sim, perception and planner as separate processes on zenoh), `jobs` walks at a time, and
//! classifies each walk as crossed, stood (the safe stop), fell, out of steps or error. Every
//! walk that did not cross, or whose planner missed a deadline, keeps its run directory (course
//! file, node configs and logs, MCAP recording) under the output folder; another crossing's
//! directory is removed unless [`CampaignSpec::keep_all`].
//!
//! The statistics: the success rate with its 95 % Wilson score interval; per obstacle kind and
//! size bin, how many obstacles were passed out of those attempted (see [`attribute`]); plan
//! times and deadline misses.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

use anyhow::{Context, Result};
use footfall_bridge::sim_node::ContinuedStep;
use footfall_model::actuator::{ActuatorUse, FiveLinkSpec};
use footfall_model::course::{Course, Envelope, Obstacle, ObstacleKind};
use footfall_model::{ModelError, ModelKind};
use serde::Serialize;

use crate::stack::{self, SimRequest};

/// Size bins per obstacle kind: the envelope's size range cut in this many equal parts.
pub const SIZE_BINS: usize = 3;

/// z of the two-sided 95 % normal interval.
const Z95: f64 = 1.959_963_984_540_054;

/// What the campaign was asked to do.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignSpec {
    pub model: ModelKind,
    pub courses: u64,
    /// The first course's seed; course i has seed `seed + i` (also the sensor-noise seed).
    pub seed: u64,
    pub realtime: bool,
    pub jobs: usize,
    /// Where the kept walks' run directories go, and `campaign.json`.
    pub out: PathBuf,
    /// Keep every walk's run directory, the crossings too (by default a crossing is kept only
    /// when its planner missed a deadline).
    pub keep_all: bool,
    /// The simulated robot's odometry errs as a real robot's does (`footfall sim
    /// --odometry-error`).
    pub odometry_error: bool,
    /// Perception places the scans with EKF SLAM's pose (`footfall sim --slam`).
    pub slam: bool,
    /// The 5-link's actuators and inertias (`footfall sim --actuators`, `--inertia`).
    pub five_link: FiveLinkSpec,
}

/// One walk for the launcher: the course file to walk, for how many steps, where its run
/// directory and recording go.
#[derive(Debug, Clone)]
pub struct WalkSpec {
    pub model: ModelKind,
    pub course_file: PathBuf,
    pub seed: u64,
    pub steps: u64,
    pub realtime: bool,
    pub odometry_error: bool,
    pub slam: bool,
    pub five_link: FiveLinkSpec,
    pub run_dir: PathBuf,
    pub record: PathBuf,
}

/// What the campaign needs to know of a walk in the stack (from the launcher's report and the
/// sim's summary).
#[derive(Debug, Clone, Default, Serialize)]
pub struct WalkReport {
    /// The sim's ending: reached_end, steps_done, stood, fell, interrupted.
    pub ending: String,
    pub falls: u64,
    pub fall_reason: Option<String>,
    /// The stance foot's x at each touchdown.
    pub footholds: Vec<f64>,
    /// Where each touchdown's controls came from: plan, continued_plan, nominal, capture_step.
    pub step_sources: Vec<String>,
    /// Why each `continued_plan` step had no new plan (the sim summary's).
    pub continued_plan_reasons: Vec<ContinuedStep>,
    /// Why the controller took its capture step, if it did.
    pub stop_reason: Option<String>,
    pub plans: usize,
    pub plans_invalid: u64,
    pub plans_rejected: u64,
    pub plan_waits_timed_out: u64,
    pub plan_time_p50_s: f64,
    pub plan_time_p99_s: f64,
    pub deadline_misses: u64,
    pub wall_time_s: f64,
    /// The sim's map pose error (perception's pose against the truth) and map height error, m.
    pub pose_error_max_m: f64,
    pub map_rms_height_error_m: f64,
    pub odometry_error_max_m: f64,
    /// The 5-link's joints against the thesis robot's modules (`None` for the CGW).
    pub actuator: Option<ActuatorUse>,
}

/// How a walk ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Reached the course's end.
    Crossed,
    /// The safe stop: the walker stands (not crossed, not a fall).
    Stood,
    Fell,
    /// The step budget ran out before the end.
    OutOfSteps,
    /// The stack did not run (a node failed, no summary).
    Error,
}

impl Outcome {
    pub const ALL: [Outcome; 5] = [
        Outcome::Crossed,
        Outcome::Stood,
        Outcome::Fell,
        Outcome::OutOfSteps,
        Outcome::Error,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Crossed => "crossed",
            Outcome::Stood => "stood",
            Outcome::Fell => "fell",
            Outcome::OutOfSteps => "out_of_steps",
            Outcome::Error => "error",
        }
    }
}

/// What became of one obstacle in one walk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Fate {
    /// A stance foot landed beyond it (a cost bump: and none inside its ±2σ band).
    Passed,
    /// The walk ended at it (a cost bump: a foothold inside its ±2σ band).
    Failed,
    /// The walk never got to it.
    NotReached,
}

/// One walk of the campaign.
#[derive(Debug, Clone, Serialize)]
pub struct Walk {
    pub seed: u64,
    pub outcome: Outcome,
    /// Why it ended so, in words (the fall, the safe stop's step sources, the error).
    pub reason: String,
    /// The last stance foot's x, m.
    pub final_x_m: f64,
    pub end_x_m: f64,
    pub obstacles: Vec<(Obstacle, Fate)>,
    /// The stack's report; `None` when the walk was an error.
    pub report: Option<WalkReport>,
    /// The run directory kept (every walk that did not cross).
    pub kept: Option<PathBuf>,
}

/// A success rate with its 95 % Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rate {
    pub successes: u64,
    pub trials: u64,
    pub rate: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Rate {
    /// The Wilson score interval: centre (p + z²/2n) / (1 + z²/n), half-width
    /// z √(p(1-p)/n + z²/4n²) / (1 + z²/n). With no trials the rate is NaN and the interval
    /// [0, 1].
    ///
    /// ```
    /// use footfall_launch::campaign::Rate;
    /// let r = Rate::wilson(19, 20);
    /// assert!((r.lo - 0.764).abs() < 1e-3 && (r.hi - 0.991).abs() < 1e-3);
    /// ```
    pub fn wilson(successes: u64, trials: u64) -> Rate {
        if trials == 0 {
            return Rate {
                successes,
                trials,
                rate: f64::NAN,
                lo: 0.0,
                hi: 1.0,
            };
        }
        let n = trials as f64;
        let p = successes as f64 / n;
        let z2 = Z95 * Z95;
        let d = 1.0 + z2 / n;
        let centre = (p + z2 / (2.0 * n)) / d;
        let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / d;
        Rate {
            successes,
            trials,
            rate: p,
            // exact at the ends, where rounding would leave 1 - 1e-16
            lo: if successes == 0 {
                0.0
            } else {
                (centre - half).max(0.0)
            },
            hi: if successes >= trials {
                1.0
            } else {
                (centre + half).min(1.0)
            },
        }
    }
}

/// One size bin of one obstacle kind.
#[derive(Debug, Clone, Serialize)]
pub struct Bin {
    /// Size range `[lo, hi]` of the bin, in the obstacle's stored unit (m, rad, cost).
    pub size: [f64; 2],
    pub passed: Rate,
}

/// One obstacle kind over the campaign.
#[derive(Debug, Clone, Serialize)]
pub struct KindStats {
    pub kind: ObstacleKind,
    /// Passed out of attempted (passed + failed).
    pub passed: Rate,
    pub not_reached: u64,
    pub bins: Vec<Bin>,
}

/// The campaign's result.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignReport {
    pub spec: CampaignSpec,
    pub envelope: Envelope,
    /// Walks per outcome, in [`Outcome::ALL`] order.
    pub outcomes: Vec<(Outcome, u64)>,
    /// Crossed out of all walks.
    pub success: Rate,
    pub by_kind: Vec<KindStats>,
    /// The median of the walks' median plan times, s.
    pub plan_time_p50_s: f64,
    /// The largest of the walks' 99th-percentile plan times, s.
    pub plan_time_p99_s: f64,
    pub deadline_misses: u64,
    /// Steps run on a previous plan (`continued_plan`), over all walks.
    pub continued_plan_steps: u64,
    /// Medians over the walks of each walk's worst map pose error and odometry error and of
    /// its map height error (the sim's summary), m.
    pub pose_error_max_median_m: f64,
    pub odometry_error_max_median_m: f64,
    pub map_rms_height_error_median_m: f64,
    /// The 5-link's joints in the walk that spent the largest fraction of its ticks at a joint's
    /// limit (`None` for the CGW): its seed and its figures.
    pub actuator_worst: Option<WorstActuatorUse>,
    pub wall_time_s: f64,
    pub walks: Vec<Walk>,
}

/// The walk of a campaign that drove its joints hardest.
#[derive(Debug, Clone, Serialize)]
pub struct WorstActuatorUse {
    pub seed: u64,
    /// The largest fraction of ticks at a limit over the campaign's walks and their joints.
    pub fraction_at_limit: f64,
    /// The largest commanded |torque| over the campaign's walks, N·m, per joint.
    pub peak_torque_nm: Vec<f64>,
    /// Ticks above a module's peak torque, over all walks.
    pub ticks_above_peak: u64,
    /// The largest fraction of a walk's joint-ticks at or within 2 % of the peak torque.
    pub near_peak_fraction_max: f64,
    pub walk: ActuatorUse,
}

/// The worst walk's actuator figures over `walks` (None when no walk has them).
fn worst_actuator_use(walks: &[Walk]) -> Option<WorstActuatorUse> {
    let with: Vec<(u64, &ActuatorUse)> = walks
        .iter()
        .filter_map(|w| Some((w.seed, w.report.as_ref()?.actuator.as_ref()?)))
        .collect();
    let (seed, worst) = with.iter().copied().max_by(|a, b| {
        a.1.worst_fraction_at_limit()
            .total_cmp(&b.1.worst_fraction_at_limit())
    })?;
    let joints = worst.joints.len();
    let peak_torque_nm = (0..joints)
        .map(|j| {
            with.iter()
                .map(|(_, u)| u.joints[j].peak_torque_nm)
                .fold(0.0, f64::max)
        })
        .collect();
    Some(WorstActuatorUse {
        seed,
        fraction_at_limit: worst.worst_fraction_at_limit(),
        peak_torque_nm,
        ticks_above_peak: with
            .iter()
            .flat_map(|(_, u)| u.joints.iter().map(|j| j.ticks_above_peak))
            .sum(),
        near_peak_fraction_max: with
            .iter()
            .map(|(_, u)| u.near_peak_fraction)
            .fold(0.0, f64::max),
        walk: worst.clone(),
    })
}

/// The running tally the progress callback sees.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tally {
    pub done: u64,
    pub crossed: u64,
    pub fell: u64,
}

/// Walk `spec.courses` generated courses with `walk`, `spec.jobs` at a time, calling `progress`
/// after each walk (in the order they finish); the walks in the report are in seed order.
pub fn run<W, P>(spec: &CampaignSpec, walk: W, mut progress: P) -> Result<CampaignReport>
where
    W: Fn(&WalkSpec) -> Result<WalkReport> + Sync,
    P: FnMut(&Walk, &Tally),
{
    let envelope =
        Envelope::for_model(spec.model).ok_or(ModelError::NoEnvelope(spec.model.name()))?;
    std::fs::create_dir_all(&spec.out)
        .with_context(|| format!("creating {}", spec.out.display()))?;
    // every course first: a bad seed fails before any walk
    let courses: Vec<Course> = (0..spec.courses)
        .map(|i| footfall_model::course::generate(spec.model, spec.seed + i))
        .collect::<Result<_, _>>()?;
    let start = std::time::Instant::now();
    let next = AtomicU64::new(0);
    let (tx, rx) = mpsc::channel::<Walk>();
    let mut walks: Vec<Walk> = Vec::new();
    let mut tally = Tally::default();
    std::thread::scope(|s| {
        for _ in 0..spec.jobs.max(1) {
            let tx = tx.clone();
            let (next, courses, walk) = (&next, &courses, &walk);
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed) as usize;
                let Some(course) = courses.get(i) else { break };
                if tx.send(walk_one(spec, course, walk)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for w in rx {
            tally.done += 1;
            tally.crossed += u64::from(w.outcome == Outcome::Crossed);
            tally.fell += u64::from(w.outcome == Outcome::Fell);
            progress(&w, &tally);
            walks.push(w);
        }
    });
    walks.sort_by_key(|w| w.seed);
    let report = summarize(spec, envelope, walks, start.elapsed().as_secs_f64());
    let json = spec.out.join("campaign.json");
    let text = serde_json::to_string_pretty(&report).unwrap_or_default();
    std::fs::write(&json, text).with_context(|| format!("writing {}", json.display()))?;
    Ok(report)
}

/// Walk one course in the full stack with [`stack::run`] (horizon 5, recorded), adding the
/// sim summary's plan counts to its report.
pub fn walk_in_stack(ws: &WalkSpec) -> Result<WalkReport> {
    let req = SimRequest {
        model: ws.model.name().to_string(),
        terrain: ws.course_file.clone(),
        steps: ws.steps,
        realtime: ws.realtime,
        seed: ws.seed,
        horizon: 5,
        run_dir: ws.run_dir.clone(),
        pushes: Vec::new(),
        peer: None,
        kill_planner_at: None,
        pause_planner_at: None,
        resume_planner_at: None,
        restart_planner_at: None,
        secure: false,
        odometry_error: ws.odometry_error,
        slam: ws.slam,
        record: Some(ws.record.clone()),
        view: None,
        five_link: ws.five_link,
    };
    let r = stack::run(&req, &mut |_| {})?;
    let summary = ws.run_dir.join("sim-summary.json");
    let text = std::fs::read_to_string(&summary)
        .with_context(|| format!("reading {}", summary.display()))?;
    let s: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("the sim summary {}", summary.display()))?;
    Ok(WalkReport {
        ending: r.ending,
        falls: r.falls,
        fall_reason: r.fall_reason,
        footholds: r.footholds,
        step_sources: r.step_sources,
        continued_plan_reasons: serde_json::from_value(s["continued_plan_reasons"].clone())
            .unwrap_or_default(),
        stop_reason: s["stop_reason"].as_str().map(str::to_string),
        plans: r.plans,
        plans_invalid: r.plans_invalid,
        plans_rejected: s["plans_rejected"].as_u64().unwrap_or(0),
        plan_waits_timed_out: s["plan_waits_timed_out"].as_u64().unwrap_or(0),
        plan_time_p50_s: r.plan_time_p50_s,
        plan_time_p99_s: r.plan_time_p99_s,
        deadline_misses: r.deadline_misses,
        wall_time_s: r.wall_time_s,
        pose_error_max_m: r.pose_error_max_m,
        map_rms_height_error_m: r.map_rms_height_error_m,
        odometry_error_max_m: r.odometry_error_max_m,
        actuator: r.actuator,
    })
}

/// Write the course, walk it, classify the walk, and keep or remove its run directory.
fn walk_one<W>(spec: &CampaignSpec, course: &Course, walk: &W) -> Walk
where
    W: Fn(&WalkSpec) -> Result<WalkReport>,
{
    let run_dir = spec
        .out
        .join(format!("{}-{}", spec.model.name(), course.seed));
    let _ = std::fs::remove_dir_all(&run_dir);
    let course_file = run_dir.join("course.toml");
    let ws = WalkSpec {
        model: spec.model,
        course_file: course_file.clone(),
        seed: course.seed,
        steps: course.steps,
        realtime: spec.realtime,
        odometry_error: spec.odometry_error,
        slam: spec.slam,
        five_link: spec.five_link,
        record: run_dir.join("walk.mcap"),
        run_dir: run_dir.clone(),
    };
    let result = std::fs::create_dir_all(&run_dir)
        .and_then(|()| std::fs::write(&course_file, &course.toml))
        .with_context(|| format!("writing {}", course_file.display()))
        .and_then(|()| walk(&ws));
    let mut w = classify(course, result);
    let missed = w.report.as_ref().is_some_and(|r| r.deadline_misses > 0);
    if w.outcome == Outcome::Crossed && !missed && !spec.keep_all {
        let _ = std::fs::remove_dir_all(&run_dir);
    } else {
        w.kept = Some(run_dir);
    }
    w
}

/// Classify a walk of `course` and say what became of each obstacle.
pub fn classify(course: &Course, result: Result<WalkReport>) -> Walk {
    let step = Envelope::for_model(course.model).map_or(0.5, |e| e.step_length_m);
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            return Walk {
                seed: course.seed,
                outcome: Outcome::Error,
                reason: format!("{e:#}"),
                final_x_m: f64::NAN,
                end_x_m: course.end_x_m,
                obstacles: course
                    .obstacles
                    .iter()
                    .map(|o| (*o, Fate::NotReached))
                    .collect(),
                report: None,
                kept: None,
            };
        }
    };
    let outcome = match report.ending.as_str() {
        _ if report.falls > 0 => Outcome::Fell,
        "reached_end" => Outcome::Crossed,
        "fell" => Outcome::Fell,
        "stood" => Outcome::Stood,
        "steps_done" => Outcome::OutOfSteps,
        _ => Outcome::Error,
    };
    let final_x = report.footholds.iter().copied().fold(0.0, f64::max);
    let obstacles = attribute(course, &report.footholds, outcome, step);
    let count = |src: &str| report.step_sources.iter().filter(|s| *s == src).count();
    let sources = format!(
        "{} plan, {} continued_plan, {} capture_step, {} nominal steps; {} plans rejected, {} \
         invalid, {} plan waits timed out",
        count("plan"),
        count("continued_plan"),
        count("capture_step"),
        count("nominal"),
        report.plans_rejected,
        report.plans_invalid,
        report.plan_waits_timed_out
    );
    let at = obstacles
        .iter()
        .find(|(o, f)| *f == Fate::Failed && o.kind.is_geometric())
        .map(|(o, _)| format!(" at the {} at {:.2} m", o.kind.name(), o.x0_m))
        .unwrap_or_default();
    let reason = match outcome {
        Outcome::Crossed => format!("reached the end at {final_x:.2} m"),
        Outcome::Fell => format!(
            "fell{at} ({}), last foothold {final_x:.2} m{}",
            report.fall_reason.as_deref().unwrap_or("no reason given"),
            last_continued(&report)
        ),
        Outcome::Stood => format!(
            "stood{at}, last foothold {final_x:.2} m; {sources}; stop: {}{}",
            report.stop_reason.as_deref().unwrap_or("no reason given"),
            last_continued(&report)
        ),
        Outcome::OutOfSteps => format!(
            "{} steps ran out at {final_x:.2} m of {:.2} m",
            report.footholds.len(),
            course.end_x_m
        ),
        Outcome::Error => format!("the sim ended `{}`", report.ending),
    };
    Walk {
        seed: course.seed,
        outcome,
        reason,
        final_x_m: final_x,
        end_x_m: course.end_x_m,
        obstacles,
        report: Some(report),
        kept: None,
    }
}

/// The last `continued_plan` step of a walk and its reason, shortened, for the walk's line.
fn last_continued(report: &WalkReport) -> String {
    match report.continued_plan_reasons.last() {
        Some(c) => {
            let mut why: String = c.reason.chars().take(240).collect();
            if why.len() < c.reason.len() {
                why.push('…');
            }
            format!(
                "; {} continued_plan steps, the last (touchdown {}): {why}",
                report.continued_plan_reasons.len(),
                c.step
            )
        }
        None => String::new(),
    }
}

/// What became of each obstacle of a walk that ended with `outcome` after `footholds`.
///
/// With the last foothold at x: a geometric obstacle is passed when it ends before x; when the
/// walk did not cross, one obstacle is blamed: after a fall the one whose extent ± one nominal
/// step holds x, else the next one ahead; after a safe stop (or the steps running out) the next
/// one ahead if it is within the camera's range (3.5 m), else none (a stop on open ground). A
/// cost bump the walker went past is passed if no foothold is inside its ±2σ band.
pub fn attribute(
    course: &Course,
    footholds: &[f64],
    outcome: Outcome,
    step: f64,
) -> Vec<(Obstacle, Fate)> {
    let x = footholds.iter().copied().fold(0.0, f64::max);
    let geo = course.obstacles.iter().filter(|o| o.kind.is_geometric());
    let blamed: Option<usize> = match outcome {
        Outcome::Crossed | Outcome::Error => None,
        Outcome::Fell => geo
            .clone()
            .position(|o| o.x0_m - step <= x && x <= o.x1_m + step)
            .or_else(|| geo.clone().position(|o| o.x1_m >= x)),
        Outcome::Stood | Outcome::OutOfSteps => geo
            .clone()
            .position(|o| o.x1_m >= x)
            .filter(|&i| geo.clone().nth(i).is_some_and(|o| o.x0_m - x < 3.5)),
    };
    let mut k = 0;
    course
        .obstacles
        .iter()
        .map(|o| {
            let fate = if o.kind.is_geometric() {
                let i = k;
                k += 1;
                if outcome == Outcome::Crossed {
                    Fate::Passed
                } else if Some(i) == blamed {
                    Fate::Failed
                } else if o.x1_m < x {
                    Fate::Passed
                } else {
                    Fate::NotReached
                }
            } else if footholds.iter().any(|f| (o.x0_m..=o.x1_m).contains(f)) {
                Fate::Failed
            } else if o.x1_m < x {
                Fate::Passed
            } else {
                Fate::NotReached
            };
            (*o, fate)
        })
        .collect()
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The campaign's statistics from its walks.
pub fn summarize(
    spec: &CampaignSpec,
    envelope: Envelope,
    walks: Vec<Walk>,
    wall_time_s: f64,
) -> CampaignReport {
    let outcomes: Vec<(Outcome, u64)> = Outcome::ALL
        .iter()
        .map(|&o| (o, walks.iter().filter(|w| w.outcome == o).count() as u64))
        .collect();
    let crossed = outcomes[0].1;
    let by_kind = envelope
        .kinds
        .iter()
        .map(|r| {
            let fates: Vec<(Obstacle, Fate)> = walks
                .iter()
                .flat_map(|w| w.obstacles.iter().copied())
                .filter(|(o, _)| o.kind == r.kind)
                .collect();
            let rate = |sel: &dyn Fn(&Obstacle) -> bool| {
                let att: Vec<Fate> = fates
                    .iter()
                    .filter(|(o, f)| sel(o) && *f != Fate::NotReached)
                    .map(|(_, f)| *f)
                    .collect();
                let passed = att.iter().filter(|f| **f == Fate::Passed).count() as u64;
                Rate::wilson(passed, att.len() as u64)
            };
            let width = (r.size[1] - r.size[0]) / SIZE_BINS as f64;
            let bins = (0..SIZE_BINS)
                .map(|b| {
                    let lo = r.size[0] + width * b as f64;
                    let hi = if b + 1 == SIZE_BINS {
                        r.size[1]
                    } else {
                        lo + width
                    };
                    let last = b + 1 == SIZE_BINS;
                    Bin {
                        size: [lo, hi],
                        passed: rate(&|o| o.size >= lo && (o.size < hi || last)),
                    }
                })
                .collect();
            KindStats {
                kind: r.kind,
                passed: rate(&|_| true),
                not_reached: fates.iter().filter(|(_, f)| *f == Fate::NotReached).count() as u64,
                bins,
            }
        })
        .collect();
    let reports: Vec<&WalkReport> = walks.iter().filter_map(|w| w.report.as_ref()).collect();
    let mut p50: Vec<f64> = reports
        .iter()
        .filter(|r| r.plans > 0)
        .map(|r| r.plan_time_p50_s)
        .collect();
    CampaignReport {
        spec: spec.clone(),
        envelope,
        success: Rate::wilson(crossed, walks.len() as u64),
        outcomes,
        by_kind,
        plan_time_p50_s: median(&mut p50),
        plan_time_p99_s: reports
            .iter()
            .filter(|r| r.plans > 0)
            .map(|r| r.plan_time_p99_s)
            .fold(f64::NAN, f64::max),
        deadline_misses: reports.iter().map(|r| r.deadline_misses).sum(),
        continued_plan_steps: reports
            .iter()
            .map(|r| {
                r.step_sources
                    .iter()
                    .filter(|s| *s == "continued_plan")
                    .count() as u64
            })
            .sum(),
        pose_error_max_median_m: median(
            &mut reports
                .iter()
                .map(|r| r.pose_error_max_m)
                .collect::<Vec<_>>(),
        ),
        odometry_error_max_median_m: median(
            &mut reports
                .iter()
                .map(|r| r.odometry_error_max_m)
                .collect::<Vec<_>>(),
        ),
        map_rms_height_error_median_m: median(
            &mut reports
                .iter()
                .map(|r| r.map_rms_height_error_m)
                .collect::<Vec<_>>(),
        ),
        actuator_worst: worst_actuator_use(&walks),
        wall_time_s,
        walks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_the_textbook_values() {
        let r = Rate::wilson(19, 20);
        assert!(
            (r.lo - 0.7639).abs() < 1e-3 && (r.hi - 0.9911).abs() < 1e-3,
            "{r:?}"
        );
        let r = Rate::wilson(0, 10);
        assert_eq!(r.lo, 0.0);
        assert!((r.hi - 0.2775).abs() < 1e-3, "{r:?}");
        let r = Rate::wilson(30, 30);
        assert_eq!(r.hi, 1.0);
        assert!((r.lo - 0.8865).abs() < 1e-3, "{r:?}");
    }

    #[test]
    fn crossings_keep_their_run_directory_only_with_a_deadline_miss_or_keep_all() {
        let dir =
            std::env::temp_dir().join(format!("footfall-campaign-keep-{}", std::process::id()));
        // seed 1 crosses cleanly, seed 2 crosses with a deadline miss, seed 3 stands
        let walk = |w: &WalkSpec| -> Result<WalkReport> {
            std::fs::write(w.run_dir.join("planner.log"), "a log")?;
            let crossed = w.seed != 3;
            Ok(WalkReport {
                ending: if crossed { "reached_end" } else { "stood" }.into(),
                footholds: if crossed { vec![0.0, 1e3] } else { vec![0.0] },
                deadline_misses: u64::from(w.seed == 2),
                ..Default::default()
            })
        };
        for keep_all in [false, true] {
            let spec = CampaignSpec {
                model: ModelKind::Cgw,
                courses: 3,
                seed: 1,
                realtime: true,
                jobs: 1,
                out: dir.join(keep_all.to_string()),
                keep_all,
                odometry_error: false,
                slam: false,
                five_link: Default::default(),
            };
            let r = run(&spec, walk, |_, _| {}).unwrap();
            for w in &r.walks {
                let run_dir = spec.out.join(format!("cgw-{}", w.seed));
                let want = keep_all || w.seed != 1;
                assert_eq!(
                    w.kept.is_some(),
                    want,
                    "keep_all {keep_all}, seed {}",
                    w.seed
                );
                assert_eq!(
                    run_dir.join("planner.log").exists(),
                    want,
                    "{}",
                    run_dir.display()
                );
            }
            assert_eq!(r.deadline_misses, 1);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_fall_is_blamed_on_the_obstacle_it_happened_at() {
        let c = footfall_model::course::generate(ModelKind::FiveLink, 3).unwrap();
        let geo: Vec<Obstacle> = c
            .obstacles
            .iter()
            .filter(|o| o.kind.is_geometric())
            .copied()
            .collect();
        let x = geo[1].x1_m + 0.1;
        let fates = attribute(&c, &[1.0, 2.0, x], Outcome::Fell, 0.36);
        assert_eq!(fates[0].1, Fate::Passed);
        assert_eq!(fates[1].1, Fate::Failed);
        assert!(fates[2..].iter().all(|(_, f)| *f == Fate::NotReached));
        // a safe stop far before the first obstacle blames none
        let fates = attribute(&c, &[0.5], Outcome::Stood, 0.36);
        assert!(fates.iter().all(|(_, f)| *f == Fate::NotReached));
        let fates = attribute(&c, &[0.5], Outcome::Crossed, 0.36);
        assert!(fates.iter().all(|(_, f)| *f == Fate::Passed));
    }
}
