//! How a trained character looks in a view, shared by `ddc animate` and `ddc render`: a run
//! with a `tex` stage renders TexNet's dynamic texture of the frame and camera, unlit, as it
//! was trained (`ddc_runtime::TexturedRuntime`); any other run renders its static texture
//! under the camera's fitted light — a training camera's own row of the light table, the mean
//! of the rows for a view of no training camera, identity without a light stage.

use super::trained::Trained;
use anyhow::{bail, Result};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_render::{render_rgb, Albedo, RenderOptions, RgbImage, ShLighting, Shaded, Surface};
use ddc_runtime::{GeometryRuntime, TexturedRuntime};

/// Renders frames of a motion for one run.
pub enum FrameRenderer {
    /// The static texture under a lighting.
    Static {
        /// Posing.
        runtime: Box<GeometryRuntime>,
        /// The static texture, 0–1.
        texture: RgbImage,
        /// The light table (training cameras), when the run has a light stage.
        lighting: Option<Vec<[f32; 27]>>,
        /// The capture's training cameras (the rows a light table of this capture has).
        training_cameras: usize,
    },
    /// TexNet's dynamic texture, unlit.
    Dynamic(Box<TexturedRuntime>),
}

impl FrameRenderer {
    /// The renderer of `trained`: dynamic when it has TexNet (a run's `tex` checkpoint, a
    /// bundle's `texnet`) and DeltaNet, static otherwise.
    pub fn of(trained: &Trained) -> Result<FrameRenderer> {
        let Some(tex) = trained.character().texture.as_ref() else {
            bail!("the character has no static texture");
        };
        if let Some(textured) = trained.textured_runtime()? {
            return Ok(FrameRenderer::Dynamic(Box::new(textured)));
        }
        let lighting = trained.lighting().map(<[_]>::to_vec);
        if lighting.is_none() {
            eprintln!("note: no fitted lighting (no light stage): identity lighting");
        }
        let texture = RgbImage::from_image(tex);
        Ok(FrameRenderer::Static {
            runtime: Box::new(trained.runtime()?),
            texture,
            lighting,
            training_cameras: trained.cameras().len(),
        })
    }

    /// `dynamic texture (TexNet), unlit` or `static texture, …`, for messages.
    pub fn describe(&self, training_camera: Option<usize>) -> String {
        match self {
            FrameRenderer::Dynamic(_) => "dynamic texture (TexNet), unlit".into(),
            FrameRenderer::Static { lighting: None, .. } => "static texture, identity light".into(),
            FrameRenderer::Static { .. } => match training_camera {
                Some(k) => format!("static texture, camera {k}'s fitted light"),
                None => "static texture, mean fitted light".into(),
            },
        }
    }

    /// Frame `t` of `frames: [T][D]` through `camera`; `training_camera` is the view's row of
    /// the light table, if it is a training camera. `camera_for` may place the camera from
    /// the frame's posed vertices (e.g. an orbit around them).
    pub fn render(
        &mut self,
        frames: &[Vec<f32>],
        t: usize,
        camera_for: &dyn Fn(&[Vec3]) -> Camera,
        training_camera: Option<usize>,
        options: &RenderOptions,
    ) -> Result<Shaded> {
        match self {
            FrameRenderer::Dynamic(rt) => {
                let verts = rt.vertices(frames, t)?.to_vec();
                let camera = camera_for(&verts);
                Ok(rt.render(frames, t, &camera, options)?)
            }
            FrameRenderer::Static {
                runtime,
                texture,
                lighting,
                training_cameras,
            } => {
                let verts = runtime.frame(frames, t)?.to_vec();
                let camera = camera_for(&verts);
                let light = light_of(lighting.as_deref(), training_camera, *training_cameras);
                let mesh = &runtime.character().mesh;
                let normals = mesh.vertex_normals(&verts);
                let surface = Surface {
                    positions: &verts,
                    faces: &mesh.faces,
                    normals: &normals,
                    albedo: if mesh.has_uvs() {
                        Albedo::Texture {
                            uvs: &mesh.uvs,
                            face_uvs: &mesh.face_uvs,
                            texture,
                        }
                    } else {
                        Albedo::Constant([0.5; 3])
                    },
                };
                Ok(render_rgb(&camera, &surface, &light, options))
            }
        }
    }
}

/// Row `k` of the light table — whose rows are the `training_cameras` training cameras in
/// order — or the mean of its rows for `None` (a view of no training camera) and for a table
/// of another camera set; identity without a table.
pub fn light_of(
    table: Option<&[[f32; 27]]>,
    k: Option<usize>,
    training_cameras: usize,
) -> ShLighting {
    match (table, k) {
        (Some(t), Some(k)) if t.len() == training_cameras && k < t.len() => {
            ShLighting::from_flat(&t[k])
        }
        (Some(t), _) => ShLighting::mean_of(t).unwrap_or_else(ShLighting::identity),
        _ => ShLighting::identity(),
    }
}
