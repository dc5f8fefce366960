//! Where a capture's files are: from `capture.toml` ([`super::manifest`]) when the folder has
//! one, else DynaCap-style discovery (one `.calibration`, one `.character`, `.motion` files,
//! `images/<c>/image_c_<c>_f_<f>.<png|jpg>` and `foregroundSegmentation/<c>/…`), and the file
//! names of the views. Every file discovery opens passes the [`PathGuard`].

use super::error::{CaptureLayoutError, Result};
use super::guard::{PathGuard, GROUND_TRUTH_DIR};
use super::manifest::{read_manifest, CaptureManifest, MotionSplit, MANIFEST_FILE};
use std::path::{Path, PathBuf};

/// Folder of the RGB images of a DynaCap-style capture: `images/<c>/image_c_<c>_f_<f>.<ext>`.
pub const IMAGES_DIR: &str = "images";

/// Folder of the foreground masks, named like the images.
pub const MASKS_DIR: &str = "foregroundSegmentation";

/// Folder of the loader's derived data (distance images) inside a capture.
pub const CACHE_DIR: &str = ".ddc-cache";

/// Extensions a view file may have, in the order they are tried.
pub const VIEW_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// `image_c_<token>_f_<frame>.<ext>`: the file name of camera `token`'s view of frame `frame`
/// (images and masks alike).
pub fn view_file_name(token: &str, frame: i64, ext: &str) -> String {
    format!("image_c_{token}_f_{frame}.{ext}")
}

/// `<dir>/<token>/image_c_<token>_f_<frame>.<ext>`.
pub fn view_path(dir: &Path, token: &str, frame: i64, ext: &str) -> PathBuf {
    dir.join(token).join(view_file_name(token, frame, ext))
}

/// The files a capture consists of, resolved to paths.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The capture folder.
    pub root: PathBuf,
    /// The manifest, when the capture has one.
    pub manifest: Option<CaptureManifest>,
    /// The `.character` file.
    pub character: PathBuf,
    /// The `.calibration` file.
    pub calibration: PathBuf,
    /// Image folder (`images/`).
    pub images: PathBuf,
    /// Mask folder (`foregroundSegmentation/`).
    pub masks: PathBuf,
    /// Motion files with their split, in order.
    pub motions: Vec<(PathBuf, MotionSplit)>,
}

impl Layout {
    /// Resolves the layout of `root`: from `capture.toml` when present, else DynaCap-style
    /// (exactly one `.calibration` and one `.character` in the folder or one level below it,
    /// every other `.motion` file there a training motion; `groundTruth/` is never listed).
    pub fn discover(root: &Path, guard: &PathGuard) -> Result<Layout> {
        let mpath = root.join(MANIFEST_FILE);
        // Anything of that name is the manifest: a device or folder there is an error, not
        // a silent fall back to discovery.
        if mpath.symlink_metadata().is_ok() {
            let m = read_manifest(&mpath, guard)?;
            let at = |s: &str| root.join(s);
            let motions = m
                .motions
                .iter()
                .map(|x| (at(&x.file), x.motion_split()))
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
                [] => Err(CaptureLayoutError::layout(root, format!("no .{ext} file"))),
                _ => Err(CaptureLayoutError::layout(
                    root,
                    format!("{} .{ext} files; add a capture.toml", hits.len()),
                )),
            }
        };
        let character = one("character")?;
        let calibration = one("calibration")?;
        // The character's rest pose is a `.motion` too: it is not training data.
        let pose = super::references::guard_references(&character, guard, false)?;
        let mut motions: Vec<(PathBuf, MotionSplit)> = files
            .iter()
            .filter(|p| has_ext(p, "motion") && !pose.as_ref().is_some_and(|q| same_file(p, q)))
            .map(|p| (p.clone(), MotionSplit::Train))
            .collect();
        motions.sort_by(|a, b| a.0.cmp(&b.0));
        if motions.is_empty() {
            return Err(CaptureLayoutError::layout(
                root,
                "no .motion file besides the rest pose",
            ));
        }
        Ok(Layout {
            root: root.to_path_buf(),
            manifest: None,
            character,
            calibration,
            images: root.join(IMAGES_DIR),
            masks: root.join(MASKS_DIR),
            motions,
        })
    }
}

impl Layout {
    /// The folder and file-name token of a camera's views (`images/<token>/…`): the camera's
    /// name, or its index when no image folder of that name exists. The image and mask folders
    /// found pass `guard`.
    pub fn camera_token(&self, name: &str, index: usize, guard: &PathGuard) -> Result<String> {
        for token in [name.to_string(), index.to_string()] {
            let dir = self.images.join(&token);
            if dir.is_dir() {
                guard.check(&dir)?;
                guard.check(&self.masks.join(&token))?;
                return Ok(token);
            }
        }
        Err(CaptureLayoutError::layout(
            self.images.join(name),
            "no image folder for this camera (by name or index)",
        ))
    }
}

/// The extension (the first of [`VIEW_EXTENSIONS`] that exists) of camera `token`'s view of
/// `frame` in `dir`; `kind` (`image`, `mask`) names the file in the error.
pub fn view_extension(dir: &Path, token: &str, frame: i64, kind: &str) -> Result<String> {
    VIEW_EXTENSIONS
        .into_iter()
        .find(|e| view_path(dir, token, frame, e).is_file())
        .map(str::to_string)
        .ok_or_else(|| {
            CaptureLayoutError::layout(
                view_path(dir, token, frame, VIEW_EXTENSIONS[0]),
                format!("no {kind} for the first view"),
            )
        })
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
    const SKIP: [&str; 4] = [GROUND_TRUTH_DIR, IMAGES_DIR, MASKS_DIR, CACHE_DIR];
    let mut out = Vec::new();
    let entries = |dir: &Path| -> Result<Vec<PathBuf>> {
        let rd = std::fs::read_dir(dir).map_err(|e| CaptureLayoutError::io(dir, &e))?;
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
