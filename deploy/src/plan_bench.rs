//! `footfall bench plan`: how long a 10-step SLQ plan takes, cold and warm-started, against the
//! step period it has to fit in (thesis 7.1: planning must run well within one step), as
//! `footfall_launch::bench_plan` measures it.
//!
//! The CGW plans over the cost band of Fig 7.2 / 7.3 (`terrains/cgw-cost-band.toml`), the 5-link
//! over the box (`terrains/box.toml`); both files are built in ([`crate::examples`]), so this
//! runs from any directory.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use footfall_launch::bench_jacobians::check_samples;
use footfall_launch::bench_plan::{
    compute, default_start_x, terrain_file, total_ticks, PlanBenchReport, PlanBenchRequest, STEPS,
};
use footfall_model::{ModelKind, Terrain};

use crate::args::ModelArg;
use crate::examples::builtin_terrain;
use crate::output::{show_report, table, Column};
use clap::Args;

/// Time a 10-step SLQ plan: cold, warm-started one step later, and with finite differences.
#[derive(Debug, Args)]
#[command(
    long_about = "Time a 10-step (--steps) SLQ plan, median over --samples solves each: a cold solve from the gait's \
                  controls with analytic Jacobians, a warm replan one step later (the horizon shifted by one \
                  step with no terrain term on the new last step, from the plan's x_1, seeded with its shifted \
                  controls), and the cold solve with forward-difference Jacobians. Reports the iterations, the \
                  time per iteration, the mean predicted step period and the warm replan as a fraction of one \
                  step (targets: < 1% for the CGW, < 5% for the 5-link; reported, not enforced). The CGW plans \
                  over the cost band of Fig 7.2 / 7.3 (deploy/terrains/cgw-cost-band.toml) from x = 0, the \
                  5-link over deploy/terrains/box.toml from x = 0.1 m (from 0 the seed, its gait's open-loop \
                  controls, falls on the box at the 7th step); both files are built in. Progress goes to \
                  stderr.\n\n\
                  Examples:\n  \
                  footfall bench plan --model cgw\n  \
                  footfall bench plan --model five-link --samples 3 --json"
)]
pub struct BenchPlanArgs {
    /// Walking model: cgw (cost band) or five-link (box).
    #[arg(long, value_enum, default_value = "cgw")]
    pub model: ModelArg,
    /// Timed solves of each kind (cold, warm, finite differences); the median is reported.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub samples: usize,
    /// Steps in the horizon, 1 to 50.
    #[arg(long, value_name = "N", default_value_t = STEPS)]
    pub steps: usize,
    /// Stance-foot position at the start, m [default: 0 for cgw, 0.1 for five-link].
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub start_x: Option<f64>,
    /// Threads that linearize each rollout's steps; 1 is serial (the plan is bit-identical)
    /// [default: the solver's, 1].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Print one JSON object instead of the table (progress still goes to stderr).
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: BenchPlanArgs) -> Result<()> {
    let kind = ModelKind::from(a.model);
    check_samples(a.samples)?;
    let file = terrain_file(kind)?;
    let text = builtin_terrain(Path::new(file)).map_or("", |(_, text)| text);
    let terrain = Terrain::from_toml_str(text).with_context(|| format!("the built-in {file}"))?;
    let req = PlanBenchRequest {
        kind,
        samples: a.samples,
        steps: a.steps,
        start_x: a.start_x.unwrap_or_else(|| default_start_x(kind)),
        terrain,
        terrain_file: file,
        threads: a.threads,
    };
    show_report(total_ticks(a.samples), a.json, render, |on| {
        compute(&req, on)
    })
}

fn ms(s: f64) -> String {
    format!("{:.2} ms", s * 1e3)
}

/// The columns of the table: the solve, its time and iterations, and the share of a step.
const COLUMNS: [Column; 6] = [
    Column::left("", "solve", 26),
    Column::right(" ", "time", 11),
    Column::right(" ", "iters", 6),
    Column::right(" ", "per iter", 12),
    Column::right(" ", "of a step", 9),
    Column::left("  ", "status", 0),
];

/// The human-readable table.
pub fn render(r: &PlanBenchReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "SLQ plan timing: {}, {} steps from x_stance = {} m on terrains/{}, median of {} solves each, \
         linearized on {} thread(s)",
        r.model,
        r.steps,
        r.start_x_m,
        r.terrain,
        r.samples,
        r.threads
    );
    let _ = writeln!(s, "  mean predicted step period {:.4} s", r.step_period_s);
    let _ = writeln!(s);
    let rows = [
        ("cold, analytic", r.solve_s, r.iterations, &r.status),
        (
            "warm (shifted), analytic",
            r.warm_solve_s,
            r.warm_iterations,
            &r.warm_status,
        ),
        (
            "cold, forward differences",
            r.fd_solve_s,
            r.fd_iterations,
            &r.fd_status,
        ),
    ]
    .map(|(name, t, it, status)| {
        vec![
            name.to_string(),
            ms(t),
            it.to_string(),
            ms(t / it.max(1) as f64),
            format!("{:.2}%", 100.0 * t / r.step_period_s),
            status.clone(),
        ]
    });
    s.push_str(&table(&COLUMNS, &rows));
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  warm replan: {:.2}% of a step (target < {:.0}%: {}); forward differences {:.1}x the analytic solve",
        100.0 * r.warm_fraction_of_step,
        100.0 * r.warm_target_fraction,
        if r.warm_within_target { "met" } else { "not met" },
        r.fd_over_analytic
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_benchmark_terrains_are_built_in() {
        for kind in [ModelKind::Cgw, ModelKind::FiveLink] {
            let file = terrain_file(kind).unwrap();
            let (_, text) = builtin_terrain(Path::new(file)).unwrap();
            assert!(Terrain::from_toml_str(text).is_ok(), "{file}");
        }
    }
}
