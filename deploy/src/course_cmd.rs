//! `footfall course`: a random course in the terrain file format, drawn from a seed within the
//! model's declared envelope (`footfall_model::course`), or the envelope itself.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use footfall_model::course::{self, Envelope};
use footfall_model::ModelKind;

/// Write a random course within the model's envelope, or print the envelope.
#[derive(Debug, clap::Args)]
#[command(
    long_about = "Draw a random course from a seed within the model's declared envelope (obstacle \
                  kinds, sizes, how many and how far apart), every obstacle beyond the range camera's \
                  first view and a flat run-out after the last one, and write it as a terrain file \
                  (TOML) that `footfall sim --terrain` reads. The same model and seed always give the \
                  same course. `footfall campaign` walks many of them.\n\n\
                  Examples:\n  \
                  footfall course --model cgw --seed 7 --out cgw-7.toml\n  \
                  footfall course --model five-link --seed 3\n  \
                  footfall course --envelope"
)]
pub struct CourseArgs {
    /// Walking model (cgw or five-link); with --envelope, only this model's.
    #[arg(long, value_enum)]
    pub model: Option<crate::args::ModelArg>,
    /// Seed of the course.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the terrain file here instead of printing it.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print the envelope (obstacle kinds, sizes, counts, spacing) instead of a course.
    #[arg(long, conflicts_with_all = ["out", "seed"])]
    pub envelope: bool,
    /// Print JSON: the course's obstacles and terrain, or the envelope.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: CourseArgs) -> Result<()> {
    let models: Vec<ModelKind> = match a.model.map(ModelKind::from) {
        Some(ModelKind::Nip) => bail!("--model nip: the NIP has no controller to walk a course"),
        Some(m) => vec![m],
        None if a.envelope => vec![ModelKind::Cgw, ModelKind::FiveLink],
        None => bail!("--model cgw|five-link is needed (or --envelope)"),
    };
    if a.envelope {
        let envs: Vec<Envelope> = models
            .iter()
            .filter_map(|m| Envelope::for_model(*m))
            .collect();
        if a.json {
            return crate::output::print_json(&envs);
        }
        for e in &envs {
            print_envelope(e);
        }
        return Ok(());
    }
    let c = course::generate(models[0], a.seed)?;
    if let Some(out) = &a.out {
        std::fs::write(out, &c.toml).with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        crate::output::print_json(&c)
    } else if let Some(out) = &a.out {
        println!(
            "wrote {} ({} obstacles, end at x = {:.2} m, --steps {})",
            out.display(),
            c.obstacles.len(),
            c.end_x_m,
            c.steps
        );
        Ok(())
    } else {
        print!("{}", c.toml);
        Ok(())
    }
}

fn print_envelope(e: &Envelope) {
    println!("{} envelope", e.model.name());
    println!("  {:<10} {:>22} {:>16}", "obstacle", "size", "length (m)");
    for r in &e.kinds {
        let (what, unit, k) = r.kind.size_display();
        let size = format!("{what} {:.2}-{:.2} {unit}", r.size[0] * k, r.size[1] * k);
        let length = if r.length[1] > 0.0 {
            format!("{:.2}-{:.2}", r.length[0], r.length[1])
        } else {
            "-".into()
        };
        println!("  {:<10} {:>22} {:>16}", r.kind.name(), size, length);
    }
    let bumps = match e.cost_bumps {
        [0, 0] => String::new(),
        [lo, hi] => format!(" and {lo}-{hi} cost bumps"),
    };
    println!(
        "  {}-{} obstacles{bumps} per course; the first at x >= {} m (beyond the \
         camera's first view), {}-{} nominal steps ({} m) of flat ground between, {} steps of \
         run-out, the end {} m before the terrain's last point",
        e.obstacles[0],
        e.obstacles[1],
        e.first_obstacle_x_m,
        e.spacing_steps[0],
        e.spacing_steps[1],
        e.step_length_m,
        e.runout_steps,
        e.end_margin_m
    );
}
