//! The `footfall curves --plot` and `footfall gap --plot` figures.
//!
//! Curves (thesis Fig 5.4 - 5.6, App. C): (a) the curve of capture Δx over E for a few Δz, exact
//! (solid) and our regression (dashed); (b) the curve of equal energy likewise; (c) the NIP phase
//! portrait (θ, θ̇) with energy contours, the separatrix E = mgl and the five steps of Fig 5.4
//! from E⁻ = 12 J, Δz = -0.1 m: pre-impact point (hollow), impact jump (dashed), post-impact
//! stance phase (solid).
//!
//! Gap (thesis Fig 7.4): (a) the pre-impact energy per step, coloured by phase; (b) per step the
//! foothold and the curve-of-capture reach from it, over the gap; the terrain with the footholds.

use std::path::Path;

use anyhow::Result;
use footfall_planner::gap::Phase;
use plotters::prelude::*;

use crate::gap_cmd::{phase_name, GapReport};
use crate::plot::{integer_label, range, write_svg, Area, FONT};
use footfall_planner::curves::cgw::CgwCurvesReport;
use footfall_planner::curves::five_link::FiveLinkCurvesReport;
use footfall_planner::curves::nip::{CurvesReport, NipFigure, LEVELS, THETA_MAX};
use footfall_planner::curves::{CurveLine, FitReport};

fn line_colour(k: usize) -> RGBColor {
    const C: [RGBColor; 5] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
    ];
    C[k % C.len()]
}

/// Write the curves figure to `path`.
pub fn curves_figure(path: &Path, r: &CurvesReport, d: &NipFigure) -> Result<()> {
    write_svg(path, (1500, 1150), |root| draw_curves(root, r, d))
}

fn draw_curves(root: &Area, r: &CurvesReport, d: &NipFigure) -> Result<()> {
    root.fill(&WHITE)?;
    let title = format!(
        "footfall curves: NIP, mgl = {} J, l = {} m — exact curves, order {} / {} regressions, Fig 5.4 cases",
        r.parameters.mgl_j, r.parameters.leg_m, r.capture.order, r.equal_energy.order
    );
    let root = root.titled(&title, (FONT, 22))?;
    let (top, bottom) = root.split_vertically(root.relative_to_height(0.5));
    let (left, right) = top.split_horizontally(top.relative_to_width(0.5));
    curve_panel(
        &left,
        &r.capture,
        &d.capture_lines,
        "(a) curve of capture (E⁺ = mgl): solid exact, dashed regression",
        SeriesLabelPosition::LowerRight,
    )?;
    curve_panel(
        &right,
        &r.equal_energy,
        &d.equal_lines,
        "(b) curve of equal energy (E⁺ = E⁻): solid exact, dashed regression",
        SeriesLabelPosition::UpperRight,
    )?;
    phase_panel(&bottom, r, d)?;
    Ok(())
}

/// Write the CGW curve-of-capture figure to `path`: Δx over E_[n-1] at the low end, middle and
/// high end of the sampled Δz, exact (solid) and the regression (dashed).
pub fn cgw_curves_figure(path: &Path, r: &CgwCurvesReport, lines: &[CurveLine]) -> Result<()> {
    let draw = |root: &Area| -> Result<()> {
        root.fill(&WHITE)?;
        let title = format!(
            "footfall curves: CGW under policy U (K_p2 = {}, K_d2 = {}, x_step^d = {} m), order {} regression",
            r.policy.kp2, r.policy.kd2, r.policy.step_target, r.capture.order
        );
        let root = root.titled(&title, (FONT, 20))?;
        curve_panel(
            &root,
            &r.capture,
            lines,
            "curve of capture (walks on / falls back; E = pre-impact kinetic energy): solid exact, dashed regression",
            SeriesLabelPosition::LowerRight,
        )
    };
    write_svg(path, (1000, 700), draw)
}

fn curve_panel(
    area: &Area,
    f: &FitReport,
    lines: &[CurveLine],
    caption: &str,
    legend: SeriesLabelPosition,
) -> Result<()> {
    let ys = lines
        .iter()
        .flat_map(|l| l.exact.iter().chain(&l.fit).flatten().map(|p| p.1));
    let (y0, y1) = range(ys, true);
    let [e0, e1] = f.domain_e_j;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 17))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(e0..e1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("pre-impact energy E⁻ (J)")
        .y_desc("step Δx (m)")
        .light_line_style(WHITE)
        .draw()?;
    for (k, l) in lines.iter().enumerate() {
        let colour = line_colour(k);
        let mut first = true;
        for run in &l.exact {
            let s = chart.draw_series(LineSeries::new(run.clone(), colour.stroke_width(2)))?;
            if first {
                s.label(format!("Δz = {:+.2} m", l.dz))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                first = false;
            }
        }
        for run in &l.fit {
            chart.draw_series(DashedLineSeries::new(
                run.clone(),
                6,
                4,
                colour.stroke_width(2),
            ))?;
        }
    }
    chart
        .configure_series_labels()
        .position(legend)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()?;
    Ok(())
}

fn phase_panel(area: &Area, r: &CurvesReport, d: &NipFigure) -> Result<()> {
    let mgl = r.parameters.mgl_j;
    let wmax = d.rate_max;
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "(c) phase portrait (Fig 5.6), the steps of Fig 5.4 from E⁻ = {} J, Δz = {} m: \
                 hollow pre-impact, dashed impact, solid stance",
                r.phase_e_minus_j, r.phase_dz_m
            ),
            (FONT, 17),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-THETA_MAX..THETA_MAX, -wmax..wmax)?;
    chart
        .configure_mesh()
        .x_desc("stance leg angle θ from the vertical (rad, positive leaning back)")
        .y_desc("θ̇ (rad/s)")
        .light_line_style(WHITE)
        .draw()?;
    let grey = BLACK.mix(0.35);
    for (level, runs) in &d.levels {
        for (k, run) in runs.iter().enumerate() {
            let s = chart.draw_series(LineSeries::new(run.clone(), grey.stroke_width(1)))?;
            if *level == LEVELS[0] && k == 0 {
                s.label(format!(
                    "energy contours {} J",
                    LEVELS.map(|l| l.to_string()).join(", ")
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(1))
                });
            }
        }
    }
    for (k, run) in d.separatrix.iter().enumerate() {
        let s = chart.draw_series(LineSeries::new(run.clone(), BLACK.stroke_width(2)))?;
        if k == 0 {
            s.label(format!("separatrix E = mgl = {mgl} J"))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
    }
    let e_minus = r.phase_e_minus_j;
    let pre_colour = RGBColor(120, 120, 120);
    for (k, run) in d.e_minus.iter().enumerate() {
        let s = chart.draw_series(DashedLineSeries::new(
            run.clone(),
            4,
            4,
            pre_colour.stroke_width(2),
        ))?;
        if k == 0 {
            s.label(format!("E⁻ = {e_minus} J (before the impacts)"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], pre_colour.stroke_width(2))
                });
        }
    }
    for (k, c) in r.phase_cases.iter().enumerate() {
        let colour = line_colour(k);
        let pre = (c.pre_impact[0], c.pre_impact[1]);
        let post = (c.post_impact[0], c.post_impact[1]);
        chart.draw_series(DashedLineSeries::new(
            [pre, post],
            5,
            3,
            colour.stroke_width(2),
        ))?;
        chart.draw_series([Circle::new(pre, 5, colour.stroke_width(2))])?;
        chart.draw_series([Circle::new(post, 5, colour.filled())])?;
        let path: Vec<(f64, f64)> = c
            .path
            .iter()
            .copied()
            .filter(|p| p.0.abs() <= THETA_MAX && p.1.abs() <= wmax)
            .collect();
        chart
            .draw_series(LineSeries::new(path, colour.stroke_width(3)))?
            .label(format!(
                "({}) Δx = {:.3} m, {}: E⁺ = {:.2} J, {}",
                c.case, c.dx_m, c.description, c.e_plus_j, c.fate
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()?;
    Ok(())
}

/// One decimal, without "-0.0".
fn no_negative_zero(v: &f64) -> String {
    format!("{:.1}", if v.abs() < 0.05 { 0.0 } else { *v })
}

fn phase_colour(p: Phase) -> RGBColor {
    match p {
        Phase::Nominal => RGBColor(110, 110, 110),
        Phase::Accumulate => RGBColor(31, 119, 180),
        Phase::Cross => RGBColor(214, 39, 40),
        Phase::Shed => RGBColor(255, 127, 14),
    }
}

const PHASES: [Phase; 4] = [Phase::Nominal, Phase::Accumulate, Phase::Cross, Phase::Shed];

/// Write the gap figure to `path`.
pub fn gap_figure(path: &Path, r: &GapReport) -> Result<()> {
    write_svg(path, (1400, 1000), |root| draw_gap(root, r))
}

fn draw_gap(root: &Area, r: &GapReport) -> Result<()> {
    root.fill(&WHITE)?;
    let title = format!(
        "footfall gap: NIP over the gap [{}, {}] m at {} J nominal, slope {:.2}° — {}",
        r.gap[0],
        r.gap[1],
        r.nominal_energy_j,
        r.slope_rad.to_degrees(),
        crate::gap_cmd::outcome(r)
    );
    let root = root.titled(&title, (FONT, 20))?;
    let (top, bottom) = root.split_vertically(root.relative_to_height(0.42));
    energy_panel(&top, r)?;
    footholds_panel(&bottom, r)?;
    Ok(())
}

fn energy_panel(area: &Area, r: &GapReport) -> Result<()> {
    let n = r.steps.len().max(1) as f64;
    let energies = r
        .steps
        .iter()
        .map(|s| s.energy_j)
        .chain(r.energy_after_j)
        .chain([r.nominal_energy_j, r.mgl_j]);
    let (_, y1) = range(energies, false);
    let y0 = r.mgl_j.min(
        r.steps
            .iter()
            .map(|s| s.energy_j)
            .fold(f64::INFINITY, f64::min),
    ) - 0.3;
    let mut chart = ChartBuilder::on(area)
        .caption(
            "(a) pre-impact energy per step, by phase (dashed: nominal, black: mgl)",
            (FONT, 17),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.4..n + 0.6, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("step n")
        .y_desc("E⁻ (J)")
        .x_label_formatter(&integer_label)
        .light_line_style(WHITE)
        .draw()?;
    for p in PHASES {
        let colour = phase_colour(p);
        let bars: Vec<_> = r
            .steps
            .iter()
            .filter(|s| s.phase == p)
            .map(|s| {
                let x = s.step as f64;
                Rectangle::new([(x - 0.35, y0), (x + 0.35, s.energy_j)], colour.filled())
            })
            .collect();
        if bars.is_empty() {
            continue;
        }
        chart
            .draw_series(bars)?
            .label(phase_name(p))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
    }
    chart.draw_series(DashedLineSeries::new(
        [(0.4, r.nominal_energy_j), (n + 0.6, r.nominal_energy_j)],
        6,
        4,
        BLACK.stroke_width(1),
    ))?;
    chart.draw_series(LineSeries::new(
        [(0.4, r.mgl_j), (n + 0.6, r.mgl_j)],
        BLACK.stroke_width(1),
    ))?;
    if let (Some(k), Some(e)) = (r.crossing_step, r.energy_after_j) {
        chart
            .draw_series([Cross::new((k as f64, e), 7, BLACK.stroke_width(2))])?
            .label(format!("E⁺ after the crossing, {e:.2} J"))
            .legend(|(x, y)| Cross::new((x + 7, y), 5, BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()?;
    Ok(())
}

fn footholds_panel(area: &Area, r: &GapReport) -> Result<()> {
    let terrain = crate::gap_cmd::terrain(r.slope_rad, r.gap)?;
    let xs = r
        .steps
        .iter()
        .flat_map(|s| [s.foothold_x, s.foothold_x + s.capture_dx.unwrap_or(0.0)])
        .chain([r.start_x_m, r.gap[0], r.gap[1]]);
    let (x0, x1) = range(xs, false);
    let rows = r.steps.len().max(1) as f64;
    let (upper, lower) = area.split_vertically(area.relative_to_height(0.62));

    // per step: the foothold and the reach of the curve of capture from it
    let mut chart = ChartBuilder::on(&upper)
        .caption(
            "(b) footholds per step and the curve-of-capture reach from each (the longest safe next step)",
            (FONT, 17),
        )
        .margin(12)
        .margin_bottom(0)
        .x_label_area_size(0)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, 0.4..rows + 0.6)?;
    chart
        .configure_mesh()
        .y_desc("step n")
        .y_label_formatter(&integer_label)
        .light_line_style(WHITE)
        .draw()?;
    chart.draw_series([Rectangle::new(
        [(r.gap[0], 0.4), (r.gap[1], rows + 0.6)],
        RED.mix(0.12).filled(),
    )])?;
    for s in &r.steps {
        let colour = phase_colour(s.phase);
        let y = s.step as f64;
        if let Some(c) = s.capture_dx {
            chart.draw_series([PathElement::new(
                vec![(s.foothold_x, y), (s.foothold_x + c, y)],
                colour.mix(0.6).stroke_width(2),
            )])?;
            chart.draw_series([PathElement::new(
                vec![(s.foothold_x + c, y - 0.25), (s.foothold_x + c, y + 0.25)],
                colour.stroke_width(2),
            )])?;
        }
        chart.draw_series([Circle::new((s.foothold_x, y), 5, colour.filled())])?;
    }

    // the terrain, the gap and the footholds on it
    let hs: Vec<f64> = [x0, x1].iter().map(|&x| terrain.height(x)).collect();
    let (z0, z1) = range(hs.iter().copied().chain([hs[0] + 0.1, hs[1] - 0.25]), false);
    let mut chart = ChartBuilder::on(&lower)
        .margin(12)
        .margin_top(4)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, z0..z1)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("z (m)")
        .y_label_formatter(&no_negative_zero)
        .light_line_style(WHITE)
        .draw()?;
    let ground = |a: f64, b: f64| -> Vec<(f64, f64)> {
        (0..=50)
            .map(|i| {
                let x = a + (b - a) * i as f64 / 50.0;
                (x, terrain.height(x))
            })
            .collect()
    };
    chart
        .draw_series(LineSeries::new(
            ground(x0, r.gap[0].max(x0)),
            BLACK.stroke_width(2),
        ))?
        .label("ground")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    chart.draw_series(LineSeries::new(
        ground(r.gap[1].min(x1), x1),
        BLACK.stroke_width(2),
    ))?;
    chart
        .draw_series([Rectangle::new(
            [(r.gap[0], terrain.height(r.gap[0])), (r.gap[1], z0)],
            RED.mix(0.25).filled(),
        )])?
        .label(format!("gap [{}, {}] m", r.gap[0], r.gap[1]))
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], RED.mix(0.25).filled()));
    for p in PHASES {
        let colour = phase_colour(p);
        let pts: Vec<_> = r
            .steps
            .iter()
            .filter(|s| s.phase == p)
            .map(|s| {
                Circle::new(
                    (s.foothold_x, terrain.height(s.foothold_x)),
                    5,
                    colour.filled(),
                )
            })
            .collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(pts)?
            .label(format!("{} footholds", phase_name(p)))
            .legend(move |(x, y)| Circle::new((x + 7, y), 5, colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()?;
    Ok(())
}

/// Write the 5-link figure: Δx_cp over E_[n-1], one colour per sampled swing-leg length, the
/// samples (dots) and the regression (dashed).
pub fn five_link_curves_figure(path: &Path, r: &FiveLinkCurvesReport) -> Result<()> {
    let draw = |root: &Area| -> Result<()> {
        root.fill(&WHITE)?;
        let f = &r.capture;
        let title = format!(
            "footfall curves: 5-link capture boundary vs swing-leg length at touchdown (Fig 6.5), order {} regression",
            f.order
        );
        let root = root.titled(&title, (FONT, 20))?;
        let [e0, e1] = f.domain_e_j;
        let mut ls: Vec<f64> = r.samples.iter().map(|s| s[1]).collect();
        ls.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        ls.sort_by(f64::total_cmp);
        ls.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let n = 41;
        let fit_line = |l: f64| -> Vec<(f64, f64)> {
            (0..n)
                .map(|i| {
                    let e = e0 + (e1 - e0) * i as f64 / (n - 1) as f64;
                    (e, f.regression.eval(e, l))
                })
                .collect()
        };
        let ys = r.samples.iter().map(|s| s[2]).chain(
            ls.iter()
                .flat_map(|&l| fit_line(l).into_iter().map(|p| p.1)),
        );
        let (y0, y1) = range(ys, false);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "curve of capture (walks on / falls back; E = pre-impact kinetic energy): dots simulated, dashed regression",
                (FONT, 17),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(e0..e1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("pre-impact kinetic energy E_[n-1] (J)")
            .y_desc("step Δx (m)")
            .light_line_style(WHITE)
            .draw()?;
        for (k, &l) in ls.iter().enumerate() {
            let t = if ls.len() > 1 {
                k as f64 / (ls.len() - 1) as f64
            } else {
                0.0
            };
            let colour = HSLColor(0.66 * (1.0 - t), 0.85, 0.45);
            chart
                .draw_series(DashedLineSeries::new(
                    fit_line(l),
                    6,
                    4,
                    colour.stroke_width(2),
                ))?
                .label(format!("l_swing = {l:.3}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart.draw_series(
                r.samples
                    .iter()
                    .filter(|s| (s[1] - l).abs() < 1e-12)
                    .map(|s| Circle::new((s[0], s[2]), 4, colour.filled())),
            )?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 13))
            .draw()?;
        Ok(())
    };
    write_svg(path, (1000, 700), draw)
}
