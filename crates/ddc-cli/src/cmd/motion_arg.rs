//! Reading a motion for a character from a `.motion`, a `.bvh` or a glTF clip.

use anyhow::{bail, Context, Result};
use ddc_character::Character;
use ddc_core::{Motion, Skeleton};
use ddc_formats::{bvh, gltf_import, skeletool};
use std::path::Path;

/// Reads `spec`: `FILE.motion`, `FILE.bvh`, or `FILE.glb[#CLIP]` (clip by name or index; the
/// first clip when omitted).
pub fn read_motion(spec: &str, bvh_scale: f32) -> Result<Motion> {
    let (file, clip) = match spec.rsplit_once('#') {
        Some((f, c)) => (f, Some(c)),
        None => (spec, None),
    };
    let path = Path::new(file);
    let ext = extension(path);
    Ok(match ext.as_str() {
        "motion" => skeletool::read_motion(path)?,
        "bvh" => bvh::read_bvh(path, bvh_scale)?.motion,
        "glb" | "gltf" => {
            let g = gltf_import::import(path)?;
            let pick = match clip {
                None => g.clips.first(),
                Some(c) => match c.parse::<usize>() {
                    Ok(i) => g.clips.get(i),
                    Err(_) => g.clips.iter().find(|(n, _)| n == c),
                },
            };
            match pick {
                Some((_, m)) => m.clone(),
                None => {
                    let names: Vec<&str> = g.clips.iter().map(|(n, _)| n.as_str()).collect();
                    bail!(
                        "{file}: no clip {:?}; clips: {names:?}",
                        clip.unwrap_or("0")
                    )
                }
            }
        }
        _ => bail!("{file}: unsupported motion file (expected .motion, .bvh, .glb or .gltf)"),
    })
}

/// The DOF vector of `frame` for `character` (see [`match_dofs`]).
pub fn frame_dofs(character: &Character, motion: &Motion, frame: usize) -> Result<Vec<f32>> {
    let values = motion.frames.get(frame).with_context(|| {
        format!(
            "frame {frame} out of range: the motion has {} frames",
            motion.frame_count()
        )
    })?;
    match_dofs(&character.skeleton, &motion.dof_names, values)
}

/// Matches one frame's DOF `values` (named by `names`, possibly empty) to the skeleton's DOFs:
/// by name when the motion names its DOFs and every skeleton DOF is among them, else by
/// position (the counts must agree).
pub fn match_dofs(skeleton: &Skeleton, names: &[String], values: &[f32]) -> Result<Vec<f32>> {
    let dofs = &skeleton.dofs;
    if !names.is_empty() {
        let by_name: Option<Vec<f32>> = dofs
            .iter()
            .map(|d| {
                let i = names.iter().position(|n| *n == d.name)?;
                values.get(i).copied()
            })
            .collect();
        if let Some(v) = by_name {
            return Ok(v);
        }
    }
    if values.len() != dofs.len() {
        bail!(
            "the motion has {} DOFs per frame but the skeleton has {} (and the DOF names do not match)",
            values.len(),
            dofs.len()
        );
    }
    Ok(values.to_vec())
}

pub fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}
