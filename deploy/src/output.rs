//! What the subcommands share on the way out: units and names of coordinates, numbers, slopes
//! and matrices as text, JSON, progress bars and where a plot went.

use std::io::IsTerminal as _;
use std::path::Path;

use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nalgebra::DMatrix;
use serde::Serialize;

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

/// Print `v` as pretty JSON on stdout.
pub fn print_json<T: Serialize>(v: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub fn progress_bar(total: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let style =
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb
}

/// Say where the plot went: on stdout with text output, on stderr with --json.
pub fn wrote_plot(path: &Path, json: bool) {
    let msg = format!("wrote the plot to {}", path.display());
    if json {
        eprintln!("{msg}");
    } else {
        println!("{msg}");
    }
}

/// Check before computing that a plot can be written where asked: its folder must exist.
pub fn check_plot_path(path: &Path) -> Result<()> {
    if path.as_os_str().is_empty() {
        bail!("--plot needs a file name");
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            bail!(
                "--plot {}: the folder {} does not exist",
                path.display(),
                dir.display()
            );
        }
    }
    if path.is_dir() {
        bail!("--plot {} is a folder, not a file", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_numbers() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, -2.5, 0.0, 1e-9]);
        let t = matrix_table(&m, &["r1".into(), "row2".into()], &["a", "b"]);
        assert_eq!(t.lines().count(), 3);
        assert!(t.contains("-2.500000e0") && t.contains("row2"));
        assert_eq!(name_values(&["a", "b"], &[0.0, 0.25]), "a=0 b=0.25");
        assert_eq!(unit_of("dtheta3"), "rad/s");
    }
}
