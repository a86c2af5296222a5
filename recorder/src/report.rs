//! The figures of a walk from its recording: terrain truth vs map, planned vs executed
//! footholds, energy per step, position error per step (the thesis' Fig 7.10), planning time
//! per step with deadline misses; and a text summary.
//!
//! Alignment of a step's plan with its execution: touchdown n is `robot/impact` with
//! `step = n`, its executed foothold x[0] + x[1] (section state, DESIGN.md). Its planned
//! foothold is `footholds[n - first_step]` of the newest `plan` received before that impact
//! that covers step n. Truth and estimate energies at touchdown n are the newest `sim/truth` and
//! `robot/state` samples stamped no later than the impact (pre-impact).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use footfall_model::terrain::{Ground, Terrain};
use footfall_msgs::{
    decode, Impact, Message, PlanMsg, PlannerStatus, RobotState, SimTruth, TerrainMap, Topic,
};

use crate::{io_err, read_recording, RecorderError, Recording};
use footfall_plot::{self as plot, Axis, Mark, Panel, Series};

/// What to report on.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    pub file: PathBuf,
    pub out_dir: PathBuf,
    /// The true terrain (TOML), for the terrain plot and the map error.
    pub terrain: Option<PathBuf>,
    /// The robot whose keys to use; `None` takes the one with the most messages.
    pub robot: Option<String>,
}

impl ReportOptions {
    pub fn new(file: impl Into<PathBuf>, out_dir: impl Into<PathBuf>) -> ReportOptions {
        ReportOptions {
            file: file.into(),
            out_dir: out_dir.into(),
            terrain: None,
            robot: None,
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
    /// Messages that did not decode (skipped).
    pub undecodable: u64,
    /// The summary.txt text.
    pub text: String,
}

#[derive(Default)]
struct Walk {
    maps: Vec<TerrainMap>,
    impacts: Vec<(u64, Impact)>,
    plans: Vec<(u64, PlanMsg)>,
    statuses: Vec<PlannerStatus>,
    truths: Vec<SimTruth>,
    states: Vec<RobotState>,
    undecodable: u64,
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

fn gather(rec: &Recording, robot: &str) -> Walk {
    let mut w = Walk::default();
    fn push<M: Message>(out: &mut Vec<M>, bytes: &[u8], bad: &mut u64) {
        match decode::<M>(bytes) {
            Ok(m) => out.push(m),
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
            Topic::Map => push(&mut w.maps, &m.data, bad),
            Topic::Impact => match decode::<Impact>(&m.data) {
                Ok(i) => w.impacts.push((m.log_time, i)),
                Err(_) => *bad += 1,
            },
            Topic::Plan => match decode::<PlanMsg>(&m.data) {
                Ok(p) => w.plans.push((m.log_time, p)),
                Err(_) => *bad += 1,
            },
            Topic::PlannerStatus => push(&mut w.statuses, &m.data, bad),
            Topic::Truth => push(&mut w.truths, &m.data, bad),
            Topic::State => push(&mut w.states, &m.data, bad),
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
            energy_truth: w
                .truths
                .iter()
                .rev()
                .find(|s| s.header.stamp_ns <= stamp)
                .map(|s| s.energy_j),
            energy_estimate: w
                .states
                .iter()
                .rev()
                .find(|s| s.header.stamp_ns <= stamp)
                .map(|s| s.energy_j),
            energy_planned: plan.zip(i).and_then(|(p, i)| p.energy.get(i).copied()),
        });
    }
    rows
}

fn true_profile(t: &Terrain, x0: f64, x1: f64) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = (0..=800)
        .map(|i| x0 + (x1 - x0) * i as f64 / 800.0)
        .collect();
    for k in t.kinks() {
        if k > x0 && k < x1 {
            xs.extend([k - 1e-9, k, k + 1e-9]);
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.into_iter()
        .filter_map(|x| match t.ground(x) {
            Ground::Solid { z, .. } => Some((x, z)),
            Ground::Gap { .. } => None,
        })
        .collect()
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn max(v: &[f64]) -> Option<f64> {
    v.iter().copied().reduce(f64::max)
}

/// Write the figures (`terrain`, `footholds`, `energy`, `position_error`, `planning_time`, each
/// as .svg and .png) and `summary.txt` into `out_dir`.
///
/// A recording without the topics a figure needs still gets the figure, empty with a note; a
/// recording with no messages, or with a schema footfall does not know, is an error.
pub fn report(opts: &ReportOptions) -> Result<ReportSummary, RecorderError> {
    let rec = read_recording(&opts.file)?;
    rec.check_schemas(|_| true)?;
    if rec.messages.is_empty() {
        return Err(RecorderError::NoMessages {
            path: opts.file.clone(),
            detail: rec.truncation.clone().unwrap_or_default(),
        });
    }
    let terrain = match &opts.terrain {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(io_err(p))?;
            Some(
                Terrain::from_toml_str(&text).map_err(|source| RecorderError::Terrain {
                    path: p.clone(),
                    source,
                })?,
            )
        }
        None => None,
    };
    let robot = match &opts.robot {
        Some(r) => r.clone(),
        None => pick_robot(&rec).ok_or_else(|| RecorderError::NoMessages {
            path: opts.file.clone(),
            detail: "none on a footfall topic".into(),
        })?,
    };
    std::fs::create_dir_all(&opts.out_dir).map_err(io_err(&opts.out_dir))?;
    let w = gather(&rec, &robot);
    let rows = steps(&w);
    let mut files = Vec::new();
    let out = |name: &str| opts.out_dir.join(name);

    // terrain
    let mut series = Vec::new();
    let map = w.maps.last();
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
        if let Some(t) = &terrain {
            series.push(Series::new(
                "true terrain",
                true_profile(t, x0, x1),
                Mark::Line,
                plot::GREY,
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
    } else if let Some(t) = &terrain {
        let (a, b) = t.x_range();
        series.push(Series::new(
            "true terrain",
            true_profile(t, a, b),
            Mark::Line,
            plot::GREY,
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

    // footholds
    let pts = |f: &dyn Fn(&StepRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| f(r).map(|v| (r.step as f64, v)))
            .collect()
    };
    files.extend(draw(
        &Chart {
            title: "Footholds: planned vs executed".into(),
            x_label: "step (touchdown)".into(),
            y_label: "foothold x (m)".into(),
            series: vec![
                Series::new(
                    "planned",
                    pts(&|r| r.planned_foothold),
                    Mark::LineDots,
                    plot::BLUE,
                ),
                Series::new(
                    "executed",
                    pts(&|r| Some(r.executed_foothold)),
                    Mark::LineDots,
                    plot::ORANGE,
                ),
            ],
            empty_note: "no robot/impact in the recording".into(),
        },
        &out("footholds"),
    )?);

    // energy
    files.extend(draw(
        &Chart {
            title: "Pre-impact energy per step".into(),
            x_label: "step (touchdown)".into(),
            y_label: "energy (J)".into(),
            series: vec![
                Series::new(
                    "truth (sim/truth)",
                    pts(&|r| r.energy_truth),
                    Mark::LineDots,
                    plot::GREY,
                ),
                Series::new(
                    "estimate (robot/state)",
                    pts(&|r| r.energy_estimate),
                    Mark::LineDots,
                    plot::GREEN,
                ),
                Series::new(
                    "planned (plan)",
                    pts(&|r| r.energy_planned),
                    Mark::LineDots,
                    plot::BLUE,
                ),
            ],
            empty_note: "no robot/impact in the recording".into(),
        },
        &out("energy"),
    )?);

    // position error, Fig 7.10
    files.extend(draw(
        &Chart {
            title: "Position error: executed - planned foothold (Fig 7.10)".into(),
            x_label: "step (touchdown)".into(),
            y_label: "error (m)".into(),
            series: vec![Series::new(
                "error",
                pts(&|r| r.error),
                Mark::LineDots,
                plot::RED,
            )],
            empty_note: "no step with both a plan and an impact".into(),
        },
        &out("position_error"),
    )?);

    // planning time
    let solve: Vec<(f64, f64)> = w
        .statuses
        .iter()
        .map(|s| (s.step as f64, s.solve_time_s * 1e3))
        .collect();
    let deadline: Vec<(f64, f64)> = w
        .statuses
        .iter()
        .filter(|s| s.deadline_s > 0.0)
        .map(|s| (s.step as f64, s.deadline_s * 1e3))
        .collect();
    let misses: Vec<(f64, f64)> = w
        .statuses
        .iter()
        .filter(|s| s.deadline_missed)
        .map(|s| (s.step as f64, s.solve_time_s * 1e3))
        .collect();
    files.extend(draw(
        &Chart {
            title: "Planning time per step".into(),
            x_label: "step".into(),
            y_label: "solve time (ms)".into(),
            series: vec![
                Series::new("solve time", solve, Mark::LineDots, plot::BLUE),
                Series::new("deadline", deadline, Mark::Thin, plot::GREY),
                Series::new("deadline missed", misses.clone(), Mark::Crosses, plot::RED),
            ],
            empty_note: "no planner/status in the recording".into(),
        },
        &out("planning_time"),
    )?);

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
    let fallen = w.truths.iter().any(|x| x.fallen);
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
    if s.undecodable > 0 {
        let _ = writeln!(t, "undecodable messages skipped: {}", s.undecodable);
    }
    let _ = writeln!(
        t,
        "step  executed_x  planned_x  error_mm  E_truth  E_est  E_plan"
    );
    for r in &s.steps {
        let f = |v: Option<f64>, sc: f64| v.map(|v| format!("{:.3}", v * sc)).unwrap_or("-".into());
        let _ = writeln!(
            t,
            "{:>4}  {:>10.4}  {:>9}  {:>8}  {:>7}  {:>5}  {:>6}",
            r.step,
            r.executed_foothold,
            f(r.planned_foothold, 1.0),
            f(r.error, 1e3),
            f(r.energy_truth, 1.0),
            f(r.energy_estimate, 1.0),
            f(r.energy_planned, 1.0)
        );
    }
    t
}

/// The part of a polyline within [x0, x1], with its ends interpolated onto the bounds.
fn clip_polyline(xs: &[f64], zs: &[f64], x0: f64, x1: f64) -> Vec<(f64, f64)> {
    let at = |x: f64| -> Option<f64> {
        let i = xs.windows(2).position(|w| w[0] <= x && x <= w[1])?;
        let (a, b) = (xs[i], xs[i + 1]);
        let f = if b > a { (x - a) / (b - a) } else { 0.0 };
        Some(zs[i] + f * (zs[i + 1] - zs[i]))
    };
    let mut out = Vec::new();
    if let Some(z) = at(x0) {
        out.push((x0, z));
    }
    out.extend(
        xs.iter()
            .zip(zs)
            .filter(|(x, _)| **x > x0 && **x < x1)
            .map(|(x, z)| (*x, *z)),
    );
    if let Some(z) = at(x1) {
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

/// Draw `c` to `<stem>.svg` and `<stem>.png`, with headroom above the data for the legend.
fn draw(c: &Chart, stem: &Path) -> Result<Vec<PathBuf>, RecorderError> {
    let (lo, hi) = plot::range(
        c.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)),
        false,
    );
    let mut panel = Panel::new(
        &c.title,
        Axis::new(&c.x_label),
        Axis::new(&c.y_label).range(lo, hi + 0.25 * (hi - lo)),
    );
    panel.series = c.series.clone();
    panel.empty_note = c.empty_note.clone();
    plot::Figure::single((960, 600), panel)
        .save(stem)
        .map_err(|e| RecorderError::Plot {
            path: e.path,
            reason: e.reason,
        })
}
