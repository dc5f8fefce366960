//! A segmentation for a rig that comes without one (paper Sec. 3.1: human-parsing labels set
//! the per-vertex rigidity, [`crate::rigidity`]): each skin bone is given a body part from
//! its name, each vertex the label of the part of its strongest bone.
//!
//! A bone's part comes, in order, from
//! 1. an override (`overrides`: bone name → part or label, e.g. from `ddc character build
//!    --config`);
//! 2. the retargeting name maps ([`crate::retarget::map`]): a rig they detect (CMU, Mixamo,
//!    Bandai Namco, the studio's) gives each bone its role (`l_knee` → left leg);
//! 3. the words of its name (`leg_joint_L_2`, `LeftForeArm`, `hand.R`): split at `_ . - :`,
//!    spaces and lower→upper case changes, matched against body-part words (foot, toe, ankle;
//!    leg, thigh, knee, shin, calf, upleg, a sided hip; hand, finger, arm, elbow, wrist,
//!    shoulder, clavicle; head, neck, face, jaw, eye, hat, hair; spine, chest, torso, pelvis,
//!    hips, body, root, back, waist) and side words (`l`, `left`, `r`, `right`);
//! 4. its parent bone's part (a helper bone such as `socket_hand_L` takes its hand's);
//! 5. the torso.
//!
//! When no head bone holds vertices (a head that moves with the chest), the torso's vertices
//! above every arm vertex become the head (geometry). The side of a sided part whose name has
//! none comes from geometry too: the character's left is
//! +x (glTF's and the studio's convention, facing +z), so the centroid of the bone's vertices
//! right or left of the template's centre line decides.
//!
//! Labels (LIP): head 13 (face), torso 5 (upper clothes, the studio's shirt), arms 14 / 15,
//! legs 16 / 17, feet 18 / 19 (shoes).

use crate::error::{CharacterError, Result};
use crate::retarget::map::{detect_rig, strip_namespace, ROLES};
use ddc_core::{Mesh, Skeleton, Skin};
use std::collections::BTreeMap;

/// A body part a bone moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BodyPart {
    /// Head and neck.
    Head,
    /// Pelvis, spine, chest.
    Torso,
    /// The character's left arm and hand.
    LeftArm,
    /// The right arm and hand.
    RightArm,
    /// The left leg, hip to ankle.
    LeftLeg,
    /// The right leg.
    RightLeg,
    /// The left foot.
    LeftFoot,
    /// The right foot.
    RightFoot,
}

impl BodyPart {
    /// Every part, in label order of [`Self::label`].
    pub const ALL: [BodyPart; 8] = [
        BodyPart::Head,
        BodyPart::Torso,
        BodyPart::LeftArm,
        BodyPart::RightArm,
        BodyPart::LeftLeg,
        BodyPart::RightLeg,
        BodyPart::LeftFoot,
        BodyPart::RightFoot,
    ];

    /// The LIP human-parsing label of the part (module docs).
    pub fn label(self) -> u8 {
        match self {
            BodyPart::Head => 13,
            BodyPart::Torso => 5,
            BodyPart::LeftArm => 14,
            BodyPart::RightArm => 15,
            BodyPart::LeftLeg => 16,
            BodyPart::RightLeg => 17,
            BodyPart::LeftFoot => 18,
            BodyPart::RightFoot => 19,
        }
    }

    /// `head`, `torso`, `left_arm`, …: the part's name in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            BodyPart::Head => "head",
            BodyPart::Torso => "torso",
            BodyPart::LeftArm => "left_arm",
            BodyPart::RightArm => "right_arm",
            BodyPart::LeftLeg => "left_leg",
            BodyPart::RightLeg => "right_leg",
            BodyPart::LeftFoot => "left_foot",
            BodyPart::RightFoot => "right_foot",
        }
    }

    /// The part named `name` ([`Self::name`]).
    pub fn from_name(name: &str) -> Option<BodyPart> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    fn sided(limb: Limb, side: Side) -> BodyPart {
        match (limb, side) {
            (Limb::Arm, Side::Left) => BodyPart::LeftArm,
            (Limb::Arm, Side::Right) => BodyPart::RightArm,
            (Limb::Leg, Side::Left) => BodyPart::LeftLeg,
            (Limb::Leg, Side::Right) => BodyPart::RightLeg,
            (Limb::Foot, Side::Left) => BodyPart::LeftFoot,
            (Limb::Foot, Side::Right) => BodyPart::RightFoot,
        }
    }
}

/// What an override gives a bone: a part, or a LIP label as is (0–20).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoneLabel {
    /// A body part (its label).
    Part(BodyPart),
    /// A label as is (e.g. 12 for a skirt's bones).
    Label(u8),
}

/// How a bone's label was found (module docs), for the report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelSource {
    /// An override.
    Override,
    /// A built-in rig table (its name).
    RigTable(&'static str),
    /// The words of the bone's name.
    Name,
    /// The words of the name, the side from the bone's vertices.
    NameAndGeometry,
    /// The parent bone's.
    Parent,
    /// Nothing matched: the torso.
    Default,
}

/// One bone's label and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct BoneSegment {
    /// The bone's name.
    pub bone: String,
    /// Its part, when the label is one.
    pub part: Option<BodyPart>,
    /// The LIP label its vertices get.
    pub label: u8,
    /// How it was found.
    pub source: LabelSource,
}

/// A segmentation and how it was made.
#[derive(Clone, Debug, PartialEq)]
pub struct Segmentation {
    /// One label per template vertex: `[N]`.
    pub labels: Vec<u8>,
    /// One entry per skin bone: `[B]`.
    pub bones: Vec<BoneSegment>,
}

impl Segmentation {
    /// Vertices per label, ascending by label.
    pub fn histogram(&self) -> BTreeMap<u8, usize> {
        let mut h = BTreeMap::new();
        for &l in &self.labels {
            *h.entry(l).or_insert(0) += 1;
        }
        h
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Limb {
    Arm,
    Leg,
    Foot,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

/// What the words of a name say.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Words {
    Head,
    Torso,
    Limb(Limb, Option<Side>),
}

/// The part of a retargeting role (`l_knee` → left leg).
fn role_part(role: &str) -> BodyPart {
    let side = if role.starts_with("l_") {
        Some(Side::Left)
    } else if role.starts_with("r_") {
        Some(Side::Right)
    } else {
        None
    };
    let limb = match role.trim_start_matches(['l', 'r']).trim_start_matches('_') {
        "clavicle" | "shoulder" | "elbow" | "wrist" => Some(Limb::Arm),
        "hip" | "knee" => Some(Limb::Leg),
        "ankle" | "toe" => Some(Limb::Foot),
        _ => None,
    };
    match (limb, side) {
        (Some(l), Some(s)) => BodyPart::sided(l, s),
        _ if role == "neck" || role == "head" => BodyPart::Head,
        _ => BodyPart::Torso,
    }
}

/// The lower-case words of a name: split at separators and lower→upper case changes.
fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut prev_lower = false;
    for c in strip_namespace(name).chars() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            prev_lower = false;
            continue;
        }
        if c.is_uppercase() && prev_lower && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        prev_lower = c.is_lowercase() || c.is_ascii_digit();
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    // Digits glued to a word (`spine1`, `leg2`) are not part of it.
    out.iter()
        .map(|w| w.trim_end_matches(|c: char| c.is_ascii_digit()).to_string())
        .filter(|w| !w.is_empty())
        .collect()
}

/// What the words of `name` say, if anything.
fn classify_words(name: &str) -> Option<Words> {
    let ws = words(name);
    let has = |keys: &[&str]| ws.iter().any(|w| keys.iter().any(|k| w.contains(k)));
    let side = if ws.iter().any(|w| w == "l" || w.starts_with("left")) {
        Some(Side::Left)
    } else if ws.iter().any(|w| w == "r" || w.starts_with("right")) {
        Some(Side::Right)
    } else {
        None
    };
    let limb = if has(&["foot", "toe", "ankle", "heel"]) {
        Some(Limb::Foot)
    } else if has(&[
        "hand", "finger", "thumb", "index", "middle", "ring", "pinky", "palm", "arm", "elbow",
        "wrist", "shoulder", "clavicle", "collar",
    ]) {
        Some(Limb::Arm)
    } else if has(&["leg", "thigh", "knee", "shin", "calf"])
        || (side.is_some() && has(&["hip", "up"]))
    {
        Some(Limb::Leg)
    } else {
        None
    };
    if let Some(l) = limb {
        return Some(Words::Limb(l, side));
    }
    if has(&[
        "head", "neck", "face", "jaw", "eye", "hat", "hair", "nose", "ear", "skull",
    ]) {
        return Some(Words::Head);
    }
    if has(&[
        "spine", "chest", "torso", "pelvis", "hip", "body", "root", "back", "waist", "abdomen",
        "belly",
    ]) {
        return Some(Words::Torso);
    }
    None
}

/// Labels every vertex of `mesh` (skinned by `skin` to `skeleton`) from its bones' names
/// (module docs). `overrides` maps bone names to parts or labels; a name no bone has is an
/// error naming it. Errors as well for a skin without bones or of another vertex count.
pub fn segment_from_bones(
    mesh: &Mesh,
    skeleton: &Skeleton,
    skin: &Skin,
    overrides: &BTreeMap<String, BoneLabel>,
) -> Result<Segmentation> {
    let n = mesh.vertex_count();
    crate::error::check_len("skin vertices", n, skin.influences.len())?;
    if skin.bones.is_empty() {
        return Err(CharacterError::Invalid {
            what: "skin",
            index: 0,
            message: "has no bones: nothing to segment by".into(),
        });
    }
    for name in overrides.keys() {
        if !skin.bones.iter().any(|b| b == name) {
            return Err(CharacterError::UnknownName {
                what: "bone in the segmentation overrides",
                name: name.clone(),
            });
        }
    }
    // Each vertex's strongest bone, and each bone's vertex centroid (x only).
    let strongest: Vec<Option<usize>> = skin
        .influences
        .iter()
        .map(|inf| {
            inf.iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|&(b, _)| usize::from(b))
        })
        .collect();
    let b_count = skin.bones.len();
    let mut sum_x = vec![0.0f64; b_count];
    let mut count = vec![0usize; b_count];
    for (i, s) in strongest.iter().enumerate() {
        if let Some(b) = *s {
            if b < b_count {
                sum_x[b] += f64::from(mesh.positions[i].x);
                count[b] += 1;
            }
        }
    }
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.x), hi.max(p.x))
        });
    let centre_x = 0.5 * (f64::from(lo) + f64::from(hi));
    let geometric_side = |b: usize| {
        if count[b] > 0 && sum_x[b] / count[b] as f64 >= centre_x {
            Side::Left
        } else {
            Side::Right
        }
    };
    let table = detect_rig(skin.bones.iter().map(String::as_str));
    let parent_bone = parent_bones(skeleton, skin);

    let mut bones: Vec<Option<BoneSegment>> = vec![None; b_count];
    // Bones in an order where parents come first (joint order), then any others.
    let mut order: Vec<usize> = (0..b_count).collect();
    order.sort_by_key(|&b| skin.bone_joints.get(b).copied().unwrap_or(usize::MAX));
    for b in order {
        let name = &skin.bones[b];
        let seg = |part: BodyPart, source| BoneSegment {
            bone: name.clone(),
            part: Some(part),
            label: part.label(),
            source,
        };
        let found = if let Some(o) = overrides.get(name) {
            match *o {
                BoneLabel::Part(p) => seg(p, LabelSource::Override),
                BoneLabel::Label(l) => BoneSegment {
                    bone: name.clone(),
                    part: None,
                    label: l,
                    source: LabelSource::Override,
                },
            }
        } else if let Some(role) = table.and_then(|t| {
            let stripped = strip_namespace(name);
            t.joints
                .iter()
                .position(|j| *j == stripped)
                .map(|i| ROLES[i])
        }) {
            seg(
                role_part(role),
                LabelSource::RigTable(table.map_or("", |t| t.name)),
            )
        } else {
            match classify_words(name) {
                Some(Words::Head) => seg(BodyPart::Head, LabelSource::Name),
                Some(Words::Torso) => seg(BodyPart::Torso, LabelSource::Name),
                Some(Words::Limb(l, Some(s))) => seg(BodyPart::sided(l, s), LabelSource::Name),
                Some(Words::Limb(l, None)) => seg(
                    BodyPart::sided(l, geometric_side(b)),
                    LabelSource::NameAndGeometry,
                ),
                None => match parent_bone[b].and_then(|p| bones[p].clone()) {
                    Some(p) => BoneSegment {
                        bone: name.clone(),
                        source: LabelSource::Parent,
                        ..p
                    },
                    None => seg(BodyPart::Torso, LabelSource::Default),
                },
            }
        };
        bones[b] = Some(found);
    }
    let bones: Vec<BoneSegment> = bones.into_iter().flatten().collect();
    let mut labels: Vec<u8> = strongest
        .iter()
        .map(|s| {
            s.and_then(|b| bones.get(b))
                .map_or(BodyPart::Torso.label(), |seg| seg.label)
        })
        .collect();
    head_from_geometry(&mut labels, mesh);
    Ok(Segmentation { labels, bones })
}

/// A rig whose head moves with a torso bone (no head bone holds vertices): the torso's
/// vertices above every arm vertex become the head, when they are a minority of the torso.
fn head_from_geometry(labels: &mut [u8], mesh: &Mesh) {
    let (head, torso) = (BodyPart::Head.label(), BodyPart::Torso.label());
    let arms = [BodyPart::LeftArm.label(), BodyPart::RightArm.label()];
    if labels.contains(&head) {
        return;
    }
    let top_of_arms = labels
        .iter()
        .zip(&mesh.positions)
        .filter(|(l, _)| arms.contains(l))
        .map(|(_, p)| p.y)
        .fold(f32::NEG_INFINITY, f32::max);
    if !top_of_arms.is_finite() {
        return;
    }
    let above = |(l, p): (&u8, &glam::Vec3)| *l == torso && p.y > top_of_arms;
    let n_above = labels
        .iter()
        .zip(&mesh.positions)
        .filter(|&x| above(x))
        .count();
    let n_torso = labels.iter().filter(|&&l| l == torso).count();
    if n_above == 0 || 2 * n_above >= n_torso {
        return;
    }
    for (l, p) in labels.iter_mut().zip(&mesh.positions) {
        if *l == torso && p.y > top_of_arms {
            *l = head;
        }
    }
}

/// Each bone's parent bone: the bone of the nearest joint above its own that some bone
/// follows (`None` for a bone at the top, or without a resolved joint).
fn parent_bones(skeleton: &Skeleton, skin: &Skin) -> Vec<Option<usize>> {
    let bone_of_joint: BTreeMap<usize, usize> = skin
        .bone_joints
        .iter()
        .enumerate()
        .map(|(b, &j)| (j, b))
        .collect();
    (0..skin.bones.len())
        .map(|b| {
            let mut j = skeleton.joints.get(*skin.bone_joints.get(b)?)?.parent;
            while let Some(k) = j {
                if let Some(&p) = bone_of_joint.get(&k) {
                    if p != b {
                        return Some(p);
                    }
                }
                j = skeleton.joints.get(k)?.parent;
            }
            None
        })
        .collect()
}
