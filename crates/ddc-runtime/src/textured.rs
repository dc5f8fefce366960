//! A textured frame of any pose from any camera (paper Sec. 3.6 at test time): geometry
//! runtime → V_fi of the frame and of the F frames before it → TexNet's dynamic texture for
//! the camera → rasterised and shaded with it under the identity lighting (the texture is
//! unlit, as it was trained).

use crate::texture::TextureRuntime;
use crate::{GeometryRuntime, Result, RuntimeError};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_render::{render_rgb, Albedo, RenderOptions, RgbImage, ShLighting, Shaded, Surface};

/// Most frames in TexNet's motion window (F + 1) that [`TexturedRuntime`] serves.
pub const MAX_TEXNET_WINDOW: usize = 8;

/// V_fi and its normals of one frame, kept for the next frames' windows.
#[derive(Debug, Clone, Default)]
struct CachedFrame {
    /// Frame index, `None` when empty.
    frame: Option<usize>,
    vertices: Vec<Vec3>,
    normals: Vec<Vec3>,
}

/// The geometry runtime and TexNet of one character.
pub struct TexturedRuntime {
    geometry: GeometryRuntime,
    texture: TextureRuntime,
    /// The last frames posed (a ring of F + 1), so that playing a motion in order poses each
    /// frame once.
    cache: Vec<CachedFrame>,
    /// The current frame's dynamic texture as an image.
    image: RgbImage,
}

impl TexturedRuntime {
    /// Both runtimes of one character (the texture runtime's template is the geometry's).
    pub fn new(geometry: GeometryRuntime, texture: TextureRuntime) -> Self {
        let window = texture.window();
        TexturedRuntime {
            geometry,
            texture,
            cache: vec![CachedFrame::default(); window],
            image: RgbImage::new(1, 1, [0.0; 3]),
        }
    }

    /// TexNet `weights` on the character `geometry` poses, refining the character's static
    /// texture: `None` when the character has no static texture. Errors as
    /// [`TextureRuntime::new`].
    pub fn with_texnet(
        geometry: GeometryRuntime,
        weights: &ddc_texnet::TexNetWeights,
    ) -> Result<Option<Self>> {
        let character = geometry.character();
        let Some(tex) = &character.texture else {
            return Ok(None);
        };
        let planar = ddc_render::uvmaps::static_planar(tex, weights.arch.size);
        let texture = TextureRuntime::new(&character.mesh, planar, weights)?;
        Ok(Some(TexturedRuntime::new(geometry, texture)))
    }

    /// Forgets the posed frames: call it when the motion changes (the cache is keyed by frame
    /// index).
    pub fn reset(&mut self) {
        for c in &mut self.cache {
            c.frame = None;
        }
    }

    /// The geometry runtime.
    pub fn geometry(&mut self) -> &mut GeometryRuntime {
        &mut self.geometry
    }

    /// The texture runtime.
    pub fn texture(&mut self) -> &mut TextureRuntime {
        &mut self.texture
    }

    /// Poses frame `t` of `frames` into the cache (if it is not there) and returns its slot.
    fn posed(&mut self, frames: &[Vec<f32>], t: usize) -> Result<usize> {
        let slot = self.slot_of(t);
        if self.cache[slot].frame != Some(t) {
            let v = self.geometry.frame(frames, t)?;
            let c = &mut self.cache[slot];
            c.vertices.clear();
            c.vertices.extend_from_slice(v);
            c.normals = self.geometry.character().mesh.vertex_normals(&c.vertices);
            c.frame = Some(t);
        }
        Ok(slot)
    }

    /// The cache slot of frame `t`.
    fn slot_of(&self, t: usize) -> usize {
        t % self.cache.len()
    }

    /// V_fi `[N]` of frame `t` of `frames` (posed once, kept for [`Self::surface`]).
    pub fn vertices(&mut self, frames: &[Vec<f32>], t: usize) -> Result<&[Vec3]> {
        let slot = self.posed(frames, t)?;
        Ok(&self.cache[slot].vertices)
    }

    /// V_fi `[N]` and T_dyn (`[3, S, S]`, 0–1) of frame `t` of `frames: [T][≤ D]` seen from
    /// a camera at `camera_centre` (world metres). The window's earlier frames are
    /// `max(t − k, 0)`, the first-frame padding of [`GeometryRuntime::frame`]. Frames posed
    /// by earlier calls are re-used by index: [`Self::reset`] after changing the motion.
    pub fn surface(
        &mut self,
        frames: &[Vec<f32>],
        t: usize,
        camera_centre: Vec3,
    ) -> Result<(&[Vec3], &[f32])> {
        if t >= frames.len() {
            return Err(RuntimeError::Config(format!(
                "frame {t} of a motion of {} frames",
                frames.len()
            )));
        }
        let w = self.cache.len();
        let mut slots = [0usize; MAX_TEXNET_WINDOW];
        if w > slots.len() {
            return Err(RuntimeError::Config(format!(
                "a window of {w} frames (at most {})",
                slots.len()
            )));
        }
        // Oldest first; the current frame last so its slot is posed last.
        for (k, slot) in slots[..w].iter_mut().enumerate() {
            *slot = self.posed(frames, t.saturating_sub(w - 1 - k))?;
        }
        let normals: Vec<&[Vec3]> = slots[..w]
            .iter()
            .map(|&s| self.cache[s].normals.as_slice())
            .collect();
        let current = &self.cache[slots[w - 1]].vertices;
        let texture = self.texture.texture(&normals, current, camera_centre)?;
        Ok((current, texture))
    }

    /// Frame `t` of `frames` rendered through `camera` with its dynamic texture, unlit.
    pub fn render(
        &mut self,
        frames: &[Vec<f32>],
        t: usize,
        camera: &Camera,
        options: &RenderOptions,
    ) -> Result<Shaded> {
        let size = self.texture.size();
        let (_, planes) = self.surface(frames, t, camera.center())?;
        self.image = ddc_render::uvmaps::planar_to_rgb(planes, size)
            .map_err(|e| RuntimeError::Config(format!("TexNet output: {e}")))?;
        // The frame's vertices and normals as `surface` posed them into the cache.
        let posed = &self.cache[self.slot_of(t)];
        let mesh = &self.geometry.character().mesh;
        let surface = Surface {
            positions: &posed.vertices,
            faces: &mesh.faces,
            normals: &posed.normals,
            albedo: Albedo::Texture {
                uvs: &mesh.uvs,
                face_uvs: &mesh.face_uvs,
                texture: &self.image,
            },
        };
        Ok(render_rgb(
            camera,
            &surface,
            &ShLighting::identity(),
            options,
        ))
    }
}
