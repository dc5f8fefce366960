//! `ddc character build`: the trainable character files (Skeletool layout) from a rigged glTF
//! or a `.character`, with what the paper prepares by hand (Sec. 3.1, 3.3) made here:
//!
//! - the segmentation with the paper's rigidity classes: kept from a `.character` that has
//!   one, else from the skin bones' names ([`crate::segment`]), `[segmentation.bones]`
//!   overriding any bone;
//! - the embedded graph: sampled with [`GraphParams::for_vertex_count`] (the paper's ~500
//!   nodes for ~5,000 vertices) unless `[graph] nodes` says otherwise, written as a `.graph`
//!   file the `.character` names;
//! - a uv atlas: kept from the file, else generated ([`crate::atlas`]); a static texture:
//!   kept, else painted per segmentation label (a colour per body part, each triangle a little
//!   lighter or darker, so the photometric losses have edges to hold on to) on a generated
//!   atlas, mid-grey on a kept one.
//!
//! Configuration (TOML, every key optional, unknown keys refused):
//!
//! ```toml
//! name = "actor"            # file stem (default: the source's)
//! [graph]
//! nodes = 120               # target node count
//! [segmentation]
//! from_names = true         # relabel even when the source has a segmentation
//! [segmentation.bones]
//! "leg-L" = "left_leg"      # a part (head, torso, left_arm, …) or a LIP label 0–20
//! "skirt-1" = 12
//! [texture]
//! size = 1024               # side of a painted texture, texels
//! ```

use crate::atlas::generate_atlas;
use crate::graph::{EmbeddedGraph, GraphParams};
use crate::segment::{segment_from_bones, BodyPart, BoneLabel, Segmentation};
use crate::{CharacterError, Result};
use ddc_core::{ErrorKind, InputError, Location, Mesh};
use ddc_formats::skeletool::{CharacterFiles, GraphFile, MAX_LABEL};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `[graph]` of the configuration.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GraphConfig {
    /// Target node count (default: [`GraphParams::for_vertex_count`]).
    pub nodes: Option<usize>,
}

/// A part name or a label, as written in `[segmentation.bones]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum BoneLabelSpec {
    /// A LIP label.
    Label(u8),
    /// A part name ([`BodyPart::name`]).
    Part(String),
}

/// `[segmentation]` of the configuration.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SegmentationConfig {
    /// Relabel from the bones even when the source has a segmentation.
    #[serde(default)]
    pub from_names: bool,
    /// Bone name → part or label.
    #[serde(default)]
    pub bones: BTreeMap<String, BoneLabelSpec>,
}

/// `[texture]` of the configuration.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TextureConfig {
    /// Side of a painted texture in texels (default 1024; 16–8192).
    pub size: Option<u32>,
}

/// The configuration of a build (module docs).
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BuildConfig {
    /// File stem of the written files.
    pub name: Option<String>,
    /// The graph.
    #[serde(default)]
    pub graph: GraphConfig,
    /// The segmentation.
    #[serde(default)]
    pub segmentation: SegmentationConfig,
    /// The painted texture.
    #[serde(default)]
    pub texture: TextureConfig,
}

impl BuildConfig {
    /// Parses the TOML `text` of `path`; errors name the file, the line and the key.
    pub fn from_toml(path: &Path, text: &str) -> Result<BuildConfig> {
        let config: BuildConfig = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            let location = line.map_or(Location::File, Location::Line);
            InputError::new(ErrorKind::Syntax, path, location, "config", e.message())
        })?;
        let bad = |field: &str, message: String| {
            CharacterError::Input(InputError::new(
                ErrorKind::InvalidValue,
                path,
                Location::File,
                field,
                message,
            ))
        };
        if let Some(size) = config.texture.size {
            if !(16..=8192).contains(&size) {
                return Err(bad("texture.size", format!("{size} is not in 16–8192")));
            }
        }
        if config.graph.nodes == Some(0) {
            return Err(bad("graph.nodes", "0 nodes".into()));
        }
        if let Some(name) = &config.name {
            let ok = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !ok {
                return Err(bad(
                    "name",
                    format!("`{name}`: use letters, digits, _ and -"),
                ));
            }
        }
        for (bone, spec) in &config.segmentation.bones {
            spec.resolve()
                .map_err(|m| bad(&format!("segmentation.bones.{bone}"), m))?;
        }
        Ok(config)
    }
}

impl BoneLabelSpec {
    fn resolve(&self) -> std::result::Result<BoneLabel, String> {
        match self {
            BoneLabelSpec::Label(l) if *l <= MAX_LABEL => Ok(BoneLabel::Label(*l)),
            BoneLabelSpec::Label(l) => Err(format!("label {l} is not in 0–{MAX_LABEL}")),
            BoneLabelSpec::Part(p) => {
                BodyPart::from_name(p).map(BoneLabel::Part).ok_or_else(|| {
                    let names: Vec<_> = BodyPart::ALL.iter().map(|p| p.name()).collect();
                    format!("`{p}` is not one of {}", names.join(", "))
                })
            }
        }
    }
}

/// Where a part of the built character came from, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// From the source file.
    Kept,
    /// Made by the build.
    Generated,
}

/// A built character, before writing.
#[derive(Debug, Clone)]
pub struct BuiltCharacter {
    /// File stem.
    pub name: String,
    /// The files (the graph included).
    pub files: CharacterFiles,
    /// The static texture.
    pub texture: image::RgbImage,
    /// The segmentation as made from the bones (`None` when kept from the source).
    pub segmentation: Option<Segmentation>,
    /// Whether the uvs were kept or generated.
    pub uvs: Origin,
    /// Whether the texture was kept or painted.
    pub texture_origin: Origin,
}

/// Reads `source` (`.glb`, `.gltf` or `.character`) and makes every part a trainable
/// character needs (module docs). The graph is sampled exactly as [`crate::Character::load`]
/// would sample it with the same parameters.
pub fn build_character(source: &Path, config: &BuildConfig) -> Result<BuiltCharacter> {
    let ext = source
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let (mut files, texture) = match ext.as_str() {
        "glb" | "gltf" => {
            let g = ddc_formats::gltf_import::import(source)?;
            let texture = g
                .texture
                .map(|t| image::DynamicImage::ImageRgba8(t).to_rgb8());
            let files = CharacterFiles {
                skeleton: g.skeleton,
                mesh: g.mesh,
                skin: g.skin,
                pose: Some(g.rest),
                ..CharacterFiles::default()
            };
            (files, texture)
        }
        "character" => {
            let files = ddc_formats::skeletool::read_character(source)?;
            let texture = crate::load::template_texture(&files.mesh)?;
            (files, texture)
        }
        _ => {
            return Err(CharacterError::UnsupportedFile(
                source.display().to_string(),
            ))
        }
    };
    let stem = match &config.name {
        Some(n) => n.clone(),
        None => source
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "character".into()),
    };
    let stem: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    // Segmentation.
    let overrides: BTreeMap<String, BoneLabel> = config
        .segmentation
        .bones
        .iter()
        .map(|(b, s)| Ok((b.clone(), s.resolve().map_err(|m| bad_config(b, m))?)))
        .collect::<Result<_>>()?;
    let relabel =
        files.segmentation.is_none() || config.segmentation.from_names || !overrides.is_empty();
    let segmentation = if relabel {
        let s = segment_from_bones(&files.mesh, &files.skeleton, &files.skin, &overrides)?;
        files.segmentation = Some(s.labels.clone());
        Some(s)
    } else {
        None
    };
    // Uv atlas and texture.
    let mesh: &mut Mesh = &mut files.mesh;
    let size = config.texture.size.unwrap_or(1024);
    let uvs = if mesh.has_uvs() && mesh.face_uvs.len() == mesh.faces.len() {
        Origin::Kept
    } else {
        let (uvs, face_uvs) = generate_atlas(mesh, size, 2.0);
        mesh.uvs = uvs;
        mesh.face_uvs = face_uvs;
        Origin::Generated
    };
    let (texture, texture_origin) = match texture {
        Some(t) => (t, Origin::Kept),
        None if uvs == Origin::Generated => {
            let labels = files.segmentation.as_deref().unwrap_or(&[]);
            (
                paint_generated_atlas(&files.mesh, labels, size),
                Origin::Generated,
            )
        }
        None => (
            image::RgbImage::from_pixel(16, 16, image::Rgb([160; 3])),
            Origin::Generated,
        ),
    };
    // Graph.
    let params = match config.graph.nodes {
        Some(nodes) => GraphParams {
            target_nodes: nodes,
            ..GraphParams::for_vertex_count(files.mesh.vertex_count())
        },
        None => GraphParams::for_vertex_count(files.mesh.vertex_count()),
    };
    let graph = EmbeddedGraph::sample(&files.mesh, &params)?;
    files.graph = Some(GraphFile {
        positions: graph.positions.clone(),
        node_vertex: graph.node_vertex.clone(),
        edges: graph.edges.clone(),
    });
    files.paths = Default::default();
    Ok(BuiltCharacter {
        name: stem,
        files,
        texture,
        segmentation,
        uvs,
        texture_origin,
    })
}

fn bad_config(bone: &str, message: String) -> CharacterError {
    CharacterError::Invalid {
        what: "segmentation override",
        index: 0,
        message: format!("{bone}: {message}"),
    }
}

/// Writes `built` into the folder `dir` (created; it must not hold another character's
/// files): `NAME.character`, `.skeleton`, `.skin`, `.obj` + `.obj.mtl` + `NAME.png`,
/// `NAME.motion` (the rest pose), `NAME.graph` and `segmentation.txt`. Returns the
/// `.character` path.
pub fn write_built(dir: &Path, built: &BuiltCharacter) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| InputError::io(dir, &e))?;
    let png = dir.join(format!("{}.png", built.name));
    let mut bytes = std::io::Cursor::new(Vec::new());
    built
        .texture
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| CharacterError::Texture {
            path: png.display().to_string(),
            message: e.to_string(),
        })?;
    ddc_core::atomic::write_atomic_bytes(&png, bytes.get_ref())?;
    let mut files = built.files.clone();
    files.mesh.texture_path = Some(png);
    if files.pose.as_ref().is_some_and(|p| p.frames.is_empty()) {
        files.pose = None;
    }
    ddc_formats::skeletool::write_character(dir, &built.name, &files)?;
    Ok(dir.join(format!("{}.character", built.name)))
}

/// The colour of a label in a painted texture (skin tones for skin, cloth colours for
/// clothes, a neutral grey for anything else).
fn label_colour(label: u8) -> [u8; 3] {
    match label {
        13..=17 => [214, 170, 140],
        2 => [70, 50, 35],
        5 | 7 | 10 => [60, 90, 160],
        9 | 8 => [50, 55, 70],
        6 | 11 | 12 => [170, 40, 50],
        18 | 19 | 3 | 4 | 1 => [45, 35, 30],
        _ => [150, 150, 150],
    }
}

/// Paints each triangle's half cell of a [`generate_atlas`] layout (gutter included, so
/// bilinear lookups at chart borders see the chart's own colour) with its label's colour,
/// ±8 % brightness per triangle (deterministic).
fn paint_generated_atlas(mesh: &Mesh, labels: &[u8], size: u32) -> image::RgbImage {
    let grid = crate::atlas::grid_side(mesh.faces.len());
    let s = size.max(4);
    let mut img = image::RgbImage::from_pixel(s, s, image::Rgb([128; 3]));
    for (y, row) in img.rows_mut().enumerate() {
        let v = 1.0 - (y as f32 + 0.5) / s as f32;
        for (x, px) in row.enumerate() {
            let u = (x as f32 + 0.5) / s as f32;
            let (gx, gy) = ((u * grid as f32) as usize, (v * grid as f32) as usize);
            let (fx, fy) = (u * grid as f32 - gx as f32, v * grid as f32 - gy as f32);
            let face = 2 * (gy * grid + gx) + usize::from(fx + fy > 1.0);
            let Some(tri) = mesh.faces.get(face) else {
                continue;
            };
            let label = labels.get(tri[0] as usize).copied().unwrap_or(0);
            let shade =
                0.92 + 0.16 * ((face.wrapping_mul(2_654_435_761) >> 7) % 101) as f32 / 100.0;
            let c = label_colour(label).map(|c| (c as f32 * shade).clamp(0.0, 255.0) as u8);
            *px = image::Rgb(c);
        }
    }
    img
}
