//! [`Character::load`]: Skeletool `.character` files and glTF 2.0 (`.glb`/`.gltf`) through
//! `ddc-formats`, with the embedded graph and rigidity built here.

use crate::character::{Character, CharacterParts};
use crate::error::{CharacterError, Result};
use crate::graph::{EmbeddedGraph, GraphParams};
use ddc_formats::obj::{read_obj_scaled, SKELETOOL_OBJ_SCALE};
use std::path::{Path, PathBuf};

/// How [`Character::load_with`] builds what the files do not hold.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// A graph OBJ (decimated template: vertices = nodes, edges = graph edges). In millimetres
    /// for `.character` files (like their template), in metres for glTF characters. `None`:
    /// the `.graph` file a `.character` names (`graph` keyword), else a graph sampled with
    /// `graph_params`.
    pub graph_obj: Option<PathBuf>,
    /// Sampling parameters; `None`: [`GraphParams::for_vertex_count`] of the template.
    pub graph_params: Option<GraphParams>,
}

impl Character {
    /// Loads a `.character` (Skeletool) or `.glb`/`.gltf` character with default
    /// [`LoadOptions`]: a sampled graph of about one node per ten vertices (at most 500) and rigidity from `segmentation.txt` when
    /// present (default rigidity otherwise).
    pub fn load(path: impl AsRef<Path>) -> Result<Character> {
        Self::load_with(path, &LoadOptions::default())
    }

    /// Loads with explicit options (see [`Character::load`]). The rest pose is the first frame
    /// of the `.character`'s `pose` motion (zeros without one) or the glTF rest. The static
    /// texture is the template's `map_Kd` image (Skeletool) or the glTF base colour; a
    /// referenced texture file that does not exist is skipped, one that exists but does not
    /// decode is an error.
    pub fn load_with(path: impl AsRef<Path>, options: &LoadOptions) -> Result<Character> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let ((parts, graph_file), graph_scale) = match ext.as_str() {
            "character" => (skeletool_parts(path)?, SKELETOOL_OBJ_SCALE),
            "glb" | "gltf" => ((gltf_parts(path)?, None), 1.0),
            _ => return Err(CharacterError::UnsupportedFile(path.display().to_string())),
        };
        let graph = match (&options.graph_obj, graph_file) {
            (Some(obj), _) => {
                let graph_mesh = read_obj_scaled(obj, graph_scale)?;
                Some(EmbeddedGraph::from_graph_mesh(&parts.mesh, &graph_mesh)?)
            }
            (None, Some(g)) => Some(EmbeddedGraph::from_placed_nodes(
                &parts.mesh,
                &g.positions,
                &g.node_vertex,
                &g.edges,
            )?),
            (None, None) => None,
        };
        let graph_params = options
            .graph_params
            .unwrap_or_else(|| GraphParams::for_vertex_count(parts.mesh.vertex_count()));
        Character::new(CharacterParts {
            graph,
            graph_params,
            ..parts
        })
    }
}

/// The static texture a Skeletool template's material names (`map_Kd`): `None` when it names
/// none or the file does not exist; an error when it exists but does not decode.
pub(crate) fn template_texture(mesh: &ddc_core::Mesh) -> Result<Option<image::RgbImage>> {
    match &mesh.texture_path {
        Some(p) if p.exists() => Ok(Some(
            image::open(p)
                .map_err(|e| CharacterError::Texture {
                    path: p.display().to_string(),
                    message: e.to_string(),
                })?
                .to_rgb8(),
        )),
        _ => Ok(None),
    }
}

/// The parts of a `.character` file and the graph file it names, if any.
fn skeletool_parts(
    path: &Path,
) -> Result<(CharacterParts, Option<ddc_formats::skeletool::GraphFile>)> {
    let files = ddc_formats::skeletool::read_character(path)?;
    let rest_pose = files
        .pose
        .as_ref()
        .and_then(|m| m.frames.first().cloned())
        .unwrap_or_default();
    let texture = template_texture(&files.mesh)?;
    let parts = CharacterParts {
        mesh: files.mesh,
        skeleton: files.skeleton,
        skin: files.skin,
        rest_pose,
        segmentation: files.segmentation,
        texture,
        ..Default::default()
    };
    Ok((parts, files.graph))
}

fn gltf_parts(path: &Path) -> Result<CharacterParts> {
    let g = ddc_formats::gltf_import::import(path)?;
    let rest_pose = g.rest.frames.first().cloned().unwrap_or_default();
    let texture = g
        .texture
        .map(|t| image::DynamicImage::ImageRgba8(t).to_rgb8());
    Ok(CharacterParts {
        mesh: g.mesh,
        skeleton: g.skeleton,
        skin: g.skin,
        rest_pose,
        texture,
        ..Default::default()
    })
}
