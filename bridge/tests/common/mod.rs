//! The real libhebi for the tests: fetched once from the hebi-py wheel by `tools/libhebi.sh`.

use footfall_bridge::{Hebi, LibrarySource};

pub fn hebi() -> Hebi {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = std::process::Command::new(format!("{root}/tools/libhebi.sh"))
        .output()
        .expect("run tools/libhebi.sh");
    assert!(
        out.status.success(),
        "fetching libhebi failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path: std::path::PathBuf = String::from_utf8(out.stdout).unwrap().trim().into();
    Hebi::load_from(LibrarySource::Flag(path)).expect("load libhebi")
}
