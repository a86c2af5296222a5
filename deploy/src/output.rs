//! What the subcommands share on the way out: tables, JSON, progress bars and where a plot went;
//! numbers, slopes, matrices and the units of named coordinates come from `footfall_model::text`.

use std::io::IsTerminal as _;
use std::path::Path;

use anyhow::Result;
use footfall_planner::curves::{OnProgress, Progress};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

pub use footfall_model::text::{describe_slope, fmt_num, matrix_table, name_values, unit_of};
pub use footfall_plot::check_target as check_plot_path;

/// Print `v` as pretty JSON on stdout.
pub fn print_json<T: Serialize>(v: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// Compute a report behind a progress bar of `ticks`, then print it as JSON or as `render`'s text.
pub fn show_report<R: Serialize>(
    ticks: u64,
    json: bool,
    render: fn(&R) -> String,
    compute: impl FnOnce(OnProgress) -> Result<R>,
) -> Result<()> {
    let pb = progress_bar(ticks);
    let report = compute(&on_progress(&pb));
    pb.finish_and_clear();
    let report = report?;
    if json {
        print_json(&report)
    } else {
        print!("{}", render(&report));
        Ok(())
    }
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

/// The progress sink of a library computation: stages as the bar's message, work as its
/// position.
pub fn on_progress(pb: &ProgressBar) -> impl Fn(Progress) + Sync + '_ {
    move |p| match p {
        Progress::Stage(m) => pb.set_message(m.to_string()),
        Progress::Advance(n) => pb.inc(n),
    }
}

/// One column of a [`table`]: the text before it, its header, its width and its alignment.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    pub before: &'static str,
    pub header: &'static str,
    pub width: usize,
    pub left: bool,
}

impl Column {
    pub const fn left(before: &'static str, header: &'static str, width: usize) -> Column {
        Column {
            before,
            header,
            width,
            left: true,
        }
    }

    pub const fn right(before: &'static str, header: &'static str, width: usize) -> Column {
        Column {
            before,
            header,
            width,
            left: false,
        }
    }
}

/// A table indented by two spaces: the header line, then a line per row of cells (a row
/// shorter than the columns ends early).
pub fn table(cols: &[Column], rows: &[Vec<String>]) -> String {
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        let mut s = String::from("  ");
        for (c, cell) in cols.iter().zip(cells) {
            s.push_str(c.before);
            match c.left {
                true => s.push_str(&format!("{cell:<w$}", w = c.width)),
                false => s.push_str(&format!("{cell:>w$}", w = c.width)),
            }
        }
        s.push('\n');
        s
    };
    let mut out = line(&mut cols.iter().map(|c| c.header));
    for r in rows {
        out.push_str(&line(&mut r.iter().map(String::as_str)));
    }
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables() {
        let cols = [Column::left("", "name", 5), Column::right(" | ", "v", 4)];
        let t = table(
            &cols,
            &[vec!["a".into(), "1.5".into()], vec!["long name".into()]],
        );
        assert_eq!(t, "  name  |    v\n  a     |  1.5\n  long name\n");
    }
}
