//! `footfall curves`: the energy method's curves of capture (and the NIP's curve of equal
//! energy), their App. C regressions and the thesis tables' error, as computed by
//! [`footfall_planner::curves`]; this module parses the arguments, spreads the expensive grids
//! over two threads, prints the report and hands the data to the figures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Result};
use clap::Args;
use footfall_launch::grid::threaded_map;
use footfall_planner::curves::cgw::{self, CgwCurvesReport};
use footfall_planner::curves::five_link::{self, FiveLinkCurvesReport};
use footfall_planner::curves::nip::{self, CurvesReport, CurvesRequest};
use footfall_planner::curves::{check_order_and_grid, FitReport, PointFn};
use indicatif::ProgressBar;
use serde::Serialize;

use crate::args::ModelArg;
use crate::output::{check_plot_path, on_progress, print_json, progress_bar, wrote_plot};

/// Curves of capture (NIP, CGW under policy U, 5-link over the swing-leg length), their App. C regressions and the thesis tables' error.
#[derive(Debug, Args)]
#[command(
    long_about = "The energy method's curves for the NIP (thesis Ch. 5, App. C; mgl = 10 J, l = 1 m): the curve \
                  of capture (the step Δx after which the walker comes to rest upright, E⁺ = mgl) and the curve \
                  of equal energy (E⁺ = E⁻), both exact on the model's impact map, sampled on a 41 × 41 grid of \
                  (pre-impact energy E, step height Δz) over the domains of Tables C.1 and C.2 (μ ± 1.5σ of each \
                  table's inputs).\n\n\
                  Fits App. C's polynomial Δx = Σ c[n][m] E*^m Δz*^n (E* = (E - μ_E)/σ_E, Δz* = (Δz - μ_Δz)/σ_Δz, \
                  total degree ≤ order) to each by least squares and prints the coefficients in the App. C \
                  layout (row n = power of Δz*, entry m = power of E*), μ, σ and the max fit error over the \
                  samples. The curve of capture is fitted at --order (default 6, Table C.1's), the curve of \
                  equal energy at --order-equal (default --order minus 2, i.e. 4, Table C.2's).\n\n\
                  Then measures the thesis' Tables C.1 and C.2 against the exact curves (max |table - exact| \
                  over their own μ ± 1.5σ), as printed and read transposed (rows as powers of E*): only \
                  transposed do they match. Also prints the five steps of Fig 5.4 from E⁻ = 12 J, 0.1 m down \
                  (on level ground every impact loses energy, so no step keeps it): (a) beyond the curve of \
                  capture, (b) on it, (c) between the curves, (d) on the curve of equal energy, (e) shorter.\n\n\
                  --plot writes an SVG: (a) the curve of capture Δx over E for several Δz, exact solid and \
                  regression dashed, (b) the curve of equal energy likewise, (c) the phase portrait of Fig 5.6 \
                  (energy contours, the separatrix E = mgl, the five steps of Fig 5.4 through their impacts). \
                  Progress goes to stderr.\n\n\
                  --model cgw: the compass gait walker's curve of capture under policy U (thesis 6.1.1, Fig 6.4, \
                  Table C.3; K_p2 = 100 1/s², K_d2 = 20 1/s, x_step^d = 0.5 m; E_[n-1] = the pre-impact kinetic \
                  energy), the step Δx between walking on and falling back, sampled on a 9 × 9 grid over Table \
                  C.3's μ ± 1σ, fitted at --order (default 5, Table C.3's) and compared with Table C.3 as printed \
                  and transposed (neither reproduces it). --plot draws Δx over E for a few Δz, exact and fit.\n\n\
                  --model five-link: the 5-link's capture boundary with the swing-leg length at touchdown as \
                  an input (thesis 6.1.2, Fig 6.5; planner::energy_five_link): the rigid walker at pre-impact \
                  kinetic energy E touching down with its swing leg at l_swing of its length, simulated under the \
                  5-link controller, sampled on a 7 × 7 grid of E (0.5 to 2 times the gait's) and l_swing \
                  (0.85 .. 0.99), fitted at --order (default 3) with l_swing as the second input. --plot draws Δx \
                  over E per l_swing, simulated and fit.\n\n\
                  Example:\n  \
                  footfall curves --model nip\n  \
                  footfall curves --model cgw --json\n  \
                  footfall curves --model five-link --json\n  \
                  footfall curves --model nip --order 5 --json\n  \
                  footfall curves --model nip --plot curves.svg"
)]
pub struct CurvesArgs {
    /// Walking model: nip, cgw or five-link (the 5-link's boundary over E and the swing-leg length, Fig 6.5).
    #[arg(long, value_enum)]
    pub model: ModelArg,
    /// Regression order (max total degree in E*, Δz*) of the curve of capture, 1 to 10
    /// [default: 6 for nip (Table C.1's), 5 for cgw (Table C.3's)].
    #[arg(long, value_name = "O")]
    pub order: Option<usize>,
    /// Regression order of the curve of equal energy, 1 to 10 [default: --order minus 2, at least 1].
    #[arg(long, value_name = "O")]
    pub order_equal: Option<usize>,
    /// Grid points per input (E and Δz) for the samples and the table errors [default: 41 for
    /// nip, 9 for cgw, 7 for five-link (E and l_swing)].
    #[arg(long, value_name = "N", hide = true)]
    pub grid: Option<usize>,
    /// Write the figure (curves, regressions, phase portrait) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object instead of text (progress still goes to stderr).
    #[arg(long)]
    pub json: bool,
}

/// Evaluate a grid on (up to) two threads, ticking `pb` per point: the command's choice of
/// parallelism for the planner's [`footfall_planner::curves::GridMap`].
fn two_threads(pb: &ProgressBar) -> impl Fn(&[(f64, f64)], PointFn) -> Vec<Option<f64>> + '_ {
    threaded_map(2, move || pb.inc(1))
}

pub fn run(a: CurvesArgs) -> Result<()> {
    if a.order_equal.is_some() && a.model != ModelArg::Nip {
        let which = if a.model == ModelArg::Cgw {
            "the CGW"
        } else {
            "the 5-link"
        };
        bail!("--order-equal is for --model nip only ({which} has no curve of equal energy here)");
    }
    if let Some(path) = &a.plot {
        check_plot_path(path)?;
    }
    let (order, grid) = (a.order, a.grid);
    match a.model {
        ModelArg::FiveLink => {
            let order = order.unwrap_or(five_link::FIVE_LINK_DEFAULT_ORDER);
            let grid = grid.unwrap_or(five_link::FIVE_LINK_DEFAULT_GRID);
            check_order_and_grid(order, grid)?;
            let run = |pb: &ProgressBar| {
                Ok(five_link::five_link_curves(
                    order,
                    grid,
                    &two_threads(pb),
                    &on_progress(pb),
                )?)
            };
            let plot = |path: &Path, r: &FiveLinkCurvesReport| {
                Ok(footfall_figures::five_link_curves_figure(path, r)?)
            };
            let ticks = five_link::five_link_total_ticks(grid);
            show(&a, ticks, run, |r| &mut r.elapsed_s, render_five_link, plot)
        }
        ModelArg::Cgw => {
            let order = order.unwrap_or(cgw::CGW_DEFAULT_ORDER);
            let grid = grid.unwrap_or(cgw::CGW_DEFAULT_GRID);
            check_order_and_grid(order, grid)?;
            let run = |pb: &ProgressBar| {
                Ok(cgw::cgw_curves(
                    order,
                    grid,
                    &two_threads(pb),
                    &on_progress(pb),
                )?)
            };
            let plot = |path: &Path, r: &CgwCurvesReport| {
                let lines = cgw::cgw_curve_lines(r, &two_threads(&ProgressBar::hidden()))?;
                Ok(footfall_figures::cgw_curves_figure(path, r, &lines)?)
            };
            show(
                &a,
                cgw::cgw_total_ticks(grid),
                run,
                |r| &mut r.elapsed_s,
                render_cgw,
                plot,
            )
        }
        ModelArg::Nip => {
            let order = order.unwrap_or(nip::DEFAULT_ORDER);
            let req = CurvesRequest {
                order,
                order_equal: a.order_equal.unwrap_or(order.saturating_sub(2).max(1)),
                grid: grid.unwrap_or(nip::DEFAULT_GRID),
            };
            nip::check_request(&req)?;
            let run = |pb: &ProgressBar| Ok(nip::nip_curves(&req, &on_progress(pb))?);
            let plot = |path: &Path, r: &CurvesReport| {
                Ok(footfall_figures::curves_figure(
                    path,
                    r,
                    &nip::nip_figure(r)?,
                )?)
            };
            show(
                &a,
                nip::total_ticks(req.grid),
                run,
                |r| &mut r.elapsed_s,
                render,
                plot,
            )
        }
    }
}

/// Compute a report under a progress bar of `ticks`, time it, print it (JSON or `render`) and
/// draw it with `plot` when --plot asks.
fn show<R: Serialize>(
    a: &CurvesArgs,
    ticks: u64,
    compute: impl FnOnce(&ProgressBar) -> Result<R>,
    elapsed_s: impl FnOnce(&mut R) -> &mut f64,
    render: fn(&R) -> String,
    plot: impl FnOnce(&Path, &R) -> Result<()>,
) -> Result<()> {
    let t0 = Instant::now();
    let pb = progress_bar(ticks);
    let report = compute(&pb);
    pb.finish_and_clear();
    let mut report = report?;
    *elapsed_s(&mut report) = t0.elapsed().as_secs_f64();
    if a.json {
        print_json(&report)?;
    } else {
        print!("{}", render(&report));
    }
    if let Some(path) = &a.plot {
        plot(path, &report)?;
        wrote_plot(path, a.json);
    }
    Ok(())
}

/// A regression over E and a second input `var` (`Δz`, m, or `l`, no unit): μ, σ, its error
/// and its coefficients in the App. C layout (row n = power of the second input).
fn fit_body(s: &mut String, f: &FitReport, var: &str, unit: &str) {
    let _ = writeln!(
        s,
        "  order {} regression: μ_E = {:.4} J, σ_E = {:.4} J, μ_{var} = {:.4}{unit}, σ_{var} = {:.4}{unit}",
        f.order, f.mu[0], f.sigma[0], f.mu[1], f.sigma[1]
    );
    let _ = writeln!(
        s,
        "  max fit error {:.4} m, rms {:.4} m over the samples",
        f.max_fit_error_m, f.rms_fit_error_m
    );
    let _ = writeln!(
        s,
        "  coefficients c[n][m] of Δx = Σ c[n][m] E*^m {var}*^n (App. C layout: row n = power of {var}*):"
    );
    let order = f.coefficients.len().saturating_sub(1);
    let _ = write!(s, "    {:7}", "");
    for m in 0..=order {
        let _ = write!(s, " {:>9}", format!("E*^{m}"));
    }
    let _ = writeln!(s);
    for (n, row) in f.coefficients.iter().enumerate() {
        let _ = write!(s, "    {:7}", format!("{var}*^{n}"));
        for c in row {
            let _ = write!(s, " {c:>9.4}");
        }
        let _ = writeln!(s);
    }
}

fn fit_section(s: &mut String, f: &FitReport, grid: usize) {
    let _ = writeln!(
        s,
        "{} over Table {}'s domain E {:.3} .. {:.3} J, Δz {:.3} .. {:.3} m ({} of {} grid points have a root)",
        f.curve,
        f.table,
        f.domain_e_j[0],
        f.domain_e_j[1],
        f.domain_dz_m[0],
        f.domain_dz_m[1],
        f.samples,
        grid * grid
    );
    fit_body(s, f, "Δz", " m");
}

/// The human-readable report.
pub fn render(r: &CurvesReport) -> String {
    let mut s = String::new();
    let p = &r.parameters;
    let _ = writeln!(
        s,
        "NIP energy curves (thesis Ch. 5, App. C): mgl = {} J, l = {} m (m = {:.4} kg, g = {} m/s²); {} × {} grids, {:.2} s",
        p.mgl_j, p.leg_m, p.mass_kg, p.g_mps2, r.grid, r.grid, r.elapsed_s
    );
    let _ = writeln!(s);
    fit_section(&mut s, &r.capture, r.grid);
    let _ = writeln!(s);
    fit_section(&mut s, &r.equal_energy, r.grid);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "thesis tables against the exact curves (max |table - exact| over μ ± 1.5σ, {} × {} grid):",
        r.grid, r.grid
    );
    let _ = writeln!(
        s,
        "  Table C.1 (capture)       as printed {:>9.4} m   transposed {:>9.4} m   ({} points)",
        r.table_c1_max_error_m, r.table_c1_transposed_max_error_m, r.table_c1_points
    );
    let _ = writeln!(
        s,
        "  Table C.2 (equal energy)  as printed {:>9.4} m   transposed {:>9.4} m   ({} points)",
        r.table_c2_max_error_m, r.table_c2_transposed_max_error_m, r.table_c2_points
    );
    let _ = writeln!(s, "  {}", r.table_finding);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Fig 5.4 cases from E⁻ = {} J, Δz = {} m (θ from the vertical, positive leaning back):",
        r.phase_e_minus_j, r.phase_dz_m
    );
    let _ = writeln!(
        s,
        "  (a step down: on level ground every impact loses energy, so no step keeps it and case (d) needs Δz < 0)"
    );
    let _ = writeln!(
        s,
        "  case  Δx (m)   θ⁻ (rad)  θ̇⁻ (rad/s)  θ⁺ (rad)  θ̇⁺ (rad/s)  E⁺ (J)   step"
    );
    for c in &r.phase_cases {
        let _ = writeln!(
            s,
            "  ({})   {:.4}  {:>8.4}  {:>10.4}  {:>8.4}  {:>10.4}  {:>7.4}  {}: {}",
            c.case,
            c.dx_m,
            c.pre_impact[0],
            c.pre_impact[1],
            c.post_impact[0],
            c.post_impact[1],
            c.e_plus_j,
            c.description,
            c.fate
        );
    }
    s
}

/// The human-readable CGW report.
pub fn render_cgw(r: &CgwCurvesReport) -> String {
    let mut s = String::new();
    let p = &r.policy;
    let _ = writeln!(
        s,
        "CGW curve of capture under policy U (thesis 6.1.1, Fig 6.4, Table C.3): l = {} m, m = {} kg; \
         K_p2 = {} 1/s², K_d2 = {} 1/s, x_step^d = {} m; E_[n-1] = {}; {} × {} grid, {:.2} s",
        r.leg_m, r.mass_kg, p.kp2, p.kd2, p.step_target, r.energy_definition, r.grid, r.grid, r.elapsed_s
    );
    let _ = writeln!(s);
    fit_section(&mut s, &r.capture, r.grid);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Table C.3 against the exact curve (over the samples): as printed max {:.4} m (rms {:.4} m), \
         transposed max {:.4} m (rms {:.4} m)",
        r.table_c3_max_error_m,
        r.table_c3_rms_error_m,
        r.table_c3_transposed_max_error_m,
        r.table_c3_transposed_rms_error_m
    );
    let _ = writeln!(s, "  {}", r.table_finding);
    s
}

/// The human-readable 5-link report.
pub fn render_five_link(r: &FiveLinkCurvesReport) -> String {
    let mut s = String::new();
    let f = &r.capture;
    let _ = writeln!(
        s,
        "5-link capture boundary with the swing-leg length at touchdown (thesis 6.1.2, Fig 6.5): leg {:.3} m, \
         m = {:.3} kg; controls after impact {:?}; E_[n-1] = {}; {} × {} grid, {:.2} s",
        r.leg_m, r.mass_kg, r.controls, r.energy_definition, r.grid, r.grid, r.elapsed_s
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "curve of capture over E {:.3} .. {:.3} J, l_swing {:.2} .. {:.2} ({} of {} grid points have a root)",
        f.domain_e_j[0],
        f.domain_e_j[1],
        r.domain_l_swing[0],
        r.domain_l_swing[1],
        f.samples,
        r.grid * r.grid
    );
    fit_body(&mut s, f, "l", "");
    let _ = writeln!(s);
    let _ = writeln!(s, "  {}", r.finding);
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_planner::curves::serial_map;

    #[test]
    fn reports_render_their_tables_and_findings() {
        let req = CurvesRequest {
            order: 4,
            order_equal: 2,
            grid: 9,
        };
        let r = nip::nip_curves(&req, &|_| {}).unwrap();
        let text = render(&r);
        for key in ["Table C.1", "transposed", "E*^0", "Δz*^4", "(e)"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
        let r = cgw::cgw_curves(3, 5, &serial_map, &|_| {}).unwrap();
        assert!(render_cgw(&r).contains("Table C.3 is not reproduced"));
        let r = five_link::five_link_curves(2, 3, &serial_map, &|_| {}).unwrap();
        let text = render_five_link(&r);
        for key in ["Fig 6.5", "l*^2", "E*^0", "moves the capture point"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
    }
}
