//! The `footfall plan --plot` figure, after the thesis' Fig 7.2 / 7.3: four panels in one SVG.
//!
//! (a) the terrain-cost cloud over x with the footholds of every SLQ iteration (one row per
//!     iteration on the right axis, coloured from blue for the seed to red for the last), the
//!     final footholds on the cost curve and the nominal ones;
//! (b) the cost per iteration;
//! (c) the deviation of every section coordinate but x_stance from the nominal gait, per step,
//!     each scaled by its largest magnitude;
//! (d) the energy deviation from the seed per step.

use std::path::Path;

use anyhow::{Context, Result};
use footfall_planner::terrain_cost::CostCloud;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plan_cmd::PlanReport;

pub(crate) const FONT: &str = "sans-serif";

/// A range around finite values with a margin; (-1, 1) when there are none.
pub(crate) fn range(values: impl IntoIterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.08 * span
    } else {
        0.5 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

/// The colour of iteration `k` of `last`: blue (seed) to red (final).
fn iteration_colour(k: usize, last: usize) -> HSLColor {
    let t = if last == 0 {
        1.0
    } else {
        k as f64 / last as f64
    };
    HSLColor(0.66 * (1.0 - t), 0.85, 0.45)
}

pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Tick labels for a count (steps, iterations): integers only.
pub(crate) fn integer_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{:.0}", v.round() + 0.0) // no "-0"
    } else {
        String::new()
    }
}

/// Where the legend of the cost curve goes: above the half of the x range with the lower cost.
fn legend_corner(pts: &[(f64, f64)], x0: f64, x1: f64) -> SeriesLabelPosition {
    let mid = 0.5 * (x0 + x1);
    let peak = |left: bool| {
        pts.iter()
            .filter(|p| (p.0 < mid) == left)
            .fold(0.0_f64, |m, p| m.max(p.1))
    };
    if peak(true) <= peak(false) {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    }
}

/// Draw an SVG of `size` pixels with `draw` and write it to `path`, naming the file on failure.
pub(crate) fn write_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<()>,
) -> Result<()> {
    let root = SVGBackend::new(path, size).into_drawing_area();
    draw(&root).with_context(|| format!("drawing the plot {}", path.display()))?;
    root.present()
        .with_context(|| format!("writing the plot {}", path.display()))?;
    Ok(())
}

/// Write the figure of a plan to `path`.
pub fn plan_figure(path: &Path, r: &PlanReport, cloud: &CostCloud) -> Result<()> {
    write_svg(path, (1400, 1000), |root| draw(root, r, cloud))
}

fn draw(root: &Area, r: &PlanReport, cloud: &CostCloud) -> Result<()> {
    root.fill(&WHITE)?;
    let title = format!(
        "footfall plan: {}, {} steps on \"{}\" — {} after {} iterations",
        r.model, r.steps, r.terrain_name, r.status, r.iterations
    );
    let root = root.titled(&title, (FONT, 22))?;
    let panels = root.split_evenly((2, 2));
    footholds_panel(&panels[0], r, cloud)?;
    cost_panel(&panels[1], r)?;
    deviation_panel(&panels[2], r)?;
    energy_panel(&panels[3], r)?;
    Ok(())
}

fn footholds_panel(area: &Area, r: &PlanReport, cloud: &CostCloud) -> Result<()> {
    let all_x = r
        .iteration_footholds
        .iter()
        .flatten()
        .chain(&r.nominal_footholds_x)
        .chain(&r.footholds_x)
        .copied()
        .chain([r.start_x_m]);
    let (x0, x1) = range(all_x, false);
    let pts: Vec<(f64, f64)> = cloud.window(x0, x1).iter().map(|p| (p[0], p[1])).collect();
    let (_, c1) = range(pts.iter().map(|p| p.1), true);
    let c1 = c1.max(1e-3);
    let last = r.iteration_footholds.len().saturating_sub(1);
    let (top, bottom) = area.split_vertically(area.relative_to_height(0.55));

    // the footholds of every iteration, one row each
    let mut chart = ChartBuilder::on(&top)
        .caption(
            "(a) footholds per SLQ iteration (blue: seed ... red: final) and the terrain cost",
            (FONT, 17),
        )
        .margin(10)
        .margin_bottom(0)
        .x_label_area_size(0)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, -0.6..(last as f64 + 0.6))?;
    chart
        .configure_mesh()
        .y_desc("SLQ iteration")
        .y_label_formatter(&integer_label)
        .light_line_style(WHITE)
        .draw()?;
    chart.draw_series(r.nominal_footholds_x.iter().map(|&f| {
        PathElement::new(
            vec![(f, -0.6), (f, last as f64 + 0.6)],
            BLACK.mix(0.35).stroke_width(1),
        )
    }))?;
    for (k, fs) in r.iteration_footholds.iter().enumerate() {
        let colour = iteration_colour(k, last);
        let size = if k == last { 5 } else { 3 };
        chart.draw_series(
            fs.iter()
                .map(move |&f| Circle::new((f, k as f64), size, colour.filled())),
        )?;
    }

    // the terrain cost with the nominal and the planned footholds on it
    let corner = legend_corner(&pts, x0, x1);
    let mut chart = ChartBuilder::on(&bottom)
        .margin(10)
        .margin_top(4)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, 0.0..c1)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("terrain cost")
        .light_line_style(WHITE)
        .draw()?;
    chart
        .draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))?
        .label("terrain cost")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(
            r.nominal_footholds_x
                .iter()
                .map(|&f| Cross::new((f, cloud.at(f)), 6, BLACK.stroke_width(2))),
        )?
        .label("nominal footholds (grey lines above)")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
    chart
        .draw_series(
            r.footholds_x
                .iter()
                .map(|&f| Circle::new((f, cloud.at(f)), 6, RED.filled())),
        )?
        .label("planned footholds")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()?;
    Ok(())
}

fn cost_panel(area: &Area, r: &PlanReport) -> Result<()> {
    let pts: Vec<(f64, f64)> = r
        .iteration_log
        .iter()
        .map(|l| (l.iteration as f64, l.cost))
        .collect();
    let (_, x1) = range(pts.iter().map(|p| p.0), true);
    let (y0, y1) = range(pts.iter().map(|p| p.1), false);
    let mut chart = ChartBuilder::on(area)
        .caption("(b) cost per iteration", (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(-0.2..x1.max(1.0), y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("SLQ iteration")
        .y_desc("cost J")
        .x_label_formatter(&integer_label)
        .light_line_style(WHITE)
        .draw()?;
    chart.draw_series(LineSeries::new(pts.clone(), BLUE.stroke_width(2)))?;
    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))?;
    Ok(())
}

fn deviation_panel(area: &Area, r: &PlanReport) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(
            "(c) state deviation from the nominal gait, scaled by its max",
            (FONT, 17),
        )
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        // the legend sits right of the last step
        .build_cartesian_2d(
            -0.2..1.5 * (r.states.len().max(2) - 1) as f64 + 0.6,
            -1.15..1.15,
        )?;
    chart
        .configure_mesh()
        .x_desc("step n")
        .x_label_formatter(&|v: &f64| {
            if *v > (r.states.len().max(2) - 1) as f64 + 0.01 {
                String::new()
            } else {
                integer_label(v)
            }
        })
        .y_desc("(x_n - x_nom,n) / max |.|")
        .y_label_formatter(&|v: &f64| format!("{:.1}", if v.abs() < 1e-9 { 0.0 } else { *v }))
        .light_line_style(WHITE)
        .draw()?;
    let nx = r.state_names.len();
    for i in 1..nx {
        let dev: Vec<f64> = r
            .states
            .iter()
            .zip(&r.nominal_states)
            .map(|(x, xd)| x[i] - xd[i])
            .collect();
        let scale = dev.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let pts: Vec<(f64, f64)> = dev
            .iter()
            .enumerate()
            .map(|(n, d)| (n as f64, d / scale))
            .collect();
        let colour = Palette99::pick(i - 1).to_rgba();
        chart.draw_series(pts.iter().map(move |&p| Circle::new(p, 3, colour.filled())))?;
        let label = format!("{} (max {:.3e})", r.state_names[i], scale);
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 12))
        .draw()?;
    Ok(())
}

fn energy_panel(area: &Area, r: &PlanReport) -> Result<()> {
    let pts: Vec<(f64, f64)> = r
        .energy_deviation_j
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_finite())
        .map(|(n, &d)| ((n + 1) as f64, d))
        .collect();
    let (y0, y1) = range(pts.iter().map(|p| p.1), true);
    let mut chart = ChartBuilder::on(area)
        .caption("(d) energy deviation from the seed per step", (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(0.8..(r.steps.max(1) as f64 + 0.2), y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("step n")
        .x_label_formatter(&integer_label)
        .y_desc("E_n - E_seed,n (J)")
        .light_line_style(WHITE)
        .draw()?;
    chart.draw_series(LineSeries::new(
        [(0.8, 0.0), (r.steps.max(1) as f64 + 0.2, 0.0)],
        BLACK.mix(0.4),
    ))?;
    chart.draw_series(LineSeries::new(pts.clone(), MAGENTA.stroke_width(2)))?;
    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, MAGENTA.filled())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_have_margins_and_survive_empty_data() {
        assert_eq!(range(Vec::<f64>::new(), false), (-1.0, 1.0));
        let (lo, hi) = range([1.0, 2.0], false);
        assert!(lo < 1.0 && hi > 2.0);
        let (lo, hi) = range([1.0, 2.0], true);
        assert!(lo < 0.0 && hi > 2.0);
        let (lo, hi) = range([3.0, f64::NAN], false);
        assert!(lo < 3.0 && hi > 3.0);
    }
}
