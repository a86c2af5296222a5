//! `footfall gait`: the model's starting period-one gait, its fixed point and stability
//! (`footfall_model::report::starting_gait_report`).

use std::fmt::Write as _;

use anyhow::Result;
use footfall_model::report::starting_gait_report_of;
pub use footfall_model::report::GaitReport;
use footfall_model::ModelKind;

use crate::args::{resolve_slope, ModelArg};
use crate::output::print_json;
use crate::output::{describe_slope, fmt_num, name_values, unit_of};
use clap::Args;

/// Find the model's starting period-one gait and its stability.
#[derive(Debug, Args)]
#[command(
    allow_negative_numbers = true,
    long_about = "Find the model's starting period-one gait: the pre-impact fixed point of P (section \
                  coordinates and the absolute link angles from the vertical), the eigenvalues of A at it \
                  (the translation mode removed), period, step length, speed and the controls that produce it.\n\n\
                  The CGW walks passively downhill and on flat ground is driven by the rear-toe impulse; the \
                  5-link uses its default controller; the NIP is passive and has no gait on level ground, so \
                  without --slope it is put on a 3° (0.05236 rad) downhill slope.\n\n\
                  Example:\n  \
                  footfall gait --model cgw --slope 0.0523599\n  \
                  footfall gait --model five-link --json"
)]
pub struct GaitArgs {
    /// Walking model.
    #[arg(long, value_enum)]
    pub model: ModelArg,
    #[command(flatten)]
    pub five_link: crate::args::FiveLinkArgs,
    /// Terrain slope, rad, positive downhill in +x [default: 0 for cgw and five-link, 0.05236 (3°) for nip].
    #[arg(long, value_name = "RAD")]
    pub slope: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: GaitArgs) -> Result<()> {
    let kind = ModelKind::from(a.model);
    let (slope, note) = resolve_slope(kind, a.slope)?;
    let report = starting_gait_report_of(kind, slope, &a.five_link.spec())?;
    if a.json {
        print_json(&report)
    } else {
        print!("{}", render(&report, note.as_deref()));
        Ok(())
    }
}

/// The human-readable report.
pub fn render(r: &GaitReport, note: Option<&str>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model        {}", r.model);
    let _ = writeln!(s, "terrain      {}", describe_slope(r.slope_rad));
    if let Some(note) = note {
        let _ = writeln!(s, "note         {note}");
    }
    let _ = writeln!(
        s,
        "controls     {}",
        name_values(&r.control_names, &r.controls)
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "pre-impact fixed point (section coordinates, stance foot at x = 0):"
    );
    let w = r.section_names.iter().map(|n| n.len()).max().unwrap_or(0);
    for (name, v) in r.section_names.iter().zip(&r.section) {
        let _ = writeln!(s, "  {name:w$} = {v:>12.6} {}", unit_of(name));
    }
    let _ = writeln!(
        s,
        "absolute link angles from vertical at touchdown (φ = 0 up, positive leaning back;"
    );
    let _ = writeln!(
        s,
        "each link points from its proximal joint outwards, so a link hanging from the hip is near ±180°):"
    );
    let w = r.link_names.iter().map(|n| n.len()).max().unwrap_or(0);
    for (name, a) in r.link_names.iter().zip(&r.absolute_angles_rad) {
        let _ = writeln!(s, "  {name:w$} = {:>9.3}°  ({a:.6} rad)", a.to_degrees());
    }
    let _ = writeln!(
        s,
        "leg angles from vertical (foot to hip): stance {:.3}°, swing {:.3}°",
        r.leg_angles_rad[0].to_degrees(),
        r.leg_angles_rad[1].to_degrees()
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "period       {:.6} s", r.period_s);
    let _ = writeln!(s, "step length  {:.6} m", r.step_length_m);
    let _ = writeln!(s, "speed        {:.6} m/s", r.speed_mps);
    let _ = writeln!(s);
    let _ = writeln!(s, "eigenvalues of A (translation mode removed):");
    for (e, m) in r.eigenvalues.iter().zip(&r.eigenvalue_magnitudes) {
        let sign = if e[1] < 0.0 { '-' } else { '+' };
        let verdict = if *m < 1.0 { "stable" } else { "unstable" };
        let _ = writeln!(
            s,
            "  {:>10.6} {sign} {:.6}i   |λ| = {m:.6}  {verdict}",
            e[0],
            e[1].abs()
        );
    }
    let _ = writeln!(
        s,
        "gait is {} (spectral radius {:.6})",
        if r.stable { "stable" } else { "unstable" },
        r.spectral_radius
    );
    let _ = writeln!(
        s,
        "Newton residual {} after {} iterations",
        fmt_sci(r.residual),
        r.iterations
    );
    s
}

fn fmt_sci(v: f64) -> String {
    if v == 0.0 {
        fmt_num(v)
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use footfall_model::report::starting_gait_report;

    #[test]
    fn renders_the_cgw_gait() {
        let r = starting_gait_report(ModelKind::Cgw, 3f64.to_radians()).unwrap();
        let text = render(&r, None);
        for key in ["pre-impact", "step length", "stable", "φ = 0 up", "dtheta1"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
    }

    #[test]
    fn nip_on_level_ground_explains_the_slope() {
        let e = anyhow::Error::from(starting_gait_report(ModelKind::Nip, 0.0).unwrap_err());
        let msg = format!("{e:#}");
        assert!(msg.contains("slope"), "{msg}");
    }
}
