//! Helpers shared by the subcommands: parsing of comma-separated vectors, slope defaults, units
//! of the named coordinates, angle wrapping and plain-text tables.

use anyhow::{bail, Result};
use footfall_model::ModelKind;
use nalgebra::DMatrix;

/// The slope the NIP uses when none is given: it has no gait on level ground. 3° in rad.
pub const NIP_DEFAULT_SLOPE: f64 = 0.052_359_877_559_829_89;

/// Largest |slope| the terrain accepts, rad (exclusive).
pub const MAX_SLOPE: f64 = 1.0;

/// The slope to use, and a note to print when it was defaulted to something that is not flat.
pub fn resolve_slope(kind: ModelKind, slope: Option<f64>) -> Result<(f64, Option<String>)> {
    let (slope, note) = match (slope, kind) {
        (Some(s), _) => (s, None),
        (None, ModelKind::Nip) => (
            NIP_DEFAULT_SLOPE,
            Some(format!(
                "no --slope given: the NIP has no flat-ground gait, using a {:.2}° ({NIP_DEFAULT_SLOPE:.5} rad) downhill slope",
                NIP_DEFAULT_SLOPE.to_degrees()
            )),
        ),
        (None, _) => (0.0, None),
    };
    check_slope(slope)?;
    Ok((slope, note))
}

/// Reject slopes that are not finite or steeper than the terrain allows (probably degrees).
pub fn check_slope(slope: f64) -> Result<()> {
    if !slope.is_finite() {
        bail!("--slope must be a finite number of radians, got {slope}");
    }
    if slope.abs() >= MAX_SLOPE {
        bail!(
            "--slope {slope} rad is steeper than the {MAX_SLOPE} rad the terrain allows; the slope is in \
             radians (did you mean {:.5} rad = {slope}°?)",
            slope.to_radians()
        );
    }
    Ok(())
}

/// A human description of a terrain slope.
pub fn describe_slope(slope: f64) -> String {
    if slope == 0.0 {
        "flat ground".to_string()
    } else {
        let dir = if slope > 0.0 { "downhill" } else { "uphill" };
        format!(
            "slope {slope:.5} rad ({:.2}°, {dir} in +x)",
            slope.to_degrees()
        )
    }
}

/// Parse a comma-separated list of numbers given to `option`, naming the bad token on failure.
pub fn parse_values(option: &str, text: &str) -> Result<Vec<f64>> {
    let tokens: Vec<&str> = text.split(',').map(str::trim).collect();
    let count = tokens.len();
    let mut out = Vec::with_capacity(count);
    for (i, tok) in tokens.iter().enumerate() {
        if tok.is_empty() {
            bail!("{option}: value {} of {count} is empty in `{text}` (expected comma-separated numbers)", i + 1);
        }
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => out.push(v),
            Ok(_) => bail!(
                "{option}: value {} of {count}, `{tok}`, is not finite",
                i + 1
            ),
            Err(_) => bail!(
                "{option}: value {} of {count}, `{tok}`, is not a number",
                i + 1
            ),
        }
    }
    Ok(out)
}

/// Check that `option` got one value per name.
pub fn check_len(option: &str, names: &[&str], values: &[f64]) -> Result<()> {
    if values.len() != names.len() {
        bail!(
            "{option} needs {} values ({}), got {}",
            names.len(),
            names.join(", "),
            values.len()
        );
    }
    Ok(())
}

/// The unit of a section coordinate or control, from its name (empty when dimensionless or
/// unknown).
pub fn unit_of(name: &str) -> &'static str {
    match name {
        "x_stance" | "step" | "next_step" | "l_step" => "m",
        "knee_stance" | "knee_swing" | "torso" => "rad",
        "u_i1" | "u_i2" => "N s",
        "kp1" | "kp2" | "kp3" | "kp4" => "N m/rad",
        "kd1" | "kd2" | "kd3" | "kd4" => "N m s/rad",
        "l_swing" => "of leg length",
        n if n.starts_with("dtheta") => "rad/s",
        _ => "",
    }
}

/// Names of the links of a model's chain, stance foot first.
pub fn link_names(kind: ModelKind, n: usize) -> Vec<String> {
    let known: &[&str] = match kind {
        ModelKind::Nip | ModelKind::Cgw => &["stance leg", "swing leg"],
        ModelKind::FiveLink => &[
            "stance calf",
            "stance thigh",
            "torso",
            "swing thigh",
            "swing calf",
        ],
    };
    (0..n)
        .map(|i| match known.get(i) {
            Some(name) => format!("link {} ({name})", i + 1),
            None => format!("link {}", i + 1),
        })
        .collect()
}

/// An angle wrapped to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut w = a.rem_euclid(tau); // [0, 2π)
    if w > std::f64::consts::PI {
        w -= tau;
    }
    w
}

/// Rows of a matrix as nested vectors (row-major), for JSON.
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// A matrix as a text table with row and column names.
pub fn matrix_table(m: &DMatrix<f64>, row_names: &[String], col_names: &[&str]) -> String {
    let cells: Vec<Vec<String>> = (0..m.nrows())
        .map(|i| {
            (0..m.ncols())
                .map(|j| format!("{:.6e}", m[(i, j)]))
                .collect()
        })
        .collect();
    let rw = row_names
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0);
    let widths: Vec<usize> = (0..m.ncols())
        .map(|j| {
            let cw = cells.iter().map(|r| r[j].len()).max().unwrap_or(0);
            cw.max(col_names.get(j).map_or(0, |s| s.chars().count()))
        })
        .collect();
    let mut out = format!("  {:rw$}", "");
    for (j, w) in widths.iter().enumerate() {
        out.push_str(&format!(
            "  {:>w$}",
            col_names.get(j).copied().unwrap_or("")
        ));
    }
    out.push('\n');
    for (i, row) in cells.iter().enumerate() {
        let name = row_names.get(i).map_or("", String::as_str);
        out.push_str(&format!("  {name:rw$}"));
        for (cell, w) in row.iter().zip(&widths) {
            out.push_str(&format!("  {cell:>w$}"));
        }
        out.push('\n');
    }
    out
}

/// `name=value` pairs, space-separated.
pub fn name_values(names: &[&str], values: &[f64]) -> String {
    names
        .iter()
        .zip(values)
        .map(|(n, v)| format!("{n}={}", fmt_num(*v)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A compact number: integers without decimals, others with up to 6 significant decimals.
pub fn fmt_num(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e9 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_and_names_bad_tokens() {
        assert_eq!(
            parse_values("--state", "0, 0.5,-1.2,1e-3").unwrap(),
            vec![0.0, 0.5, -1.2, 1e-3]
        );
        let e = parse_values("--state", "0,abc,1").unwrap_err().to_string();
        assert!(
            e.contains("--state") && e.contains("`abc`") && e.contains("value 2 of 3"),
            "{e}"
        );
        let e = parse_values("--control", "1,,2").unwrap_err().to_string();
        assert!(e.contains("--control") && e.contains("empty"), "{e}");
        assert!(parse_values("--state", "nan").is_err());
        assert!(parse_values("--state", "inf").is_err());
    }

    #[test]
    fn length_errors_name_the_expected_values() {
        let names = ["x_stance", "step", "dtheta1", "dtheta2"];
        assert!(check_len("--state", &names, &[0.0; 4]).is_ok());
        let e = check_len("--state", &names, &[0.0; 3])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--state needs 4 values (x_stance, step, dtheta1, dtheta2), got 3"
        );
    }

    #[test]
    fn slope_defaults_and_checks() {
        let (s, note) = resolve_slope(ModelKind::Nip, None).unwrap();
        assert!((s - 3f64.to_radians()).abs() < 1e-15);
        assert!(note.unwrap().contains("slope"));
        assert_eq!(resolve_slope(ModelKind::Cgw, None).unwrap(), (0.0, None));
        assert_eq!(
            resolve_slope(ModelKind::FiveLink, None).unwrap(),
            (0.0, None)
        );
        assert_eq!(
            resolve_slope(ModelKind::Nip, Some(0.0)).unwrap(),
            (0.0, None)
        );
        let e = resolve_slope(ModelKind::Cgw, Some(3.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("radians"), "{e}");
        assert!(check_slope(f64::NAN).is_err());
        assert!(check_slope(-0.1).is_ok());
    }

    #[test]
    fn wraps_angles_to_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-0.3) + 0.3).abs() < 1e-15);
        assert!((wrap_angle(0.3 + 4.0 * PI) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn tables_and_numbers() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, -2.5, 0.0, 1e-9]);
        let t = matrix_table(&m, &["r1".into(), "row2".into()], &["a", "b"]);
        assert_eq!(t.lines().count(), 3);
        assert!(t.contains("-2.500000e0") && t.contains("row2"));
        assert_eq!(rows(&m), vec![vec![1.0, -2.5], vec![0.0, 1e-9]]);
        assert_eq!(name_values(&["a", "b"], &[0.0, 0.25]), "a=0 b=0.25");
        assert_eq!(
            link_names(ModelKind::Cgw, 2),
            vec!["link 1 (stance leg)", "link 2 (swing leg)"]
        );
        assert_eq!(link_names(ModelKind::FiveLink, 5).len(), 5);
        assert_eq!(unit_of("dtheta3"), "rad/s");
    }
}
