//! Numbers, slopes, matrices and the walkers' named coordinates as text, for reports and error messages:
//! what the libraries' messages and the command line say about them is written here once.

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

/// A matrix, given by its rows, as a text table with row and column names.
pub fn matrix_table(m: &[Vec<f64>], row_names: &[String], col_names: &[&str]) -> String {
    let cells: Vec<Vec<String>> = m
        .iter()
        .map(|row| row.iter().map(|v| format!("{v:.6e}")).collect())
        .collect();
    let ncols = cells.first().map_or(0, Vec::len);
    let rw = row_names
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0);
    let widths: Vec<usize> = (0..ncols)
        .map(|j| {
            let cw = cells.iter().map(|r| r.get(j).map_or(0, String::len)).max();
            let cw = cw.unwrap_or(0);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AnyWalker, ModelKind, Terrain, Walker};

    #[test]
    fn numbers_slopes_and_names() {
        assert_eq!(name_values(&["a", "b"], &[0.0, 0.25]), "a=0 b=0.25");
        assert_eq!(fmt_num(1.0 / 3.0), "0.333333");
        assert_eq!(fmt_num(-2.0), "-2");
        assert_eq!(describe_slope(0.0), "flat ground");
        let s = describe_slope(-0.1);
        assert!(s.contains("uphill") && s.contains("-5.73°"), "{s}");
        assert_eq!(unit_of("dtheta3"), "rad/s");
        let t = matrix_table(
            &[vec![1.0, -2.5], vec![0.0, 1e-9]],
            &["r1".into(), "row2".into()],
            &["a", "b"],
        );
        assert_eq!(t.lines().count(), 3);
        assert!(t.contains("-2.500000e0") && t.contains("row2"), "{t}");
    }

    #[test]
    fn every_coordinate_of_the_models_has_a_unit_or_is_known_dimensionless() {
        for kind in [ModelKind::Nip, ModelKind::Cgw, ModelKind::FiveLink] {
            let w = AnyWalker::new(kind, Terrain::flat()).unwrap();
            for name in w.state_names().iter().chain(w.control_names()) {
                assert!(
                    !unit_of(name).is_empty(),
                    "{}: {name} has no unit",
                    kind.name()
                );
            }
        }
    }
}
