//! The thesis' figures that `footfall plan`, `curves` and `gap` draw, built from the reports the
//! planner returns and drawn by `footfall-plot`; nothing here computes physics.
//!
//! Plan (after the thesis' Fig 7.2 / 7.3): (a) the footholds of every SLQ iteration over the
//! terrain cost, (b) the cost per iteration, (c) the state deviation from the nominal gait per
//! step, scaled by its max, (d) the energy deviation from the seed per step, (e) the walker at
//! every planned touchdown over the terrain, shaded by its cost, to scale.
//!
//! Curves (Fig 5.4 - 5.6, 6.4, 6.5, App. C): the exact curves (solid) and our regressions (dashed)
//! for a few Δz or swing-leg lengths; for the NIP also the phase portrait with energy contours,
//! the separatrix E = mgl and the five steps of Fig 5.4 (hollow pre-impact, dashed impact, solid
//! stance).
//!
//! Gap (Fig 7.4): (a) the pre-impact energy per step by phase; (b) per step the foothold and the
//! curve-of-capture reach from it over the gap, and (c) the NIP at every touchdown over the
//! terrain and the gap, to scale.

use std::path::Path;

use footfall_model::figure::StickFigure;
use footfall_model::terrain::{Terrain, TerrainError};
use footfall_planner::curves::cgw::CgwCurvesReport;
use footfall_planner::curves::five_link::FiveLinkCurvesReport;
use footfall_planner::curves::nip::{CurvesReport, NipFigure, LEVELS, THETA_MAX};
use footfall_planner::curves::{CurveLine, FitReport};
use footfall_planner::gap::{GapReport, Phase};
use footfall_planner::plan_report::PlanReport;
use footfall_planner::terrain_cost::CostCloud;
use footfall_plot::{
    palette, ramp, range, segment_points, span, to_scale_height, Axis, Color, Figure, Legend, Mark,
    Panel, PlotError, RGBAColor, RGBColor, Series, BLACK, RED,
};

/// Why a figure was not written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Terrain(#[from] TerrainError),
}

pub type Result<T> = std::result::Result<T, FigureError>;

/// A figure of one panel over the whole page, written to `path`.
fn one_panel(path: &Path, title: &str, p: Panel) -> Result<()> {
    Ok(Figure::new(title, (1000, 700))
        .add([0.0, 0.0, 1.0, 1.0], p)
        .write(path)?)
}

/// Write the figure of a plan over `terrain` to `path`.
pub fn plan_figure(
    path: &Path,
    r: &PlanReport,
    cloud: &CostCloud,
    terrain: &Terrain,
) -> Result<()> {
    let title = format!(
        "footfall plan: {}, {} steps on \"{}\" — {} after {} iterations",
        r.model, r.steps, r.terrain_name, r.status, r.iterations
    );
    let xs = r
        .iteration_footholds
        .iter()
        .flatten()
        .chain(&r.nominal_footholds_x)
        .chain(&r.footholds_x)
        .copied()
        .chain([r.start_x_m]);
    let (x0, x1) = range(xs, false);
    let last = r.iteration_footholds.len().saturating_sub(1);
    let mut a = Panel::new(
        "(a) footholds per SLQ iteration (blue: seed ... red: final)",
        Axis::new("").range(x0, x1),
        Axis::new("SLQ iteration")
            .range(-0.6, last as f64 + 0.6)
            .integers(),
    )
    .legend(Legend::None);
    let rows = -0.6..last as f64 + 0.6;
    let nominal = r
        .nominal_footholds_x
        .iter()
        .flat_map(|&f| [(f, rows.start), (f, rows.end)]);
    a.push(Series::new("", nominal.collect(), Mark::Segments, BLACK.mix(0.35)).size(1));
    for (k, fs) in r.iteration_footholds.iter().enumerate() {
        let pts = fs.iter().map(|&f| (f, k as f64)).collect();
        let t = if last == 0 {
            1.0
        } else {
            k as f64 / last as f64
        };
        a.push(Series::new("", pts, Mark::Dots, ramp(t)).size(if k == last { 5 } else { 3 }));
    }
    let costs: Vec<(f64, f64)> = cloud.window(x0, x1).iter().map(|p| (p[0], p[1])).collect();
    let (_, c1) = range(costs.iter().map(|p| p.1), true);
    let mut cost = Panel::new(
        "terrain cost",
        Axis::new("x (m)").range(x0, x1),
        Axis::new("terrain cost").range(0.0, c1.max(1e-3)),
    )
    .legend(legend_corner(&costs, x0, x1));
    cost.push(Series::new("terrain cost", costs, Mark::Line, BLACK));
    let on_cost = |fs: &[f64]| fs.iter().map(|&f| (f, cloud.at(f))).collect();
    cost.push(Series::new(
        "nominal footholds (grey lines above)",
        on_cost(&r.nominal_footholds_x),
        Mark::Crosses,
        BLACK,
    ));
    cost.push(
        Series::new(
            "planned footholds",
            on_cost(&r.footholds_x),
            Mark::Dots,
            RED,
        )
        .size(6),
    );

    let log: Vec<(f64, f64)> = r
        .iteration_log
        .iter()
        .map(|l| (l.iteration as f64, l.cost))
        .collect();
    let (_, i1) = range(log.iter().map(|p| p.0), true);
    let mut b = Panel::new(
        "(b) cost per iteration",
        Axis::new("SLQ iteration")
            .range(-0.2, i1.max(1.0))
            .integers(),
        Axis::new("cost J"),
    );
    b.push(Series::new("", log, Mark::LineDots, palette(0)));

    let n_last = (r.states.len().max(2) - 1) as f64;
    let mut c = Panel::new(
        "(c) state deviation from the nominal gait, scaled by its max",
        // the legend sits right of the last step
        Axis::new("step n")
            .range(-0.2, 1.5 * n_last + 0.6)
            .integers(),
        Axis::new("(x_n - x_nom,n) / max |.|").range(-1.15, 1.15),
    );
    for i in 1..r.state_names.len() {
        let dev: Vec<f64> = r
            .states
            .iter()
            .zip(&r.nominal_states)
            .map(|(x, xd)| x[i] - xd[i])
            .collect();
        let scale = dev.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let pts = dev.iter().enumerate().map(|(n, d)| (n as f64, d / scale));
        let label = format!("{} (max {:.3e})", r.state_names[i], scale);
        c.push(Series::new(&label, pts.collect(), Mark::LineDots, palette(i - 1)).size(3));
    }

    let energy: Vec<(f64, f64)> = r
        .energy_deviation_j
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_finite())
        .map(|(n, &d)| ((n + 1) as f64, d))
        .collect();
    let xe = r.steps.max(1) as f64 + 0.2;
    let mut d = Panel::new(
        "(d) energy deviation from the seed per step",
        Axis::new("step n").range(0.8, xe).integers(),
        Axis::new("E_n - E_seed,n (J)").with_zero(),
    );
    d.push(Series::new(
        "",
        vec![(0.8, 0.0), (xe, 0.0)],
        Mark::Thin,
        BLACK.mix(0.4),
    ));
    d.push(Series::new("", energy, Mark::LineDots, palette(4)));

    let figures: Vec<(RGBAColor, &StickFigure)> = r
        .touchdown_figures
        .iter()
        .enumerate()
        .filter_map(|(n, f)| {
            f.as_ref()
                .map(|f| (ramp(n as f64 / r.steps.max(1) as f64), f))
        })
        .collect();
    let cost_at = |x: f64| cloud.at(x) / c1.max(1e-9);
    let (e, e_px) = walker_panel(
        "(e) the walker at every planned touchdown (blue: start ... red: last), over the terrain shaded by its cost",
        &terrain.outline(x0, x1),
        (x0, x1),
        &figures,
        &cost_at,
    );
    let top = 1000.0 / (1000.0 + e_px);
    let at = |y: f64| y * top;
    Figure::new(&title, (1400, (1000.0 + e_px).round() as u32))
        .add([0.0, 0.0, 0.5, at(0.3)], a)
        .add([0.0, at(0.3), 0.5, at(0.5)], cost)
        .add([0.5, 0.0, 1.0, at(0.5)], b)
        .add([0.0, at(0.5), 0.5, top], c)
        .add([0.5, at(0.5), 1.0, top], d)
        .add([0.0, top, 1.0, 1.0], e)
        .write(path)?;
    Ok(())
}

/// A panel that draws walkers (each in its colour) to scale over the ground (`ground`, a
/// polyline), the ground shaded red by `shade` in [0, 1] (the terrain cost; 0 draws nothing);
/// and that panel's height for the page's width of 1400 px. Figures not wholly within `x` are
/// left out (a panel draws nothing outside itself).
fn walker_panel(
    title: &str,
    ground: &[Vec<(f64, f64)>],
    x: (f64, f64),
    figures: &[(RGBAColor, &StickFigure)],
    shade: &dyn Fn(f64) -> f64,
) -> (Panel, f64) {
    let inside = |f: &StickFigure| {
        f.segments
            .iter()
            .flatten()
            .all(|p| p[0] >= x.0 && p[0] <= x.1)
    };
    let zs = ground.iter().flatten().map(|p| p.1).chain(
        figures
            .iter()
            .flat_map(|(_, f)| f.segments.iter().flatten().map(|p| p[1])),
    );
    let (za, zb) = span(zs).unwrap_or((-0.1, 1.0));
    let z = (za - 0.08, zb + 0.08);
    let mut p = Panel::new(
        title,
        Axis::new("x (m)").range(x.0, x.1),
        Axis::new("z (m)").range(z.0, z.1),
    )
    .legend(Legend::None);
    const BANDS: usize = 300;
    let w = (x.1 - x.0) / BANDS as f64;
    for k in 0..BANDS {
        let (a, b) = (x.0 + k as f64 * w, x.0 + (k + 1) as f64 * w);
        let c = shade(0.5 * (a + b)).clamp(0.0, 1.0);
        if c > 1e-3 {
            p.push(Series::new(
                "",
                vec![(a, 0.0), (b, 0.0)],
                Mark::Bands,
                RED.mix(0.35 * c),
            ));
        }
    }
    for run in ground {
        p.push(Series::new("", run.clone(), Mark::Line, BLACK));
    }
    for (colour, f) in figures.iter().filter(|(_, f)| inside(f)) {
        p.push(Series::new("", segment_points(&f.segments), Mark::Segments, *colour).size(2));
        let feet = vec![
            (f.stance_foot[0], f.stance_foot[1]),
            (f.swing_foot[0], f.swing_foot[1]),
        ];
        p.push(Series::new("", feet, Mark::Dots, *colour).size(3));
    }
    let h = to_scale_height(x, z, 1400.0);
    (p, h)
}

/// Where the legend of the cost curve goes: above the half of the x range with the lower cost.
fn legend_corner(pts: &[(f64, f64)], x0: f64, x1: f64) -> Legend {
    let mid = 0.5 * (x0 + x1);
    let peak = |left: bool| {
        pts.iter()
            .filter(|p| (p.0 < mid) == left)
            .fold(0.0_f64, |m, p| m.max(p.1))
    };
    if peak(true) <= peak(false) {
        Legend::UpperLeft
    } else {
        Legend::UpperRight
    }
}

/// Δx over E: the exact curve (solid) and the regression (dashed) per line.
fn curve_panel(title: &str, x_label: &str, f: &FitReport, lines: &[CurveLine]) -> Panel {
    let [e0, e1] = f.domain_e_j;
    let mut p = Panel::new(
        title,
        Axis::new(x_label).range(e0, e1),
        Axis::new("step Δx (m)").with_zero(),
    )
    .legend(Legend::LowerRight);
    for (k, l) in lines.iter().enumerate() {
        for (i, run) in l.exact.iter().enumerate() {
            let name = if i == 0 {
                format!("Δz = {:+.2} m", l.dz)
            } else {
                String::new()
            };
            p.push(Series::new(&name, run.clone(), Mark::Line, palette(k)));
        }
        for run in &l.fit {
            p.push(Series::new("", run.clone(), Mark::Dashed, palette(k)));
        }
    }
    p
}

/// Write the NIP curves figure to `path`.
pub fn curves_figure(path: &Path, r: &CurvesReport, d: &NipFigure) -> Result<()> {
    let title = format!(
        "footfall curves: NIP, mgl = {} J, l = {} m — exact curves, order {} / {} regressions, Fig 5.4 cases",
        r.parameters.mgl_j, r.parameters.leg_m, r.capture.order, r.equal_energy.order
    );
    let e = "pre-impact energy E⁻ (J)";
    let a = curve_panel(
        "(a) curve of capture (E⁺ = mgl): solid exact, dashed regression",
        e,
        &r.capture,
        &d.capture_lines,
    );
    let b = curve_panel(
        "(b) curve of equal energy (E⁺ = E⁻): solid exact, dashed regression",
        e,
        &r.equal_energy,
        &d.equal_lines,
    )
    .legend(Legend::UpperRight);
    let mgl = r.parameters.mgl_j;
    let wmax = d.rate_max;
    let mut c = Panel::new(
        &format!(
            "(c) phase portrait (Fig 5.6), the steps of Fig 5.4 from E⁻ = {} J, Δz = {} m: \
             hollow pre-impact, dashed impact, solid stance",
            r.phase_e_minus_j, r.phase_dz_m
        ),
        Axis::new("stance leg angle θ from the vertical (rad, positive leaning back)")
            .range(-THETA_MAX, THETA_MAX),
        Axis::new("θ̇ (rad/s)").range(-wmax, wmax),
    )
    .legend(Legend::UpperLeft);
    let contours = format!(
        "energy contours {} J",
        LEVELS.map(|l| l.to_string()).join(", ")
    );
    let named = |k: usize, name: &str| {
        if k == 0 {
            name.to_string()
        } else {
            String::new()
        }
    };
    for (j, (_, runs)) in d.levels.iter().enumerate() {
        for (k, run) in runs.iter().enumerate() {
            let name = named(j + k, &contours);
            c.push(Series::new(&name, run.clone(), Mark::Thin, BLACK.mix(0.35)));
        }
    }
    for (k, run) in d.separatrix.iter().enumerate() {
        let name = named(k, &format!("separatrix E = mgl = {mgl} J"));
        c.push(Series::new(&name, run.clone(), Mark::Line, BLACK));
    }
    let before = format!("E⁻ = {} J (before the impacts)", r.phase_e_minus_j);
    for (k, run) in d.e_minus.iter().enumerate() {
        let name = named(k, &before);
        c.push(Series::new(
            &name,
            run.clone(),
            Mark::Dashed,
            RGBColor(120, 120, 120),
        ));
    }
    for (k, case) in r.phase_cases.iter().enumerate() {
        let pre = (case.pre_impact[0], case.pre_impact[1]);
        let post = (case.post_impact[0], case.post_impact[1]);
        c.push(Series::new("", vec![pre, post], Mark::Dashed, palette(k)));
        c.push(Series::new("", vec![pre], Mark::Rings, palette(k)).size(5));
        c.push(Series::new("", vec![post], Mark::Dots, palette(k)).size(5));
        let path = case
            .path
            .iter()
            .copied()
            .filter(|p| p.0.abs() <= THETA_MAX && p.1.abs() <= wmax);
        let name = format!(
            "({}) Δx = {:.3} m, {}: E⁺ = {:.2} J, {}",
            case.case, case.dx_m, case.description, case.e_plus_j, case.fate
        );
        c.push(Series::new(&name, path.collect(), Mark::Line, palette(k)).size(3));
    }
    Figure::new(&title, (1500, 1150))
        .add([0.0, 0.0, 0.5, 0.5], a)
        .add([0.5, 0.0, 1.0, 0.5], b)
        .add([0.0, 0.5, 1.0, 1.0], c)
        .write(path)?;
    Ok(())
}

/// Write the CGW curve-of-capture figure to `path`: Δx over E_[n-1] at the low end, middle and
/// high end of the sampled Δz, exact (solid) and the regression (dashed).
pub fn cgw_curves_figure(path: &Path, r: &CgwCurvesReport, lines: &[CurveLine]) -> Result<()> {
    let title = format!(
        "footfall curves: CGW under policy U (K_p2 = {}, K_d2 = {}, x_step^d = {} m), order {} regression",
        r.policy.kp2, r.policy.kd2, r.policy.step_target, r.capture.order
    );
    let p = curve_panel(
        "curve of capture (walks on / falls back; E = pre-impact kinetic energy): solid exact, dashed regression",
        "pre-impact energy E⁻ (J)",
        &r.capture,
        lines,
    );
    one_panel(path, &title, p)
}

/// Write the 5-link figure: Δx_cp over E_[n-1], one colour per sampled swing-leg length, the
/// samples (dots) and the regression (dashed).
pub fn five_link_curves_figure(path: &Path, r: &FiveLinkCurvesReport) -> Result<()> {
    let f = &r.capture;
    let title = format!(
        "footfall curves: 5-link capture boundary vs swing-leg length at touchdown (Fig 6.5), order {} regression",
        f.order
    );
    let [e0, e1] = f.domain_e_j;
    let mut ls: Vec<f64> = r.samples.iter().map(|s| s[1]).collect();
    ls.sort_by(f64::total_cmp);
    ls.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let mut p = Panel::new(
        "curve of capture (walks on / falls back; E = pre-impact kinetic energy): dots simulated, dashed regression",
        Axis::new("pre-impact kinetic energy E_[n-1] (J)").range(e0, e1),
        Axis::new("step Δx (m)"),
    )
    .legend(Legend::LowerRight);
    for (k, &l) in ls.iter().enumerate() {
        let t = if ls.len() > 1 {
            k as f64 / (ls.len() - 1) as f64
        } else {
            0.0
        };
        let fit = (0..41).map(|i| {
            let e = e0 + (e1 - e0) * i as f64 / 40.0;
            (e, f.regression.eval(e, l))
        });
        let name = format!("l_swing = {l:.3}");
        p.push(Series::new(&name, fit.collect(), Mark::Dashed, ramp(t)));
        let dots = r.samples.iter().filter(|s| (s[1] - l).abs() < 1e-12);
        p.push(Series::new(
            "",
            dots.map(|s| (s[0], s[2])).collect(),
            Mark::Dots,
            ramp(t),
        ));
    }
    one_panel(path, &title, p)
}

fn phase_colour(p: Phase) -> RGBColor {
    match p {
        Phase::Nominal => RGBColor(110, 110, 110),
        Phase::Accumulate => footfall_plot::BLUE,
        Phase::Cross => RED,
        Phase::Shed => footfall_plot::ORANGE,
    }
}

const PHASES: [Phase; 4] = [Phase::Nominal, Phase::Accumulate, Phase::Cross, Phase::Shed];

/// Write the gap figure to `path`.
pub fn gap_figure(path: &Path, r: &GapReport) -> Result<()> {
    let c = &r.crossing;
    let title = format!(
        "footfall gap: NIP over the gap [{}, {}] m at {} J nominal, slope {:.2}° — {}",
        c.gap[0],
        c.gap[1],
        r.nominal_energy_j,
        r.slope_rad.to_degrees(),
        r.outcome()
    );
    let n = c.steps.len().max(1) as f64;
    let energies = c.steps.iter().map(|s| s.energy_j);
    let (_, y1) = range(
        energies
            .clone()
            .chain(c.energy_after_j)
            .chain([r.nominal_energy_j, r.mgl_j]),
        false,
    );
    let y0 = r.mgl_j.min(energies.fold(f64::INFINITY, f64::min)) - 0.3;
    let mut a = Panel::new(
        "(a) pre-impact energy per step, by phase (dashed: nominal, black: mgl)",
        Axis::new("step n").range(0.4, n + 0.6).integers(),
        Axis::new("E⁻ (J)").range(y0, y1),
    )
    .legend(Legend::UpperLeft);
    let of = |p: Phase| c.steps.iter().filter(move |s| s.phase == p);
    for p in PHASES {
        let bars = of(p).map(|s| (s.step as f64, s.energy_j)).collect();
        a.push(Series::new(p.name(), bars, Mark::Bars, phase_colour(p)));
    }
    let across = |e: f64| vec![(0.4, e), (n + 0.6, e)];
    a.push(Series::new("", across(r.nominal_energy_j), Mark::Dashed, BLACK).size(1));
    a.push(Series::new("", across(r.mgl_j), Mark::Thin, BLACK));
    if let (Some(k), Some(e)) = (c.crossing_step, c.energy_after_j) {
        let name = format!("E⁺ after the crossing, {e:.2} J");
        a.push(Series::new(&name, vec![(k as f64, e)], Mark::Crosses, BLACK).size(7));
    }

    let terrain = footfall_planner::gap::gap_terrain(r.slope_rad, c.gap)?;
    let xs = c
        .steps
        .iter()
        .flat_map(|s| [s.foothold_x, s.foothold_x + s.capture_dx.unwrap_or(0.0)])
        .chain([r.start_x_m, c.gap[0], c.gap[1]]);
    let (x0, x1) = range(xs, false);
    let mut b = Panel::new(
        "(b) footholds per step and the curve-of-capture reach from each (the longest safe next step)",
        Axis::new("").range(x0, x1),
        Axis::new("step n").range(0.4, n + 0.6).integers(),
    )
    .legend(Legend::None);
    let gap = vec![(c.gap[0], 0.0), (c.gap[1], 0.0)];
    b.push(Series::new("", gap.clone(), Mark::Bands, RED.mix(0.12)));
    let gap_name = format!("gap [{}, {}] m", c.gap[0], c.gap[1]);
    for p in PHASES {
        let colour = phase_colour(p);
        let reach = of(p).filter_map(|s| s.capture_dx.map(|c| (s, c)));
        let spans = reach.clone().flat_map(|(s, c)| {
            [
                (s.foothold_x, s.step as f64),
                (s.foothold_x + c, s.step as f64),
            ]
        });
        b.push(Series::new(
            "",
            spans.collect(),
            Mark::Segments,
            colour.mix(0.6),
        ));
        let ticks = reach.flat_map(|(s, c)| {
            let (x, y) = (s.foothold_x + c, s.step as f64);
            [(x, y - 0.25), (x, y + 0.25)]
        });
        b.push(Series::new("", ticks.collect(), Mark::Segments, colour));
        let feet = of(p).map(|s| (s.foothold_x, s.step as f64)).collect();
        b.push(Series::new("", feet, Mark::Dots, colour).size(5));
    }
    let figures: Vec<(RGBAColor, &StickFigure)> = c
        .steps
        .iter()
        .zip(&r.touchdown_figures)
        .filter_map(|(s, f)| f.as_ref().map(|f| (phase_colour(s.phase).to_rgba(), f)))
        .collect();
    let (mut ground, ground_px) = walker_panel(
        "(c) the NIP at every touchdown, coloured by phase, over the terrain and the gap (to scale)",
        &terrain.outline(x0, x1),
        (x0, x1),
        &figures,
        &|_| 0.0,
    );
    ground.legend = Legend::LowerLeft;
    ground
        .series
        .insert(0, Series::new(&gap_name, gap, Mark::Bands, RED.mix(0.25)));
    for p in PHASES {
        let feet = of(p).map(|s| (s.foothold_x, terrain.height(s.foothold_x)));
        let name = format!("{} footholds", p.name());
        ground.push(Series::new(&name, feet.collect(), Mark::Dots, phase_colour(p)).size(5));
    }
    // (a) and (b) over 780 px as before, (c) to scale below
    let height = 780.0 + ground_px;
    let top = 780.0 / height;
    Figure::new(&title, (1400, height.round() as u32))
        .add([0.0, 0.0, 1.0, 0.42 / 0.78 * top], a)
        .add([0.0, 0.42 / 0.78 * top, 1.0, top], b)
        .add([0.0, top, 1.0, 1.0], ground)
        .write(path)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_model::poincare::JacobianMethod;
    use footfall_model::{ModelKind, Terrain};
    use footfall_planner::curves::{cgw, five_link, nip, serial_map};
    use footfall_planner::plan_report::PlanSetup;

    fn svg(name: &str, write: impl FnOnce(&Path) -> Result<()>) -> String {
        let dir = std::env::temp_dir().join(format!("footfall-figures-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        write(&path).unwrap();
        std::fs::read_to_string(&path).unwrap()
    }

    fn has_panels(text: &str, panels: &[&str]) {
        assert!(text.contains("<svg"), "{text:.200}");
        for p in panels {
            assert!(text.contains(p), "panel {p} missing");
        }
    }

    #[test]
    fn a_plan_is_drawn_in_four_panels() {
        let mut s = PlanSetup::new(
            ModelKind::Cgw,
            Terrain::flat(),
            3,
            0.0,
            JacobianMethod::Analytic,
        )
        .unwrap();
        let r = s.solve_report("flat").unwrap();
        let text = svg("plan.svg", |p| plan_figure(p, &r, &s.cloud, &s.terrain));
        has_panels(
            &text,
            &[
                "(a) footholds",
                "(b) cost",
                "(c) state",
                "(d) energy",
                "(e) the walker",
            ],
        );
        // a walker at each planned touchdown, its swing foot on the planned foothold
        let drawn: Vec<&StickFigure> = r.touchdown_figures.iter().flatten().collect();
        assert_eq!(drawn.len(), r.steps + 1);
        for (f, x) in drawn[1..].iter().zip(&r.footholds_x) {
            assert!((f.swing_foot[0] - x).abs() < 1e-9, "{f:?} vs {x}");
        }
    }

    #[test]
    fn the_gap_crossing_is_drawn_by_phase() {
        let r = footfall_planner::gap::walk_gap(
            3f64.to_radians(),
            footfall_planner::gap::DEFAULT_GAP,
            footfall_planner::gap::DEFAULT_ENERGY,
        )
        .unwrap();
        let text = svg("gap.svg", |p| gap_figure(p, &r));
        has_panels(
            &text,
            &[
                "(a) pre-impact energy",
                "(b) footholds",
                "(c) the NIP",
                "accumulate",
            ],
        );
        // the NIP at every touchdown, both feet down: the swing foot on the step's foothold,
        // the stance foot on the one before
        assert_eq!(r.touchdown_figures.len(), r.crossing.steps.len());
        for (s, f) in r.crossing.steps.iter().zip(&r.touchdown_figures) {
            let f = f.as_ref().unwrap();
            assert!((f.swing_foot[0] - s.foothold_x).abs() < 1e-9, "{s:?} {f:?}");
            assert!((f.stance_foot[0] - (s.foothold_x - s.step_m)).abs() < 1e-9);
        }
        let png =
            std::env::temp_dir().join(format!("footfall-figures-{}/gap.png", std::process::id()));
        gap_figure(&png, &r).unwrap();
        assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    }

    #[test]
    fn the_curves_of_the_three_models_are_drawn() {
        let req = nip::CurvesRequest {
            order: 4,
            order_equal: 2,
            grid: 9,
        };
        let r = nip::nip_curves(&req, &|_| {}).unwrap();
        let d = nip::nip_figure(&r).unwrap();
        let text = svg("nip.svg", |p| curves_figure(p, &r, &d));
        has_panels(
            &text,
            &["(a) curve of capture", "(b) curve of equal", "(c) phase"],
        );
        let r = cgw::cgw_curves(3, 5, &serial_map, &|_| {}).unwrap();
        let lines = cgw::cgw_curve_lines(&r, &serial_map).unwrap();
        let text = svg("cgw.svg", |p| cgw_curves_figure(p, &r, &lines));
        has_panels(&text, &["policy U", "curve of capture"]);
        let r = five_link::five_link_curves(2, 3, &serial_map, &|_| {}).unwrap();
        let text = svg("five.svg", |p| five_link_curves_figure(p, &r));
        has_panels(&text, &["Fig 6.5", "l_swing = "]);
    }
}
