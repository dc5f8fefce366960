//! [`GroundTruth`]: the ground-truth meshes of some motions of a capture, read from its
//! `groundTruth/` folder, looked up by motion and global frame index.

use crate::error::{GroundTruthError, Result};
use crate::manifest::{read_manifest, MANIFEST_FILE};
use crate::mesh::{read_mesh, GroundTruthFile};
use ddc_formats::capture::GROUND_TRUTH_DIR;
use glam::Vec3;
use std::collections::BTreeMap;
use std::path::Path;

/// Ground-truth meshes of some motions of a capture.
#[derive(Debug, Clone, Default)]
pub struct GroundTruth {
    /// Template vertex count N.
    pub vertices: usize,
    motions: BTreeMap<String, GroundTruthFile>,
}

impl GroundTruth {
    /// Reads the ground truth of the named motions of the capture at `root`; `None` when the
    /// capture has no `groundTruth/ground_truth.toml` (real captures). Motions the manifest
    /// does not list are left out; a mesh file whose vertex count or frames are not the
    /// manifest's is an error.
    pub fn load(root: &Path, motions: &[&str]) -> Result<Option<GroundTruth>> {
        let path = root.join(GROUND_TRUTH_DIR).join(MANIFEST_FILE);
        // Anything of that name is the manifest (a device or folder there is an error).
        if path.symlink_metadata().is_err() {
            return Ok(None);
        }
        let manifest = read_manifest(&path)?;
        let mut out = GroundTruth {
            vertices: manifest.vertices,
            motions: BTreeMap::new(),
        };
        for m in (manifest.motions.iter()).filter(|m| motions.contains(&&*m.name)) {
            let file = root.join(&m.file);
            let g = read_mesh(&file)?;
            if !g.frames.is_empty() && g.vertices != manifest.vertices {
                return Err(GroundTruthError::Vertices {
                    path: file,
                    expected: manifest.vertices,
                    got: g.vertices,
                });
            }
            let got_first = g.first_frame as usize;
            if got_first != m.first_frame || g.frames.len() != m.frame_count {
                return Err(GroundTruthError::Frames {
                    path: file,
                    expected_first: m.first_frame,
                    expected_count: m.frame_count,
                    got_first,
                    got_count: g.frames.len(),
                });
            }
            out.motions.insert(m.name.clone(), g);
        }
        Ok(Some(out))
    }

    /// The motions read, by name.
    pub fn motion_names(&self) -> impl Iterator<Item = &str> {
        self.motions.keys().map(String::as_str)
    }

    /// The vertices `[N]` of motion `motion` at global frame index `frame_id`.
    pub fn positions(&self, motion: &str, frame_id: i64) -> Option<&[Vec3]> {
        self.motions.get(motion)?.positions(frame_id)
    }
}
