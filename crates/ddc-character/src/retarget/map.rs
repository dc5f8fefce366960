//! Joint-name maps: which source joint drives which target bone.
//!
//! Every built-in rig is a table from a canonical role (`hips`, `l_knee`, …) to the joint name
//! that rig uses for it. A map from a source rig to a target rig composes the source table with
//! the target table, each detected from the joint names (the table that names the most joints
//! wins). A TOML file can override or extend any entry:
//!
//! ```toml
//! [joints]
//! "LeftUpLeg" = "LeftHip"   # source joint = target bone
//! "LHipJoint" = ""          # known, deliberately not driven (not reported as unmapped)
//! ```

use super::RetargetError;
use std::collections::BTreeMap;
use std::path::Path;

/// The canonical roles, parents before children.
pub const ROLES: [&str; 22] = [
    "hips",
    "spine1",
    "spine2",
    "spine3",
    "neck",
    "head",
    "l_clavicle",
    "l_shoulder",
    "l_elbow",
    "l_wrist",
    "r_clavicle",
    "r_shoulder",
    "r_elbow",
    "r_wrist",
    "l_hip",
    "l_knee",
    "l_ankle",
    "l_toe",
    "r_hip",
    "r_knee",
    "r_ankle",
    "r_toe",
];

/// A built-in rig: a name and its joint name per role (`ROLES` order).
#[derive(Debug, Clone, Copy)]
pub struct RigTable {
    /// The rig's name (`studio`, `cmu`, `mixamo`, `bandai-namco`).
    pub name: &'static str,
    /// Joint name per entry of [`ROLES`].
    pub joints: [&'static str; 22],
    /// Joints the rig has that drive nothing on purpose (finger and helper joints).
    pub ignored: &'static [&'static str],
}

/// The studio's skeleton (`ddc synth`): bone names are the joint-name prefixes.
pub const STUDIO: RigTable = RigTable {
    name: "studio",
    joints: [
        "Root",
        "Spine1",
        "Spine2",
        "Spine3",
        "Neck",
        "Head",
        "LeftClavicle",
        "LeftShoulder",
        "LeftElbow",
        "LeftWrist",
        "RightClavicle",
        "RightShoulder",
        "RightElbow",
        "RightWrist",
        "LeftHip",
        "LeftKnee",
        "LeftAnkle",
        "LeftToe",
        "RightHip",
        "RightKnee",
        "RightAnkle",
        "RightToe",
    ],
    ignored: &[],
};

/// The CMU database in the cgspeed BVH conversion.
pub const CMU: RigTable = RigTable {
    name: "cmu",
    joints: [
        "Hips",
        "LowerBack",
        "Spine",
        "Spine1",
        "Neck",
        "Head",
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "LeftHand",
        "RightShoulder",
        "RightArm",
        "RightForeArm",
        "RightHand",
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftToeBase",
        "RightUpLeg",
        "RightLeg",
        "RightFoot",
        "RightToeBase",
    ],
    ignored: &[
        "LHipJoint",
        "RHipJoint",
        "Neck1",
        "LeftFingerBase",
        "LeftHandIndex1",
        "LThumb",
        "RightFingerBase",
        "RightHandIndex1",
        "RThumb",
    ],
};

/// Mixamo (any `mixamorig…:` prefix is stripped before matching).
pub const MIXAMO: RigTable = RigTable {
    name: "mixamo",
    joints: [
        "Hips",
        "Spine",
        "Spine1",
        "Spine2",
        "Neck",
        "Head",
        "LeftShoulder",
        "LeftArm",
        "LeftForeArm",
        "LeftHand",
        "RightShoulder",
        "RightArm",
        "RightForeArm",
        "RightHand",
        "LeftUpLeg",
        "LeftLeg",
        "LeftFoot",
        "LeftToeBase",
        "RightUpLeg",
        "RightLeg",
        "RightFoot",
        "RightToeBase",
    ],
    ignored: &["HeadTop_End", "LeftToe_End", "RightToe_End"],
};

/// The Bandai Namco Research Motion Dataset.
pub const BANDAI_NAMCO: RigTable = RigTable {
    name: "bandai-namco",
    joints: [
        "Hips",
        "Spine",
        "Chest",
        "Chest",
        "Neck",
        "Head",
        "Shoulder_L",
        "UpperArm_L",
        "LowerArm_L",
        "Hand_L",
        "Shoulder_R",
        "UpperArm_R",
        "LowerArm_R",
        "Hand_R",
        "UpperLeg_L",
        "LowerLeg_L",
        "Foot_L",
        "Toes_L",
        "UpperLeg_R",
        "LowerLeg_R",
        "Foot_R",
        "Toes_R",
    ],
    ignored: &[],
};

/// Every built-in rig, in detection-preference order.
pub const BUILT_IN: [RigTable; 4] = [STUDIO, CMU, MIXAMO, BANDAI_NAMCO];

/// `name` without a `prefix:` namespace (`mixamorig:Hips` → `Hips`).
pub fn strip_namespace(name: &str) -> &str {
    name.rsplit_once(':').map_or(name, |(_, n)| n)
}

/// The built-in rig that names the most of `names` (ties: the earlier in [`BUILT_IN`]), with
/// the number of its roles found; `None` when no rig names at least four of them.
pub fn detect_rig<'a>(names: impl IntoIterator<Item = &'a str> + Clone) -> Option<RigTable> {
    let mut best: Option<(usize, RigTable)> = None;
    for rig in BUILT_IN {
        let found = rig
            .joints
            .iter()
            .filter(|j| names.clone().into_iter().any(|n| strip_namespace(n) == **j))
            .count();
        if found >= 4 && best.as_ref().is_none_or(|(f, _)| found > *f) {
            best = Some((found, rig));
        }
    }
    best.map(|(_, r)| r)
}

/// Source joint name → target bone name (an empty target: known, not driven).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct JointMap {
    /// The entries, by source joint name (namespace stripped).
    pub entries: BTreeMap<String, String>,
    /// Where the map came from, for messages (`cmu → studio`, a TOML path, …).
    pub origin: String,
    /// Source joints a map file names: each must be in the clip.
    pub required: std::collections::BTreeSet<String>,
}

impl JointMap {
    /// The composed built-in map: each role's source joint drives the target bone of that role;
    /// the source rig's ignored joints map to nothing. Roles one rig names twice (Bandai Namco's
    /// single `Chest`) drive the first target bone of that name only.
    pub fn between(source: &RigTable, target: &RigTable) -> JointMap {
        let mut entries = BTreeMap::new();
        for (s, t) in source.joints.iter().zip(target.joints.iter()) {
            entries
                .entry(s.to_string())
                .or_insert_with(|| t.to_string());
        }
        for i in source.ignored {
            entries.entry(i.to_string()).or_insert_with(String::new);
        }
        JointMap {
            entries,
            origin: format!("{} → {}", source.name, target.name),
            required: Default::default(),
        }
    }

    /// Reads a TOML map (`[joints] "source" = "target"`) and lays it over `self`.
    pub fn override_with_file(&mut self, path: &Path) -> Result<(), RetargetError> {
        let bytes = ddc_core::input::read_bounded(path, 1 << 20).map_err(RetargetError::Input)?;
        let text = String::from_utf8_lossy(&bytes);
        self.override_with_toml(path, &text)
    }

    /// Parses TOML text (see [`JointMap::override_with_file`]); `path` names it in errors.
    pub fn override_with_toml(&mut self, path: &Path, text: &str) -> Result<(), RetargetError> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            joints: BTreeMap<String, String>,
        }
        let file: File = toml::from_str(text).map_err(|e| RetargetError::MapFile {
            file: path.display().to_string(),
            message: e.to_string(),
        })?;
        for (s, t) in file.joints {
            let s = strip_namespace(&s).to_string();
            self.required.insert(s.clone());
            self.entries.insert(s, t);
        }
        self.origin = format!("{} + {}", self.origin, path.display());
        Ok(())
    }

    /// The target bone `source` drives: `Some("")` for a known joint that drives nothing,
    /// `None` for a joint the map does not know.
    pub fn target_of(&self, source: &str) -> Option<&str> {
        self.entries
            .get(strip_namespace(source))
            .map(String::as_str)
    }
}
