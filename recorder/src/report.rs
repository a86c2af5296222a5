//! The figures of a walk from its recording: the walk itself (the robot at every touchdown over
//! the terrain, [`crate::walk`]), terrain truth vs map, energy per step (with the curve of
//! capture, as an energy, at the touchdowns the energy method placed), position error per step
//! (executed minus planned foothold, the thesis' Fig 7.10), planning time per step with deadline
//! misses; and a text summary.
//!
//! Alignment of a step's plan with its execution: touchdown n is `robot/impact` with
//! `step = n`, its executed foothold x[0] + x[1] (section state, DESIGN.md). Its planned
//! foothold is `footholds[n - first_step]` of the newest `plan` received before that impact
//! that covers step n. Truth and estimate energies at touchdown n are the newest `sim/truth` and
//! `robot/state` samples stamped no later than the impact (pre-impact). Its curve of capture is
//! that plan's `capture_energy[n - first_step]` where its `placement` says the energy method
//! placed the touchdown.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use footfall_model::terrain::{Ground, Terrain};
use footfall_msgs::{
    decode, Impact, Message, NodeConfig, PlanMsg, PlannerStatus, RobotState, SimTruth, TerrainMap,
    Topic,
};

use crate::walk::{poses, walk_figure, walk_frames, PoseSource, TouchdownPose, WalkInputs};
use crate::{io_err, read_recording, RecorderError, Recording};
use footfall_plot::{self as plot, Axis, Color, Mark, Panel, Series};

/// What to report on.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    pub file: PathBuf,
    pub out_dir: PathBuf,
    /// The true terrain (TOML), for the terrain plot, the walk and the map error; `None` takes
    /// the terrain file the recorded sim configuration names, if it can be read.
    pub terrain: Option<PathBuf>,
    /// The robot whose keys to use; `None` takes the one with the most messages.
    pub robot: Option<String>,
    /// Also write `walk.gif`, the walk animated ([`crate::walk`]).
    pub animate: bool,
}

impl ReportOptions {
    pub fn new(file: impl Into<PathBuf>, out_dir: impl Into<PathBuf>) -> ReportOptions {
        ReportOptions {
            file: file.into(),
            out_dir: out_dir.into(),
            terrain: None,
            robot: None,
            animate: false,
        }
    }
}

/// One touchdown.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct StepRow {
    pub step: u64,
    pub executed_foothold: f64,
    pub planned_foothold: Option<f64>,
    /// executed - planned, m.
    pub error: Option<f64>,
    pub energy_truth: Option<f64>,
    pub energy_estimate: Option<f64>,
    pub energy_planned: Option<f64>,
    /// The curve of capture at the touchdown as an energy, J, from the step's plan where the
    /// energy method placed the touchdown ([`PlanMsg::capture_energy_used`]): the least
    /// pre-impact energy that still carries the walker over its new foot. `energy_planned`
    /// above it: the plan is left of the curve of capture.
    pub energy_capture: Option<f64>,
    /// How the step's plan says the touchdown was placed ([`PlanMsg::placement`]'s code);
    /// `None` without a plan or in a plan recorded without it.
    pub placement: Option<u8>,
}

/// What the report found, and the files it wrote.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ReportSummary {
    pub files: Vec<PathBuf>,
    pub robot: String,
    pub steps: Vec<StepRow>,
    pub plans: u64,
    pub deadline_misses: u64,
    pub mean_solve_time_s: Option<f64>,
    pub max_solve_time_s: Option<f64>,
    pub mean_abs_error: Option<f64>,
    pub max_abs_error: Option<f64>,
    /// RMS of mapped minus true height over the map's ground cells, m (with `terrain`).
    pub map_rms_error: Option<f64>,
    /// The true terrain used, and where it came from (`--terrain` or the recorded sim config).
    pub terrain: Option<String>,
    /// What the energy panel says of the curve of capture (its title's note).
    pub capture_note: String,
    /// The robot as `walk.svg` draws it at every touchdown.
    pub poses: Vec<TouchdownPose>,
    /// Why touchdowns are missing from the walk, if any are.
    pub pose_notes: Vec<String>,
    /// With `animate`: what `walk.gif` holds, or why it was not written.
    pub animation: Option<String>,
    /// Messages that did not decode (skipped).
    pub undecodable: u64,
    /// The summary.txt text.
    pub text: String,
}

/// A robot's messages in a recording, by topic, in receive order (with their log time where
/// the report aligns by it).
#[derive(Default)]
pub(crate) struct Walk {
    pub maps: Vec<(u64, TerrainMap)>,
    pub impacts: Vec<(u64, Impact)>,
    pub plans: Vec<(u64, PlanMsg)>,
    pub statuses: Vec<PlannerStatus>,
    pub truths: Vec<(u64, SimTruth)>,
    pub states: Vec<(u64, RobotState)>,
    pub configs: Vec<NodeConfig>,
    pub undecodable: u64,
}

fn pick_robot(rec: &Recording) -> Option<String> {
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for c in rec.channels.values() {
        if Topic::from_key(&c.topic).is_some() {
            if let Some(robot) = c.topic.split('/').nth(1) {
                *counts.entry(robot.to_owned()).or_default() += c.messages;
            }
        }
    }
    counts.into_iter().max_by_key(|(_, n)| *n).map(|(r, _)| r)
}

pub(crate) fn gather(rec: &Recording, robot: &str) -> Walk {
    let mut w = Walk::default();
    fn push<M: Message>(out: &mut Vec<M>, bytes: &[u8], bad: &mut u64) {
        match decode::<M>(bytes) {
            Ok(m) => out.push(m),
            Err(_) => *bad += 1,
        }
    }
    // a plan an earlier footfall recorded decodes upgraded, without a curve of capture
    fn logged<M: Message>(
        out: &mut Vec<(u64, M)>,
        rec: &Recording,
        m: &crate::RecordedMessage,
        bad: &mut u64,
    ) {
        match decode::<M>(&rec.payload(m)) {
            Ok(d) => out.push((m.log_time, d)),
            Err(_) => *bad += 1,
        }
    }
    for m in &rec.messages {
        let Some(t) = Topic::from_key(&m.topic) else {
            continue;
        };
        if t.key(robot) != *m.topic {
            continue;
        }
        let bad = &mut w.undecodable;
        match t {
            Topic::Map => logged(&mut w.maps, rec, m, bad),
            Topic::Impact => logged(&mut w.impacts, rec, m, bad),
            Topic::Plan => logged(&mut w.plans, rec, m, bad),
            Topic::PlannerStatus => push(&mut w.statuses, &m.data, bad),
            Topic::Truth => logged(&mut w.truths, rec, m, bad),
            Topic::State => logged(&mut w.states, rec, m, bad),
            Topic::Config => push(&mut w.configs, &m.data, bad),
            _ => {}
        }
    }
    w
}

fn steps(w: &Walk) -> Vec<StepRow> {
    let mut rows = Vec::new();
    for (t_impact, imp) in &w.impacts {
        if imp.x.len() < 2 {
            continue;
        }
        let n = imp.step;
        let plan = w
            .plans
            .iter()
            .rev()
            .filter(|(t, _)| t <= t_impact)
            .map(|(_, p)| p)
            .find(|p| n >= p.first_step && n - p.first_step < p.footholds.len() as u64);
        let i = plan.map(|p| (n - p.first_step) as usize);
        let stamp = imp.header.stamp_ns;
        let executed = imp.x[0] + imp.x[1];
        let planned = plan.zip(i).map(|(p, i)| p.footholds[i]);
        rows.push(StepRow {
            step: n,
            executed_foothold: executed,
            planned_foothold: planned,
            error: planned.map(|p| executed - p),
            // the last samples before the impact: one stamped at the impact's own tick is
            // already post-impact (the 5-link's lost 2 J in it)
            energy_truth: w
                .truths
                .iter()
                .rev()
                .find(|(_, s)| s.header.stamp_ns < stamp)
                .map(|(_, s)| s.energy_j),
            energy_estimate: w
                .states
                .iter()
                .rev()
                .find(|(_, s)| s.header.stamp_ns < stamp)
                .map(|(_, s)| s.energy_j),
            energy_planned: plan.zip(i).and_then(|(p, i)| p.energy.get(i).copied()),
            energy_capture: plan.zip(i).and_then(|(p, i)| p.capture_energy_used(i)),
            placement: plan.zip(i).and_then(|(p, i)| p.placement.get(i).copied()),
        });
    }
    rows
}

/// The true terrain over [x0, x1] as line series, one per stretch between gaps, the first
/// named `name`.
pub(crate) fn terrain_lines(
    name: &str,
    t: &Terrain,
    (x0, x1): (f64, f64),
    colour: plot::RGBAColor,
    size: u32,
) -> Vec<Series> {
    let runs = t.outline(x0, x1).into_iter().enumerate();
    runs.map(|(k, run)| {
        let name = if k == 0 { name } else { "" };
        Series::new(name, run, Mark::Line, colour).size(size)
    })
    .collect()
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn max(v: &[f64]) -> Option<f64> {
    v.iter().copied().reduce(f64::max)
}

/// The true terrain: the file `opts.terrain` names, else the one the recorded sim configuration
/// names when it can be read (a recording made elsewhere may name a file not here: then none).
fn true_terrain(
    opts: &ReportOptions,
    w: &Walk,
) -> Result<Option<(Terrain, String)>, RecorderError> {
    let read = |p: &Path| -> Result<Terrain, RecorderError> {
        let text = std::fs::read_to_string(p).map_err(io_err(p))?;
        Terrain::from_toml_str(&text).map_err(|source| RecorderError::Terrain {
            path: p.to_owned(),
            source,
        })
    };
    if let Some(p) = &opts.terrain {
        return Ok(Some((read(p)?, format!("{} (--terrain)", p.display()))));
    }
    let recorded = w.configs.iter().rev().find_map(|c| {
        let v: serde_json::Value = serde_json::from_str(&c.json).ok()?;
        (c.node == "sim").then_some(())?;
        Some(PathBuf::from(v.get("terrain")?.as_str()?))
    });
    Ok(recorded.and_then(|p| {
        let t = read(&p).ok()?;
        Some((t, format!("{} (the recorded sim config)", p.display())))
    }))
}

/// Write the figures (`walk`, `terrain`, `energy`, `position_error`, `planning_time`, each as
/// .svg and .png) and `summary.txt` into `out_dir`.
///
/// A recording without the topics a figure needs still gets the figure, empty or in part with
/// a note saying what is missing; a recording with no messages, or with a schema footfall does
/// not know, is an error.
pub fn report(opts: &ReportOptions) -> Result<ReportSummary, RecorderError> {
    let rec = read_recording(&opts.file)?;
    rec.check_schemas(|_| true)?;
    if rec.messages.is_empty() {
        return Err(RecorderError::NoMessages {
            path: opts.file.clone(),
            detail: rec.truncation.clone().unwrap_or_default(),
        });
    }
    let robot = match &opts.robot {
        Some(r) => r.clone(),
        None => pick_robot(&rec).ok_or_else(|| RecorderError::NoMessages {
            path: opts.file.clone(),
            detail: "none on a footfall topic".into(),
        })?,
    };
    std::fs::create_dir_all(&opts.out_dir).map_err(io_err(&opts.out_dir))?;
    let w = gather(&rec, &robot);
    let truth = true_terrain(opts, &w)?;
    let terrain = truth.as_ref().map(|t| &t.0);
    let rows = steps(&w);
    let poses = poses(&w);
    let mut files = Vec::new();
    let out = |name: &str| opts.out_dir.join(name);

    // terrain
    let mut series = Vec::new();
    let map = w.maps.last().map(|(_, m)| m);
    let mut map_rms = None;
    if let Some(m) = map {
        let cells: Vec<(f64, f64)> = m
            .heights
            .iter()
            .enumerate()
            .filter(|(i, _)| m.flags.get(*i).copied().unwrap_or(0) == 1)
            .map(|(i, h)| (m.x0 + i as f64 * m.dx, *h))
            .collect();
        // the mapped profile carries the prior far beyond what was seen: show the perceived
        // extent and a metre around it
        let (x0, x1) = (m.extent_min - 1.0, m.extent_max + 1.0);
        if let Some(t) = terrain {
            series.extend(terrain_lines(
                "true terrain",
                t,
                (x0, x1),
                plot::GREY.to_rgba(),
                2,
            ));
            let errs: Vec<f64> = cells
                .iter()
                .filter(|(x, _)| matches!(t.ground(*x), Ground::Solid { .. }))
                .map(|(x, h)| (h - t.height(*x)).powi(2))
                .collect();
            map_rms = mean(&errs).map(f64::sqrt);
        }
        series.push(Series::new(
            "mapped profile",
            clip_polyline(&m.profile_x, &m.profile_z, x0, x1),
            Mark::Line,
            plot::BLUE,
        ));
        series.push(Series::new("mapped cells", cells, Mark::Dots, plot::ORANGE));
    } else if let Some(t) = terrain {
        series.extend(terrain_lines(
            "true terrain",
            t,
            t.x_range(),
            plot::GREY.to_rgba(),
            2,
        ));
    }
    files.extend(draw(
        &Chart {
            title: format!(
                "Terrain: {} vs mapped (last terrain/map)",
                if terrain.is_some() {
                    "truth"
                } else {
                    "no truth given (--terrain)"
                }
            ),
            x_label: "x (m)".into(),
            y_label: "z (m)".into(),
            series,
            empty_note: "no terrain/map in the recording".into(),
        },
        &out("terrain"),
    )?);

    let capture_note = capture_note(&rows, &w.plans);
    let charts = [
        ("position_error", error_chart(&rows)),
        ("energy", energy_chart(&rows, &capture_note)),
        ("planning_time", planning_chart(&w.statuses)),
    ];
    for (name, c) in &charts {
        files.extend(draw(c, &out(name))?);
    }
    let [mut b, mut c, mut d] = charts.map(|(_, chart)| chart.panel());
    b.title = "(b) executed - planned foothold per step (Fig 7.10)".into();
    c.title = format!("(c) pre-impact energy per step; {capture_note}");
    d.title = "(d) planning time and deadline per step".into();
    let fig = walk_figure(WalkInputs {
        walk: &w,
        rows: &rows,
        poses: &poses,
        terrain,
        below: [b, c, d],
    });
    files.extend(fig.save(&out("walk")).map_err(plot_err)?);
    let animation = if opts.animate {
        Some(match walk_frames(&w, terrain) {
            Ok((frames, delay_ms)) => {
                let path = out("walk.gif");
                plot::Figure::gif(&path, &frames, delay_ms).map_err(plot_err)?;
                files.push(path);
                format!(
                    "walk.gif: {} frames, {delay_ms} ms of sim time apart",
                    frames.len()
                )
            }
            Err(why) => format!("walk.gif not written: {why}"),
        })
    } else {
        None
    };

    let errors: Vec<f64> = rows.iter().filter_map(|r| r.error.map(f64::abs)).collect();
    let solve_s: Vec<f64> = w.statuses.iter().map(|s| s.solve_time_s).collect();
    let mut s = ReportSummary {
        files,
        robot: robot.clone(),
        plans: w.plans.len() as u64,
        deadline_misses: w.statuses.iter().filter(|s| s.deadline_missed).count() as u64,
        mean_solve_time_s: mean(&solve_s),
        max_solve_time_s: max(&solve_s),
        mean_abs_error: mean(&errors),
        max_abs_error: max(&errors),
        map_rms_error: map_rms,
        capture_note,
        terrain: truth.as_ref().map(|t| t.1.clone()),
        poses: poses.poses,
        pose_notes: poses.notes,
        animation,
        undecodable: w.undecodable,
        steps: rows,
        text: String::new(),
    };
    s.text = summary_text(&rec, &w, &s);
    let path = out("summary.txt");
    std::fs::write(&path, &s.text).map_err(io_err(&path))?;
    s.files.push(path);
    Ok(s)
}

/// Points (step, value) of the rows that have the value.
fn per_step(rows: &[StepRow], f: impl Fn(&StepRow) -> Option<f64>) -> Vec<(f64, f64)> {
    rows.iter()
        .filter_map(|r| f(r).map(|v| (r.step as f64, v)))
        .collect()
}

/// Executed minus planned foothold per step, mm (the thesis' Fig 7.10).
fn error_chart(rows: &[StepRow]) -> Chart {
    let error = per_step(rows, |r| r.error.map(|e| e * 1e3));
    let zero = match (error.first(), error.last()) {
        (Some(a), Some(b)) => vec![(a.0, 0.0), (b.0, 0.0)],
        _ => vec![],
    };
    Chart {
        title: "Position error: executed - planned foothold (Fig 7.10)".into(),
        x_label: "step (touchdown)".into(),
        y_label: "executed - planned (mm)".into(),
        series: vec![
            Series::new("", zero, Mark::Thin, plot::GREY),
            Series::new("error", error, Mark::LineDots, plot::RED),
        ],
        empty_note: "no step with both a plan and an impact".into(),
    }
}

/// What the energy panel can say of the curve of capture: at how many steps the energy method
/// placed the touchdown (and the panel draws it), or why at none.
fn capture_note(rows: &[StepRow], plans: &[(u64, PlanMsg)]) -> String {
    let used = rows.iter().filter(|r| r.energy_capture.is_some()).count();
    if used > 0 {
        let steps = if used == 1 { "step" } else { "steps" };
        format!("curve of capture at the {used} {steps} the energy method placed")
    } else if plans.is_empty() {
        "no plan, no curve of capture".into()
    } else if plans.iter().all(|(_, p)| p.placement.is_empty()) {
        // a recording made before plans carried it (or plans sent without it)
        "the plans carry no curve of capture".into()
    } else {
        "no step placed by the energy method: no curve of capture".into()
    }
}

/// Pre-impact energy per step: truth, estimate and the plan's prediction, and where the energy
/// method placed the step the curve of capture (the least pre-impact energy that carries the
/// walker over its new foot) with a bar from it up to the planned energy: the plan's margin.
fn energy_chart(rows: &[StepRow], capture_note: &str) -> Chart {
    let margin: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| match (r.energy_capture, r.energy_planned) {
            (Some(c), Some(p)) if c.is_finite() && p.is_finite() => {
                Some([(r.step as f64, c), (r.step as f64, p)])
            }
            _ => None,
        })
        .flatten()
        .collect();
    Chart {
        title: format!("Pre-impact energy per step; {capture_note}"),
        x_label: "step (touchdown)".into(),
        y_label: "energy (J)".into(),
        series: vec![
            Series::new(
                "truth (sim/truth)",
                per_step(rows, |r| r.energy_truth),
                Mark::LineDots,
                plot::GREY,
            ),
            Series::new(
                "estimate (robot/state)",
                per_step(rows, |r| r.energy_estimate),
                Mark::LineDots,
                plot::GREEN,
            ),
            Series::new(
                "planned (plan)",
                per_step(rows, |r| r.energy_planned),
                Mark::LineDots,
                plot::BLUE,
            ),
            Series::new(
                "planned margin over it",
                margin,
                Mark::Segments,
                plot::RED.mix(0.3),
            )
            .size(6),
            Series::new(
                "curve of capture: least energy over the new foot",
                per_step(rows, |r| r.energy_capture),
                Mark::Crosses,
                plot::RED,
            ),
        ],
        empty_note: "no robot/impact in the recording".into(),
    }
}

/// Solve time per planning cycle against its deadline, the misses marked.
fn planning_chart(statuses: &[PlannerStatus]) -> Chart {
    let ms = |f: &dyn Fn(&PlannerStatus) -> Option<f64>| -> Vec<(f64, f64)> {
        statuses
            .iter()
            .filter_map(|s| f(s).map(|v| (s.step as f64, v * 1e3)))
            .collect()
    };
    Chart {
        title: "Planning time per step".into(),
        x_label: "step".into(),
        y_label: "solve time (ms)".into(),
        series: vec![
            Series::new(
                "solve time",
                ms(&|s| Some(s.solve_time_s)),
                Mark::LineDots,
                plot::BLUE,
            ),
            Series::new(
                "deadline",
                ms(&|s| (s.deadline_s > 0.0).then_some(s.deadline_s)),
                Mark::Thin,
                plot::GREY,
            ),
            Series::new(
                "deadline missed",
                ms(&|s| s.deadline_missed.then_some(s.solve_time_s)),
                Mark::Crosses,
                plot::RED,
            ),
        ],
        empty_note: "no planner/status in the recording".into(),
    }
}

fn summary_text(rec: &Recording, w: &Walk, s: &ReportSummary) -> String {
    let mut t = String::new();
    let opt = |v: Option<f64>, scale: f64, unit: &str| match v {
        Some(v) => format!("{:.4} {unit}", v * scale),
        None => "-".into(),
    };
    let _ = writeln!(t, "recording: {}", rec.describe());
    let _ = writeln!(t, "robot: {}", s.robot);
    let _ = writeln!(t, "messages per key:");
    for c in rec.channels.values() {
        let _ = writeln!(t, "  {:<36} {:>8}", c.topic, c.messages);
    }
    let fallen = w.truths.iter().any(|(_, x)| x.fallen);
    let _ = writeln!(
        t,
        "steps (impacts): {}, plans: {}, planner cycles: {}, fell: {}",
        s.steps.len(),
        s.plans,
        w.statuses.len(),
        if w.truths.is_empty() {
            "unknown (no sim/truth)".into()
        } else {
            fallen.to_string()
        }
    );
    let _ = writeln!(
        t,
        "position error |executed - planned foothold|: mean {}, max {} over {} steps",
        opt(s.mean_abs_error, 1e3, "mm"),
        opt(s.max_abs_error, 1e3, "mm"),
        s.steps.iter().filter(|r| r.error.is_some()).count()
    );
    let _ = writeln!(
        t,
        "planning time: mean {}, max {}; deadline misses: {}",
        opt(s.mean_solve_time_s, 1e3, "ms"),
        opt(s.max_solve_time_s, 1e3, "ms"),
        s.deadline_misses
    );
    let _ = writeln!(
        t,
        "map vs true terrain: RMS height error {}",
        opt(s.map_rms_error, 1e3, "mm")
    );
    let _ = writeln!(
        t,
        "true terrain: {}",
        s.terrain
            .as_deref()
            .unwrap_or("none (no --terrain, no readable terrain in the sim config)")
    );
    let truth = s
        .poses
        .iter()
        .filter(|p| p.source == PoseSource::Truth)
        .count();
    let _ = writeln!(
        t,
        "walk: the robot drawn at {} touchdowns ({} from sim/truth, {} from robot/state)",
        s.poses.len(),
        truth,
        s.poses.len() - truth
    );
    for n in &s.pose_notes {
        let _ = writeln!(t, "  {n}");
    }
    if let Some(a) = &s.animation {
        let _ = writeln!(t, "{a}");
    }
    if s.undecodable > 0 {
        let _ = writeln!(t, "undecodable messages skipped: {}", s.undecodable);
    }
    let _ = writeln!(
        t,
        "step  executed_x  planned_x  error_mm  E_truth  E_est  E_plan  E_capture  placed"
    );
    for r in &s.steps {
        let f = |v: Option<f64>, sc: f64| v.map(|v| format!("{:.3}", v * sc)).unwrap_or("-".into());
        let _ = writeln!(
            t,
            "{:>4}  {:>10.4}  {:>9}  {:>8}  {:>7}  {:>5}  {:>6}  {:>9}  {:>6}",
            r.step,
            r.executed_foothold,
            f(r.planned_foothold, 1.0),
            f(r.error, 1e3),
            f(r.energy_truth, 1.0),
            f(r.energy_estimate, 1.0),
            f(r.energy_planned, 1.0),
            f(r.energy_capture, 1.0),
            placement_name(r.placement)
        );
    }
    t
}

/// A [`PlanMsg::placement`] code as a word for the summary's table.
fn placement_name(p: Option<u8>) -> &'static str {
    match p {
        None => "-",
        Some(PlanMsg::PLACED_GAIT) => "gait",
        Some(PlanMsg::PLACED_ACCUMULATE) => "accum",
        Some(PlanMsg::PLACED_KEEP) => "keep",
        Some(PlanMsg::PLACED_SHED) => "shed",
        Some(_) => "?",
    }
}

/// The height of a polyline at x (on the first segment holding it), if x is on it.
pub(crate) fn profile_at(xs: &[f64], zs: &[f64], x: f64) -> Option<f64> {
    let i = xs.windows(2).position(|w| w[0] <= x && x <= w[1])?;
    let (a, b) = (xs[i], xs[i + 1]);
    let f = if b > a { (x - a) / (b - a) } else { 0.0 };
    Some(zs[i] + f * (zs[i + 1] - zs[i]))
}

/// The part of a polyline within [x0, x1], with its ends interpolated onto the bounds.
pub(crate) fn clip_polyline(xs: &[f64], zs: &[f64], x0: f64, x1: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    if let Some(z) = profile_at(xs, zs, x0) {
        out.push((x0, z));
    }
    out.extend(
        xs.iter()
            .zip(zs)
            .filter(|(x, _)| **x > x0 && **x < x1)
            .map(|(x, z)| (*x, *z)),
    );
    if let Some(z) = profile_at(xs, zs, x1) {
        out.push((x1, z));
    }
    out
}

/// One chart of the report: a title, axis labels, the series and what to say when there are
/// none.
struct Chart {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    empty_note: String,
}

impl Chart {
    /// The chart as a panel, with headroom above the data for the legend: a quarter of the
    /// data's range, a tenth per legend entry beyond two.
    fn panel(&self) -> Panel {
        let (lo, hi) = plot::range(
            self.series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1)),
            false,
        );
        let entries = self.series.iter().filter(|s| !s.name.is_empty()).count();
        let headroom = 0.25 + 0.1 * entries.saturating_sub(2) as f64;
        let mut panel = Panel::new(
            &self.title,
            Axis::new(&self.x_label),
            Axis::new(&self.y_label).range(lo, hi + headroom * (hi - lo)),
        );
        panel.series = self.series.clone();
        panel.empty_note = self.empty_note.clone();
        panel
    }
}

fn plot_err(e: plot::PlotError) -> RecorderError {
    RecorderError::Plot {
        path: e.path,
        reason: e.reason,
    }
}

/// Draw `c` to `<stem>.svg` and `<stem>.png`.
fn draw(c: &Chart, stem: &Path) -> Result<Vec<PathBuf>, RecorderError> {
    plot::Figure::single((960, 600), c.panel())
        .save(stem)
        .map_err(plot_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steps_energy_is_the_last_sample_before_its_impact() {
        // the sim publishes its state at the impact's own tick after the impact: that sample's
        // energy is post-impact (lower) and must not be the step's pre-impact energy
        let at = |ns: u64, e: f64| {
            let mut s = RobotState {
                energy_j: e,
                ..Default::default()
            };
            s.header.stamp_ns = ns;
            (ns, s)
        };
        let truth = |ns: u64, e: f64| {
            let mut s = SimTruth {
                energy_j: e,
                ..Default::default()
            };
            s.header.stamp_ns = ns;
            (ns, s)
        };
        let mut imp = Impact {
            step: 1,
            x: vec![0.2, 0.3, 0.0, 0.0],
            ..Default::default()
        };
        imp.header.stamp_ns = 20;
        let w = Walk {
            impacts: vec![(20, imp)],
            states: vec![at(0, 26.0), at(10, 26.5), at(20, 24.6), at(30, 24.7)],
            truths: vec![truth(10, 26.4), truth(20, 24.5)],
            ..Walk::default()
        };
        let rows = steps(&w);
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].energy_estimate, Some(26.5));
        assert_eq!(rows[0].energy_truth, Some(26.4));
        assert!((rows[0].executed_foothold - 0.5).abs() < 1e-15);
    }
}
