//! The JSON documents of a bundle's metadata: the skeleton and skin names (`character`), the
//! runtime settings (`runtime`) and the cameras (`cameras`). Every `f32` is written as the
//! `f64` of the same value (exact: it parses back to the same `f32`), a non-finite one as the
//! string `"inf"`, `"-inf"` or `"nan"`.

use ddc_character::Skinning;
use ddc_core::{Dof, Joint, JointKind, Marker, ScalingJoint, Skeleton};
use ddc_motion::{NodeTranslation, RotationEncoding, TranslationFrame};
use glam::Vec3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// An `f32` in JSON (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct F(pub(super) f32);

impl Serialize for F {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let x = self.0;
        if x.is_finite() {
            s.serialize_f64(f64::from(x))
        } else if x.is_nan() {
            s.serialize_str("nan")
        } else if x > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

impl<'de> Deserialize<'de> for F {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<F, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = F;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number, \"inf\", \"-inf\" or \"nan\"")
            }
            fn visit_f64<E>(self, v: f64) -> Result<F, E> {
                Ok(F(v as f32))
            }
            fn visit_i64<E>(self, v: i64) -> Result<F, E> {
                Ok(F(v as f32))
            }
            fn visit_u64<E>(self, v: u64) -> Result<F, E> {
                Ok(F(v as f32))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<F, E> {
                match v {
                    "inf" => Ok(F(f32::INFINITY)),
                    "-inf" => Ok(F(f32::NEG_INFINITY)),
                    "nan" => Ok(F(f32::NAN)),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

fn v3(v: Vec3) -> [F; 3] {
    [F(v.x), F(v.y), F(v.z)]
}

fn vec3(v: [F; 3]) -> Vec3 {
    Vec3::new(v[0].0, v[1].0, v[2].0)
}

/// `revolute` or `prismatic`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Revolute,
    Prismatic,
}

#[derive(Debug, Serialize, Deserialize)]
struct JointJson {
    name: String,
    kind: Kind,
    parent: Option<usize>,
    offset: [F; 3],
    axis: [F; 3],
    scale: F,
}

#[derive(Debug, Serialize, Deserialize)]
struct MarkerJson {
    name: String,
    joint: usize,
    offset: [F; 3],
    size: F,
    color: [F; 3],
    orientation: Option<[F; 4]>,
}

#[derive(Debug, Serialize, Deserialize)]
struct ScalingJson {
    name: String,
    joints: Vec<usize>,
}

#[derive(Debug, Serialize, Deserialize)]
struct DofJson {
    name: String,
    limits: Option<[F; 2]>,
    /// `(joint, weight)` pairs.
    joints: Vec<(usize, F)>,
}

/// The skeleton in SI units (metres, radians), joints parents first.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct SkeletonJson {
    joints: Vec<JointJson>,
    markers: Vec<MarkerJson>,
    scaling_joints: Vec<ScalingJson>,
    dofs: Vec<DofJson>,
}

impl SkeletonJson {
    pub(super) fn of(s: &Skeleton) -> SkeletonJson {
        SkeletonJson {
            joints: s
                .joints
                .iter()
                .map(|j| JointJson {
                    name: j.name.clone(),
                    kind: match j.kind {
                        JointKind::Revolute => Kind::Revolute,
                        JointKind::Prismatic => Kind::Prismatic,
                    },
                    parent: j.parent,
                    offset: v3(j.offset),
                    axis: v3(j.axis),
                    scale: F(j.scale),
                })
                .collect(),
            markers: s
                .markers
                .iter()
                .map(|m| MarkerJson {
                    name: m.name.clone(),
                    joint: m.joint,
                    offset: v3(m.offset),
                    size: F(m.size),
                    color: v3(m.color),
                    orientation: m.orientation.map(|q| q.map(F)),
                })
                .collect(),
            scaling_joints: s
                .scaling_joints
                .iter()
                .map(|g| ScalingJson {
                    name: g.name.clone(),
                    joints: g.joints.clone(),
                })
                .collect(),
            dofs: s
                .dofs
                .iter()
                .map(|d| DofJson {
                    name: d.name.clone(),
                    limits: d.limits.map(|(lo, hi)| [F(lo), F(hi)]),
                    joints: d.joints.iter().map(|&(j, w)| (j, F(w))).collect(),
                })
                .collect(),
        }
    }

    pub(super) fn skeleton(self) -> Skeleton {
        Skeleton {
            joints: self
                .joints
                .into_iter()
                .map(|j| Joint {
                    name: j.name,
                    kind: match j.kind {
                        Kind::Revolute => JointKind::Revolute,
                        Kind::Prismatic => JointKind::Prismatic,
                    },
                    parent: j.parent,
                    offset: vec3(j.offset),
                    axis: vec3(j.axis),
                    scale: j.scale.0,
                })
                .collect(),
            markers: self
                .markers
                .into_iter()
                .map(|m| Marker {
                    name: m.name,
                    joint: m.joint,
                    offset: vec3(m.offset),
                    size: m.size.0,
                    color: vec3(m.color),
                    orientation: m.orientation.map(|q| q.map(|x| x.0)),
                })
                .collect(),
            scaling_joints: self
                .scaling_joints
                .into_iter()
                .map(|g| ScalingJoint {
                    name: g.name,
                    joints: g.joints,
                })
                .collect(),
            dofs: self
                .dofs
                .into_iter()
                .map(|d| Dof {
                    name: d.name,
                    limits: d.limits.map(|[lo, hi]| (lo.0, hi.0)),
                    joints: d.joints.into_iter().map(|(j, w)| (j, w.0)).collect(),
                })
                .collect(),
        }
    }
}

/// Metadata `character`: what of the character is names and small numbers.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct CharacterJson {
    /// The skeleton.
    pub(super) skeleton: SkeletonJson,
    /// Skin bone names `[B]`, as the source lists them.
    pub(super) skin_bones: Vec<String>,
    /// The joint each bone follows `[B]`, or empty (resolved by name).
    pub(super) skin_bone_joints: Vec<usize>,
}

/// `dqs` or `lbs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum SkinningName {
    Dqs,
    Lbs,
}

impl SkinningName {
    pub(super) fn of(s: Skinning) -> Self {
        match s {
            Skinning::Dqs => SkinningName::Dqs,
            Skinning::Lbs => SkinningName::Lbs,
        }
    }

    pub(super) fn skinning(self) -> Skinning {
        match self {
            SkinningName::Dqs => Skinning::Dqs,
            SkinningName::Lbs => Skinning::Lbs,
        }
    }
}

/// Metadata `runtime`: how the networks' inputs are built and the final pose skinned
/// (`ddc_runtime::RuntimeOptions` without the choices of the machine that runs it), and the
/// frame rate of the training motions.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct RuntimeJson {
    /// Frames before the current one in the motion window, F.
    pub(super) frames_before: usize,
    /// The window normalisation's translation frame.
    pub(super) translation_frame: TranslationFrame,
    /// Whether the normalised root rotation is wrapped to (−π, π].
    pub(super) wrap_rotation_y: bool,
    /// Skinning of the network inputs.
    pub(super) input_skinning: SkinningName,
    /// Rotation encoding of M_eg.
    pub(super) rotation: RotationEncoding,
    /// Translation features of M_eg.
    pub(super) node_translation: NodeTranslation,
    /// Skinning of the final pose (Eq. 3, `eq:vi`).
    pub(super) skinning: SkinningName,
    /// Frames per second of the training motions (what retargeting resamples to).
    pub(super) fps: F,
}

/// One entry of metadata `cameras` (its matrices are tensors).
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct CameraJson {
    pub(super) name: String,
    pub(super) sensor: [F; 2],
    pub(super) width: u32,
    pub(super) height: u32,
}
