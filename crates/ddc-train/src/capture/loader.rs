//! [`Capture`]: cameras at training resolution, the training frames with their motion
//! windows, and views (image, mask, distance image) loaded on demand.

use super::distance::{self, CacheCounters, CacheStats};
use super::error::{CaptureError, Result};
use super::resample::{resample_mask, resample_rgb, training_size};
use super::rng::Rng;
use ddc_core::{Camera, ErrorKind, InputError, Location, Motion};
use ddc_formats::capture::{
    guard_character, view_extension, view_path, CaptureManifest, Layout, MotionSplit, PathGuard,
    CACHE_DIR, MANIFEST_FILE,
};
use ddc_render::{GrayImage, Image, Mask, RgbImage};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Which cameras of a capture to load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Split {
    /// The training cameras (the default; all of them without a manifest).
    #[default]
    Train,
    /// The held-out cameras: for evaluation code only.
    Test,
}

/// How [`Capture::open`] loads a capture.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadOptions {
    /// Which motions' frames ([`MotionSplit::Train`] unless evaluating).
    pub frames: MotionSplit,
    /// Which cameras.
    pub cameras: Split,
    /// Longer image side at training resolution (`None`: native; never upsampled). Images,
    /// masks, distance images and cameras ([`Camera::rescaled`]) all use it.
    pub resolution: Option<u32>,
    /// Folder of the distance-image cache (`None`: `<capture>/.ddc-cache`). A training run
    /// passes a folder inside the run when the capture is read-only.
    pub cache_dir: Option<PathBuf>,
    /// Check at open time that every image and mask of the selected views exists.
    pub verify_files: bool,
    /// Accept files the character names outside the capture folder
    /// ([`PathGuard::allowing_outside`]; `--allow-outside-capture`).
    pub allow_outside_capture: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            frames: MotionSplit::Train,
            cameras: Split::Train,
            resolution: None,
            cache_dir: None,
            verify_files: true,
            allow_outside_capture: false,
        }
    }
}

/// One selected camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureCamera {
    /// Index in the calibration file (what the manifest's camera lists hold).
    pub index: usize,
    /// The camera at training resolution.
    pub camera: Camera,
    /// The camera as calibrated.
    pub full: Camera,
    /// Folder and file-name token of its images (`images/<token>/image_c_<token>_f_<f>`):
    /// the camera's name, or its index when no folder of that name exists.
    pub token: String,
}

/// One motion of the selected split.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureMotion {
    /// Name (file stem without a manifest).
    pub name: String,
    /// The `.motion` file.
    pub path: PathBuf,
    /// DOF values per frame; `frame_ids` are the image frame indices `f`.
    pub motion: Motion,
}

/// One selected frame: row `row` of motion `motion`, images `..._f_<frame_id>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameRef {
    /// Index into [`Capture::motions`].
    pub motion: usize,
    /// Row in that motion.
    pub row: usize,
    /// Image frame index `f`.
    pub frame_id: i64,
}

/// The motion window `M_t = {S_{t-2}, S_{t-1}, S_t}` of a frame (paper Sec. 3.2, F = 2),
/// raw DOF values (the geometry/texture normalisations are applied by the network inputs).
/// Frames before the start of the motion repeat its first frame (paper Sec. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionWindow {
    /// Index into [`Capture::frames`] of frame `t`.
    pub frame: usize,
    /// Indices into [`Capture::frames`] of `t-2, t-1, t`: within the motion, or reaching
    /// into the previous motion of the split when its frames immediately precede (one
    /// continuous performance); the first frame repeated where neither has them.
    pub frames: [usize; 3],
    /// DOF values: `[3][D]`, oldest first.
    pub dofs: [Vec<f32>; 3],
}

/// One camera's view of one frame at training resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Index into [`Capture::cameras`].
    pub camera: usize,
    /// Index into [`Capture::frames`].
    pub frame: usize,
    /// RGB in `[0, 1]`: `[H·W]`.
    pub image: RgbImage,
    /// Foreground mask `F_c`: `[H·W]`.
    pub mask: Mask,
    /// `D_c`: distance in pixels to the nearest contour pixel of `mask` (`+inf` without
    /// contour), `[H·W]` — `ddc_render::dt::contour_distance` of `mask`, cached on disk.
    pub distance: GrayImage,
}

/// What one training step draws: a batch of frames and the cameras its multi-view losses use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StepSample {
    /// Indices into [`Capture::frames`]: `[B]` (distinct while `B ≤` frame count).
    pub frames: Vec<usize>,
    /// Indices into [`Capture::cameras`], ascending: `[C]` (the paper samples 40).
    pub cameras: Vec<usize>,
}

/// A capture opened for training (or, on request, evaluation).
#[derive(Debug)]
pub struct Capture {
    layout: Layout,
    guard: PathGuard,
    cameras: Vec<CaptureCamera>,
    motions: Vec<CaptureMotion>,
    frames: Vec<FrameRef>,
    size: (u32, u32),
    image_ext: String,
    mask_ext: String,
    cache: PathBuf,
    counters: CacheCounters,
}

impl Capture {
    /// Opens the capture folder `root` (with `capture.toml`, or DynaCap-style; see
    /// [`Layout::discover`]). Reads the calibration and the selected motions; images are
    /// read by [`Self::view`]. Nothing under `groundTruth/` is ever opened.
    pub fn open(root: &Path, options: &LoadOptions) -> Result<Capture> {
        let guard = PathGuard::new(root)?.allowing_outside(options.allow_outside_capture);
        let layout = Layout::discover(root, &guard)?;
        let manifest = layout.manifest.clone();
        if manifest.is_none()
            && (options.frames != MotionSplit::Train || options.cameras == Split::Test)
        {
            let msg =
                "no capture.toml: every frame and camera is training data, there is no test split";
            return Err(CaptureError::no_such_split(root, msg));
        }
        let all = ddc_formats::skeletool::read_calibration(&guard.check(&layout.calibration)?)?;
        let indices = camera_indices(manifest.as_ref(), options.cameras, all.len(), root)?;
        let size = common_size(&all, &indices, manifest.as_ref(), root)?;
        let size = training_size(size.0, size.1, options.resolution);
        let cameras = indices
            .iter()
            .map(|&i| {
                let full = all[i].clone();
                let token = layout.camera_token(&full.name, i, &guard)?;
                let camera = full.rescaled(size.0, size.1);
                Ok(CaptureCamera {
                    index: i,
                    camera,
                    full,
                    token,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let (motions, frames) = read_motions(&layout, options.frames, &guard)?;
        if frames.is_empty() {
            return Err(CaptureError::no_such_split(
                root,
                "the selected split has no frames",
            ));
        }
        let (c, f) = (&cameras[0].token, frames[0].frame_id);
        let image_ext = view_extension(&layout.images, c, f, "image")?;
        let mask_ext = view_extension(&layout.masks, c, f, "mask")?;
        let cache = options
            .cache_dir
            .clone()
            .unwrap_or_else(|| root.join(CACHE_DIR));
        guard.check(&cache)?;
        let cap = Capture {
            layout,
            guard,
            cameras,
            motions,
            frames,
            size,
            image_ext,
            mask_ext,
            cache,
            counters: CacheCounters::default(),
        };
        if options.verify_files {
            cap.verify_files()?;
        }
        Ok(cap)
    }

    /// The resolved file layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The manifest, when the capture has one.
    pub fn manifest(&self) -> Option<&CaptureManifest> {
        self.layout.manifest.as_ref()
    }

    /// The guard every file access of this capture goes through.
    pub fn guard(&self) -> &PathGuard {
        &self.guard
    }

    /// The selected cameras, at training resolution.
    pub fn cameras(&self) -> &[CaptureCamera] {
        &self.cameras
    }

    /// The selected motions.
    pub fn motions(&self) -> &[CaptureMotion] {
        &self.motions
    }

    /// The selected frames, motion by motion.
    pub fn frames(&self) -> &[FrameRef] {
        &self.frames
    }

    /// Training resolution `(width, height)` of every view.
    pub fn resolution(&self) -> (u32, u32) {
        self.size
    }

    /// Distance images computed and reused so far by this `Capture`.
    pub fn cache_stats(&self) -> CacheStats {
        self.counters.stats()
    }

    /// The RGB image file of a view.
    pub fn image_path(&self, camera: usize, frame: usize) -> Result<PathBuf> {
        let (c, f) = self.refs(camera, frame)?;
        Ok(view_path(
            &self.layout.images,
            &c.token,
            f.frame_id,
            &self.image_ext,
        ))
    }

    /// The mask file of a view.
    pub fn mask_path(&self, camera: usize, frame: usize) -> Result<PathBuf> {
        let (c, f) = self.refs(camera, frame)?;
        Ok(view_path(
            &self.layout.masks,
            &c.token,
            f.frame_id,
            &self.mask_ext,
        ))
    }

    fn refs(&self, camera: usize, frame: usize) -> Result<(&CaptureCamera, &FrameRef)> {
        match (self.cameras.get(camera), self.frames.get(frame)) {
            (Some(c), Some(f)) => Ok((c, f)),
            _ => Err(CaptureError::Invalid(format!(
                "view (camera {camera}, frame {frame}) outside {} cameras × {} frames",
                self.cameras.len(),
                self.frames.len()
            ))),
        }
    }

    /// The motion window of frame `frame` (index into [`Self::frames`]).
    pub fn window(&self, frame: usize) -> Result<MotionWindow> {
        if frame >= self.frames.len() {
            return Err(CaptureError::Invalid(format!(
                "frame {frame} of {}",
                self.frames.len()
            )));
        }
        let mut frames = [frame; 3];
        for k in (0..2).rev() {
            let next = frames[k + 1];
            frames[k] = if self.continues(next) { next - 1 } else { next };
        }
        let dofs = frames.map(|i| {
            let r = self.frames[i];
            self.motions[r.motion].motion.frames[r.row].clone()
        });
        Ok(MotionWindow {
            frame,
            frames,
            dofs,
        })
    }

    /// Whether frame `i` (index into [`Self::frames`]) follows frame `i - 1` in time: the
    /// same motion, or the first frame of a motion whose frame ids continue the previous
    /// motion's (the studio's continuous performances).
    pub fn continues(&self, i: usize) -> bool {
        let (Some(a), Some(b)) = (
            i.checked_sub(1).and_then(|j| self.frames.get(j)),
            self.frames.get(i),
        ) else {
            return false;
        };
        a.motion == b.motion || (b.row == 0 && a.frame_id + 1 == b.frame_id)
    }

    /// Loads one view: image and mask decoded and area-downsampled to the training
    /// resolution, distance image from the cache (computed and cached on first use).
    pub fn view(&self, camera: usize, frame: usize) -> Result<View> {
        let (c, f) = self.refs(camera, frame)?;
        let (w, h) = self.size;
        let ipath = self.image_path(camera, frame)?;
        let mpath = self.mask_path(camera, frame)?;
        let image = resample_rgb(&decode(&self.guard, &ipath)?, w, h);
        let mask = resample_mask(&decode_mask(&self.guard, &mpath)?, w, h);
        let file = distance::cache_path(&self.cache, self.size, &c.token, f.frame_id);
        let stamp = distance::stamp(&self.guard.check(&mpath)?)?;
        let distance = distance::distance_image(&mask, &file, stamp, &self.guard, &self.counters)?;
        Ok(View {
            camera,
            frame,
            image,
            mask,
            distance,
        })
    }

    /// Loads `(camera, frame)` views in parallel, in the order given.
    pub fn views(&self, which: &[(usize, usize)]) -> Result<Vec<View>> {
        which.par_iter().map(|&(c, f)| self.view(c, f)).collect()
    }

    /// Draws a step's frames (`batch` of them) and cameras (`cameras` of them, all when
    /// fewer exist) from `rng`.
    pub fn sample(&self, rng: &mut Rng, batch: usize, cameras: usize) -> Result<StepSample> {
        if batch == 0 || cameras == 0 {
            return Err(CaptureError::Invalid(
                "batch and camera count must be positive".into(),
            ));
        }
        let n = self.frames.len();
        let mut frames = rng.choose(n, batch);
        while frames.len() < batch {
            frames.push(rng.below(n));
        }
        let mut cams = rng.choose(self.cameras.len(), cameras);
        cams.sort_unstable();
        Ok(StepSample {
            frames,
            cameras: cams,
        })
    }

    /// Computes (or validates) the distance image of every selected view, in parallel;
    /// `progress(done, total)` after each. Returns this call's counts.
    pub fn prepare_distances(
        &self,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<CacheStats> {
        let before = self.cache_stats();
        let all: Vec<(usize, usize)> = (0..self.frames.len())
            .flat_map(|f| (0..self.cameras.len()).map(move |c| (c, f)))
            .collect();
        let done = std::sync::atomic::AtomicUsize::new(0);
        all.par_iter().try_for_each(|&(c, f)| -> Result<()> {
            self.view(c, f)?;
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(d, all.len());
            Ok(())
        })?;
        let after = self.cache_stats();
        Ok(CacheStats {
            computed: after.computed - before.computed,
            reused: after.reused - before.reused,
        })
    }

    /// Checks that every selected view's image and mask file exists.
    pub fn verify_files(&self) -> Result<()> {
        for f in 0..self.frames.len() {
            for c in 0..self.cameras.len() {
                for p in [self.image_path(c, f)?, self.mask_path(c, f)?] {
                    if !p.is_file() {
                        let e = InputError::new(
                            ErrorKind::MissingFile,
                            &p,
                            Location::File,
                            "view",
                            "missing",
                        );
                        return Err(e.into());
                    }
                }
            }
        }
        Ok(())
    }

    /// Loads the capture's character; every file it references is checked by the guard
    /// first (as is `options.graph_obj`).
    pub fn load_character(
        &self,
        options: &ddc_character::LoadOptions,
    ) -> Result<ddc_character::Character> {
        guard_character(&self.layout.character, &self.guard)?;
        if let Some(g) = &options.graph_obj {
            self.guard.check(g)?;
        }
        Ok(ddc_character::Character::load_with(
            &self.layout.character,
            options,
        )?)
    }
}

/// A mask file at its native size: foreground where the brightest channel is at least ½.
pub(crate) fn decode_mask(guard: &PathGuard, path: &Path) -> Result<Mask> {
    Ok(decode(guard, path)?.map(|p| p[0].max(p[1]).max(p[2]) >= 0.5 - 0.5 / 255.0))
}

/// An image file through `guard`, RGB in `[0, 1]`.
pub(crate) fn decode(guard: &PathGuard, path: &Path) -> Result<RgbImage> {
    let bytes = guard.read(path)?;
    let img = image::load_from_memory(&bytes).map_err(|e| {
        InputError::new(
            ErrorKind::BadHeader,
            path,
            Location::File,
            "image",
            e.to_string(),
        )
    })?;
    let img = img.to_rgb32f();
    let (w, h) = img.dimensions();
    if w == 0 || h == 0 {
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            Location::File,
            "size",
            "no pixels",
        )
        .into());
    }
    let data = img
        .into_raw()
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok(Image {
        width: w,
        height: h,
        data,
    })
}

fn camera_indices(
    m: Option<&CaptureManifest>,
    split: Split,
    n: usize,
    root: &Path,
) -> Result<Vec<usize>> {
    let v = match (m, split) {
        (None, _) => (0..n).collect(),
        (Some(m), Split::Train) => m.train_cameras.clone(),
        (Some(m), Split::Test) => m.test_cameras.clone(),
    };
    if let Some(&c) = v.iter().find(|&&c| c >= n) {
        return Err(CaptureError::layout(
            root,
            format!("camera {c} listed, the calibration has {n}"),
        ));
    }
    if v.is_empty() {
        return Err(CaptureError::no_such_split(
            root,
            "no cameras in the selected split",
        ));
    }
    Ok(v)
}

/// The calibrated size shared by the selected cameras (and the manifest).
fn common_size(
    all: &[Camera],
    idx: &[usize],
    m: Option<&CaptureManifest>,
    root: &Path,
) -> Result<(u32, u32)> {
    let first = &all[idx[0]];
    let size = (first.width, first.height);
    if let Some(c) = idx
        .iter()
        .map(|&i| &all[i])
        .find(|c| (c.width, c.height) != size)
    {
        let msg = format!(
            "camera {} is {}×{}, camera {} is {}×{}",
            c.name, c.width, c.height, first.name, size.0, size.1
        );
        return Err(CaptureError::layout(root, msg));
    }
    if let Some(m) = m.filter(|m| (m.image_width, m.image_height) != size) {
        let msg = format!(
            "manifest says {}×{}, the calibration {}×{}",
            m.image_width, m.image_height, size.0, size.1
        );
        return Err(CaptureError::layout(root, msg));
    }
    Ok(size)
}

fn read_motions(
    layout: &Layout,
    split: MotionSplit,
    guard: &PathGuard,
) -> Result<(Vec<CaptureMotion>, Vec<FrameRef>)> {
    let mut motions = Vec::new();
    let mut frames = Vec::new();
    for (k, (path, motion_split)) in layout.motions.iter().enumerate() {
        if *motion_split != split {
            continue;
        }
        let motion = ddc_formats::skeletool::read_motion(&guard.check(path)?)?;
        let name = match &layout.manifest {
            Some(m) => {
                let e = &m.motions[k];
                let ids = &motion.frame_ids;
                let expect_first = e.first_frame as i64;
                if ids.len() != e.frame_count || ids.first().is_some_and(|&f| f != expect_first) {
                    return Err(CaptureError::manifest(
                        layout.root.join(MANIFEST_FILE),
                        format!(
                            "motion {}: manifest says {} frames from {}, {} has {} from {:?}",
                            e.name,
                            e.frame_count,
                            e.first_frame,
                            path.display(),
                            ids.len(),
                            ids.first()
                        ),
                    ));
                }
                e.name.clone()
            }
            None => path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        let mi = motions.len();
        frames.extend(
            motion
                .frame_ids
                .iter()
                .enumerate()
                .map(|(row, &frame_id)| FrameRef {
                    motion: mi,
                    row,
                    frame_id,
                }),
        );
        motions.push(CaptureMotion {
            name,
            path: path.clone(),
            motion,
        });
    }
    Ok((motions, frames))
}
