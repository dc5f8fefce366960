//! `ddc inspect PATH [--json]`: one summary for every supported file kind.

use super::motion_arg::extension;
use crate::report;
use anyhow::{bail, Result};
use ddc_character::kinematics::{global_transforms, joint_positions};
use ddc_core::{Aabb, Skeleton};
use ddc_formats::{bvh, gltf_import, obj, ply, skeletool};
use glam::Vec3;
use serde_json::{json, Map, Value};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// A .character, .skeleton, .motion, .skin, .calibration, .graph, segmentation.txt, .obj,
    /// .mtl, .ply, .png, .glb/.gltf or .bvh file.
    path: PathBuf,
    /// Print one JSON object with the keys kind, vertices, faces, joints, dofs, frames, fps,
    /// cameras, bbox_min, bbox_max (null where not applicable).
    #[arg(long)]
    json: bool,
    /// Metres per BVH unit (0.01 for centimetres).
    #[arg(long, default_value_t = bvh::CENTIMETRES, value_parser = super::checks::bvh_scale)]
    bvh_scale: f32,
}

/// The fields of the report; `None` prints as null.
#[derive(Default)]
struct Summary {
    kind: &'static str,
    vertices: Option<usize>,
    faces: Option<usize>,
    joints: Option<usize>,
    dofs: Option<usize>,
    frames: Option<usize>,
    fps: Option<f32>,
    cameras: Option<usize>,
    bbox: Option<Aabb>,
}

impl Summary {
    fn to_map(&self) -> Map<String, Value> {
        let v3 = |v: Vec3| json!([v.x, v.y, v.z]);
        let mut m = Map::new();
        m.insert("kind".into(), json!(self.kind));
        m.insert("vertices".into(), json!(self.vertices));
        m.insert("faces".into(), json!(self.faces));
        m.insert("joints".into(), json!(self.joints));
        m.insert("dofs".into(), json!(self.dofs));
        m.insert("frames".into(), json!(self.frames));
        m.insert("fps".into(), json!(self.fps));
        m.insert("cameras".into(), json!(self.cameras));
        m.insert(
            "bbox_min".into(),
            self.bbox.map_or(Value::Null, |b| v3(b.min)),
        );
        m.insert(
            "bbox_max".into(),
            self.bbox.map_or(Value::Null, |b| v3(b.max)),
        );
        m
    }
}

pub fn run(args: &Args) -> Result<()> {
    let summary = summarise(args)?;
    report::print(&summary.to_map(), args.json);
    Ok(())
}

/// Rest joint positions of a skeleton (all DOFs zero).
fn rest_joints(skeleton: &Skeleton) -> Result<Vec<Vec3>> {
    Ok(joint_positions(&global_transforms(skeleton, &[])?))
}

fn summarise(args: &Args) -> Result<Summary> {
    let path = args.path.as_path();
    let s = match extension(path).as_str() {
        "character" => {
            let c = skeletool::read_character(path)?;
            Summary {
                kind: "character",
                vertices: Some(c.mesh.vertex_count()),
                faces: Some(c.mesh.face_count()),
                joints: Some(c.skeleton.joints.len()),
                dofs: Some(c.skeleton.dofs.len()),
                bbox: c.mesh.bbox(),
                ..Summary::default()
            }
        }
        "skeleton" => {
            let sk = skeletool::read_skeleton(path)?;
            Summary {
                kind: "skeleton",
                joints: Some(sk.joints.len()),
                dofs: Some(sk.dofs.len()),
                bbox: Aabb::of_points(&rest_joints(&sk)?),
                ..Summary::default()
            }
        }
        "motion" => {
            let m = skeletool::read_motion(path)?;
            Summary {
                kind: "motion",
                dofs: Some(m.dof_count()),
                frames: Some(m.frame_count()),
                fps: Some(m.fps),
                ..Summary::default()
            }
        }
        "skin" => {
            let sk = skeletool::read_skin(path)?;
            Summary {
                kind: "skin",
                vertices: Some(sk.influences.len()),
                joints: Some(sk.bones.len()),
                ..Summary::default()
            }
        }
        "calibration" => {
            let cams = skeletool::read_calibration(path)?;
            let centres: Vec<Vec3> = cams.iter().map(|c| c.center()).collect();
            Summary {
                kind: "calibration",
                cameras: Some(cams.len()),
                bbox: Aabb::of_points(&centres),
                ..Summary::default()
            }
        }
        "obj" | "ply" => {
            let mesh = if extension(path) == "obj" {
                obj::read_obj(path)?
            } else {
                ply::read_ply(path)?
            };
            Summary {
                kind: "mesh",
                vertices: Some(mesh.vertex_count()),
                faces: Some(mesh.face_count()),
                bbox: mesh.bbox(),
                ..Summary::default()
            }
        }
        "glb" | "gltf" => {
            let g = gltf_import::import(path)?;
            let first = g.clips.first().map(|(_, m)| m);
            for (name, m) in &g.clips {
                eprintln!("clip {name:?}: {} frames at {} fps", m.frame_count(), m.fps);
            }
            Summary {
                kind: "gltf",
                vertices: Some(g.mesh.vertex_count()),
                faces: Some(g.mesh.face_count()),
                joints: Some(g.skin.bones.len()),
                dofs: Some(g.skeleton.dofs.len()),
                frames: first.map(|m| m.frame_count()),
                fps: first.map(|m| m.fps),
                bbox: g.mesh.bbox(),
                ..Summary::default()
            }
        }
        "graph" => {
            let g = skeletool::read_graph(path)?;
            eprintln!("embedded graph: {} nodes, {} edges", g.positions.len(), g.edges.len());
            Summary {
                kind: "graph",
                vertices: Some(g.positions.len()),
                bbox: Aabb::of_points(&g.positions),
                ..Summary::default()
            }
        }
        "txt" if path.file_name().is_some_and(|n| n == skeletool::SEGMENTATION_FILE) => {
            let labels = skeletool::read_segmentation(path)?;
            let mut hist = std::collections::BTreeMap::new();
            for l in &labels {
                *hist.entry(*l).or_insert(0usize) += 1;
            }
            let parts: Vec<String> = hist.iter().map(|(l, n)| format!("{l}: {n}")).collect();
            eprintln!("labels (label: vertices): {}", parts.join(", "));
            Summary {
                kind: "segmentation",
                vertices: Some(labels.len()),
                ..Summary::default()
            }
        }
        "mtl" => {
            let text = ddc_core::input::read_text_bounded(path, 1 << 20)?;
            for l in text.lines().map(str::trim).filter(|l| l.starts_with("map_")) {
                eprintln!("{l}");
            }
            Summary {
                kind: "material",
                ..Summary::default()
            }
        }
        "png" => {
            let (w, h) = image::image_dimensions(path)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            eprintln!("image: {w}×{h}");
            Summary {
                kind: "image",
                ..Summary::default()
            }
        }
        "bvh" => {
            let clip = bvh::read_bvh(path, args.bvh_scale)?;
            // The bounding box of the joints over the whole clip: what a user checks units by.
            let mut points = Vec::new();
            for frame in &clip.motion.frames {
                let g = global_transforms(&clip.skeleton, frame)?;
                points.extend(clip.joint_of_bvh_node.iter().map(|&j| Vec3::from(g[j].translation)));
            }
            Summary {
                kind: "bvh",
                joints: Some(clip.node_names.len()),
                dofs: Some(clip.skeleton.dofs.len()),
                frames: Some(clip.motion.frame_count()),
                fps: Some(clip.motion.fps),
                bbox: Aabb::of_points(&points),
                ..Summary::default()
            }
        }
        other => bail!(
            "{}: unsupported file kind {other:?} (expected .character, .skeleton, .motion, .skin, .calibration, .graph, segmentation.txt, .obj, .mtl, .ply, .png, .glb, .gltf or .bvh)",
            path.display()
        ),
    };
    Ok(s)
}
