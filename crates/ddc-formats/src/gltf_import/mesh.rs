//! The skinned mesh: primitives merged, seams welded, skinned to the rest pose.

use super::access::{acc_err, decode, Decoded, FLOAT_OR_NORM};
use super::load::Loaded;
use ddc_core::{ErrorKind, InputError, Location, Mesh};
use glam::{DMat3, DMat4, DVec3, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};
use std::collections::HashMap;
use std::path::Path;

/// Most influences kept per vertex (the Skin type's documented bound).
const MAX_INFLUENCES: usize = 6;

/// The merged mesh and its per-vertex influences over the skin's joints.
pub(crate) struct SkinnedMesh {
    pub mesh: Mesh,
    pub influences: Vec<Vec<(u16, f32)>>,
    /// Vertices before welding (sum over primitives).
    pub source_vertices: usize,
    /// glTF image index of the base-colour texture of the first textured primitive.
    pub texture_image: Option<usize>,
}

struct Primitive {
    positions: Decoded,
    normals: Option<Decoded>,
    uvs: Option<Decoded>,
    /// COLOR_0 (RGB or RGBA, linear).
    colors: Option<Decoded>,
    /// Per vertex `(joint, weight)` pairs, sorted by weight, normalised.
    influences: Vec<Vec<(u16, f32)>>,
    triangles: Vec<[usize; 3]>,
}

fn optional(
    file: &Path,
    buffers: &Loaded,
    prim: &gltf::Primitive,
    sem: Semantic,
    types: &[DataType],
    dims: Dimensions,
    n: usize,
) -> Result<Option<Decoded>, InputError> {
    let Some(acc) = prim.get(&sem) else {
        return Ok(None);
    };
    let field = sem.to_string();
    let d = decode(file, buffers, &acc, types, dims, &field)?;
    if d.count() != n {
        return Err(acc_err(
            ErrorKind::CountMismatch,
            file,
            acc.index(),
            &field,
            format!("{} elements, POSITION has {n}", d.count()),
        ));
    }
    Ok(Some(d))
}

fn read_influences(
    file: &Path,
    buffers: &Loaded,
    prim: &gltf::Primitive,
    n: usize,
    joint_count: usize,
) -> Result<Vec<Vec<(u16, f32)>>, InputError> {
    let mut pairs: Vec<Vec<(u16, f64)>> = vec![Vec::new(); n];
    let mut weights_acc = 0;
    for set in 0..2 {
        let (ja, wa) = (
            prim.get(&Semantic::Joints(set)),
            prim.get(&Semantic::Weights(set)),
        );
        let (ja, wa) = match (ja, wa) {
            (None, None) if set > 0 => break,
            (None, None) => {
                return Err(InputError::new(
                    ErrorKind::InvalidValue,
                    file,
                    Location::File,
                    "JOINTS_0",
                    "a primitive of the skinned mesh has no JOINTS_0/WEIGHTS_0",
                ))
            }
            (Some(j), None) => {
                return Err(acc_err(
                    ErrorKind::InvalidValue,
                    file,
                    j.index(),
                    &format!("WEIGHTS_{set}"),
                    format!("JOINTS_{set} without WEIGHTS_{set}"),
                ))
            }
            (None, Some(w)) => {
                return Err(acc_err(
                    ErrorKind::InvalidValue,
                    file,
                    w.index(),
                    &format!("JOINTS_{set}"),
                    format!("WEIGHTS_{set} without JOINTS_{set}"),
                ))
            }
            (Some(j), Some(w)) => (j, w),
        };
        let joints = optional(
            file,
            buffers,
            prim,
            Semantic::Joints(set),
            &[DataType::U8, DataType::U16],
            Dimensions::Vec4,
            n,
        )?
        .unwrap_or(Decoded {
            comps: 4,
            values: Vec::new(),
        });
        let weights = optional(
            file,
            buffers,
            prim,
            Semantic::Weights(set),
            FLOAT_OR_NORM,
            Dimensions::Vec4,
            n,
        )?
        .unwrap_or(Decoded {
            comps: 4,
            values: Vec::new(),
        });
        weights_acc = wa.index();
        for (v, p) in pairs.iter_mut().enumerate() {
            for c in 0..4 {
                let (j, w) = (joints.get(v)[c], weights.get(v)[c]);
                if w < 0.0 {
                    return Err(acc_err(
                        ErrorKind::InvalidValue,
                        file,
                        wa.index(),
                        "weights",
                        format!("vertex {v} has weight {w}"),
                    ));
                }
                if j as usize >= joint_count {
                    return Err(acc_err(
                        ErrorKind::IndexOutOfRange,
                        file,
                        ja.index(),
                        "joints",
                        format!("vertex {v} names joint {j}, the skin has {joint_count}"),
                    ));
                }
                if w > 0.0 {
                    match p.iter_mut().find(|(pj, _)| *pj == j as u16) {
                        Some(e) => e.1 += w,
                        None => p.push((j as u16, w)),
                    }
                }
            }
        }
    }
    pairs
        .into_iter()
        .enumerate()
        .map(|(v, mut p)| {
            // Largest weight first: it is the sign reference for dual-quaternion blending.
            p.sort_by(|a, b| b.1.total_cmp(&a.1));
            p.truncate(MAX_INFLUENCES);
            let sum: f64 = p.iter().map(|x| x.1).sum();
            if sum <= 0.0 {
                return Err(acc_err(
                    ErrorKind::InvalidValue,
                    file,
                    weights_acc,
                    "weights",
                    format!("vertex {v} has all weights zero"),
                ));
            }
            Ok(p.into_iter().map(|(j, w)| (j, (w / sum) as f32)).collect())
        })
        .collect()
}

fn read_primitive(
    file: &Path,
    buffers: &Loaded,
    prim: &gltf::Primitive,
    joint_count: usize,
) -> Result<Primitive, InputError> {
    if prim.mode() != Mode::Triangles {
        return Err(InputError::new(
            ErrorKind::Unsupported,
            file,
            Location::File,
            "primitive mode",
            format!("{:?} (only triangles)", prim.mode()),
        ));
    }
    let Some(pa) = prim.get(&Semantic::Positions) else {
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            file,
            Location::File,
            "POSITION",
            "primitive without POSITION",
        ));
    };
    let positions = decode(
        file,
        buffers,
        &pa,
        &[DataType::F32],
        Dimensions::Vec3,
        "POSITION",
    )?;
    let n = positions.count();
    let normals = optional(
        file,
        buffers,
        prim,
        Semantic::Normals,
        &[DataType::F32],
        Dimensions::Vec3,
        n,
    )?;
    let uvs = optional(
        file,
        buffers,
        prim,
        Semantic::TexCoords(0),
        FLOAT_OR_NORM,
        Dimensions::Vec2,
        n,
    )?;
    let color_dims = match prim.get(&Semantic::Colors(0)).map(|a| a.dimensions()) {
        Some(Dimensions::Vec4) => Dimensions::Vec4,
        _ => Dimensions::Vec3,
    };
    let colors = optional(
        file,
        buffers,
        prim,
        Semantic::Colors(0),
        FLOAT_OR_NORM,
        color_dims,
        n,
    )?;
    let influences = read_influences(file, buffers, prim, n, joint_count)?;
    let (index_acc, indices): (usize, Vec<usize>) = match prim.indices() {
        Some(ia) => {
            let d = decode(
                file,
                buffers,
                &ia,
                &[DataType::U8, DataType::U16, DataType::U32],
                Dimensions::Scalar,
                "indices",
            )?;
            if let Some((k, &i)) = d.values.iter().enumerate().find(|(_, &i)| i as usize >= n) {
                return Err(acc_err(
                    ErrorKind::IndexOutOfRange,
                    file,
                    ia.index(),
                    "indices",
                    format!("index {k} is {i}, {n} vertices"),
                ));
            }
            (ia.index(), d.values.iter().map(|&i| i as usize).collect())
        }
        None => (pa.index(), (0..n).collect()),
    };
    if indices.len() % 3 != 0 {
        return Err(acc_err(
            ErrorKind::CountMismatch,
            file,
            index_acc,
            "indices",
            format!("{} indices is not a multiple of 3", indices.len()),
        ));
    }
    let triangles = indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Ok(Primitive {
        positions,
        normals,
        uvs,
        colors,
        influences,
        triangles,
    })
}

/// Bit pattern of a position, with -0.0 folded onto 0.0, for exact welding.
fn weld_key(p: &[f64]) -> [u64; 3] {
    std::array::from_fn(|c| if p[c] == 0.0 { 0 } else { p[c].to_bits() })
}

/// Reads all primitives of `mesh`, welds vertices with identical bind-space positions (keeping
/// the first duplicate's influences, averaging normals, keeping uvs per face corner), and
/// skins them with `skin_mats[j] = G_j · IBM_j` at the rest pose.
pub(crate) fn read_mesh(
    file: &Path,
    buffers: &Loaded,
    mesh: &gltf::Mesh,
    skin_mats: &[DMat4],
) -> Result<SkinnedMesh, InputError> {
    let prims: Vec<Primitive> = mesh
        .primitives()
        .map(|p| read_primitive(file, buffers, &p, skin_mats.len()))
        .collect::<Result<_, _>>()?;
    let texture_image = mesh.primitives().find_map(|p| {
        p.material()
            .pbr_metallic_roughness()
            .base_color_texture()
            .map(|t| t.texture().source().index())
    });
    let any_uvs = prims.iter().any(|p| p.uvs.is_some());
    let all_normals = prims.iter().all(|p| p.normals.is_some());
    let any_colors = prims.iter().any(|p| p.colors.is_some());
    let mut colors = Vec::new();
    let (mut bind_pos, mut bind_nrm, mut infl) = (Vec::new(), Vec::new(), Vec::new());
    let (mut faces, mut face_uvs, mut uvs) = (Vec::new(), Vec::new(), Vec::new());
    let mut weld: HashMap<[u64; 3], u32> = HashMap::new();
    let mut source = 0usize;
    for p in &prims {
        let n = p.positions.count();
        let mut map = Vec::with_capacity(n);
        for v in 0..n {
            let pos = p.positions.get(v);
            let nrm = p
                .normals
                .as_ref()
                .map_or(DVec3::ZERO, |d| DVec3::from_slice(d.get(v)));
            let id = *weld.entry(weld_key(pos)).or_insert_with(|| {
                bind_pos.push(DVec3::from_slice(pos));
                bind_nrm.push(DVec3::ZERO);
                infl.push(p.influences[v].clone());
                if any_colors {
                    // Primitives without COLOR_0 are white, as the glTF default material is.
                    let c = p.colors.as_ref().map_or(Vec3::ONE, |d| {
                        Vec3::new(d.get(v)[0] as f32, d.get(v)[1] as f32, d.get(v)[2] as f32)
                    });
                    colors.push(c);
                }
                bind_pos.len() as u32 - 1
            });
            bind_nrm[id as usize] += nrm;
            map.push(id);
            if any_uvs {
                // glTF puts uv (0,0) at the top-left of the image; Mesh at the bottom-left.
                let uv = p.uvs.as_ref().map_or(Vec2::ZERO, |d| {
                    Vec2::new(d.get(v)[0] as f32, 1.0 - d.get(v)[1] as f32)
                });
                uvs.push(uv);
            }
        }
        for t in &p.triangles {
            let f = t.map(|i| map[i]);
            // Seam welding can collapse a sliver triangle; drop it.
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                continue;
            }
            faces.push(f);
            if any_uvs {
                face_uvs.push(t.map(|i| (source + i) as u32));
            }
        }
        source += n;
    }
    let mut positions = Vec::with_capacity(bind_pos.len());
    let mut normals = Vec::with_capacity(bind_pos.len());
    for (v, pairs) in infl.iter().enumerate() {
        let m: DMat4 = pairs
            .iter()
            .map(|&(j, w)| skin_mats[j as usize] * w as f64)
            .fold(DMat4::ZERO, |a, b| a + b);
        positions.push(m.transform_point3(bind_pos[v]).as_vec3());
        let lin = DMat3::from_mat4(m);
        let nt = if lin.determinant().abs() > 1e-300 {
            lin.inverse().transpose()
        } else {
            lin
        };
        normals.push((nt * bind_nrm[v]).normalize_or_zero().as_vec3());
    }
    let mut mesh = Mesh {
        positions,
        faces,
        normals,
        uvs,
        face_uvs,
        colors,
        ..Mesh::default()
    };
    if !all_normals {
        mesh.normals = mesh.vertex_normals(&mesh.positions);
    }
    Ok(SkinnedMesh {
        mesh,
        influences: infl,
        source_vertices: source,
        texture_image,
    })
}
