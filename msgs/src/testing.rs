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
