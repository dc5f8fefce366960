//! The dynamic texture at run time (paper Sec. 3.6): the uv-space encoding of a motion
//! window's deformed surfaces and of the camera ([`ddc_render::uvmaps`], the code training
//! uses) → TexNet on plain weights ([`ddc_texnet::PlainTexNet`]) → T_dyn, `[3, S, S]`.
//! Allocation-free per call once built.

use crate::{Result, RuntimeError};
use ddc_core::glam::Vec3;
use ddc_core::Mesh;
use ddc_render::uvmaps::{input_channels, planar_to_rgb, texnet_input_into, CAMERA_CHANNELS};
use ddc_render::{RgbImage, UvAtlas};
use ddc_texnet::{PlainTexNet, TexNetWeights};

/// TexNet for one template: its uv atlas, the static texture it refines and the buffers of
/// one call.
pub struct TextureRuntime {
    atlas: UvAtlas,
    faces: Vec<[u32; 3]>,
    net: PlainTexNet,
    /// The window length F + 1.
    window: usize,
    /// T_st at TexNet's size, planar `[3, S, S]` in 0–1.
    static_planar: Vec<f32>,
    /// Vertices of the template (of every surface passed in).
    vertices: usize,
    /// `[3(F+1) + 6, S, S]`.
    input: Vec<f32>,
    /// T_dyn, `[3, S, S]`.
    output: Vec<f32>,
}

fn config(e: impl std::fmt::Display) -> RuntimeError {
    RuntimeError::Config(format!("TexNet: {e}"))
}

impl TextureRuntime {
    /// TexNet of `weights` for the template `mesh` (topology and per-corner uvs) and its
    /// static texture `static_planar: [3, S, S]` (0–1, at the network's size S; see
    /// [`ddc_render::uvmaps::rgb_to_planar`]). The network's input channels must be
    /// `3(F+1) + 6` for a whole window length F + 1.
    pub fn new(mesh: &Mesh, static_planar: Vec<f32>, weights: &TexNetWeights) -> Result<Self> {
        if !mesh.has_uvs() {
            return Err(config("the template has no uvs"));
        }
        let arch = weights.arch.clone();
        let window = (arch.in_channels.checked_sub(CAMERA_CHANNELS))
            .filter(|c| c % 3 == 0 && *c > 0)
            .map(|c| c / 3)
            .ok_or_else(|| {
                config(format!(
                    "{} input channels is not 3(F+1) + 6",
                    arch.in_channels
                ))
            })?;
        let s = arch.size;
        let plane = s * s;
        if static_planar.len() != 3 * plane {
            return Err(config(format!(
                "static texture of {} values, the network's size {s}² needs {}",
                static_planar.len(),
                3 * plane
            )));
        }
        let net = PlainTexNet::new(weights.clone()).map_err(config)?;
        Ok(TextureRuntime {
            atlas: UvAtlas::new(&mesh.face_uvs, &mesh.uvs, s as u32),
            faces: mesh.faces.clone(),
            vertices: mesh.vertex_count(),
            net,
            window,
            static_planar,
            input: vec![0.0; input_channels(window - 1) * plane],
            output: vec![0.0; 3 * plane],
        })
    }

    /// The window length F + 1 (normal maps per input).
    pub fn window(&self) -> usize {
        self.window
    }

    /// The texture side S.
    pub fn size(&self) -> u32 {
        self.atlas.size()
    }

    /// The instruction set TexNet's kernels run on (`portable`, `avx2`).
    pub fn isa_name(&self) -> &'static str {
        self.net.isa().name()
    }

    /// The plain network (e.g. to time its forward pass alone).
    pub fn network(&mut self) -> &mut PlainTexNet {
        &mut self.net
    }

    /// The last input [`Self::texture`] built, `[3(F+1) + 6, S, S]`, and T_st `[3, S, S]`.
    pub fn last_input(&self) -> (&[f32], &[f32]) {
        (&self.input, &self.static_planar)
    }

    /// TexNet's multiply-adds per texture.
    pub fn multiply_adds(&self) -> u64 {
        self.net.multiply_adds()
    }

    /// T_dyn `[3, S, S]` (0–1) for a window of deformed surfaces seen from a camera:
    /// `window_normals: [F+1][N]` unit vertex normals of each window frame's V_fi (oldest
    /// first), `positions: [N]` V_fi of the current frame, `camera_centre` in world metres.
    pub fn texture(
        &mut self,
        window_normals: &[&[Vec3]],
        positions: &[Vec3],
        camera_centre: Vec3,
    ) -> Result<&[f32]> {
        if window_normals.len() != self.window {
            return Err(RuntimeError::Config(format!(
                "TexNet takes {} normal maps, got {}",
                self.window,
                window_normals.len()
            )));
        }
        let n = self.vertices;
        if let Some(bad) = std::iter::once(positions.len())
            .chain(window_normals.iter().map(|w| w.len()))
            .find(|&len| len != n)
        {
            return Err(RuntimeError::Config(format!(
                "TexNet: a surface of {bad} vertices for a template of {n}"
            )));
        }
        texnet_input_into(
            &self.atlas,
            &self.faces,
            window_normals,
            positions,
            camera_centre,
            &mut self.input,
        )
        .map_err(config)?;
        self.net
            .forward(&self.input, &self.static_planar, &mut self.output)
            .map_err(config)?;
        Ok(&self.output)
    }

    /// [`Self::texture`] as an RGB image (for [`ddc_render::shade()`] and PNG output).
    pub fn texture_image(
        &mut self,
        window_normals: &[&[Vec3]],
        positions: &[Vec3],
        camera_centre: Vec3,
    ) -> Result<RgbImage> {
        let s = self.size();
        let planes = self.texture(window_normals, positions, camera_centre)?;
        planar_to_rgb(planes, s).map_err(config)
    }
}
