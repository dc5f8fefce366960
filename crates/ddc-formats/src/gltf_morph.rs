//! A character's learned per-frame deformation as one glTF 2.0 binary: the mesh at the first
//! frame, one morph target per frame (its displacement from the first frame) and a
//! step-interpolated `weights` track that switches on target k at time k / fps, with the
//! texture embedded. [`read_morph_glb`] reads such a file back (ddc's own reader of it).
//!
//! glTF wants uvs per vertex; ddc keeps them per face corner, so vertices are split by
//! (position, uv) pair: [`corner_vertices`] gives that split (glTF vertex → ddc vertex).

use ddc_core::{ErrorKind, InputError, Location, Mesh};
use glam::Vec3;
use std::path::Path;

/// The glTF vertices of `mesh`: `(ddc vertex, uv index)` per glTF vertex (uv `u32::MAX` when
/// the mesh has no uvs), and the triangles over them `[F]`.
pub fn corner_vertices(mesh: &Mesh) -> (Vec<(u32, u32)>, Vec<[u32; 3]>) {
    let uvs = mesh.has_uvs();
    let mut index = std::collections::HashMap::new();
    let mut verts = Vec::new();
    let faces = mesh
        .faces
        .iter()
        .enumerate()
        .map(|(f, tri)| {
            let mut out = [0u32; 3];
            for c in 0..3 {
                let key = (tri[c], if uvs { mesh.face_uvs[f][c] } else { u32::MAX });
                out[c] = *index.entry(key).or_insert_with(|| {
                    verts.push(key);
                    (verts.len() - 1) as u32
                });
            }
            out
        })
        .collect();
    (verts, faces)
}

fn err(path: &Path, field: &str, msg: impl Into<String>) -> InputError {
    InputError::new(ErrorKind::InvalidValue, path, Location::File, field, msg)
}

struct Bin {
    data: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
}

impl Bin {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let mut v = serde_json::json!({
            "buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()
        });
        if let Some(t) = target {
            v["target"] = t.into();
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn floats(
        &mut self,
        values: &[f32],
        kind: &str,
        comps: usize,
        target: Option<u32>,
        bounds: bool,
    ) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let mut a = serde_json::json!({
            "bufferView": view, "componentType": 5126, "count": values.len() / comps, "type": kind
        });
        if bounds {
            let mut lo = vec![f32::INFINITY; comps];
            let mut hi = vec![f32::NEG_INFINITY; comps];
            for chunk in values.chunks(comps) {
                for c in 0..comps {
                    lo[c] = lo[c].min(chunk[c]);
                    hi[c] = hi[c].max(chunk[c]);
                }
            }
            a["min"] = lo.into();
            a["max"] = hi.into();
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }
}

/// Writes `frames: [F][N]` (positions of `mesh`'s vertices per frame, metres) as one GLB at
/// `path`, atomically; `texture_png` is embedded as the base colour. Errors name the field.
pub fn write_morph_glb(
    path: &Path,
    mesh: &Mesh,
    texture_png: Option<&[u8]>,
    frames: &[Vec<Vec3>],
    fps: f32,
) -> Result<(), InputError> {
    let n = mesh.positions.len();
    if frames.is_empty() {
        return Err(err(path, "frames", "no frames to export"));
    }
    if let Some(i) = frames.iter().position(|f| f.len() != n) {
        return Err(err(
            path,
            "frames",
            format!("frame {i} has {} positions, the mesh {n}", frames[i].len()),
        ));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(err(
            path,
            "fps",
            format!("{fps} is not a positive frame rate"),
        ));
    }
    let (verts, faces) = corner_vertices(mesh);
    let mut bin = Bin {
        data: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let base: Vec<f32> = verts
        .iter()
        .flat_map(|&(v, _)| frames[0][v as usize].to_array())
        .collect();
    let pos = bin.floats(&base, "VEC3", 3, Some(34962), true);
    let normals = mesh.vertex_normals(&frames[0]);
    let nrm: Vec<f32> = verts
        .iter()
        .flat_map(|&(v, _)| {
            normals
                .get(v as usize)
                .copied()
                .unwrap_or(Vec3::Y)
                .normalize_or(Vec3::Y)
                .to_array()
        })
        .collect();
    let nrm = bin.floats(&nrm, "VEC3", 3, Some(34962), false);
    let mut attributes = serde_json::json!({ "POSITION": pos, "NORMAL": nrm });
    if mesh.has_uvs() {
        let uv: Vec<f32> = verts
            .iter()
            .flat_map(|&(_, u)| {
                let t = mesh.uvs[u as usize];
                [t.x, 1.0 - t.y]
            })
            .collect();
        attributes["TEXCOORD_0"] = bin.floats(&uv, "VEC2", 2, Some(34962), false).into();
    }
    let idx: Vec<u8> = faces
        .iter()
        .flatten()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let iv = bin.view(&idx, Some(34963));
    bin.accessors.push(serde_json::json!({
        "bufferView": iv, "componentType": 5125, "count": faces.len() * 3, "type": "SCALAR"
    }));
    let indices = bin.accessors.len() - 1;
    let mut targets = Vec::with_capacity(frames.len());
    for f in frames {
        let d: Vec<f32> = verts
            .iter()
            .flat_map(|&(v, _)| (f[v as usize] - frames[0][v as usize]).to_array())
            .collect();
        targets
            .push(serde_json::json!({ "POSITION": bin.floats(&d, "VEC3", 3, Some(34962), true) }));
    }
    let k = frames.len();
    let times: Vec<f32> = (0..k).map(|i| i as f32 / fps).collect();
    let input = bin.floats(&times, "SCALAR", 1, None, true);
    let mut weights = vec![0.0f32; k * k];
    for i in 0..k {
        weights[i * k + i] = 1.0;
    }
    let output = bin.floats(&weights, "SCALAR", 1, None, false);
    let mut primitive = serde_json::json!({
        "attributes": attributes, "indices": indices, "targets": targets, "mode": 4
    });
    let mut doc = serde_json::json!({
        "asset": { "version": "2.0", "generator": "ddc export" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": "character" }],
        "animations": [{
            "name": "motion",
            "samplers": [{ "input": input, "output": output, "interpolation": "STEP" }],
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }]
        }],
    });
    if let Some(png) = texture_png {
        let view = bin.view(png, None);
        doc["images"] = serde_json::json!([{ "bufferView": view, "mimeType": "image/png" }]);
        doc["samplers"] = serde_json::json!([{ "magFilter": 9729, "minFilter": 9729 }]);
        doc["textures"] = serde_json::json!([{ "source": 0, "sampler": 0 }]);
        doc["materials"] = serde_json::json!([{
            "name": "static texture",
            "pbrMetallicRoughness": {
                "baseColorTexture": { "index": 0 }, "metallicFactor": 0.0, "roughnessFactor": 1.0
            }
        }]);
        primitive["material"] = 0.into();
    }
    let mut mesh_weights = vec![0.0f32; k];
    mesh_weights[0] = 1.0;
    doc["meshes"] = serde_json::json!([{
        "name": "character", "primitives": [primitive], "weights": mesh_weights
    }]);
    while !bin.data.len().is_multiple_of(4) {
        bin.data.push(0);
    }
    doc["buffers"] = serde_json::json!([{ "byteLength": bin.data.len() }]);
    doc["bufferViews"] = bin.views.into();
    doc["accessors"] = bin.accessors.into();
    let mut json = serde_json::to_vec(&doc).map_err(|e| err(path, "JSON", e.to_string()))?;
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.data.len();
    let total =
        u32::try_from(total).map_err(|_| err(path, "size", "over 4 GiB: export fewer frames"))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.data.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin.data);
    ddc_core::atomic::write_atomic_bytes(path, &out)
}

/// A morph-target clip read back: positions per glTF vertex per keyframe `[K][V]` and the
/// keyframe times (seconds).
#[derive(Debug, Clone)]
pub struct MorphClip {
    /// Positions `[K][V]`: base + Σ weight · target at each keyframe.
    pub frames: Vec<Vec<Vec3>>,
    /// Keyframe times `[K]`.
    pub times: Vec<f32>,
}

/// Reads the first mesh's morph targets and the first `weights` animation of a glTF file,
/// through the same bounded loader and accessor decoder as every glTF read
/// ([`crate::gltf_import`]): file, buffer and decoded sizes are capped before anything is
/// allocated, and the keyframes' positions (keyframes × vertices × 3 values) are charged
/// against the same cap ([`crate::gltf_import::MAX_DECODED_VALUES`]).
pub fn read_morph_glb(path: &Path) -> Result<MorphClip, InputError> {
    use crate::gltf_import::access::decode;
    use crate::gltf_import::MAX_DECODED_VALUES;
    use gltf::accessor::{DataType, Dimensions};
    let loaded = crate::gltf_import::load::load(path)?;
    let doc = &loaded.doc;
    let prim = doc
        .meshes()
        .next()
        .ok_or_else(|| err(path, "meshes", "no mesh"))?
        .primitives()
        .next()
        .ok_or_else(|| err(path, "primitives", "no primitive"))?;
    let vec3s = |acc: &gltf::Accessor, field: &str| -> Result<Vec<Vec3>, InputError> {
        let d = decode(
            path,
            &loaded,
            acc,
            &[DataType::F32],
            Dimensions::Vec3,
            field,
        )?;
        Ok((0..d.count())
            .map(|i| {
                let v = d.get(i);
                Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
            })
            .collect())
    };
    let position = prim
        .get(&gltf::Semantic::Positions)
        .ok_or_else(|| err(path, "POSITION", "no positions"))?;
    let base = vec3s(&position, "POSITION")?;
    let targets = prim
        .morph_targets()
        .enumerate()
        .map(|(j, t)| {
            let field = format!("targets[{j}].POSITION");
            let acc = t
                .positions()
                .ok_or_else(|| err(path, &field, "no positions"))?;
            let target = vec3s(&acc, &field)?;
            if target.len() != base.len() {
                let msg = format!("{} positions, the mesh has {}", target.len(), base.len());
                return Err(err(path, &field, msg));
            }
            Ok(target)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let anim = doc
        .animations()
        .next()
        .ok_or_else(|| err(path, "animations", "no animation"))?;
    let channel = anim
        .channels()
        .find(|c| c.target().property() == gltf::animation::Property::MorphTargetWeights)
        .ok_or_else(|| err(path, "animations", "no weights channel"))?;
    let scalars = |acc: &gltf::Accessor, field: &str| -> Result<Vec<f32>, InputError> {
        let d = decode(
            path,
            &loaded,
            acc,
            &[DataType::F32],
            Dimensions::Scalar,
            field,
        )?;
        Ok((0..d.count()).map(|i| d.get(i)[0] as f32).collect())
    };
    let sampler = channel.sampler();
    let times = scalars(&sampler.input(), "animation input")?;
    let weights = scalars(&sampler.output(), "animation output")?;
    let t = targets.len();
    if weights.len() != times.len() * t {
        return Err(err(
            path,
            "animation output",
            format!(
                "{} weights for {} times × {t} targets",
                weights.len(),
                times.len()
            ),
        ));
    }
    loaded
        .charge(times.len().saturating_mul(base.len()).saturating_mul(3))
        .map_err(|total| {
            let msg = format!(
                "{} keyframes of {} vertices bring the values of this file to {total}, more \
                 than the {MAX_DECODED_VALUES} accepted",
                times.len(),
                base.len()
            );
            InputError::new(ErrorKind::TooLarge, path, Location::File, "animation", msg)
        })?;
    let frames = (0..times.len())
        .map(|k| {
            let mut p = base.clone();
            for (j, target) in targets.iter().enumerate() {
                let w = weights[k * t + j];
                if w != 0.0 {
                    for (q, d) in p.iter_mut().zip(target) {
                        *q += w * *d;
                    }
                }
            }
            p
        })
        .collect();
    Ok(MorphClip { frames, times })
}
