//! The character section of a bundle: the parts [`Character::new`] assembles a character from
//! (template, skeleton, skin, rest pose, the embedded graph as trained, segmentation, static
//! texture) and the per-vertex rigidity it was trained with, so that reading rebuilds the same
//! character (bind transforms, normalised skin weights and node skins are derived again by
//! the same code).

use ddc_character::{Adjacency, Character, CharacterParts, EmbeddedGraph, VertexWeights};
use ddc_core::camera::MAX_IMAGE_SIDE;
use ddc_core::{Mesh, Skin};
use glam::{Mat4, Vec2, Vec3};

use super::json::{CharacterJson, SkeletonJson};
use super::tensors::{Any, Is, Reader, Writer};
use super::BundleError;

/// Largest decoded texture, bytes of RGB (the glTF reader's bound on decoded pixels).
const MAX_TEXTURE_BYTES: u64 = 256 << 20;

fn flat3(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

fn flat_faces(f: &[[u32; 3]]) -> Vec<u32> {
    f.iter().flatten().copied().collect()
}

/// Row-major values of 4×4 matrices `[B, 4, 4]`.
fn flat_mat4(m: &[Mat4]) -> Vec<f32> {
    m.iter()
        .flat_map(|m| m.transpose().to_cols_array())
        .collect()
}

fn vec3s(v: &[f32]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

fn faces(v: &[u32]) -> Vec<[u32; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// 4×4 matrices from row-major values.
pub(super) fn mat4s(v: &[f32]) -> Vec<Mat4> {
    v.chunks_exact(16)
        .map(|c| {
            let mut a = [0.0f32; 16];
            a.copy_from_slice(c);
            Mat4::from_cols_array(&a).transpose()
        })
        .collect()
}

/// Writes the character's tensors and its `character` metadata.
pub(super) fn write(w: &mut Writer, c: &Character) -> Result<(), BundleError> {
    let (n, m) = (c.vertex_count(), &c.mesh);
    let f = m.face_count();
    w.f32("mesh.positions", vec![n, 3], &flat3(&m.positions));
    w.u32("mesh.faces", vec![f, 3], &flat_faces(&m.faces));
    if !m.normals.is_empty() {
        w.f32("mesh.normals", vec![m.normals.len(), 3], &flat3(&m.normals));
    }
    if !m.colors.is_empty() {
        w.f32("mesh.colors", vec![m.colors.len(), 3], &flat3(&m.colors));
    }
    if !m.uvs.is_empty() || !m.face_uvs.is_empty() {
        let uvs: Vec<f32> = m.uvs.iter().flat_map(|u| u.to_array()).collect();
        w.f32("mesh.uvs", vec![m.uvs.len(), 2], &uvs);
        w.u32(
            "mesh.face_uvs",
            vec![m.face_uvs.len(), 3],
            &flat_faces(&m.face_uvs),
        );
    }
    let skin = &c.skin;
    let mut offsets = Vec::with_capacity(skin.influences.len() + 1);
    offsets.push(0u32);
    let (mut bones, mut weights) = (Vec::new(), Vec::new());
    for row in &skin.influences {
        for &(b, wt) in row {
            bones.push(b);
            weights.push(wt);
        }
        offsets.push(
            u32::try_from(bones.len()).map_err(|_| BundleError::Invalid {
                what: "skin".into(),
                message: "more than 2³² influences".into(),
            })?,
        );
    }
    w.u32("skin.offsets", vec![offsets.len()], &offsets);
    w.u16("skin.bones", vec![bones.len()], &bones);
    w.f32("skin.weights", vec![weights.len()], &weights);
    if !skin.inverse_bind.is_empty() {
        let b = skin.inverse_bind.len();
        w.f32(
            "skin.inverse_bind",
            vec![b, 4, 4],
            &flat_mat4(&skin.inverse_bind),
        );
    }
    w.f32("rest_pose", vec![c.rest_pose.len()], &c.rest_pose);
    let g = &c.graph;
    let k = g.node_count();
    w.f32("graph.positions", vec![k, 3], &flat3(&g.positions));
    w.u32("graph.node_vertex", vec![k], &g.node_vertex);
    let edges: Vec<u32> = g.edges.iter().flat_map(|&(a, b)| [a, b]).collect();
    w.u32("graph.edges", vec![g.edges.len(), 2], &edges);
    let a = &g.neighbors;
    w.u32("graph.neighbor_offsets", vec![a.offsets.len()], &a.offsets);
    w.u32("graph.neighbor_indices", vec![a.indices.len()], &a.indices);
    w.f32("graph.radius", vec![k], &g.radius);
    let vw = &g.weights;
    w.u32("graph.weight_offsets", vec![vw.offsets.len()], &vw.offsets);
    w.u32("graph.weight_nodes", vec![vw.nodes.len()], &vw.nodes);
    w.f32("graph.weights", vec![vw.weights.len()], &vw.weights);
    if let Some(s) = &c.segmentation {
        w.u8("segmentation", s);
    }
    w.f32("rigidity", vec![c.rigidity.len()], &c.rigidity);
    if let Some(t) = &c.texture {
        w.u8("texture.png", &encode_png(t)?);
    }
    w.json(
        "character",
        &CharacterJson {
            skeleton: SkeletonJson::of(&c.skeleton),
            skin_bones: skin.bones.clone(),
            skin_bone_joints: skin.bone_joints.clone(),
        },
    )
}

/// PNG bytes of the texture (lossless: decoding gives the same pixels).
fn encode_png(t: &image::RgbImage) -> Result<Vec<u8>, BundleError> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    t.write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|e| BundleError::Invalid {
            what: "texture".into(),
            message: e.to_string(),
        })?;
    Ok(bytes.into_inner())
}

/// The 8-bit RGB texture of PNG bytes, the decoder bounded.
fn decode_png(r: &Reader<'_>, png: &[u8]) -> Result<image::RgbImage, BundleError> {
    let name = "texture.png";
    let mut reader =
        image::ImageReader::with_format(std::io::Cursor::new(png), image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_TEXTURE_BYTES);
    reader.limits(limits);
    match reader.decode() {
        Ok(image::DynamicImage::ImageRgb8(t)) => Ok(t),
        Ok(other) => Err(r.error(name, format!("expected 8-bit RGB, got {:?}", other.color()))),
        Err(e) => Err(r.error(name, e.to_string())),
    }
}

/// Checks that CSR `offsets` start at 0, never decrease and end at `nnz`.
fn check_csr(r: &Reader<'_>, name: &str, offsets: &[u32], nnz: usize) -> Result<(), BundleError> {
    if offsets.first() != Some(&0) {
        return Err(r.error(name, "the first row must start at 0"));
    }
    if let Some(i) = offsets.windows(2).position(|w| w[1] < w[0]) {
        return Err(r.error(name, format!("row {} starts before row {i}", i + 1)));
    }
    if offsets.last().map(|&o| o as usize) != Some(nnz) {
        return Err(r.error(
            name,
            format!(
                "the last offset must be the {nnz} entries, got {:?}",
                offsets.last()
            ),
        ));
    }
    Ok(())
}

/// Checks that every index of `values` is below `bound`.
fn check_indices(
    r: &Reader<'_>,
    name: &str,
    values: &[u32],
    bound: usize,
) -> Result<(), BundleError> {
    match values.iter().position(|&v| v as usize >= bound) {
        Some(i) => Err(r.error(
            name,
            format!("entry {i} is {}, not below {bound}", values[i]),
        )),
        None => Ok(()),
    }
}

/// The template mesh `[N]`.
fn read_mesh(r: &Reader<'_>) -> Result<Mesh, BundleError> {
    let (_, positions) = r.f32("mesh.positions", &[Any, Is(3)])?;
    let n = positions.len() / 3;
    let (_, face_values) = r.u32("mesh.faces", &[Any, Is(3)])?;
    check_indices(r, "mesh.faces", &face_values, n)?;
    let f = face_values.len() / 3;
    let normals = r.f32_opt("mesh.normals", &[Is(n), Is(3)])?;
    let colors = r.f32_opt("mesh.colors", &[Is(n), Is(3)])?;
    let uvs = r.f32_opt("mesh.uvs", &[Any, Is(2)])?;
    let face_uvs = r.u32_opt("mesh.face_uvs", &[Is(f), Is(3)])?;
    let (uvs, face_uvs) = match (uvs, face_uvs) {
        (None, None) => (Vec::new(), Vec::new()),
        (Some((_, u)), Some((_, fu))) => {
            check_indices(r, "mesh.face_uvs", &fu, u.len() / 2)?;
            let uvs = u.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect();
            (uvs, faces(&fu))
        }
        (Some(_), None) => return Err(r.error("mesh.face_uvs", "missing (mesh.uvs is there)")),
        (None, Some(_)) => return Err(r.error("mesh.uvs", "missing (mesh.face_uvs is there)")),
    };
    Ok(Mesh {
        positions: vec3s(&positions),
        faces: faces(&face_values),
        normals: normals.map(|(_, v)| vec3s(&v)).unwrap_or_default(),
        colors: colors.map(|(_, v)| vec3s(&v)).unwrap_or_default(),
        uvs,
        face_uvs,
        texture_path: None,
    })
}

/// The skin over `n` vertices with `meta`'s bone names.
fn read_skin(r: &Reader<'_>, meta: &CharacterJson, n: usize) -> Result<Skin, BundleError> {
    let (_, offsets) = r.u32("skin.offsets", &[Is(n + 1)])?;
    let (_, bones) = r.u16("skin.bones", &[Any])?;
    let (_, weights) = r.f32("skin.weights", &[Is(bones.len())])?;
    check_csr(r, "skin.offsets", &offsets, bones.len())?;
    let b = meta.skin_bones.len();
    if let Some(i) = bones.iter().position(|&x| usize::from(x) >= b) {
        return Err(r.error(
            "skin.bones",
            format!("entry {i} is bone {}, the skin names {b}", bones[i]),
        ));
    }
    let influences = offsets
        .windows(2)
        .map(|w| {
            let (a, e) = (w[0] as usize, w[1] as usize);
            bones[a..e]
                .iter()
                .copied()
                .zip(weights[a..e].iter().copied())
                .collect()
        })
        .collect();
    let inverse_bind = r
        .f32_opt("skin.inverse_bind", &[Is(b), Is(4), Is(4)])?
        .map(|(_, v)| mat4s(&v))
        .unwrap_or_default();
    Ok(Skin {
        bones: meta.skin_bones.clone(),
        bone_joints: meta.skin_bone_joints.clone(),
        influences,
        inverse_bind,
    })
}

/// The embedded graph over `n` vertices (its invariants are checked by [`Character::new`]).
fn read_graph(r: &Reader<'_>, n: usize) -> Result<EmbeddedGraph, BundleError> {
    let (_, positions) = r.f32("graph.positions", &[Any, Is(3)])?;
    let k = positions.len() / 3;
    let (_, node_vertex) = r.u32("graph.node_vertex", &[Is(k)])?;
    let (_, edges) = r.u32("graph.edges", &[Any, Is(2)])?;
    let (_, offsets) = r.u32("graph.neighbor_offsets", &[Is(k + 1)])?;
    let (_, indices) = r.u32("graph.neighbor_indices", &[Any])?;
    let (_, radius) = r.f32("graph.radius", &[Is(k)])?;
    let (_, w_offsets) = r.u32("graph.weight_offsets", &[Is(n + 1)])?;
    let (_, w_nodes) = r.u32("graph.weight_nodes", &[Any])?;
    let (_, weights) = r.f32("graph.weights", &[Is(w_nodes.len())])?;
    check_csr(r, "graph.neighbor_offsets", &offsets, indices.len())?;
    check_indices(r, "graph.neighbor_indices", &indices, k)?;
    check_csr(r, "graph.weight_offsets", &w_offsets, w_nodes.len())?;
    check_indices(r, "graph.weight_nodes", &w_nodes, k)?;
    check_indices(r, "graph.node_vertex", &node_vertex, n)?;
    check_indices(r, "graph.edges", &edges, k)?;
    Ok(EmbeddedGraph {
        positions: vec3s(&positions),
        node_vertex,
        edges: edges.chunks_exact(2).map(|e| (e[0], e[1])).collect(),
        neighbors: Adjacency { offsets, indices },
        radius,
        weights: VertexWeights {
            offsets: w_offsets,
            nodes: w_nodes,
            weights,
        },
    })
}

/// The character of the bundle.
pub(super) fn read(r: &Reader<'_>) -> Result<Character, BundleError> {
    let meta: CharacterJson = r.json("character")?;
    let mesh = read_mesh(r)?;
    let n = mesh.vertex_count();
    let skin = read_skin(r, &meta, n)?;
    let graph = read_graph(r, n)?;
    let skeleton = meta.skeleton.skeleton();
    let d = skeleton.dofs.len();
    let (_, rest_pose) = r.f32("rest_pose", &[Is(d)])?;
    let segmentation = r.u8_opt("segmentation")?;
    if let Some(s) = &segmentation {
        if s.len() != n {
            return Err(r.error(
                "segmentation",
                format!("expected shape [{n}], got [{}]", s.len()),
            ));
        }
    }
    let (_, rigidity) = r.f32("rigidity", &[Is(n)])?;
    let texture = match r.u8_opt("texture.png")? {
        Some(png) => Some(decode_png(r, &png)?),
        None => None,
    };
    let mut character = Character::new(CharacterParts {
        mesh,
        skeleton,
        skin,
        rest_pose,
        graph: Some(graph),
        segmentation,
        texture,
        ..CharacterParts::default()
    })
    .map_err(|source| BundleError::Character {
        path: r.path().to_path_buf(),
        source: Box::new(source),
    })?;
    character.rigidity = rigidity;
    Ok(character)
}
