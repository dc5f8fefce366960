//! Output folders that appear whole or not at all: filled under a temporary name beside the
//! destination and renamed onto it once complete (`ddc animate`, `ddc export --format
//! obj|ply`, `ddc character build`). A failure before [`Staged::finish`] removes the
//! temporary folder and leaves the destination as it was.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A temporary folder that becomes `out`.
pub struct Staged {
    tmp: tempfile::TempDir,
    out: PathBuf,
}

impl Staged {
    /// A temporary folder `.{what}-…` in `out`'s parent (created if missing).
    pub fn new(out: &Path, what: &str) -> Result<Staged> {
        let parent = out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).with_context(|| format!("create {}", parent.display()))?;
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{what}-"))
            .tempdir_in(parent)
            .with_context(|| format!("temporary folder in {}", parent.display()))?;
        Ok(Staged {
            tmp,
            out: out.to_path_buf(),
        })
    }

    /// The folder to fill.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// Renames the filled folder onto `out` (an empty folder there is replaced).
    pub fn finish(self) -> Result<()> {
        let out = &self.out;
        if out.exists() {
            std::fs::remove_dir(out).with_context(|| format!("replace {}", out.display()))?;
        }
        let kept = self.tmp.keep();
        std::fs::rename(&kept, out).with_context(|| format!("move the files to {}", out.display()))
    }
}
