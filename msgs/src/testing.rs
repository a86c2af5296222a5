//! What the tests of several crates share: the independent decoder that footfall's CDR and
//! `ros2msg` schemas are checked against, Python's `mcap-ros2-support` (with `mcap`), in the
//! venv that `tools/py-venv.sh` makes from PyPI on first use (`target/py-venv`).

use std::path::PathBuf;
use std::process::Command;

/// The workspace's `tools/` folder.
fn tools() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../tools"))
}

/// The venv's python, made on first use. Panics (a test's failure) when the venv cannot be made.
pub fn python() -> PathBuf {
    let out = Command::new(tools().join("py-venv.sh"))
        .output()
        .expect("run tools/py-venv.sh");
    assert!(
        out.status.success(),
        "creating the Python venv failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().into()
}

/// Decodes every case (`{"type", "schema", "cdr": hex, "expected": fields as serde_json
/// writes them}`) from its schema text alone with `tools/check_cdr.py` and compares it field
/// for field: `Ok` with the script's report when all match, `Err` with it otherwise.
pub fn check_cdr(cases: &serde_json::Value) -> Result<String, String> {
    let file = std::env::temp_dir().join(format!(
        "footfall-cdr-cases-{}-{:?}.json",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::write(&file, cases.to_string()).map_err(|e| format!("{}: {e}", file.display()))?;
    let out = Command::new(python())
        .arg(tools().join("check_cdr.py"))
        .arg(&file)
        .output()
        .map_err(|e| format!("running tools/check_cdr.py: {e}"))?;
    let _ = std::fs::remove_file(&file);
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if out.status.success() {
        Ok(report)
    } else {
        Err(report)
    }
}

/// `msg` as footfall encoded a plan before `placement` and `capture_energy` were appended (the
/// payload a recording made with [`crate::PLAN_MSG_SCHEMA_V1`] holds): the fields up to
/// `continued_reason`, in their wire order.
pub fn encode_plan_v1(msg: &crate::PlanMsg) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct V1<'a> {
        header: &'a crate::Header,
        first_step: u64,
        based_on_impact: u64,
        nx: u32,
        nu: u32,
        x: &'a [f64],
        u: &'a [f64],
        k: &'a [f64],
        u_min: &'a [f64],
        u_max: &'a [f64],
        footholds: &'a [f64],
        energy: &'a [f64],
        step_period_s: f64,
        iterations: u32,
        cost: f64,
        solve_time_s: f64,
        status: &'a str,
        continued_reason: &'a str,
    }
    let m = msg;
    let v1 = V1 {
        header: &m.header,
        first_step: m.first_step,
        based_on_impact: m.based_on_impact,
        nx: m.nx,
        nu: m.nu,
        x: &m.x,
        u: &m.u,
        k: &m.k,
        u_min: &m.u_min,
        u_max: &m.u_max,
        footholds: &m.footholds,
        energy: &m.energy,
        step_period_s: m.step_period_s,
        iterations: m.iterations,
        cost: m.cost,
        solve_time_s: m.solve_time_s,
        status: &m.status,
        continued_reason: &m.continued_reason,
    };
    cdr::serialize::<_, _, cdr::CdrLe>(&v1, cdr::Infinite)
        .unwrap_or_else(|e| panic!("CDR encoding of a legacy plan failed: {e}"))
}
