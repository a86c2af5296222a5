//! `footfall gap`: the NIP crossing a gap by energy management (thesis 5.1, 5.2, 7.2, Fig 7.4),
//! with the planner's [`walk_gap`] on the real model: short steps to gain energy, one long step
//! over the gap, long steps to shed the surplus.

use std::fmt::Write as _;

use anyhow::{bail, Result};
use footfall_planner::gap::{check_gap, walk_gap, walk_thesis_gap, GapCase};
pub use footfall_planner::gap::{GapReport, DEFAULT_ENERGY, DEFAULT_GAP};

use crate::args::{check_slope, parse_values, NIP_DEFAULT_SLOPE};
use crate::output::{check_plot_path, print_json, wrote_plot};
use crate::output::{describe_slope, fmt_num};
use clap::Args;
use std::path::PathBuf;

/// Walk the NIP over a gap by energy management (thesis Fig 7.4).
#[derive(Debug, Args)]
#[command(
    allow_negative_numbers = true,
    long_about = "Gap crossing by energy management (thesis 5.1, 5.2, 7.2, Fig 7.4): the NIP (mgl = 10 J, l = 1 m) \
                  walks steadily down a slope at --energy, pre-impact local energy, from x = 0. Ahead lies a \
                  gap too wide for that energy: from the last foothold before it the far lip is beyond the \
                  curve of capture. So it steps short (left of the curve of equal energy) to gain energy \
                  until the curve of capture clears the far lip, crosses with one long step, losing energy, \
                  and sheds the surplus with long steps back to the nominal energy. The footholds come from \
                  the exact curves; every step is taken on the model, so a fall is the walker's.\n\n\
                  Prints per step the phase (nominal, accumulate, cross, shed), the pre-impact energy, the \
                  foothold and the curve-of-capture reach from it, and a summary beside the thesis' numbers \
                  (7 steps of accumulation, crossing at step 9, ~4.5 J lost crossing, 10.05 J after). --plot \
                  writes an SVG (PNG for a .png name): (a) the energy per step by phase, (b) the footholds and \
                  reaches per step over the gap, (c) the NIP at every touchdown over the terrain and the gap, to \
                  scale (Fig 7.4's walker).\n\n\
                  The thesis gives neither the slope nor the gap of Fig 7.4 (its 3° is the CGW's, Fig \
                  7.1). On the default 3° slope the walk is Fig 7.4's in kind but gains too little energy \
                  per step for its numbers. --thesis walks the terrain that reproduces them, found by a \
                  grid search (planner/examples/fig74_search.rs): a 16° descent with the gap at \
                  [3.75, 4.70] m, from 10.5 J; --json then has crossing_step, energy_lost_j and \
                  energy_after_j to set beside the thesis' 9, ~4.5 J and 10.05 J.\n\n\
                  Not crossing is a result, not an error: the exit status is 0 and the reason is printed. \
                  Bad input (a --gap with x0 ≥ x1, an --energy not above mgl) exits 1; --thesis with \
                  --slope, --gap or --energy is a usage error (exit 2).\n\n\
                  Example:\n  \
                  footfall gap\n  \
                  footfall gap --thesis --json\n  \
                  footfall gap --gap 4,4.8 --json\n  \
                  footfall gap --plot gap.svg"
)]
pub struct GapArgs {
    /// Terrain slope, rad, positive downhill in +x [default: 0.05236 (3°)].
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = NIP_DEFAULT_SLOPE,
        hide_default_value = true
    )]
    pub slope: f64,
    /// The gap's near and far lip, m, comma-separated (x0 < x1; the walk starts at x = 0) [default: 3.0,3.75].
    #[arg(long, value_name = "X0,X1", allow_hyphen_values = true)]
    pub gap: Option<String>,
    /// Nominal pre-impact local energy of the steady gait, J (above mgl = 10 J).
    #[arg(long, value_name = "J", default_value_t = DEFAULT_ENERGY)]
    pub energy: f64,
    /// Fig 7.4's own terrain: a 16° descent, the gap at [3.75, 4.70] m, 10.5 J (it reproduces the
    /// thesis' numbers; the thesis gives no slope or gap). Not with --slope, --gap or --energy.
    #[arg(long, conflicts_with_all = ["slope", "gap", "energy"])]
    pub thesis: bool,
    /// Write the figure (energy per step, footholds over the gap, the NIP at every touchdown) to
    /// this file: SVG, or PNG when it ends in .png.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: GapArgs) -> Result<()> {
    if let Some(path) = &a.plot {
        check_plot_path(path)?;
    }
    let report = if a.thesis {
        walk_thesis_gap()?
    } else {
        let gap = match &a.gap {
            Some(text) => parse_gap(text)?,
            None => DEFAULT_GAP,
        };
        check_slope(a.slope)?;
        walk_gap(a.slope, gap, a.energy)?
    };
    if a.json {
        print_json(&report)?;
        if !report.crossing.crossed {
            eprintln!("warning: {}", report.outcome());
        }
    } else {
        print!("{}", render(&report));
    }
    if let Some(path) = &a.plot {
        footfall_figures::gap_figure(path, &report)?;
        wrote_plot(path, a.json);
    }
    Ok(())
}

/// Parse `--gap X0,X1`: two finite numbers, X0 < X1, ahead of the start and on the profile.
pub fn parse_gap(text: &str) -> Result<[f64; 2]> {
    let v = parse_values("--gap", text)?;
    let [x0, x1] = v[..] else {
        bail!(
            "--gap needs 2 values (x0,x1 in m), got {} in `{text}`",
            v.len()
        );
    };
    check_gap([x0, x1])?;
    Ok([x0, x1])
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.2} {unit}"))
}

/// The human-readable report.
pub fn render(r: &GapReport) -> String {
    let (mut s, c) = (String::new(), &r.crossing);
    let _ = writeln!(
        s,
        "NIP gap crossing by energy management (thesis Fig 7.4): mgl = {} J, l = {} m",
        fmt_num(r.mgl_j),
        fmt_num(r.leg_m)
    );
    if r.case == GapCase::Thesis {
        let _ = writeln!(
            s,
            "Fig 7.4's terrain (--thesis): the thesis gives no slope or gap; these reproduce its numbers"
        );
    }
    let _ = writeln!(
        s,
        "terrain: {}, gap [{}, {}] m; nominal E⁻ = {} J, steady step {:.4} m, stance foot at x = {} m",
        describe_slope(r.slope_rad),
        fmt_num(c.gap[0]),
        fmt_num(c.gap[1]),
        fmt_num(r.nominal_energy_j),
        r.nominal_step_m,
        fmt_num(r.start_x_m)
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "step  phase       E⁻ (J)  foothold (m)  step (m)  capture reach Δx (m)  farthest safe x (m)"
    );
    for l in &c.steps {
        let (reach, far) = match l.capture_dx {
            Some(c) => (format!("{c:.4}"), format!("{:.4}", l.foothold_x + c)),
            None => ("-".into(), "-".into()),
        };
        let _ = writeln!(
            s,
            "{:>4}  {:10}  {:>6.3}  {:>12.4}  {:>8.4}  {:>20}  {:>19}",
            l.step,
            l.phase.name(),
            l.energy_j,
            l.foothold_x,
            l.step_m,
            reach,
            far
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "result: {}", r.outcome());
    let _ = writeln!(s, "                          footfall   thesis");
    let t = &r.thesis;
    let _ = writeln!(
        s,
        "  accumulating steps      {:>8}   {:>6}",
        r.accumulate_steps, t.accumulate_steps
    );
    let _ = writeln!(
        s,
        "  crossing step           {:>8}   {:>6}",
        c.crossing_step
            .map_or_else(|| "-".into(), |n| n.to_string()),
        t.crossing_step
    );
    let _ = writeln!(
        s,
        "  energy lost crossing    {:>8}   {:>6}",
        opt(c.energy_lost_j, "J"),
        format!("~{} J", t.energy_lost_j)
    );
    let _ = writeln!(
        s,
        "  energy after crossing   {:>8}   {:>6}",
        opt(c.energy_after_j, "J"),
        format!("{} J", t.energy_after_j)
    );
    let _ = writeln!(
        s,
        "(thesis: 7 steps of accumulation, crossing at step 9, ~4.5 J lost crossing, 10.05 J after)"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_planner::gap::{THESIS_GAP, THESIS_SLOPE};

    #[test]
    fn gaps_parse_and_bad_ones_are_named() {
        assert_eq!(parse_gap("3,3.75").unwrap(), [3.0, 3.75]);
        assert_eq!(parse_gap(" 4 , 4.5 ").unwrap(), [4.0, 4.5]);
        for (bad, want) in [
            ("3,2", "less than"),
            ("3,3", "less than"),
            ("a,4", "not a number"),
            ("3", "2 values"),
            ("1,2,3", "2 values"),
            ("-1,0.5", "ahead"),
            ("3,31", "end of the terrain"),
            ("3,inf", "not finite"),
        ] {
            let e = format!("{:#}", parse_gap(bad).unwrap_err());
            assert!(e.contains("--gap") && e.contains(want), "{bad}: {e}");
        }
    }

    #[test]
    fn the_thesis_gap_is_named_in_the_text() {
        let r = walk_thesis_gap().unwrap();
        let text = render(&r);
        assert!(text.contains("--thesis"), "{text}");
        assert!(text.contains(&describe_slope(THESIS_SLOPE)), "{text}");
        assert_eq!(r.crossing.gap, THESIS_GAP);
        let plain = render(&walk_gap(NIP_DEFAULT_SLOPE, DEFAULT_GAP, DEFAULT_ENERGY).unwrap());
        assert!(!plain.contains("--thesis"), "{plain}");
    }

    #[test]
    fn the_default_gap_is_crossed() {
        let r = walk_gap(NIP_DEFAULT_SLOPE, DEFAULT_GAP, DEFAULT_ENERGY).unwrap();
        let text = render(&r);
        for key in ["crossed the gap", "thesis", "accumulate", "capture reach"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(v["steps"][0]["phase"], "nominal");
    }
}
