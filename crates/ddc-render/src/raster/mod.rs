//! The CPU rasterizer: triangle id, perspective-correct barycentrics and depth per pixel.
//!
//! Conventions (shared by every consumer of a [`Raster`]):
//! - Buffers are row-major `[H * W]`; pixel `(x, y)` is index `y * W + x`; coverage is tested
//!   at pixel centres `(x + 0.5, y + 0.5)` in the camera's pixel coordinates
//!   ([`ddc_core::Camera::project`]).
//! - `tri_id[i]` is the index into `faces` of the nearest covering triangle, or [`BACKGROUND`].
//! - `bary[i]` are the perspective-correct barycentrics of the hit point, ordered like the
//!   face's corners (`point = Σ_k bary[k] · positions[face[k]]`), summing to 1; `[0; 3]` on
//!   background.
//! - `depth[i]` is the hit point's camera-space `z` in metres; `+inf` on background.
//! - Back faces: by default both sides are rasterised ([`CullMode::None`]), which silhouettes
//!   of open or self-intersecting meshes need; [`CullMode::Back`] culls faces whose
//!   counter-clockwise normal points away from the camera.
//! - Near plane: fragments nearer than [`RasterOptions::near`] are discarded; triangles
//!   crossing the plane are rasterised exactly where they are in front of it (homogeneous
//!   rasterization, see `setup.rs`), triangles wholly behind it are skipped.
//! - Skipped silently (never a panic): faces with an index out of range or a non-finite
//!   vertex, and faces with zero area seen from the camera.
//! - Ties: a pixel exactly on an edge shared by two triangles belongs to exactly one of them;
//!   equal depths go to the lower face index. The result is deterministic and independent of
//!   the number of threads.
//!
//! Barycentrics as a function of the vertices (for re-evaluating them differentiably with
//! the triangle ids held fixed, as the paper does): with `P_k = K (R v_k + t)` the
//! homogeneous pixel coordinates of the face's corners and `p̃ = (x + 0.5, y + 0.5, 1)`,
//! `e_a = (P_b × P_c) · p̃`, `e_b = (P_c × P_a) · p̃`, `e_c = (P_a × P_b) · p̃`,
//! `bary_k = e_k / (e_a + e_b + e_c)` and `depth = det[P_a P_b P_c] / (e_a + e_b + e_c)`.
//! This is exactly the ray–plane intersection, so it is perspective-correct by construction.
//!
//! Implementation: vertices go once through `K (R p + t)`, triangles are set up in parallel,
//! binned (counting sort, face order kept) into bands of [`BAND_ROWS`] rows, and the bands
//! are rasterised in parallel with rayon, each into its own disjoint slice of the output. The
//! inner loop only tests coverage and inverse depth; barycentrics and depth are resolved
//! once per pixel afterwards, for the winning triangle only.

mod band;
mod naive;
mod setup;
mod uv;

pub use naive::rasterize_naive;
pub use uv::rasterize_uv;

use crate::image::Mask;
use ddc_core::Camera;
use glam::Vec3;
use rayon::prelude::*;
use setup::TriSetup;

/// `tri_id` of a pixel that no triangle covers.
pub const BACKGROUND: u32 = u32::MAX;

/// Rows per band of the parallel rasterizer: small enough for load balance on a few cores,
/// large enough that most small triangles touch one band.
pub const BAND_ROWS: u32 = 16;

/// Which triangles to skip by orientation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CullMode {
    /// Rasterise both sides (the default: silhouettes must not depend on winding).
    #[default]
    None,
    /// Skip faces whose counter-clockwise normal points away from the camera.
    Back,
    /// Skip faces whose counter-clockwise normal points towards the camera.
    Front,
}

/// Options of [`rasterize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RasterOptions {
    /// Orientation culling; default [`CullMode::None`].
    pub cull: CullMode,
    /// Near plane in metres (camera z); fragments nearer are discarded. Default 1e-3;
    /// values below 1e-6 (or non-finite) are raised to 1e-6.
    pub near: f32,
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            cull: CullMode::None,
            near: 1e-3,
        }
    }
}

/// The nearest surface per pixel. All buffers are `[H * W]`, row-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Raster {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Face index of the visible triangle, or [`BACKGROUND`]: `[H * W]`.
    pub tri_id: Vec<u32>,
    /// Perspective-correct barycentrics in the face's corner order, `[0; 3]` on background:
    /// `[H * W]`.
    pub bary: Vec<[f32; 3]>,
    /// Camera-space depth `z` in metres, `+inf` on background: `[H * W]`.
    pub depth: Vec<f32>,
}

/// One covered pixel of a [`Raster`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fragment {
    /// Face index.
    pub tri: u32,
    /// Perspective-correct barycentrics in corner order.
    pub bary: [f32; 3],
    /// Camera depth in metres.
    pub depth: f32,
}

/// The covered pixels of a [`Raster`] as three parallel lists of length `P`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoveredPixels {
    /// Pixel indices `y * W + x`: `[P]`, ascending.
    pub pixel: Vec<u32>,
    /// Face index per covered pixel: `[P]`.
    pub tri: Vec<u32>,
    /// Perspective-correct barycentrics per covered pixel: `[P]`.
    pub bary: Vec<[f32; 3]>,
}

impl Raster {
    /// An all-background raster of `width × height`.
    pub fn empty(width: u32, height: u32) -> Raster {
        let n = width as usize * height as usize;
        Raster {
            width,
            height,
            tri_id: vec![BACKGROUND; n],
            bary: vec![[0.0; 3]; n],
            depth: vec![f32::INFINITY; n],
        }
    }

    /// Whether all three buffers have `width * height` entries (always true for rasters made
    /// here; consumers check it before indexing a raster assembled by hand).
    pub fn is_consistent(&self) -> bool {
        let n = self.width as usize * self.height as usize;
        self.tri_id.len() == n && self.bary.len() == n && self.depth.len() == n
    }

    /// Coverage mask: `true` where a triangle is visible.
    pub fn mask(&self) -> Mask {
        Mask {
            width: self.width,
            height: self.height,
            data: self.tri_id.iter().map(|&t| t != BACKGROUND).collect(),
        }
    }

    /// The fragment at pixel `(x, y)`, or `None` on background or outside the image.
    pub fn fragment(&self, x: u32, y: u32) -> Option<Fragment> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = y as usize * self.width as usize + x as usize;
        let tri = *self.tri_id.get(i)?;
        (tri != BACKGROUND).then(|| Fragment {
            tri,
            bary: self.bary[i],
            depth: self.depth[i],
        })
    }

    /// The covered pixels as parallel lists, in row-major order — the layout a
    /// gather-based (differentiable) shader wants: `(pixel index y·W + x, face, bary)`.
    pub fn covered_pixels(&self) -> CoveredPixels {
        let mut out = CoveredPixels::default();
        for (i, (&t, &b)) in self.tri_id.iter().zip(&self.bary).enumerate() {
            if t != BACKGROUND {
                out.pixel.push(i as u32);
                out.tri.push(t);
                out.bary.push(b);
            }
        }
        out
    }

    /// Number of covered pixels.
    pub fn covered_count(&self) -> usize {
        self.tri_id.iter().filter(|&&t| t != BACKGROUND).count()
    }

    pub(crate) fn reset(&mut self, width: u32, height: u32) {
        let n = width as usize * height as usize;
        self.width = width;
        self.height = height;
        // Contents are overwritten band by band; only the lengths matter here.
        self.tri_id.resize(n, BACKGROUND);
        self.bary.resize(n, [0.0; 3]);
        self.depth.resize(n, f32::INFINITY);
    }
}

/// Rasterises `faces: [F]` over `positions: [N]` (world, metres) into `camera`'s image.
/// See the module documentation for every convention. Allocates a new [`Raster`]; use a
/// [`Rasterizer`] to reuse buffers across calls.
pub fn rasterize(
    camera: &Camera,
    positions: &[Vec3],
    faces: &[[u32; 3]],
    opts: &RasterOptions,
) -> Raster {
    let mut out = Raster::default();
    Rasterizer::default().rasterize_into(camera, positions, faces, opts, &mut out);
    out
}

/// Reusable scratch buffers for repeated rasterization (no allocation after the first call
/// of a given size).
#[derive(Debug, Default)]
pub struct Rasterizer {
    hp: Vec<setup::HVert>,
    setups: Vec<Option<TriSetup>>,
    band_start: Vec<u32>,
    bins: Vec<u32>,
}

/// `1 / near` after sanitising `near`.
pub(crate) fn inv_near(opts: &RasterOptions) -> f64 {
    let near = if opts.near.is_finite() && opts.near > 1e-6 {
        opts.near
    } else {
        1e-6
    };
    1.0 / near as f64
}

/// Sign of `det K` (normally +1), which decides what "front-facing" means for `det M`.
pub(crate) fn k_sign(camera: &Camera) -> f64 {
    let (fx, fy, ..) = camera.focal_center();
    if fx * fy < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// Options with the near plane sanitised, as the setup expects.
pub(crate) fn sanitised(opts: &RasterOptions) -> RasterOptions {
    RasterOptions {
        near: (1.0 / inv_near(opts)) as f32,
        ..*opts
    }
}

impl Rasterizer {
    /// Like [`rasterize`], writing into `out` (resized as needed) and reusing scratch memory.
    pub fn rasterize_into(
        &mut self,
        camera: &Camera,
        positions: &[Vec3],
        faces: &[[u32; 3]],
        opts: &RasterOptions,
        out: &mut Raster,
    ) {
        let (w, h) = (camera.width, camera.height);
        out.reset(w, h);
        if w == 0 || h == 0 {
            return;
        }
        setup::homogeneous(camera, positions, &mut self.hp);
        self.run(faces, opts, k_sign(camera), out);
    }

    /// Rasterises `faces` over the homogeneous vertices already in `self.hp` into `out`
    /// (already reset to its size).
    pub(crate) fn run(
        &mut self,
        faces: &[[u32; 3]],
        opts: &RasterOptions,
        ks: f64,
        out: &mut Raster,
    ) {
        let (w, h) = (out.width, out.height);
        if w == 0 || h == 0 {
            return;
        }
        let opts = sanitised(opts);
        let inv_near = inv_near(&opts);
        let hp = &self.hp;
        faces
            .par_iter()
            .with_min_len(512)
            .map(|&f| setup::setup(hp, f, w, h, &opts, ks))
            .collect_into_vec(&mut self.setups);
        self.bin(h);

        let band_px = (BAND_ROWS * w) as usize;
        let (setups, band_start, bins) = (&self.setups, &self.band_start, &self.bins);
        out.tri_id
            .par_chunks_mut(band_px)
            .zip(out.depth.par_chunks_mut(band_px))
            .zip(out.bary.par_chunks_mut(band_px))
            .enumerate()
            .for_each(|(b, ((ids, depth), bary))| {
                let list = &bins[band_start[b] as usize..band_start[b + 1] as usize];
                let y0 = b as u32 * BAND_ROWS;
                band::raster_band(setups, list, y0, w, inv_near, ids, depth);
                band::resolve_band(setups, y0, w, ids, depth, bary);
            });
    }

    /// Counting sort of the set-up faces into bands, keeping face order inside each band.
    fn bin(&mut self, height: u32) {
        let bands = height.div_ceil(BAND_ROWS) as usize;
        self.band_start.clear();
        self.band_start.resize(bands + 1, 0);
        for t in self.setups.iter().flatten() {
            for b in t.y0 / BAND_ROWS..=t.y1 / BAND_ROWS {
                self.band_start[b as usize + 1] += 1;
            }
        }
        for b in 0..bands {
            self.band_start[b + 1] += self.band_start[b];
        }
        let total = self.band_start[bands] as usize;
        self.bins.clear();
        self.bins.resize(total, 0);
        let mut fill: Vec<u32> = self.band_start[..bands].to_vec();
        for (i, t) in self.setups.iter().enumerate() {
            if let Some(t) = t {
                for b in t.y0 / BAND_ROWS..=t.y1 / BAND_ROWS {
                    let slot = &mut fill[b as usize];
                    self.bins[*slot as usize] = i as u32;
                    *slot += 1;
                }
            }
        }
    }
}
