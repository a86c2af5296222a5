//! `footfall gait`: the model's starting period-one gait, its fixed point and stability.

use std::fmt::Write as _;

use anyhow::{Context, Result};
use footfall_model::gait::starting_gait;
use footfall_model::models::direction_angle;
use footfall_model::poincare::{step, Settings, StepData};
use footfall_model::{ModelKind, Walker};
use serde::Serialize;

use crate::args::{resolve_slope, ModelArg};
use crate::output::print_json;
use crate::output::{describe_slope, fmt_num, link_names, name_values, unit_of, wrap_angle};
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
    let report = compute(kind, slope, note)?;
    if a.json {
        print_json(&report)
    } else {
        print!("{}", render(&report));
        Ok(())
    }
}

/// Everything `footfall gait` reports. The JSON keys are the field names.
#[derive(Debug, Clone, Serialize)]
pub struct GaitReport {
    pub model: &'static str,
    pub slope_rad: f64,
    pub section_names: Vec<&'static str>,
    /// The pre-impact fixed point x, stance foot at x = 0.
    pub section: Vec<f64>,
    pub link_names: Vec<String>,
    /// Absolute link angles from the vertical at the pre-impact state, wrapped to (-π, π].
    pub absolute_angles_rad: Vec<f64>,
    /// Absolute leg angles from the vertical at the pre-impact state: the line from each foot to
    /// the hip, [stance, swing] (φ = 0 up, positive leaning back).
    pub leg_angles_rad: [f64; 2],
    /// Eigenvalues of A without the translation coordinate, as [re, im].
    pub eigenvalues: Vec<[f64; 2]>,
    pub eigenvalue_magnitudes: Vec<f64>,
    pub spectral_radius: f64,
    pub stable: bool,
    pub period_s: f64,
    pub step_length_m: f64,
    pub speed_mps: f64,
    pub control_names: Vec<&'static str>,
    pub controls: Vec<f64>,
    /// Newton's final periodicity residual (max-norm) and its iterations.
    pub residual: f64,
    pub iterations: usize,
    /// Set when the slope was defaulted (not part of the JSON).
    #[serde(skip)]
    pub note: Option<String>,
}

/// Find the starting gait of `kind` on `slope` and collect the report.
pub fn compute(kind: ModelKind, slope: f64, note: Option<String>) -> Result<GaitReport> {
    let settings = Settings::default();
    let (walker, gait) = starting_gait(kind, slope, &settings).with_context(|| {
        format!(
            "finding the {} gait on {}",
            kind.name(),
            describe_slope(slope)
        )
    })?;
    // one step at the gait rebuilds the full pre-impact state D⁻¹(x)
    let mut data = StepData::new(&walker);
    step(&walker, &mut data, &gait.x, &gait.u, None, &settings).context("stepping at the gait")?;
    let q = data.q_minus;
    let absolute_angles_rad: Vec<f64> = q.phi[..q.n].iter().map(|&a| wrap_angle(a)).collect();
    let ch = walker.chain();
    let hip = ch.joint(q.base, &q.phi[..q.n], walker.hip_joint());
    let swing_foot = ch.end_effector(q.base, &q.phi[..q.n]);
    let leg = |foot: [f64; 2]| direction_angle([hip[0] - foot[0], hip[1] - foot[1]]);
    let leg_angles_rad = [leg(q.base), leg(swing_foot)];
    let eigenvalues: Vec<[f64; 2]> = gait.eigenvalues.iter().map(|e| [e.re, e.im]).collect();
    let eigenvalue_magnitudes: Vec<f64> = gait.eigenvalues.iter().map(|e| e.norm()).collect();
    Ok(GaitReport {
        model: kind.name(),
        slope_rad: slope,
        section_names: walker.state_names().to_vec(),
        section: gait.x.clone(),
        link_names: link_names(kind, q.n),
        absolute_angles_rad,
        leg_angles_rad,
        eigenvalues,
        eigenvalue_magnitudes,
        spectral_radius: gait.spectral_radius(),
        stable: gait.is_stable(),
        period_s: gait.period_s,
        step_length_m: gait.step_length_m,
        speed_mps: gait.speed_mps,
        control_names: walker.control_names().to_vec(),
        controls: gait.u.clone(),
        residual: gait.residual,
        iterations: gait.iterations,
        note,
    })
}

/// The human-readable report.
pub fn render(r: &GaitReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model        {}", r.model);
    let _ = writeln!(s, "terrain      {}", describe_slope(r.slope_rad));
    if let Some(note) = &r.note {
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

    #[test]
    fn cgw_gait_on_three_degrees() {
        let r = compute(ModelKind::Cgw, 3f64.to_radians(), None).unwrap();
        assert_eq!(r.section.len(), 4);
        assert_eq!(r.absolute_angles_rad.len(), 2);
        assert!(r.stable);
        assert!(
            r.step_length_m > 0.3 && r.step_length_m < 0.8,
            "{}",
            r.step_length_m
        );
        // at touchdown the stance leg leans forward (negative) and the swing leg points from the
        // hip down and forward: between -180° and -90°
        let (stance, swing) = (r.absolute_angles_rad[0], r.absolute_angles_rad[1]);
        assert!(
            stance < 0.0 && swing > -std::f64::consts::PI && swing < -std::f64::consts::FRAC_PI_2,
            "{:?}",
            r.absolute_angles_rad
        );
        let text = render(&r);
        for key in ["pre-impact", "step length", "stable", "φ = 0 up", "dtheta1"] {
            assert!(text.contains(key), "{key} missing in\n{text}");
        }
        // on a slope the legs straddle the hip: stance leaning forward, swing leaning back
        assert!(
            r.leg_angles_rad[0] < 0.0 && r.leg_angles_rad[1] > 0.0,
            "{:?}",
            r.leg_angles_rad
        );
        let json = serde_json::to_value(&r).unwrap();
        assert!(json.get("note").is_none());
        assert_eq!(json["eigenvalues"].as_array().unwrap().len(), 3);
    }

    #[test]
    fn nip_on_level_ground_explains_the_slope() {
        let e = compute(ModelKind::Nip, 0.0, None).unwrap_err();
        let msg = format!("{e:#}");
        assert!(msg.contains("slope"), "{msg}");
    }
}
