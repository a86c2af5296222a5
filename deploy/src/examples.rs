//! The example terrains, built into the binary so that `footfall` works from any directory: a
//! terrain argument that names an existing file reads that file; otherwise a name of one of
//! `deploy/terrains/*.toml` (`course.toml`, `course`, or `deploy/terrains/course.toml`) is the
//! built-in copy.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use footfall_model::Terrain;

/// The terrains of `deploy/terrains/`, by file name.
pub const TERRAINS: [(&str, &str); 5] = [
    ("box.toml", include_str!("../terrains/box.toml")),
    (
        "cgw-cost-band.toml",
        include_str!("../terrains/cgw-cost-band.toml"),
    ),
    ("course.toml", include_str!("../terrains/course.toml")),
    ("flat.toml", include_str!("../terrains/flat.toml")),
    (
        "gap-course.toml",
        include_str!("../terrains/gap-course.toml"),
    ),
];

/// The built-in terrain `name` names (its file name, with or without `.toml`), if any.
pub fn builtin_terrain(name: &Path) -> Option<(&'static str, &'static str)> {
    let file = name.file_name()?.to_str()?;
    TERRAINS
        .iter()
        .find(|(f, _)| *f == file || f.strip_suffix(".toml") == Some(file))
        .copied()
}

/// Where a terrain's text came from.
pub struct TerrainText {
    /// The file as given, or `built-in <name>`.
    pub label: String,
    pub text: Cow<'static, str>,
    /// The built-in file name when it is not a file on disk.
    pub builtin: Option<&'static str>,
}

/// The text of the terrain `arg` names: a file that exists wins, then a built-in example.
pub fn terrain_text(arg: &Path) -> Result<TerrainText> {
    if !arg.exists() {
        if let Some((name, text)) = builtin_terrain(arg) {
            return Ok(TerrainText {
                label: format!("built-in {name}"),
                text: Cow::Borrowed(text),
                builtin: Some(name),
            });
        }
    }
    let text = std::fs::read_to_string(arg).with_context(|| {
        format!(
            "cannot read terrain file {} (built-in terrains: {})",
            arg.display(),
            TERRAINS.map(|t| t.0).join(", ")
        )
    })?;
    Ok(TerrainText {
        label: arg.display().to_string(),
        text: Cow::Owned(text),
        builtin: None,
    })
}

/// Read and validate a terrain; errors name the file (and, from the parser, the line or key at
/// fault).
pub fn read_terrain(arg: &Path) -> Result<Terrain> {
    let t = terrain_text(arg)?;
    Terrain::from_toml_str(&t.text).map_err(|e| anyhow!("{}: {e}", t.label))
}

/// A path to the terrain `arg` names for a process that reads files: `arg` itself when it
/// exists or is no built-in, else the built-in copy written into `dir`.
pub fn terrain_file(arg: &Path, dir: &Path) -> Result<PathBuf> {
    match terrain_text(arg) {
        Ok(TerrainText {
            builtin: Some(name),
            text,
            ..
        }) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let path = dir.join(name);
            std::fs::write(&path, text.as_bytes())
                .with_context(|| format!("writing the built-in terrain to {}", path.display()))?;
            Ok(path)
        }
        _ => Ok(arg.to_path_buf()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_terrains_parse_and_resolve_by_name() {
        for (name, text) in TERRAINS {
            Terrain::from_toml_str(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        for arg in ["course.toml", "course", "deploy/terrains/course.toml"] {
            assert_eq!(builtin_terrain(Path::new(arg)).unwrap().0, "course.toml");
        }
        assert!(builtin_terrain(Path::new("nowhere.toml")).is_none());
    }
}
