//! Motions: one DOF vector per frame.

/// A motion: DOF values per frame, in the units the skeleton's DOF weights expect (radians for
/// rotations; translations as stored in the file, the skeleton's DOF weight converting them).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Motion {
    /// Frames per second (Skeletool motions carry none; 25 by convention).
    pub fps: f32,
    /// The frame index column of the file, one per frame.
    pub frame_ids: Vec<i64>,
    /// DOF values: `[frames][dofs]`.
    pub frames: Vec<Vec<f32>>,
    /// DOF names when the source names them (BVH, glTF); empty for Skeletool motions.
    pub dof_names: Vec<String>,
}

impl Motion {
    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Number of DOFs per frame (from the first frame, or the DOF names of an empty motion).
    pub fn dof_count(&self) -> usize {
        self.frames.first().map_or(self.dof_names.len(), Vec::len)
    }
}
