//! `footfall record`, `replay` and `report`: handed to `footfall-recorder` as they are, except
//! `footfall replay FILE --check-planner`, which re-plans the recorded planner inputs here, and a
//! report's `--terrain` that names a built-in terrain (written to the temp dir for the recorder).

use std::process::Command;

use anyhow::{bail, Context, Result};
use clap::Args;
use footfall_launch::stack::node_exe;

use crate::output::print_json;
use crate::{examples, replay_check};

/// Arguments handed to footfall-recorder as they are.
#[derive(Debug, Args)]
pub struct PassArgs {
    #[arg(
        trailing_var_arg = true,
        allow_hyphen_values = true,
        value_name = "ARGS"
    )]
    pub args: Vec<String>,
}

pub fn record(a: PassArgs) -> Result<()> {
    pass_through("record", &a.args)
}

pub fn replay(a: PassArgs) -> Result<()> {
    if !a.args.iter().any(|x| x == "--check-planner") {
        return pass_through("replay", &a.args);
    }
    let files: Vec<&String> = a.args.iter().filter(|x| !x.starts_with("--")).collect();
    let [file] = files.as_slice() else {
        bail!("--check-planner takes one recording: footfall replay FILE --check-planner [--json]");
    };
    let report = footfall_launch::replay_check::run(std::path::Path::new(file.as_str()))?;
    if a.args.iter().any(|x| x == "--json") {
        print_json(&report)?;
    } else {
        print!("{}", replay_check::render(&report));
    }
    if report.identical != report.compared || report.compared == 0 {
        std::process::exit(2);
    }
    Ok(())
}

pub fn report(a: PassArgs) -> Result<()> {
    let mut args = a.args;
    if let Some(i) = args.iter().position(|x| x == "--terrain") {
        if let Some(t) = args.get(i + 1) {
            let dir = std::env::temp_dir().join(format!("footfall-report-{}", std::process::id()));
            let path = examples::terrain_file(std::path::Path::new(t), &dir)?;
            args[i + 1] = path.display().to_string();
        }
    }
    pass_through("report", &args)
}

/// Run `footfall-recorder <sub> <args>` in the foreground and exit with its status.
pub fn pass_through(sub: &str, args: &[String]) -> Result<()> {
    let exe = node_exe("footfall-recorder")?;
    let status = Command::new(&exe)
        .arg(sub)
        .args(args)
        .status()
        .with_context(|| format!("running {}", exe.display()))?;
    if !status.success() {
        std::process::exit(status.code().unwrap_or(1));
    }
    Ok(())
}
