//! The real libhebi for the tests: fetched once from the hebi-py wheel by `tools/libhebi.sh`.

use footfall_bridge::{Hebi, LibrarySource};

pub fn hebi() -> Hebi {
    Hebi::load_from(LibrarySource::Flag(libhebi_path())).expect("load libhebi")
}

/// The path of the real libhebi (fetched on first use).
pub fn libhebi_path() -> std::path::PathBuf {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = std::process::Command::new(format!("{root}/tools/libhebi.sh"))
        .output()
        .expect("run tools/libhebi.sh");
    assert!(
        out.status.success(),
        "fetching libhebi failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap().trim().into()
}
