//! TexNet's inputs in uv space (paper Sec. 3.6): for each texel of the uv atlas the surface
//! point it shows, and from that the stacked global-normal maps `T_norm` of a motion window and
//! the camera map `T_cam`.
//!
//! All maps are channel-major (planar) `[C, S, S]` with row 0 the top row of the texture
//! (uv v = 1), the layout of [`crate::texture::sample_texture`]; texels outside every uv chart
//! are zero in every channel.
//!
//! The camera map (our reading of "the position and orientation of the camera" per texel):
//! channels 0–2 are the camera centre relative to the frame's anchor (the texture
//! normalisation M̃ removes the global translation only), divided by
//! [`CAMERA_MAP_METRES`]; channels 3–5 the unit direction from the texel's surface point to
//! the camera centre (the viewing direction, world axes, which carries the view-dependent
//! effects).

use crate::error::RenderError;
use crate::raster::{rasterize_uv, BACKGROUND};
use glam::{Vec2, Vec3};

/// The length that divides camera positions in the camera map (metres): the order of a
/// capture dome's radius, so that the position channels are of order one.
pub const CAMERA_MAP_METRES: f32 = 4.0;

/// Channels of the camera map.
pub const CAMERA_CHANNELS: usize = 6;

/// TexNet's input channels for a motion window of `frames_before + 1` poses: `3(F+1)` normal
/// channels and the [`CAMERA_CHANNELS`].
pub const fn input_channels(frames_before: usize) -> usize {
    3 * (frames_before + 1) + CAMERA_CHANNELS
}

/// The covered texels of a `size × size` uv atlas: which face and barycentrics each shows.
#[derive(Debug, Clone, PartialEq)]
pub struct UvAtlas {
    size: u32,
    /// Covered texel indices `y · S + x`, increasing.
    texels: Vec<u32>,
    /// The face of each covered texel.
    faces: Vec<u32>,
    /// The (affine) barycentrics of the texel centre in the face's corner order.
    bary: Vec<[f32; 3]>,
}

impl UvAtlas {
    /// Rasterises the mesh's uv layout (`face_uvs: [F]` indexing `uvs: [U]`, as
    /// [`ddc_core::Mesh`] keeps them) at `size × size`; texel `(x, y)` has uv
    /// `((x + 0.5)/S, 1 − (y + 0.5)/S)`.
    pub fn new(face_uvs: &[[u32; 3]], uvs: &[Vec2], size: u32) -> UvAtlas {
        let raster = rasterize_uv(face_uvs, uvs, size, size);
        let mut atlas = UvAtlas {
            size,
            texels: Vec::new(),
            faces: Vec::new(),
            bary: Vec::new(),
        };
        for (i, (&tri, &b)) in raster.tri_id.iter().zip(&raster.bary).enumerate() {
            if tri != BACKGROUND {
                atlas.texels.push(i as u32);
                atlas.faces.push(tri);
                atlas.bary.push(b);
            }
        }
        atlas
    }

    /// The side `S`.
    pub fn size(&self) -> u32 {
        self.size
    }

    /// Number of covered texels.
    pub fn covered(&self) -> usize {
        self.texels.len()
    }

    /// Texels per channel, `S²`.
    pub fn plane(&self) -> usize {
        (self.size as usize).pow(2)
    }

    /// Whether each texel is covered: `[S · S]`.
    pub fn coverage(&self) -> Vec<bool> {
        let mut m = vec![false; self.plane()];
        for &t in &self.texels {
            m[t as usize] = true;
        }
        m
    }

    /// `(texel index, face, barycentrics)` of every covered texel.
    pub fn texels(&self) -> impl Iterator<Item = (usize, u32, [f32; 3])> + '_ {
        (self.texels.iter().zip(&self.faces).zip(&self.bary))
            .map(|((&t, &f), &b)| (t as usize, f, b))
    }

    /// Interpolates per-vertex `values: [N]` over `faces: [F]` (the mesh's position faces;
    /// the atlas's face indices are shared) into the texels: `[S · S]`, zero where uncovered
    /// or where a face index is out of range.
    pub fn interpolate(&self, faces: &[[u32; 3]], values: &[Vec3]) -> Vec<Vec3> {
        let mut out = vec![Vec3::ZERO; self.plane()];
        for (t, f, b) in self.texels() {
            if let Some(v) = corner_values(faces, values, f) {
                out[t] = v[0] * b[0] + v[1] * b[1] + v[2] * b[2];
            }
        }
        out
    }

    /// Writes the unit global normals of the surface (`vertex_normals: [N]` over `faces`)
    /// into three planes of `out`: `out[c · S² + texel]` for `c` in `0..3`. `out` must hold
    /// at least `3 S²` values; uncovered texels are set to zero.
    pub fn normal_map_into(
        &self,
        faces: &[[u32; 3]],
        vertex_normals: &[Vec3],
        out: &mut [f32],
    ) -> Result<(), RenderError> {
        let p = self.plane();
        check_len("normal map", 3 * p, out.len())?;
        out[..3 * p].fill(0.0);
        for (t, f, b) in self.texels() {
            if let Some(v) = corner_values(faces, vertex_normals, f) {
                let n = (v[0] * b[0] + v[1] * b[1] + v[2] * b[2]).normalize_or_zero();
                for c in 0..3 {
                    out[c * p + t] = n[c];
                }
            }
        }
        Ok(())
    }

    /// Writes the camera map (module docs) into six planes of `out` (`[6, S, S]`, at least
    /// `6 S²` values): the camera centre `camera_centre` relative to `anchor` over
    /// [`CAMERA_MAP_METRES`], and the unit direction from each texel's surface point
    /// (`positions: [N]` over `faces`) to the camera. Uncovered texels are zero.
    pub fn camera_map_into(
        &self,
        faces: &[[u32; 3]],
        positions: &[Vec3],
        camera_centre: Vec3,
        anchor: Vec3,
        out: &mut [f32],
    ) -> Result<(), RenderError> {
        let p = self.plane();
        check_len("camera map", CAMERA_CHANNELS * p, out.len())?;
        out[..CAMERA_CHANNELS * p].fill(0.0);
        let rel = (camera_centre - anchor) / CAMERA_MAP_METRES;
        for (t, f, b) in self.texels() {
            let Some(v) = corner_values(faces, positions, f) else {
                continue;
            };
            let point = v[0] * b[0] + v[1] * b[1] + v[2] * b[2];
            let view = (camera_centre - point).normalize_or_zero();
            for c in 0..3 {
                out[c * p + t] = rel[c];
                out[(3 + c) * p + t] = view[c];
            }
        }
        Ok(())
    }
}

/// `got` values where at least `need` are needed.
fn check_len(what: &'static str, need: usize, got: usize) -> Result<(), RenderError> {
    if got < need {
        return Err(RenderError::InvalidArgument {
            name: what,
            message: format!("{got} values, need {need}"),
        });
    }
    Ok(())
}

/// The three corner values of face `f`, `None` when an index is out of range.
fn corner_values(faces: &[[u32; 3]], values: &[Vec3], f: u32) -> Option<[Vec3; 3]> {
    let face = faces.get(f as usize)?;
    Some([
        *values.get(face[0] as usize)?,
        *values.get(face[1] as usize)?,
        *values.get(face[2] as usize)?,
    ])
}

/// The centroid of `positions` (the anchor of a frame's camera map: it moves with the
/// global translation that the texture normalisation removes, and needs no DOF layout).
/// Zero for no positions.
pub fn anchor(positions: &[Vec3]) -> Vec3 {
    if positions.is_empty() {
        return Vec3::ZERO;
    }
    positions.iter().copied().sum::<Vec3>() / positions.len() as f32
}

/// Assembles TexNet's input `[3(F+1) + 6, S, S]` into `out`: the normal map of each window
/// frame's surface (`window_normals: [F+1][N]`, oldest first) and the camera map of the
/// current (last) frame's `positions: [N]`.
pub fn texnet_input_into(
    atlas: &UvAtlas,
    faces: &[[u32; 3]],
    window_normals: &[&[Vec3]],
    positions: &[Vec3],
    camera_centre: Vec3,
    out: &mut [f32],
) -> Result<(), RenderError> {
    let p = atlas.plane();
    let cam = 3 * window_normals.len() * p;
    // Exactly: a buffer for another window length would shift the camera planes.
    if out.len() != cam + CAMERA_CHANNELS * p {
        return Err(RenderError::InvalidArgument {
            name: "TexNet input",
            message: format!(
                "{} values, a window of {} frames needs exactly {}",
                out.len(),
                window_normals.len(),
                cam + CAMERA_CHANNELS * p
            ),
        });
    }
    for (k, normals) in window_normals.iter().enumerate() {
        atlas.normal_map_into(faces, normals, &mut out[3 * k * p..3 * (k + 1) * p])?;
    }
    atlas.camera_map_into(
        faces,
        positions,
        camera_centre,
        anchor(positions),
        &mut out[cam..cam + CAMERA_CHANNELS * p],
    )
}

/// A planar `[3, S, S]` texture in `[0, 1]` (a TexNet output) as an RGB image for
/// [`crate::shade()`] and [`crate::io`].
pub fn planar_to_rgb(planes: &[f32], size: u32) -> Result<crate::RgbImage, RenderError> {
    let p = (size as usize).pow(2);
    if planes.len() != 3 * p {
        return Err(RenderError::DataLength {
            width: size,
            height: size,
            expected: 3 * p,
            got: planes.len(),
        });
    }
    Ok(crate::Image {
        width: size,
        height: size,
        data: (0..p)
            .map(|i| [planes[i], planes[p + i], planes[2 * p + i]])
            .collect(),
    })
}

/// An RGB image as planar `[3, H, W]` values (the static texture as TexNet reads it).
pub fn rgb_to_planar(image: &crate::RgbImage) -> Vec<f32> {
    let p = image.data.len();
    let mut out = vec![0.0; 3 * p];
    for (i, px) in image.data.iter().enumerate() {
        for c in 0..3 {
            out[c * p + i] = px[c];
        }
    }
    out
}

/// The static texture T_st as planar `[3, S, S]` values in 0–1 at side `size` (bilinear
/// resampling, as the renderer samples, when the texture has another size): TexNet's
/// `static_texture` input, for training and the runtime alike.
pub fn static_planar(texture: &image::RgbImage, size: usize) -> Vec<f32> {
    let size = size as u32;
    let rgb = crate::RgbImage::from_image(texture);
    if rgb.size() == (size, size) {
        return rgb_to_planar(&rgb);
    }
    let resampled = crate::Image::from_fn(size, size, |x, y| {
        let uv = Vec2::new(
            (x as f32 + 0.5) / size as f32,
            1.0 - (y as f32 + 0.5) / size as f32,
        );
        crate::texture::sample_texture(&rgb, uv)
    });
    rgb_to_planar(&resampled)
}
