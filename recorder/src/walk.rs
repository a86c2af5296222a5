//! The picture of a walk (`walk.svg` / `walk.png`, after the thesis' Fig 7.8 and 7.10): the
//! walker as a stick figure at every touchdown over the true terrain and the terrain as it was
//! mapped, the planned and executed footholds on the terrain, and below the executed minus
//! planned foothold, the energy and the planning time per step.
//!
//! Which pose is drawn at touchdown n: the first `sim/truth` sample of step n (the simulator's
//! true state, published at the state rate, so at most one state period after the impact: 10 ms
//! at the default 100 Hz). Its stance foot is the foot that touched down, exactly where it
//! landed; the trailing foot has just left the ground. Without `sim/truth` (a robot, not the
//! sim) it is the first `robot/state` sample of step n, the robot's own estimate. Each
//! [`TouchdownPose`] says which it is.

use std::collections::{BTreeMap, BTreeSet};

use footfall_model::figure::{stick_figure, StickFigure};
use footfall_model::terrain::{Ground, Terrain};
use footfall_model::{AnyWalker, ModelKind, Walker};
use footfall_msgs::{RobotState, SimTruth};
use footfall_plot::{self as plot, ramp, Axis, Color, Figure, Legend, Mark, Panel, Series};

use crate::report::{clip_polyline, gather, profile_at, terrain_lines, StepRow, Walk};
use crate::Recording;

/// Where a drawn pose came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// `sim/truth`: the simulator's true state.
    Truth,
    /// `robot/state`: the robot's estimate.
    Estimate,
}

/// The walker at one touchdown, as the walk picture draws it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TouchdownPose {
    /// The touchdown (0: the start).
    pub step: u64,
    pub source: PoseSource,
    /// Time of validity of the sample drawn, ns.
    pub stamp_ns: u64,
    pub figure: StickFigure,
}

/// The poses a recording gives, one per touchdown, and why any are missing.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct TouchdownPoses {
    /// The model drawn (`cgw`, `five-link`), when the recording says or its angles tell.
    pub model: Option<&'static str>,
    pub poses: Vec<TouchdownPose>,
    /// Why some touchdowns, or all, have no pose; empty when none is missing.
    pub notes: Vec<String>,
}

/// The stick figure at every touchdown of `robot`'s walk in `rec` (see the module docs for
/// which sample is drawn): what `walk.svg` draws, for a test to compare with the footholds.
pub fn touchdown_poses(rec: &Recording, robot: &str) -> TouchdownPoses {
    poses(&gather(rec, robot))
}

/// The model of the walk: the impacts' `model`, else the sim's recorded configuration, else
/// told by the number of link angles (the NIP is never simulated).
fn model_of(w: &Walk) -> Option<ModelKind> {
    let from_config = || {
        w.configs.iter().rev().find_map(|c| {
            let v: serde_json::Value = serde_json::from_str(&c.json).ok()?;
            v.get("model")?.as_str()?.parse().ok()
        })
    };
    let from_angles = || {
        let n = w.truths.first().map(|(_, s)| s.phi.len());
        match n.or_else(|| w.states.first().map(|(_, s)| s.phi.len())) {
            Some(2) => Some(ModelKind::Cgw),
            Some(5) => Some(ModelKind::FiveLink),
            _ => None,
        }
    };
    w.impacts
        .iter()
        .find_map(|(_, i)| i.model.parse().ok())
        .or_else(from_config)
        .or_else(from_angles)
}

/// What the walk draws of one `sim/truth` or `robot/state` sample.
struct Sample<'a> {
    log_time: u64,
    stamp_ns: u64,
    step: u64,
    stance: [f64; 2],
    phi: &'a [f64],
}

/// A message that places the robot: its stance foot and absolute link angles.
trait Placed {
    fn sample(&self, log_time: u64) -> Sample<'_>;
}

// sim/truth and robot/state carry the pose in fields of the same names
macro_rules! placed {
    ($($t:ty),*) => {$(
        impl Placed for $t {
            fn sample(&self, log_time: u64) -> Sample<'_> {
                Sample {
                    log_time,
                    stamp_ns: self.header.stamp_ns,
                    step: self.step,
                    stance: [self.stance_x, self.stance_z],
                    phi: &self.phi,
                }
            }
        }
    )*};
}
placed!(SimTruth, RobotState);

fn samples<M: Placed>(v: &[(u64, M)]) -> Vec<Sample<'_>> {
    v.iter().map(|(t, m)| m.sample(*t)).collect()
}

/// The walker of the walk's model, to draw it with.
fn walker_of(w: &Walk) -> Result<AnyWalker, String> {
    let kind = model_of(w).ok_or_else(|| {
        "the model is unknown (no robot/impact or sim config names it)".to_string()
    })?;
    AnyWalker::new(kind, Terrain::flat()).map_err(|e| format!("the {} model: {e}", kind.name()))
}

pub(crate) fn poses(w: &Walk) -> TouchdownPoses {
    let mut out = TouchdownPoses::default();
    if w.truths.is_empty() && w.states.is_empty() {
        out.notes
            .push("no sim/truth or robot/state in the recording: no robot drawn".into());
        return out;
    }
    let walker = match walker_of(w) {
        Ok(walker) => walker,
        Err(why) => {
            out.notes.push(format!("{why}: no robot drawn"));
            return out;
        }
    };
    let kind = walker.kind();
    out.model = Some(kind.name());
    // the first sample of each step, the truth's before the estimate's
    let (truths, states) = (samples(&w.truths), samples(&w.states));
    let mut first: BTreeMap<u64, Vec<(PoseSource, &Sample)>> = BTreeMap::new();
    for (source, all) in [
        (PoseSource::Truth, &truths),
        (PoseSource::Estimate, &states),
    ] {
        let mut seen = BTreeSet::new();
        for s in all.iter().filter(|s| seen.insert(s.step)) {
            first.entry(s.step).or_default().push((source, s));
        }
    }
    let mut skipped = Vec::new();
    for (n, candidates) in first {
        let mut why = None;
        for (source, s) in candidates {
            match stick_figure(&walker, s.stance, s.phi) {
                Ok(figure) => {
                    out.poses.push(TouchdownPose {
                        step: n,
                        source,
                        stamp_ns: s.stamp_ns,
                        figure,
                    });
                    why = None;
                    break;
                }
                Err(e) => why = Some(format!("touchdown {n}: {e}")),
            }
        }
        skipped.extend(why);
    }
    if let Some(first) = skipped.first() {
        out.notes.push(format!(
            "{} touchdowns not drawn ({}), the first: {first}",
            skipped.len(),
            kind.name()
        ));
    }
    out
}

/// What the walk picture is drawn from, besides the walk.
pub(crate) struct WalkInputs<'a> {
    pub walk: &'a Walk,
    pub rows: &'a [StepRow],
    pub poses: &'a TouchdownPoses,
    pub terrain: Option<&'a Terrain>,
    /// The panels below the walk: position error, energy and planning time per step.
    pub below: [Panel; 3],
}

/// Page width, px, and how much of the walk one strip shows at most, m.
const WIDTH: u32 = 1800;
const STRIP_M: f64 = 9.0;
const MAX_STRIPS: usize = 4;
/// Height of the page title, and of the row of panels below the walk, px.
const TITLE_PX: f64 = 36.0;
const BELOW_PX: f64 = 430.0;
/// Headroom over the walk in the first strip for the legend, px.
const LEGEND_PX: f64 = 150.0;

/// A figure drawn darker every this many touchdowns (about ten of them in a walk).
fn marked_every(n: usize) -> usize {
    n.div_ceil(10).max(1)
}

/// The walk picture: the walk in strips of at most [`STRIP_M`] over the page's width, each to
/// scale (a metre up is a metre along), and the three `below` panels under it.
pub(crate) fn walk_figure(i: WalkInputs<'_>) -> Figure {
    let w = i.walk;
    let map = w.maps.last().map(|(_, m)| m);
    let ground = |x: f64| -> f64 {
        if let Some(t) = i.terrain {
            if let Ground::Solid { z, .. } = t.ground(x) {
                return z;
            }
        }
        map.and_then(|m| profile_at(&m.profile_x, &m.profile_z, x))
            .unwrap_or(0.0)
    };
    let planned: Vec<(f64, f64)> = i
        .rows
        .iter()
        .filter_map(|r| r.planned_foothold.map(|x| (x, ground(x))))
        .collect();
    let executed: Vec<(f64, f64)> = i
        .rows
        .iter()
        .map(|r| (r.executed_foothold, ground(r.executed_foothold)))
        .collect();
    let figures = &i.poses.poses;
    let every = marked_every(figures.len());
    let marked = |k: usize| k % every == 0 || k + 1 == figures.len();
    let colour = |k: usize| ramp(k as f64 / (figures.len().max(2) - 1) as f64);

    // the x extent of the walk, cut into strips each of which holds whole figures
    let xs = figures
        .iter()
        .flat_map(|p| p.figure.segments.iter().flatten().map(|q| q[0]))
        .chain(planned.iter().chain(&executed).map(|p| p.0));
    let (xa, xb) = plot::span(xs).unwrap_or_else(|| match map {
        Some(m) => (m.extent_min, m.extent_max),
        None => i.terrain.map_or((-1.0, 1.0), |t| t.x_range()),
    });
    let strips = (((xb - xa) / STRIP_M).ceil() as usize).clamp(1, MAX_STRIPS);
    let len = (xb - xa) / strips as f64;
    let mut bounds: Vec<(f64, f64)> = (0..strips)
        .map(|s| (xa + s as f64 * len, xa + (s + 1) as f64 * len))
        .collect();
    let strip_of = |x: f64| (((x - xa) / len.max(1e-9)) as usize).min(strips - 1);
    for p in figures {
        let s = strip_of(p.figure.stance_foot[0]);
        for q in p.figure.segments.iter().flatten() {
            bounds[s].0 = bounds[s].0.min(q[0]);
            bounds[s].1 = bounds[s].1.max(q[0]);
        }
    }
    let bounds: Vec<(f64, f64)> = bounds
        .into_iter()
        .map(|(a, b)| (a - 0.25, b + 0.25))
        .collect();

    let mut panels = Vec::new();
    for (s, &(x0, x1)) in bounds.iter().enumerate() {
        let first = s == 0;
        let name = |n: &str| if first { n.to_string() } else { String::new() };
        let inside = |x: f64| x >= x0 && x <= x1;
        let mut series = Vec::new();
        if let Some(t) = i.terrain {
            let gaps = t
                .gaps
                .iter()
                .filter(|g| g[1] > x0 && g[0] < x1)
                .flat_map(|g| [(g[0].max(x0), 0.0), (g[1].min(x1), 0.0)]);
            series.push(Series::new(
                &name("gap"),
                gaps.collect(),
                Mark::Bands,
                plot::RED.mix(0.15),
            ));
            series.extend(terrain_lines(
                &name("true terrain"),
                t,
                (x0, x1),
                plot::GREY.mix(0.55),
                5,
            ));
        }
        // the map at each marked touchdown: the part it had newly seen since the last one, in
        // that touchdown's colour
        let mut seen = f64::NEG_INFINITY;
        let mut labelled = false;
        for (k, p) in figures.iter().enumerate().filter(|(k, _)| marked(*k)) {
            let Some(m) = map_at(w, p.step) else {
                continue;
            };
            let (a, b) = (seen.max(m.extent_min).max(x0), m.extent_max.min(x1));
            seen = seen.max(m.extent_max);
            if b <= a {
                continue;
            }
            let n = if first && !labelled {
                labelled = true;
                "mapped terrain (terrain/map) at the marked touchdowns: the part newly seen, in their colour"
            } else {
                ""
            };
            series.push(Series::new(
                n,
                clip_polyline(&m.profile_x, &m.profile_z, a, b),
                Mark::Line,
                colour(k),
            ));
        }
        let segs = |k: usize| -> Vec<(f64, f64)> {
            let f = &figures[k].figure;
            if !(inside(f.stance_foot[0]) && f.segments.iter().flatten().all(|q| inside(q[0]))) {
                return vec![];
            }
            plot::segment_points(&f.segments)
        };
        let light: Vec<(f64, f64)> = (0..figures.len())
            .filter(|k| !marked(*k))
            .flat_map(segs)
            .collect();
        let source = match figures.first().map(|p| p.source) {
            Some(PoseSource::Estimate) => "robot/state, the estimate",
            _ => "sim/truth",
        };
        series.push(
            Series::new(
                &name(&format!("robot at each touchdown ({source})")),
                light,
                Mark::Segments,
                plot::GREY.mix(0.6),
            )
            .size(1),
        );
        let mut labelled = false;
        for k in (0..figures.len()).filter(|k| marked(*k)) {
            let pts = segs(k);
            let n = if first && !labelled && !pts.is_empty() {
                labelled = true;
                match every {
                    1 => "every touchdown darker, blue (first) to red (last)".to_string(),
                    e => format!("every {e} touchdowns darker, blue (first) to red (last)"),
                }
            } else {
                String::new()
            };
            series.push(Series::new(&n, pts, Mark::Segments, colour(k)).size(2));
        }
        let clip = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
            v.iter().copied().filter(|p| inside(p.0)).collect()
        };
        series.push(
            Series::new(
                &name("planned foothold (plan)"),
                clip(&planned),
                Mark::Rings,
                plot::BLUE,
            )
            .size(6),
        );
        series.push(
            Series::new(
                &name("executed foothold (robot/impact)"),
                clip(&executed),
                Mark::Dots,
                plot::ORANGE,
            )
            .size(3),
        );

        // to scale: the z range the strip's pixels give at its x scale
        let zs = series
            .iter()
            .filter(|s| s.mark != Mark::Bands)
            .flat_map(|s| s.points.iter().map(|p| p.1));
        let (za, zb) = plot::span(zs).unwrap_or((-0.1, 1.0));
        let ppm = (WIDTH as f64 - plot::PANEL_FRAME_PX.0) / (x1 - x0);
        let head = if first { LEGEND_PX / ppm } else { 0.0 };
        let (z0, z1) = (za - 0.05, zb + 0.08 + head);
        let title = if first {
            let note = i
                .poses
                .notes
                .first()
                .map(|n| format!(" ({n})"))
                .unwrap_or_default();
            format!("(a) the walk: the robot at every touchdown over the true and mapped terrain, with the footholds{note}")
        } else {
            format!("(a, continued) x from {x0:.1} to {x1:.1} m")
        };
        let mut p = Panel::new(
            &title,
            Axis::new("x (m)").range(x0, x1),
            Axis::new("z (m)").range(z0, z1),
        )
        .legend(if first {
            Legend::UpperRight
        } else {
            Legend::None
        });
        p.series = series;
        p.empty_note = i
            .poses
            .notes
            .first()
            .cloned()
            .unwrap_or_else(|| "nothing to draw".into());
        let h = plot::to_scale_height((x0, x1), (z0, z1), WIDTH as f64);
        panels.push((p, h));
    }

    let walk_px: f64 = panels.iter().map(|p| p.1).sum();
    let height = TITLE_PX + walk_px + BELOW_PX;
    let area = height - TITLE_PX;
    let steps = i.rows.len();
    let mut fig = Figure::new(
        &format!(
            "The walk: {steps} touchdowns{}",
            i.poses
                .model
                .map(|m| format!(" of the {m}"))
                .unwrap_or_default()
        ),
        (WIDTH, height.round() as u32),
    );
    let mut y = 0.0;
    for (p, h) in panels {
        fig = fig.add([0.0, y / area, 1.0, (y + h) / area], p);
        y += h;
    }
    let top = y / area;
    for (k, p) in i.below.into_iter().enumerate() {
        let x = k as f64 / 3.0;
        fig = fig.add([x, top, x + 1.0 / 3.0, 1.0], p);
    }
    fig
}

/// The newest map received before touchdown `step` (the one the plan from it saw): the newest
/// received before the impact of that step, else the newest of all for the start.
fn map_at(w: &Walk, step: u64) -> Option<&footfall_msgs::TerrainMap> {
    let t = w
        .impacts
        .iter()
        .find(|(_, i)| i.step == step)
        .map(|(t, _)| *t);
    match t {
        Some(t) => w.maps.iter().rev().find(|(tm, _)| *tm <= t).map(|(_, m)| m),
        None => w.maps.first().map(|(_, m)| m),
    }
}

/// Sim time between the frames of `walk.gif`, s, and the most frames it has (a longer walk
/// plays faster than real time).
const FRAME_S: f64 = 0.1;
const MAX_FRAMES: usize = 600;
/// The frame's width, px, and the stretch of ground it shows around the hip, m.
const FRAME_W: u32 = 1000;
const BEHIND_M: f64 = 2.0;
const AHEAD_M: f64 = 3.0;

/// The frames of `walk.gif` (`--animate`), [`FRAME_S`] of sim time apart: the robot (sim/truth,
/// else robot/state) in a window that follows its hip, to scale, over the true terrain, the
/// map as it was then (the newest terrain/map received before the sample) and the footholds of
/// the plan then, with the footholds executed so far. Its frame delay, ms, with them. An error
/// says why there is nothing to animate.
pub(crate) fn walk_frames(
    w: &Walk,
    terrain: Option<&Terrain>,
) -> Result<(Vec<Figure>, u32), String> {
    let walker = walker_of(w)?;
    let samples = if w.truths.is_empty() {
        samples(&w.states)
    } else {
        samples(&w.truths)
    };
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err("no sim/truth or robot/state in the recording".into());
    };
    let span_s = last.stamp_ns.saturating_sub(first.stamp_ns) as f64 * 1e-9;
    let every_s = FRAME_S.max(span_s / MAX_FRAMES as f64);
    let mut picked = Vec::new();
    let mut next = first.stamp_ns;
    for s in &samples {
        if s.stamp_ns >= next {
            picked.push(s);
            next = s.stamp_ns + (every_s * 1e9) as u64;
        }
    }
    let executed: Vec<(u64, f64)> = w
        .impacts
        .iter()
        .filter(|(_, i)| i.x.len() >= 2)
        .map(|(_, i)| (i.header.stamp_ns, i.x[0] + i.x[1]))
        .collect();
    let ground = |x: f64| match terrain.map(|t| t.ground(x)) {
        Some(Ground::Solid { z, .. }) => Some(z),
        _ => None,
    };
    let mut frames = Vec::new();
    let mut height_m = None;
    let mut bad = None;
    for s in picked {
        let (log, stamp, base) = (s.log_time, s.stamp_ns, s.stance);
        let f = match stick_figure(&walker, base, s.phi) {
            Ok(f) => f,
            Err(e) => {
                bad.get_or_insert(e.to_string());
                continue;
            }
        };
        // a window of one height for every frame: the first figure's and half a metre
        let h = *height_m.get_or_insert_with(|| {
            let zs = f.segments.iter().flatten().map(|p| p[1]);
            plot::span(zs).map_or(1.0, |(a, b)| b - a) + 0.5
        });
        let (x0, x1) = (f.hip[0] - BEHIND_M, f.hip[0] + AHEAD_M);
        let (z0, z1) = (base[1] - 0.25, base[1] - 0.25 + h);
        let inside = |p: &(f64, f64)| p.0 >= x0 && p.0 <= x1;
        let clamp = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            v.into_iter()
                .filter(inside)
                .map(|(x, z)| (x, z.clamp(z0, z1)))
                .collect()
        };
        let mut p = Panel::new(
            &format!("t = {:.2} s, step {}", stamp as f64 * 1e-9, s.step),
            Axis::new("x (m)").range(x0, x1),
            Axis::new("z (m)").range(z0, z1),
        )
        .legend(Legend::None);
        if let Some(t) = terrain {
            for run in t.outline(x0, x1) {
                p.push(Series::new("", clamp(run), Mark::Line, plot::GREY.mix(0.55)).size(5));
            }
        }
        if let Some((_, m)) = w.maps.iter().rev().find(|(t, _)| *t <= log) {
            let (a, b) = (m.extent_min.max(x0), m.extent_max.min(x1));
            if b > a {
                let seen = clip_polyline(&m.profile_x, &m.profile_z, a, b);
                p.push(Series::new("", clamp(seen), Mark::Line, plot::BLUE));
            }
        }
        let on_ground = |x: f64| (x, ground(x).unwrap_or(base[1]));
        if let Some((_, plan)) = w.plans.iter().rev().find(|(t, _)| *t <= log) {
            let rings = plan.footholds.iter().map(|&x| on_ground(x)).collect();
            p.push(Series::new("", clamp(rings), Mark::Rings, plot::BLUE).size(6));
        }
        let done = executed
            .iter()
            .filter(|(t, _)| *t <= stamp)
            .map(|&(_, x)| on_ground(x));
        p.push(Series::new("", clamp(done.collect()), Mark::Dots, plot::ORANGE).size(3));
        if f.segments
            .iter()
            .flatten()
            .all(|q| q[0] >= x0 && q[0] <= x1 && q[1] >= z0 && q[1] <= z1)
        {
            p.push(
                Series::new(
                    "",
                    plot::segment_points(&f.segments),
                    Mark::Segments,
                    plot::BLACK,
                )
                .size(3),
            );
        }
        let size = (
            FRAME_W,
            plot::to_scale_height((x0, x1), (z0, z1), FRAME_W as f64).round() as u32 + 40,
        );
        frames.push(Figure::single(size, p));
    }
    if frames.is_empty() {
        return Err(format!(
            "no sample draws as the {}: {}",
            walker.kind().name(),
            bad.unwrap_or_default()
        ));
    }
    Ok((frames, (every_s * 1e3).round() as u32))
}
