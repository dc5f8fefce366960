//! The whole-capture check run before `ddc train` takes a step and before `ddc eval`
//! measures anything ([`check_capture`]): every split and every camera, not only what one
//! stage loads, so a broken capture fails at once with a typed error naming the file and
//! what is wrong, instead of hours into a run.
//!
//! What it checks, in order:
//! - the layout (`capture.toml` or DynaCap-style discovery) and the character's references
//!   (the ground-truth guard, and containment unless allowed: [`PathGuard::check_named`]);
//! - the calibration: camera names unique, every camera the manifest lists present, the
//!   listed cameras all of the manifest's size;
//! - each camera's image and mask folders exist;
//! - the skeleton, and each motion of every split: at least one frame, its DOF count (and
//!   names, where the file names them) the skeleton's, its frames where the manifest says;
//! - every frame of every motion has an image and a mask for every camera, whose sizes
//!   (read from the file headers) are the calibration's;
//! - no camera's masks are all empty;
//! - with [`CheckOptions::decode`] (`ddc train --check-only`), every image and mask is
//!   decoded whole.
//!
//! Nothing is written.

use super::error::{CaptureError, Result};
use super::loader::{decode, decode_mask};
use ddc_core::{Camera, ErrorKind, InputError, Location, Skeleton};
use ddc_formats::capture::{
    guard_character, view_extension, view_path, Layout, PathGuard, MANIFEST_FILE,
};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How [`check_capture`] checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CheckOptions {
    /// Decode every image and mask whole (not only their headers).
    pub decode: bool,
    /// Accept files the character names outside the capture folder.
    pub allow_outside_capture: bool,
}

/// What a passed check saw.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// The capture folder.
    pub root: PathBuf,
    /// Cameras in the calibration.
    pub cameras: usize,
    /// Training and held-out cameras (all cameras are training cameras without a manifest).
    pub split_cameras: (usize, usize),
    /// Native image size `(width, height)`.
    pub size: (u32, u32),
    /// The skeleton's DOF count.
    pub dofs: usize,
    /// Motions over every split.
    pub motions: usize,
    /// Frames over every motion.
    pub frames: usize,
    /// (camera, frame) views whose image and mask were checked.
    pub views: usize,
    /// Image and mask files decoded whole.
    pub decoded: usize,
}

impl CheckReport {
    /// The report as lines of text (what `ddc train --check-only` prints).
    pub fn lines(&self) -> Vec<String> {
        let (w, h) = self.size;
        let mut out = vec![
            format!("capture {}: ok", self.root.display()),
            format!(
                "  {} cameras ({} training, {} held out), {w}×{h} pixels",
                self.cameras, self.split_cameras.0, self.split_cameras.1
            ),
            format!(
                "  {} motions, {} frames, {} DOFs",
                self.motions, self.frames, self.dofs
            ),
            format!(
                "  {} views: every image and mask present, sizes agree, no camera's masks all empty",
                self.views
            ),
        ];
        if self.decoded > 0 {
            out.push(format!("  {} files decoded whole", self.decoded));
        }
        out
    }
}

fn input(kind: ErrorKind, file: &Path, field: &str, message: String) -> CaptureError {
    InputError::new(kind, file, Location::File, field, message).into()
}

/// Checks the capture at `root` whole (see the module docs); the first problem found is the
/// error: [`CaptureError::Input`] naming the file and field for a file that is missing,
/// unreadable or disagrees with another ([`ErrorKind::InvalidValue`] for duplicate camera
/// names, wrong sizes and all-empty masks, [`ErrorKind::CountMismatch`] for DOF counts,
/// [`ErrorKind::UnknownName`] for DOF names, [`ErrorKind::MissingFile`] for a missing view
/// or camera folder), [`CaptureError::Layout`] for the layout, the manifest and the guard.
pub fn check_capture(root: &Path, options: &CheckOptions) -> Result<CheckReport> {
    let guard = PathGuard::new(root)?.allowing_outside(options.allow_outside_capture);
    let layout = Layout::discover(root, &guard)?;
    let calib_path = guard.check(&layout.calibration)?;
    let all = ddc_formats::skeletool::read_calibration(&calib_path)?;
    unique_names(&all, &layout.calibration)?;
    let (train, test) = match &layout.manifest {
        Some(m) => (m.train_cameras.clone(), m.test_cameras.clone()),
        None => ((0..all.len()).collect(), Vec::new()),
    };
    let manifest_path = root.join(MANIFEST_FILE);
    for (field, list) in [("train_cameras", &train), ("test_cameras", &test)] {
        if let Some(&c) = list.iter().find(|&&c| c >= all.len()) {
            return Err(CaptureError::manifest(
                &manifest_path,
                format!(
                    "field `{field}`: camera {c} is listed, {} has {} cameras",
                    layout.calibration.display(),
                    all.len()
                ),
            ));
        }
    }
    let listed: Vec<usize> = train.iter().chain(&test).copied().collect();
    let size = common_size(&all, &listed, &layout, &calib_path)?;
    let tokens = listed
        .iter()
        .map(|&i| camera_folders(&layout, &all[i], i, &guard))
        .collect::<Result<Vec<_>>>()?;
    guard_character(&layout.character, &guard)?;
    let skeleton = read_skeleton(&layout.character, &guard)?;
    let frames = check_motions(&layout, &skeleton, &guard)?;
    let frame_count = frames.len();
    let views: Vec<(usize, i64)> = (0..listed.len())
        .flat_map(|c| frames.iter().map(move |&f| (c, f)))
        .collect();
    let exts = match (tokens.first(), frames.first()) {
        (Some(t), Some(&f)) => (
            view_extension(&layout.images, t, f, "image")?,
            view_extension(&layout.masks, t, f, "mask")?,
        ),
        _ => return Err(CaptureError::layout(root, "no cameras or no frames")),
    };
    let paths = |c: usize, f: i64| {
        (
            view_path(&layout.images, &tokens[c], f, &exts.0),
            view_path(&layout.masks, &tokens[c], f, &exts.1),
        )
    };
    views.par_iter().try_for_each(|&(c, f)| -> Result<()> {
        let (image, mask) = paths(c, f);
        let cam = &all[listed[c]];
        let isize = header_size(&guard, &image, "image")?;
        if isize != (cam.width, cam.height) {
            let msg = format!(
                "{}×{} pixels, the calibration says camera {} is {}×{}",
                isize.0, isize.1, cam.name, cam.width, cam.height
            );
            return Err(input(ErrorKind::InvalidValue, &image, "size", msg));
        }
        let msize = header_size(&guard, &mask, "mask")?;
        if msize != isize {
            let msg = format!(
                "{}×{} pixels, its image {} is {}×{}",
                msize.0,
                msize.1,
                image.display(),
                isize.0,
                isize.1
            );
            return Err(input(ErrorKind::InvalidValue, &mask, "size", msg));
        }
        Ok(())
    })?;
    // A camera whose every mask is empty sees no actor: calibration or folders are wrong.
    (0..listed.len())
        .into_par_iter()
        .try_for_each(|c| -> Result<()> {
            for &f in &frames {
                let m = decode_mask(&guard, &paths(c, f).1)?;
                if m.data.iter().any(|&p| p) {
                    return Ok(());
                }
            }
            let msg = format!(
                "all {} masks of camera {} are empty",
                frames.len(),
                all[listed[c]].name
            );
            let dir = layout.masks.join(&tokens[c]);
            Err(input(ErrorKind::InvalidValue, &dir, "mask", msg))
        })?;
    let mut decoded = 0;
    if options.decode {
        views.par_iter().try_for_each(|&(c, f)| -> Result<()> {
            let (image, mask) = paths(c, f);
            decode(&guard, &image)?;
            decode(&guard, &mask)?;
            Ok(())
        })?;
        decoded = 2 * views.len();
    }
    Ok(CheckReport {
        root: root.to_path_buf(),
        cameras: all.len(),
        split_cameras: (train.len(), test.len()),
        size,
        dofs: skeleton.dofs.len(),
        motions: layout.motions.len(),
        frames: frame_count,
        views: views.len(),
        decoded,
    })
}

/// [`ErrorKind::InvalidValue`] naming the calibration when two cameras share a name (their
/// image folders would be one folder).
fn unique_names(all: &[Camera], calibration: &Path) -> Result<()> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (i, c) in all.iter().enumerate() {
        if let Some(j) = seen.insert(c.name.as_str(), i) {
            let msg = format!(
                "camera name `{}` is given twice (cameras {j} and {i})",
                c.name
            );
            return Err(input(ErrorKind::InvalidValue, calibration, "name", msg));
        }
    }
    Ok(())
}

/// The size every listed camera has, which the manifest states too.
fn common_size(
    all: &[Camera],
    listed: &[usize],
    layout: &Layout,
    calibration: &Path,
) -> Result<(u32, u32)> {
    let Some(&first) = listed.first() else {
        return Err(CaptureError::layout(&layout.root, "no cameras listed"));
    };
    let size = match &layout.manifest {
        Some(m) => (m.image_width, m.image_height),
        None => (all[first].width, all[first].height),
    };
    if let Some(c) = listed
        .iter()
        .map(|&i| &all[i])
        .find(|c| (c.width, c.height) != size)
    {
        let msg = format!(
            "camera {} is {}×{}, the capture's images are {}×{}",
            c.name, c.width, c.height, size.0, size.1
        );
        return Err(input(ErrorKind::InvalidValue, calibration, "size", msg));
    }
    Ok(size)
}

/// The token of camera `i`'s folders, both of which must exist.
fn camera_folders(layout: &Layout, cam: &Camera, i: usize, guard: &PathGuard) -> Result<String> {
    let token = layout.camera_token(&cam.name, i, guard).map_err(|_| {
        let msg = format!("no image folder for camera {i} (`{}` or `{i}`)", cam.name);
        input(
            ErrorKind::MissingFile,
            &layout.images.join(&cam.name),
            "camera",
            msg,
        )
    })?;
    let masks = layout.masks.join(&token);
    if !masks.is_dir() {
        let msg = format!("no mask folder for camera {i} (`{}`)", cam.name);
        return Err(input(ErrorKind::MissingFile, &masks, "camera", msg));
    }
    Ok(token)
}

/// The skeleton of the character (`.character` or glTF).
fn read_skeleton(character: &Path, guard: &PathGuard) -> Result<Skeleton> {
    let path = guard.check(character)?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    Ok(match ext.as_str() {
        "glb" | "gltf" => ddc_formats::gltf_import::import(&path)?.skeleton,
        _ => ddc_formats::skeletool::read_character(&path)?.skeleton,
    })
}

/// Checks every motion of every split against the skeleton and the manifest; returns the
/// frame ids of all of them, in order.
fn check_motions(layout: &Layout, skeleton: &Skeleton, guard: &PathGuard) -> Result<Vec<i64>> {
    let d = skeleton.dofs.len();
    let names: Vec<&str> = skeleton.dofs.iter().map(|x| x.name.as_str()).collect();
    let mut ids = Vec::new();
    for (k, (path, _)) in layout.motions.iter().enumerate() {
        let motion = ddc_formats::skeletool::read_motion(&guard.check(path)?)?;
        if motion.frames.is_empty() {
            return Err(input(
                ErrorKind::Truncated,
                path,
                "frame",
                "no frames".into(),
            ));
        }
        if let Some((i, f)) = motion.frames.iter().enumerate().find(|(_, f)| f.len() != d) {
            let msg = format!(
                "frame {} has {} DOF values, the skeleton has {d}",
                motion.frame_ids.get(i).copied().unwrap_or(i as i64),
                f.len()
            );
            return Err(input(ErrorKind::CountMismatch, path, "dofs", msg));
        }
        if !motion.dof_names.is_empty() {
            if let Some((i, n)) = (motion.dof_names.iter().enumerate())
                .find(|(i, n)| names.get(*i) != Some(&n.as_str()))
            {
                let msg = format!(
                    "DOF {i} is `{n}`, the skeleton's is `{}`",
                    names.get(i).unwrap_or(&"")
                );
                return Err(input(ErrorKind::UnknownName, path, "dof names", msg));
            }
        }
        if let Some(m) = &layout.manifest {
            let e = &m.motions[k];
            let first = motion.frame_ids.first().copied();
            if motion.frame_ids.len() != e.frame_count || first != Some(e.first_frame as i64) {
                return Err(CaptureError::manifest(
                    layout.root.join(MANIFEST_FILE),
                    format!(
                        "field `motions[{k}].frame_count`: motion {} says {} frames from {}, \
                         {} has {} from {}",
                        e.name,
                        e.frame_count,
                        e.first_frame,
                        path.display(),
                        motion.frame_ids.len(),
                        first.unwrap_or_default()
                    ),
                ));
            }
        }
        ids.extend_from_slice(&motion.frame_ids);
    }
    Ok(ids)
}

/// The `(width, height)` of an image file from its header; the file must exist.
fn header_size(guard: &PathGuard, path: &Path, kind: &str) -> Result<(u32, u32)> {
    let p = guard.check(path)?;
    if !p.is_file() {
        let msg = format!("the {kind} of this view is missing");
        return Err(input(ErrorKind::MissingFile, path, kind, msg));
    }
    let bad = |e: String| input(ErrorKind::BadHeader, path, kind, e);
    image::ImageReader::open(&p)
        .map_err(|e| CaptureError::Input(InputError::io(path, &e)))?
        .with_guessed_format()
        .map_err(|e| bad(e.to_string()))?
        .into_dimensions()
        .map_err(|e| bad(e.to_string()))
}
