//! The path guard: the single gate every file the capture loader touches passes through, so
//! training provably never reads the capture's ground truth (the synthetic studio writes the
//! simulated meshes there; reading them would leak the answer into weakly supervised training).

use super::error::{CaptureLayoutError, Result};
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

/// Name of the evaluation-only folder inside a capture.
pub const GROUND_TRUTH_DIR: &str = "groundTruth";

/// Rejects every path under `<capture>/groundTruth` (compared case-insensitively, after
/// resolving `.`/`..` lexically and, for paths that exist, symlinks) with
/// [`CaptureLayoutError::GroundTruth`], and records every path it lets through.
///
/// Paths that one file of the capture *names* (a character's skeleton, mesh, skin and pose, a
/// mesh's materials, a material's textures, a glTF file's buffers and images) go through
/// [`Self::check_named`], which also refuses a path outside the capture folder with
/// [`CaptureLayoutError::OutsideCapture`] unless the guard was built with
/// [`Self::allowing_outside`] (the command line's `--allow-outside-capture`).
#[derive(Debug)]
pub struct PathGuard {
    /// The capture folder, lexically normalised and absolute.
    root: PathBuf,
    /// The capture folder with symlinks resolved (when it exists).
    root_canonical: Option<PathBuf>,
    /// Whether [`Self::check_named`] lets paths outside the capture through.
    allow_outside: bool,
    /// The forbidden folder, lexically normalised and absolute.
    forbidden: PathBuf,
    /// The forbidden folder with symlinks resolved (when it exists).
    forbidden_canonical: Option<PathBuf>,
    /// The first [`LOG_LIMIT`] approved paths and the count of all of them.
    approved: Mutex<(Vec<PathBuf>, usize)>,
}

/// How many approved paths [`PathGuard::approved`] keeps (a long run approves millions).
pub const LOG_LIMIT: usize = 100_000;

impl PathGuard {
    /// A guard for the capture folder `root`.
    pub fn new(root: &Path) -> Result<PathGuard> {
        let root = absolute(root)?;
        let forbidden = root.join(GROUND_TRUTH_DIR);
        let forbidden_canonical = std::fs::canonicalize(&forbidden).ok();
        Ok(PathGuard {
            root_canonical: std::fs::canonicalize(&root).ok(),
            root,
            allow_outside: false,
            forbidden,
            forbidden_canonical,
            approved: Mutex::new((Vec::new(), 0)),
        })
    }

    /// This guard, letting [`Self::check_named`] accept paths outside the capture when
    /// `allow` (the ground truth stays refused).
    pub fn allowing_outside(mut self, allow: bool) -> PathGuard {
        self.allow_outside = allow;
        self
    }

    /// Whether paths outside the capture are accepted by [`Self::check_named`].
    pub fn allows_outside(&self) -> bool {
        self.allow_outside
    }

    /// The capture folder (absolute, lexically normalised).
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// [`Self::check`] for a path that the file `named_by` names, which must also lie inside
    /// the capture folder (lexically and, when it exists, with symlinks resolved) unless the
    /// guard allows outside paths: [`CaptureLayoutError::OutsideCapture`] otherwise.
    pub fn check_named(&self, path: &Path, named_by: &Path) -> Result<PathBuf> {
        let abs = self.check(path)?;
        if self.allow_outside {
            return Ok(abs);
        }
        let outside = || CaptureLayoutError::OutsideCapture {
            path: path.to_path_buf(),
            named_by: named_by.to_path_buf(),
        };
        if !is_under(&abs, &self.root) {
            return Err(outside());
        }
        if let (Ok(canon), Some(root)) = (std::fs::canonicalize(&abs), &self.root_canonical) {
            if !is_under(&canon, root) {
                return Err(outside());
            }
        }
        Ok(abs)
    }

    /// `Ok(path)` when `path` is outside the ground-truth folder; the path is logged.
    pub fn check(&self, path: &Path) -> Result<PathBuf> {
        let abs = absolute(path)?;
        let reject = || CaptureLayoutError::GroundTruth(path.to_path_buf());
        if is_under(&abs, &self.forbidden) {
            return Err(reject());
        }
        // Symlinks (a camera folder linked into groundTruth, say) resolve to their target.
        if let Ok(canon) = std::fs::canonicalize(&abs) {
            let hit_lexical = is_under(&canon, &self.forbidden);
            let hit_canon = self
                .forbidden_canonical
                .as_ref()
                .is_some_and(|f| is_under(&canon, f));
            if hit_lexical || hit_canon {
                return Err(reject());
            }
        }
        if let Ok(mut log) = self.approved.lock() {
            if log.0.len() < LOG_LIMIT {
                log.0.push(abs.clone());
            }
            log.1 += 1;
        }
        Ok(abs)
    }

    /// Reads a whole regular file after [`Self::check`], at most
    /// [`ddc_core::input::MAX_BINARY_BYTES`] (see [`ddc_core::input::read_bounded`]).
    pub fn read(&self, path: &Path) -> Result<Vec<u8>> {
        let p = self.check(path)?;
        Ok(ddc_core::input::read_bounded(
            &p,
            ddc_core::input::MAX_BINARY_BYTES,
        )?)
    }

    /// Reads a UTF-8 text file after [`Self::check`], at most
    /// [`ddc_core::input::MAX_TEXT_BYTES`].
    pub fn read_text(&self, path: &Path) -> Result<String> {
        let p = self.check(path)?;
        Ok(ddc_core::input::read_text_bounded(
            &p,
            ddc_core::input::MAX_TEXT_BYTES,
        )?)
    }

    /// The paths let through so far (absolute, lexically normalised), in order; the first
    /// [`LOG_LIMIT`] of them.
    pub fn approved(&self) -> Vec<PathBuf> {
        self.approved
            .lock()
            .map(|l| l.0.clone())
            .unwrap_or_default()
    }

    /// How many checks passed so far.
    pub fn approved_count(&self) -> usize {
        self.approved.lock().map(|l| l.1).unwrap_or_default()
    }
}

/// `path` made absolute against the working directory, with `.` and `..` resolved lexically
/// (so `images/../groundTruth/x` is caught even when it does not exist).
fn absolute(path: &Path) -> Result<PathBuf> {
    let base = if path.is_absolute() {
        PathBuf::new()
    } else {
        std::env::current_dir().map_err(|e| CaptureLayoutError::io(path, &e))?
    };
    let mut out = PathBuf::new();
    for c in base.components().chain(path.components()) {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    Ok(out)
}

/// Whether `path` is `dir` or inside it; components compare ASCII case-insensitively because
/// captures live on case-insensitive file systems too (`GroundTruth/` is the same folder).
fn is_under(path: &Path, dir: &Path) -> bool {
    let mut p = path.components();
    for d in dir.components() {
        match p.next() {
            Some(c) if c.as_os_str().eq_ignore_ascii_case(d.as_os_str()) => {}
            _ => return false,
        }
    }
    true
}
