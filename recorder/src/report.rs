//! The figures of a walk from its recording: the walk itself (the robot at every touchdown over
//! the terrain, [`crate::walk`]), terrain truth vs map, energy per step (with the curve of
//! capture, as an energy, at the touchdowns the energy method placed), position error per step
//! (executed minus planned foothold, the thesis' Fig 7.10), planning time per step with deadline
//! misses; for a 5-link, each joint's commanded torque and rate against its actuator's limits
//! ([`actuator_loads`]); and a text summary.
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

use footfall_model::actuator::{ActuatorChoice, ActuatorUse, FiveLinkActuators};
use footfall_model::terrain::{Ground, Terrain};
use footfall_model::Chain;
use footfall_msgs::{
    decode, Feedback, Impact, Message, NodeConfig, PlanMsg, PlannerStatus, RobotState, SimTruth,
    TerrainMap, Topic,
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

/// How hard a walk drove one of the 5-link's joints, over the `robot/feedback` ticks that carry
/// the 5-link's five efforts, against the module the thesis robot has at the joint
/// ([`FiveLinkActuators::THESIS`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JointLoad {
    /// The model's joint: `stance_knee`, `stance_hip`, `swing_hip`, `swing_knee`.
    pub joint: String,
    /// The module (`X8-3`, `X5-4`).
    pub actuator: String,
    /// The module's peak torque, N·m, and top speed, rad/s.
    pub peak_torque_limit_nm: f64,
    pub top_speed_limit_rad_s: f64,
    /// The largest commanded |torque|, N·m.
    pub max_abs_torque_nm: f64,
    /// The largest |joint rate|, rad/s; `None` when no tick carries the 5 link rates.
    pub max_abs_rate_rad_s: Option<f64>,
    /// Ticks whose commanded |torque| is at the peak torque, above it or within 2 % of it
    /// ([`AT_LIMIT_FRACTION`]), and their fraction of the ticks.
    pub ticks_near_peak: u64,
    pub fraction_near_peak: f64,
    /// Ticks whose commanded |torque| exceeds the peak torque (the module cannot give it).
    pub ticks_above_peak: u64,
    /// Ticks at the speed-torque envelope at the tick's joint rate or within 2 % of the peak of
    /// it ([`footfall_model::actuator::TorqueLimits::at_limit`]; it falls with speed, so this
    /// counts more than `ticks_near_peak`); only ticks with rates.
    pub ticks_at_envelope: u64,
    /// Ticks whose |joint rate| exceeds the module's top speed.
    pub ticks_above_top_speed: u64,
}

/// The `actuators` figure's numbers: [`JointLoad`] for joints 1-4 (in
/// [`FiveLinkActuators::JOINT_NAMES`]' order) over `ticks` ticks.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ActuatorLoads {
    pub ticks: u64,
    pub joints: Vec<JointLoad>,
}

/// The time series behind [`ActuatorLoads`]: per joint 1-4, (t, torque N·m) and (t, rate rad/s)
/// of every tick, t the feedback's stamp in s.
#[derive(Debug)]
pub(crate) struct JointSeries {
    pub torque: [Vec<(f64, f64)>; 4],
    pub rate: [Vec<(f64, f64)>; 4],
}

/// The 5-link's joint torques and rates from its `robot/feedback`, against the thesis robot's
/// modules; `Err` says why there are none (no feedback, or feedback not of a 5-link).
///
/// Torques: `effort` is the controller's commanded generalized forces Q in absolute link
/// coordinates (the bridge's `publish_feedback` sends the force it holds), turned into the
/// torques of the joints between links by [`Chain::joint_torques_of`]; τ\[0\], the stance foot's
/// pin, has no actuator and is left out.
///
/// Rates: `velocity` holds absolute link rates φ̇ (the bridge fills it with the controller's
/// estimate `dphi`, the rates of the links' angles from the vertical, as `robot/state` does,
/// although the message's own doc says joint rates), so joint j's rate is φ̇\[j\] − φ̇\[j−1\],
/// the relative rate the joint turns at (as the sim's own actuator account takes it).
pub(crate) fn actuator_loads(
    feedback: &[Feedback],
) -> Result<(ActuatorLoads, JointSeries), String> {
    let five: Vec<&Feedback> = feedback.iter().filter(|f| f.effort.len() == 5).collect();
    if five.is_empty() {
        let Some(f) = feedback.first() else {
            return Err("no robot/feedback in the recording".into());
        };
        return Err(format!(
            "robot/feedback carries {} efforts, not the 5-link's 5: no actuators to draw",
            f.effort.len()
        ));
    }
    let act = FiveLinkActuators::THESIS;
    let mut series = JointSeries {
        torque: Default::default(),
        rate: Default::default(),
    };
    // the counts are the sim's own (`ActuatorUse`, its summary's `actuator` section)
    let mut counted = ActuatorUse::new(ActuatorChoice::Thesis, act);
    let mut tau = [0.0; 5];
    for f in &five {
        let t = f.header.stamp_ns as f64 * 1e-9;
        Chain::joint_torques_of(&f.effort, &mut tau);
        let dphi = f.velocity.get(..5);
        for i in 0..4 {
            series.torque[i].push((t, tau[i + 1]));
            if let Some(dphi) = dphi {
                series.rate[i].push((t, dphi[i + 1] - dphi[i]));
            }
        }
        // a tick without the link rates counts its torque at rest
        counted.observe(&f.effort, dphi.unwrap_or(&[0.0; 5]));
    }
    let ticks = counted.ticks;
    let joints = counted
        .joints
        .iter()
        .map(|ju| {
            let l = ju.actuator.limits();
            JointLoad {
                joint: ju.joint.clone(),
                actuator: ju.actuator.name().to_string(),
                peak_torque_limit_nm: l.peak_torque_nm,
                top_speed_limit_rad_s: l.top_speed_rad_s,
                max_abs_torque_nm: ju.peak_torque_nm,
                max_abs_rate_rad_s: (ticks > 0).then_some(ju.peak_rate_rad_s),
                ticks_near_peak: ju.ticks_near_peak,
                fraction_near_peak: if ticks > 0 {
                    ju.ticks_near_peak as f64 / ticks as f64
                } else {
                    0.0
                },
                ticks_above_peak: ju.ticks_above_peak,
                ticks_at_envelope: ju.ticks_at_limit,
                ticks_above_top_speed: ju.ticks_above_top_speed,
            }
        })
        .collect();
    Ok((ActuatorLoads { ticks, joints }, series))
}

/// Points per drawn series of the `actuators` figure: a 30 s walk at 1 kHz is thinned to this
/// by [`plot::decimate_min_max`], which keeps every bucket's extremes (the peaks).
const ACTUATOR_POINTS: usize = 2000;

/// The `actuators` figure's axes reach at most this many times the limit (peak torque, top
/// speed) either way.
const ACTUATOR_AXIS_CUT: f64 = 3.0;

/// The `actuators` figure: a row per joint, its commanded torque over time against ±peak torque
/// on the left, its joint rate against ±top speed on the right; each panel's title names the
/// joint, its module and the fraction of ticks within 2 % of the peak torque.
fn actuator_figure(loads: &ActuatorLoads, series: &JointSeries) -> plot::Figure {
    let act = FiveLinkActuators::THESIS;
    let mut fig = plot::Figure::new(
        &format!(
            "Actuators: commanded joint torque and joint rate vs the thesis modules \
             ({} knees, {} hips), {} ticks",
            act.knee, act.hip, loads.ticks
        ),
        (1600, 1500),
    );
    let t_span =
        plot::span(series.torque.iter().flat_map(|s| s.iter().map(|p| p.0))).unwrap_or((0.0, 1.0));
    // the limits as two horizontal segments over the walk's time
    let limit_lines = |v: f64| vec![(t_span.0, v), (t_span.1, v), (t_span.0, -v), (t_span.1, -v)];
    // a diverging estimate commands torques of 1e20 N·m and more: the axis stops at
    // ±ACTUATOR_AXIS_CUT limits, the points beyond drawn on its edge, and its label says so
    let y_axis = |label: &str, data: &[(f64, f64)], limit: f64| {
        let cut = ACTUATOR_AXIS_CUT * limit;
        let values = data.iter().map(|p| p.1.clamp(-cut, cut));
        let (lo, hi) = plot::range(values.chain([limit, -limit]), false);
        let label = if data.iter().any(|p| p.1.abs() > cut) {
            let cut = format!("{cut:.3}");
            format!(
                "{label}, cut at ±{}",
                cut.trim_end_matches('0').trim_end_matches('.')
            )
        } else {
            label.to_string()
        };
        Axis::new(&label).range(lo, hi)
    };
    let drawn = |data: &[(f64, f64)], limit: f64| {
        let cut = ACTUATOR_AXIS_CUT * limit;
        let clamped: Vec<(f64, f64)> = data.iter().map(|&(t, v)| (t, v.clamp(-cut, cut))).collect();
        plot::decimate_min_max(&clamped, ACTUATOR_POINTS)
    };
    let rows = loads.joints.len() as f64;
    for (i, ju) in loads.joints.iter().enumerate() {
        let (y0, y1) = (i as f64 / rows, (i + 1) as f64 / rows);
        let pct = 100.0 * ju.fraction_near_peak;
        let mut torque = Panel::new(
            &format!(
                "{} {}: torque vs ±{} N·m peak; {pct:.1} % of ticks within 2 % of it",
                ju.joint, ju.actuator, ju.peak_torque_limit_nm
            ),
            Axis::new("time (s)"),
            y_axis("torque (N·m)", &series.torque[i], ju.peak_torque_limit_nm),
        )
        .legend(plot::Legend::None);
        torque.push(
            Series::new(
                "",
                limit_lines(ju.peak_torque_limit_nm),
                Mark::Segments,
                plot::RED,
            )
            .size(1),
        );
        torque.push(
            Series::new(
                "",
                drawn(&series.torque[i], ju.peak_torque_limit_nm),
                Mark::Line,
                plot::BLUE,
            )
            .size(1),
        );
        torque.empty_note = "no torques".into();
        let mut rate = Panel::new(
            &format!(
                "{} {}: rate vs ±{} rad/s top speed; {pct:.1} % of ticks near peak torque",
                ju.joint, ju.actuator, ju.top_speed_limit_rad_s
            ),
            Axis::new("time (s)"),
            y_axis(
                "joint rate (rad/s)",
                &series.rate[i],
                ju.top_speed_limit_rad_s,
            ),
        )
        .legend(plot::Legend::None);
        if !series.rate[i].is_empty() {
            rate.push(
                Series::new(
                    "",
                    limit_lines(ju.top_speed_limit_rad_s),
                    Mark::Segments,
                    plot::RED,
                )
                .size(1),
            );
        }
        rate.push(
            Series::new(
                "",
                drawn(&series.rate[i], ju.top_speed_limit_rad_s),
                Mark::Line,
                plot::GREEN,
            )
            .size(1),
        );
        rate.empty_note = "robot/feedback carries no 5 link rates".into();
        fig = fig
            .add([0.0, y0, 0.5, y1], torque)
            .add([0.5, y0, 1.0, y1], rate);
    }
    fig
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
    /// For a 5-link recording, how hard the walk drove each joint against its actuator
    /// (the `actuators` figure's numbers); `None` for other recordings.
    pub actuators: Option<ActuatorLoads>,
    /// What the `actuators` figure shows, or why it is empty.
    pub actuator_note: String,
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
    pub feedback: Vec<Feedback>,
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
            Topic::Feedback => push(&mut w.feedback, &m.data, bad),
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

/// Write the figures (`walk`, `terrain`, `energy`, `position_error`, `planning_time`,
/// `actuators`, each as .svg and .png) and `summary.txt` into `out_dir`.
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
    let (actuators, actuator_note) = match actuator_loads(&w.feedback) {
        Ok((loads, series)) => {
            let fig = actuator_figure(&loads, &series);
            files.extend(fig.save(&out("actuators")).map_err(plot_err)?);
            let act = FiveLinkActuators::THESIS;
            let note = format!(
                "{} robot/feedback ticks of the 5-link against {} knees, {} hips",
                loads.ticks, act.knee, act.hip
            );
            (Some(loads), note)
        }
        Err(why) => {
            // like every figure whose topics are missing: drawn, empty, saying why
            let chart = Chart {
                title: "Actuators: commanded joint torque and joint rate vs the modules' limits"
                    .into(),
                x_label: "time (s)".into(),
                y_label: "torque (N·m)".into(),
                series: vec![],
                empty_note: why.clone(),
            };
            files.extend(draw(&chart, &out("actuators"))?);
            (None, why)
        }
    };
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
        actuators,
        actuator_note,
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
    match &s.actuators {
        Some(a) => {
            let _ = writeln!(
                t,
                "actuators: {}; joint torques from robot/feedback's efforts, joint rates from \
                 its link rates",
                s.actuator_note
            );
            let _ = writeln!(
                t,
                "  joint        module  peak_Nm  max|tau|_Nm  top_rad_s  max|rate|_rad_s  \
                 near_peak  frac_near  above_peak  at_envelope  above_top"
            );
            for j in &a.joints {
                // a diverged estimate's 1e24 N·m in a column's width
                let num = |v: f64| {
                    if v.abs() < 1e5 {
                        format!("{v:.3}")
                    } else {
                        format!("{v:.3e}")
                    }
                };
                let rate = j.max_abs_rate_rad_s.map_or("-".into(), num);
                let _ = writeln!(
                    t,
                    "  {:<11}  {:<6}  {:>7.3}  {:>11}  {:>9.3}  {:>15}  {:>9}  {:>9.4}  \
                     {:>10}  {:>11}  {:>9}",
                    j.joint,
                    j.actuator,
                    j.peak_torque_limit_nm,
                    num(j.max_abs_torque_nm),
                    j.top_speed_limit_rad_s,
                    rate,
                    j.ticks_near_peak,
                    j.fraction_near_peak,
                    j.ticks_above_peak,
                    j.ticks_at_envelope,
                    j.ticks_above_top_speed
                );
            }
        }
        None => {
            let _ = writeln!(t, "actuators: {}", s.actuator_note);
        }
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

    fn feedback(ns: u64, effort: Vec<f64>, velocity: Vec<f64>) -> Feedback {
        let mut f = Feedback {
            effort,
            velocity,
            ..Default::default()
        };
        f.header.stamp_ns = ns;
        f
    }

    #[test]
    fn joint_loads_are_relative_torques_and_rates_against_the_modules() {
        // joint torques τ = [0.3, 8, 1, -6.9, 0.5] as absolute forces Q_b = τ_b − τ_{b+1}
        let tau = [0.3, 8.0, 1.0, -6.9, 0.5];
        let q: Vec<f64> = (0..5)
            .map(|b| tau[b] - tau.get(b + 1).copied().unwrap_or(0.0))
            .collect();
        let fb = [
            feedback(1_000_000, q, vec![0.0; 5]),
            // absolute link rates: joint rates 1, 0, 0, 9 (the swing knee above 8.796)
            feedback(2_000_000, vec![0.0; 5], vec![0.5, 1.5, 1.5, 1.5, -7.5]),
            // no link rates: a torque tick without a rate
            feedback(3_000_000, vec![0.0; 5], vec![]),
        ];
        let (loads, series) = actuator_loads(&fb).unwrap();
        assert_eq!(loads.ticks, 3);
        let names: Vec<_> = loads
            .joints
            .iter()
            .map(|j| (&*j.joint, &*j.actuator))
            .collect();
        assert_eq!(
            names,
            [
                ("stance_knee", "X8-3"),
                ("stance_hip", "X5-4"),
                ("swing_hip", "X5-4"),
                ("swing_knee", "X8-3")
            ]
        );
        let knee = &loads.joints[0];
        assert!((knee.max_abs_torque_nm - 8.0).abs() < 1e-12);
        assert_eq!((knee.ticks_near_peak, knee.ticks_above_peak), (1, 1));
        assert!((knee.fraction_near_peak - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(knee.max_abs_rate_rad_s, Some(1.0));
        // -6.9 N·m on an X5-4 (7): within 2 %, not above
        let hip = &loads.joints[2];
        assert_eq!((hip.ticks_near_peak, hip.ticks_above_peak), (1, 0));
        assert_eq!(loads.joints[1].ticks_near_peak, 0);
        assert_eq!(loads.joints[3].max_abs_rate_rad_s, Some(9.0));
        assert_eq!(loads.joints[3].ticks_above_top_speed, 1);
        assert_eq!(series.torque[0].len(), 3);
        assert_eq!(series.rate[0].len(), 2);
        let close = |p: (f64, f64), q: (f64, f64)| (p.0 - q.0).abs() + (p.1 - q.1).abs() < 1e-12;
        assert!(
            close(series.torque[0][0], (1e-3, 8.0)),
            "{:?}",
            series.torque[0]
        );
        assert!(
            close(series.rate[3][1], (2e-3, -9.0)),
            "{:?}",
            series.rate[3]
        );
    }

    #[test]
    fn a_recording_not_of_the_5_link_has_no_joint_loads() {
        let e = actuator_loads(&[feedback(0, vec![1.0, 2.0, 3.0], vec![0.0; 3])]).unwrap_err();
        assert!(e.contains("3 efforts"), "{e}");
        assert!(actuator_loads(&[])
            .unwrap_err()
            .contains("no robot/feedback"));
    }

    #[test]
    fn decimation_keeps_the_peaks() {
        let pts: Vec<(f64, f64)> = (0..30_000)
            .map(|i| (i as f64 * 1e-3, (i as f64 * 1e-3).sin()))
            .chain([(30.0, 9.0), (30.001, -9.0)])
            .chain((30_002..31_000).map(|i| (i as f64 * 1e-3, 0.0)))
            .collect();
        let d = plot::decimate_min_max(&pts, 2000);
        assert!(d.len() <= 2000 && d.len() > 1000, "{}", d.len());
        assert!(d.contains(&(30.0, 9.0)) && d.contains(&(30.001, -9.0)));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "in time order");
        let short = &pts[..10];
        assert_eq!(plot::decimate_min_max(short, 2000), short);
    }
}
