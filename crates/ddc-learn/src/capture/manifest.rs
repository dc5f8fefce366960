//! `capture.toml`, the manifest ddc-studio writes (format `ddc-capture-1`), and the layout of a
//! manifest-less DynaCap-style folder.
//!
//! ```toml
//! format = "ddc-capture-1"
//! preset = "tiny"                    # informational
//! seed = 7                           # informational
//! fps = 25.0
//! character = "character/actor.character"
//! calibration = "cameras.calibration"
//! images = "images"                  # images/<cam>/image_c_<cam>_f_<f>.png
//! masks = "foregroundSegmentation"   # same names
//! image_width = 64
//! image_height = 64
//! frames = 120                       # total over all motions
//! train_cameras = [0, 1, 3]          # indices into the calibration's cameras
//! test_cameras = [2]
//! [[motions]]
//! name = "walk"
//! split = "train"                    # or "test"
//! file = "motions/walk.motion"       # frame ids = global frame indices f
//! first_frame = 0
//! frame_count = 60
//! ```
//! The schema is `ddc_studio::manifest::CaptureManifest`; unknown keys are ignored.

use super::error::{CaptureError, Result};
use super::guard::{PathGuard, GROUND_TRUTH_DIR};
use std::path::{Path, PathBuf};

/// File name of the manifest inside a capture folder.
pub const MANIFEST_FILE: &str = "capture.toml";

/// `capture.toml` is the studio's schema: one definition for the writer and the reader.
pub use ddc_studio::manifest::{CaptureManifest as Manifest, ManifestMotion};

/// Reads and checks `capture.toml` through `guard`.
pub fn read_manifest(path: &Path, guard: &PathGuard) -> Result<Manifest> {
    let text = guard.read_text(path)?;
    let bad = |message: String| CaptureError::Manifest {
        path: path.to_path_buf(),
        message,
    };
    let m: Manifest = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if m.format != "ddc-capture-1" {
        return Err(bad(format!(
            "format `{}`, expected `ddc-capture-1`",
            m.format
        )));
    }
    if let Some(x) = m
        .motions
        .iter()
        .find(|x| x.split != "train" && x.split != "test")
    {
        return Err(bad(format!("motion {}: split `{}`", x.name, x.split)));
    }
    let cams = m.train_cameras.iter().chain(&m.test_cameras);
    if let Some(c) = cams
        .clone()
        .find(|&&c| m.test_cameras.contains(&c) && m.train_cameras.contains(&c))
    {
        return Err(bad(format!(
            "camera {c} is both a training and a test camera"
        )));
    }
    if m.train_cameras.is_empty() {
        return Err(bad("no training cameras".into()));
    }
    Ok(m)
}

/// The files a capture consists of, resolved to paths.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The capture folder.
    pub root: PathBuf,
    /// The manifest, when the capture has one.
    pub manifest: Option<Manifest>,
    /// The `.character` file.
    pub character: PathBuf,
    /// The `.calibration` file.
    pub calibration: PathBuf,
    /// Image folder (`images/`).
    pub images: PathBuf,
    /// Mask folder (`foregroundSegmentation/`).
    pub masks: PathBuf,
    /// Motion files with their split (`true` = test), in order.
    pub motions: Vec<(PathBuf, bool)>,
}

impl Layout {
    /// Resolves the layout of `root`: from `capture.toml` when present, else DynaCap-style
    /// (exactly one `.calibration` and one `.character` in the folder or one level below it,
    /// every other `.motion` file there a training motion; `groundTruth/` is never listed).
    pub fn discover(root: &Path, guard: &PathGuard) -> Result<Layout> {
        let mpath = root.join(MANIFEST_FILE);
        if mpath.is_file() {
            let m = read_manifest(&mpath, guard)?;
            let at = |s: &str| root.join(s);
            let motions = m
                .motions
                .iter()
                .map(|x| (at(&x.file), x.split == "test"))
                .collect();
            return Ok(Layout {
                root: root.to_path_buf(),
                character: at(&m.character),
                calibration: at(&m.calibration),
                images: at(&m.images),
                masks: at(&m.masks),
                motions,
                manifest: Some(m),
            });
        }
        let files = list_candidates(root)?;
        let one = |ext: &str| -> Result<PathBuf> {
            let hits: Vec<&PathBuf> = files.iter().filter(|p| has_ext(p, ext)).collect();
            match hits.as_slice() {
                [p] => Ok((*p).clone()),
                [] => Err(CaptureError::layout(root, format!("no .{ext} file"))),
                _ => Err(CaptureError::layout(
                    root,
                    format!("{} .{ext} files; add a capture.toml", hits.len()),
                )),
            }
        };
        let character = one("character")?;
        let calibration = one("calibration")?;
        // The character's rest pose is a `.motion` too: it is not training data.
        let pose = guard_character(&character, guard)?;
        let mut motions: Vec<(PathBuf, bool)> = files
            .iter()
            .filter(|p| has_ext(p, "motion") && !pose.as_ref().is_some_and(|q| same_file(p, q)))
            .map(|p| (p.clone(), false))
            .collect();
        motions.sort();
        if motions.is_empty() {
            return Err(CaptureError::layout(
                root,
                "no .motion file besides the rest pose",
            ));
        }
        Ok(Layout {
            root: root.to_path_buf(),
            manifest: None,
            character,
            calibration,
            images: root.join("images"),
            masks: root.join("foregroundSegmentation"),
            motions,
        })
    }
}

fn has_ext(p: &Path, ext: &str) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Files of `root` and of its direct subfolders, except the ground truth and the image,
/// mask and cache folders (huge, and never holding these files).
fn list_candidates(root: &Path) -> Result<Vec<PathBuf>> {
    const SKIP: [&str; 4] = [
        GROUND_TRUTH_DIR,
        "images",
        "foregroundSegmentation",
        ".ddc-cache",
    ];
    let mut out = Vec::new();
    let entries = |dir: &Path| -> Result<Vec<PathBuf>> {
        let rd = std::fs::read_dir(dir).map_err(|e| CaptureError::io(dir, &e))?;
        let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        v.sort();
        Ok(v)
    };
    for p in entries(root)? {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        if p.is_dir() {
            if SKIP.iter().any(|s| s.eq_ignore_ascii_case(&name)) {
                continue;
            }
            out.extend(entries(&p)?.into_iter().filter(|q| q.is_file()));
        } else if p.is_file() {
            out.push(p);
        }
    }
    Ok(out)
}

/// Checks every file a `.character` names with `guard` (each keyword's path,
/// `segmentation.txt` beside it, the template's `mtllib` files and their `map_Kd` textures),
/// so that a character pointing into `groundTruth/` is refused before the Skeletool reader
/// opens anything. Files that do not exist are left for the reader to report. Returns the
/// rest-pose `.motion` the character names, if any.
pub fn guard_character(character: &Path, guard: &PathGuard) -> Result<Option<PathBuf>> {
    let text = guard.read_text(character)?;
    let dir = character.parent().unwrap_or(Path::new(""));
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .skip(1);
    let mut pose = None;
    while let (Some(key), Some(rel)) = (lines.next(), lines.next()) {
        let p = dir.join(rel.replace('\\', "/"));
        guard.check(&p)?;
        let key = key.to_ascii_lowercase();
        if key == "mesh" && p.is_file() {
            for mtl in obj_refs(&p, "mtllib", guard)? {
                guard.check(&mtl)?;
                if mtl.is_file() {
                    for tex in obj_refs(&mtl, "map_Kd", guard)? {
                        guard.check(&tex)?;
                    }
                }
            }
        }
        if key == "pose" {
            pose = Some(p);
        }
    }
    guard.check(&dir.join(ddc_formats::skeletool::SEGMENTATION_FILE))?;
    Ok(pose)
}

/// Paths named after `keyword` in an OBJ or MTL file, resolved against its folder.
fn obj_refs(path: &Path, keyword: &str, guard: &PathGuard) -> Result<Vec<PathBuf>> {
    let text = guard.read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    Ok(text
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let rest = l.strip_prefix(keyword)?;
            rest.starts_with([' ', '\t']).then(|| dir.join(rest.trim()))
        })
        .collect())
}
