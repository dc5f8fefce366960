//! BVH motion-capture import, expressed in the Skeletool joint model.
//!
//! Each BVH node (ROOT/JOINT) becomes a chain of 1-DOF model joints, one per channel, in the
//! order the `CHANNELS` line lists them: BVH composes a node's local transform as
//! `T(OFFSET) · C₁ · C₂ · …` (rotations in listed order, R = R_c1·R_c2·R_c3), which is exactly a
//! chain of Skeletool joints where the first carries the OFFSET and the others have zero
//! offset. Children hang off the last joint of their parent's chain, which therefore carries
//! the node's full transform. Chain joints are named `<Node>_<channel>` (e.g.
//! `Hips_Zrotation`) so the Skeletool bone rule ("the last joint whose name before the first
//! `_` matches") finds a node's full transform; underscores inside node names are replaced by
//! `-` for the same reason. A node without channels becomes one joint `<Node>_fixed` without a
//! DOF. End Sites are kept as a DOF-less joint `<Node>End_site`, so bone lengths to the ends
//! are available.
//!
//! Units: angles in degrees become radians; lengths (OFFSETs and position channels) are
//! multiplied by the caller's `unit_scale_m_per_unit`. One DOF per channel, weight 1, so the
//! motion stores metres and radians directly. `Frame Time` becomes `fps = 1 / frame_time` (snapped to an integer
//! within 0.01 %).

use ddc_core::{Dof, ErrorKind, InputError, Joint, JointKind, Motion, Skeleton};
use glam::Vec3;
use std::path::Path;

/// Metres per unit of the CMU database in the cgspeed BVH conversion (Bruce Hahne), which keeps
/// the ASF convention "length 0.45": one unit is 1/0.45 inch. Hip height of subject 12 comes out
/// at ≈ 0.92 m with this factor.
pub const CMU_CGSPEED_M_PER_UNIT: f32 = 0.0254 / 0.45;
/// Metres per unit for BVH files in centimetres (most exporters: Blender, MotionBuilder).
pub const CENTIMETRES: f32 = 0.01;

/// A BVH file converted to the joint model.
#[derive(Debug, Clone)]
pub struct BvhClip {
    /// The converted skeleton (metres, one DOF per channel).
    pub skeleton: Skeleton,
    /// DOF values per frame: metres for position channels, radians for rotation channels.
    pub motion: Motion,
    /// BVH node names as the file spells them (End Sites not included).
    pub node_names: Vec<String>,
    /// Parent BVH node of each node.
    pub node_parents: Vec<Option<usize>>,
    /// The last model joint of each BVH node's chain (its full transform).
    pub joint_of_bvh_node: Vec<usize>,
    /// `(bvh node, model joint)` of every End Site.
    pub end_sites: Vec<(usize, usize)>,
    /// Seconds per frame as the file states it.
    pub frame_time: f32,
}

/// `name` with `_` replaced by `-`, so that `<name>_<suffix>` joint names resolve under the
/// Skeletool bone rule (the part before the first `_` names the bone). Empty names become `node`.
pub(crate) fn bone_safe_name(name: &str) -> String {
    if name.is_empty() {
        return "node".into();
    }
    name.replace('_', "-").replace(char::is_whitespace, "-")
}

/// Deepest joint nesting accepted (the parser recurses per level).
const MAX_DEPTH: usize = 1000;

/// Shortest `Frame Time` accepted, seconds (100 000 frames per second).
pub const MIN_FRAME_TIME: f32 = 1e-5;
/// Longest `Frame Time` accepted, seconds.
pub const MAX_FRAME_TIME: f32 = 3600.0;

/// One channel of a node.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Channel {
    Position(usize),
    Rotation(usize),
}

fn parse_channel(s: &str) -> Option<Channel> {
    let axis = match s.as_bytes().first()? {
        b'X' | b'x' => 0,
        b'Y' | b'y' => 1,
        b'Z' | b'z' => 2,
        _ => return None,
    };
    match s[1..].to_ascii_lowercase().as_str() {
        "position" => Some(Channel::Position(axis)),
        "rotation" => Some(Channel::Rotation(axis)),
        _ => None,
    }
}

/// Whitespace tokens with their 1-based line numbers.
struct Tokens<'a> {
    toks: Vec<(usize, &'a str)>,
    pos: usize,
    file: &'a Path,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self, field: &str) -> Result<(usize, &'a str), InputError> {
        let t = self.toks.get(self.pos).copied().ok_or_else(|| {
            InputError::at_line(
                ErrorKind::Truncated,
                self.file,
                self.last_line,
                field,
                "file ends inside HIERARCHY",
            )
        })?;
        self.pos += 1;
        Ok(t)
    }

    fn expect(&mut self, word: &str, field: &str) -> Result<usize, InputError> {
        let (line, t) = self.next(field)?;
        if t != word {
            return Err(syntax(
                self.file,
                line,
                field,
                format!("expected `{word}`, got `{t}`"),
            ));
        }
        Ok(line)
    }

    fn number(&mut self, field: &str) -> Result<f32, InputError> {
        let (line, t) = self.next(field)?;
        parse_num(self.file, line, field, t)
    }

    /// Three numbers times `scale` metres per unit; [`ErrorKind::NonFinite`] when the product
    /// overflows `f32`.
    fn offset(&mut self, field: &str, scale: f32) -> Result<Vec3, InputError> {
        let v = Vec3::new(
            self.number(field)?,
            self.number(field)?,
            self.number(field)?,
        ) * scale;
        if v.is_finite() {
            return Ok(v);
        }
        let line = self.toks[self.pos - 1].0;
        Err(InputError::at_line(
            ErrorKind::NonFinite,
            self.file,
            line,
            field,
            format!("offset {v} m after scaling by {scale} m per unit"),
        ))
    }
}

fn syntax(file: &Path, line: usize, field: &str, msg: impl Into<String>) -> InputError {
    InputError::at_line(ErrorKind::Syntax, file, line, field, msg)
}

fn parse_num(file: &Path, line: usize, field: &str, t: &str) -> Result<f32, InputError> {
    let v: f64 = t
        .parse()
        .map_err(|_| syntax(file, line, field, format!("`{t}` is not a number")))?;
    if !v.is_finite() {
        return Err(InputError::at_line(
            ErrorKind::NonFinite,
            file,
            line,
            field,
            format!("`{t}` is not finite"),
        ));
    }
    Ok(v as f32)
}

/// Hierarchy being built: model joints plus the BVH channel → DOF bookkeeping.
struct Builder {
    skel: Skeleton,
    /// Per DOF: is it a rotation (degrees → radians) or a position (unit scale)?
    dof_is_rotation: Vec<bool>,
    node_names: Vec<String>,
    node_parents: Vec<Option<usize>>,
    joint_of_node: Vec<usize>,
    end_sites: Vec<(usize, usize)>,
    scale: f32,
}

impl Builder {
    fn push_joint(
        &mut self,
        name: String,
        kind: JointKind,
        parent: Option<usize>,
        offset: Vec3,
        axis: Vec3,
    ) -> usize {
        self.skel.joints.push(Joint {
            name,
            kind,
            parent,
            offset,
            axis,
            scale: 1.0,
        });
        self.skel.joints.len() - 1
    }

    /// Reads `{ OFFSET … CHANNELS … (JOINT …)* (End Site {…})? }` of node `name`, `depth`
    /// levels below its root.
    fn node(
        &mut self,
        t: &mut Tokens,
        name: &str,
        parent_node: Option<usize>,
        depth: usize,
    ) -> Result<(), InputError> {
        let node = self.node_names.len();
        if depth > MAX_DEPTH {
            let line = t.toks.get(t.pos).map_or(t.last_line, |x| x.0);
            return Err(syntax(
                t.file,
                line,
                "JOINT",
                format!("nesting deeper than {MAX_DEPTH}"),
            ));
        }
        self.node_names.push(name.to_string());
        self.node_parents.push(parent_node);
        self.joint_of_node.push(usize::MAX);
        let parent_joint = parent_node.map(|p| self.joint_of_node[p]);
        let base = bone_safe_name(name);
        t.expect("{", "node")?;
        t.expect("OFFSET", "OFFSET")?;
        let offset = t.offset("OFFSET", self.scale)?;
        let (cl, kw) = t.next("CHANNELS")?;
        let mut channels = Vec::new();
        if kw == "CHANNELS" {
            let (nl, n) = t.next("CHANNELS")?;
            let n: usize = n.parse().map_err(|_| {
                syntax(
                    t.file,
                    nl,
                    "CHANNELS",
                    format!("`{n}` is not a channel count"),
                )
            })?;
            for _ in 0..n {
                let (l, c) = t.next("CHANNELS")?;
                match parse_channel(c) {
                    Some(ch) => channels.push((c, ch)),
                    // A count larger than the names given runs into the next keyword.
                    None if matches!(c, "JOINT" | "End" | "}") => {
                        return Err(InputError::at_line(
                            ErrorKind::CountMismatch,
                            t.file,
                            l,
                            "CHANNELS",
                            format!("{n} channels declared, {} given", channels.len()),
                        ))
                    }
                    None => {
                        return Err(InputError::at_line(
                            ErrorKind::UnknownName,
                            t.file,
                            l,
                            "CHANNELS",
                            format!("unknown channel `{c}`"),
                        ))
                    }
                }
            }
        } else {
            t.pos -= 1;
            let _ = cl;
        }
        let mut last = parent_joint;
        let mut first_offset = Some(offset);
        for (cname, ch) in &channels {
            let (kind, axis) = match *ch {
                Channel::Position(a) => (JointKind::Prismatic, a),
                Channel::Rotation(a) => (JointKind::Revolute, a),
            };
            let name = format!("{base}_{cname}");
            let j = self.push_joint(
                name.clone(),
                kind,
                last,
                first_offset.take().unwrap_or(Vec3::ZERO),
                Vec3::AXES[axis],
            );
            self.skel.dofs.push(Dof {
                name,
                limits: None,
                joints: vec![(j, 1.0)],
            });
            self.dof_is_rotation.push(kind == JointKind::Revolute);
            last = Some(j);
        }
        if let Some(off) = first_offset {
            last = Some(self.push_joint(
                format!("{base}_fixed"),
                JointKind::Revolute,
                last,
                off,
                Vec3::X,
            ));
        }
        let own = last.unwrap_or(0);
        self.joint_of_node[node] = own;
        loop {
            let (line, kw) = t.next("node")?;
            match kw {
                "}" => return Ok(()),
                "JOINT" => {
                    let (_, child) = t.next("JOINT")?;
                    self.node(t, child, Some(node), depth + 1)?;
                }
                "End" => {
                    t.expect("Site", "End Site")?;
                    t.expect("{", "End Site")?;
                    t.expect("OFFSET", "End Site OFFSET")?;
                    let off = t.offset("End Site OFFSET", self.scale)?;
                    t.expect("}", "End Site")?;
                    let j = self.push_joint(
                        format!("{base}End_site"),
                        JointKind::Revolute,
                        Some(own),
                        off,
                        Vec3::X,
                    );
                    self.end_sites.push((node, j));
                }
                other if parse_channel(other).is_some() => {
                    return Err(InputError::at_line(
                        ErrorKind::CountMismatch,
                        t.file,
                        line,
                        "CHANNELS",
                        format!("more channel names than declared in node `{name}`"),
                    ))
                }
                other => {
                    return Err(syntax(
                        t.file,
                        line,
                        "node",
                        format!("unexpected `{other}` in node `{name}`"),
                    ))
                }
            }
        }
    }
}

/// Reads a BVH file; lengths are multiplied by `unit_scale_m_per_unit` (e.g.
/// [`CMU_CGSPEED_M_PER_UNIT`], [`CENTIMETRES`], or 1.0 for files in metres).
///
/// Errors (all [`InputError`] with the 1-based line): missing file → `MissingFile`; first
/// keyword not `HIERARCHY` → `BadHeader`; unknown channel name → `UnknownName`; a `CHANNELS`
/// count larger than the names given, or a frame line whose value count differs from the total
/// channel count → `CountMismatch`; NaN/inf → `NonFinite`; file ends before `MOTION`, the
/// frame header or the declared number of frames → `Truncated`; frame time ≤ 0 →
/// `InvalidValue`.
pub fn read_bvh(path: impl AsRef<Path>, unit_scale_m_per_unit: f32) -> Result<BvhClip, InputError> {
    let path = path.as_ref();
    let bytes = ddc_core::input::read_bounded(path, ddc_core::input::MAX_TEXT_BYTES)?;
    let text = String::from_utf8_lossy(&bytes);
    parse_bvh(path, &text, unit_scale_m_per_unit)
}

/// Parses BVH text (see [`read_bvh`]); `path` only names the file in errors.
pub fn parse_bvh(
    path: &Path,
    text: &str,
    unit_scale_m_per_unit: f32,
) -> Result<BvhClip, InputError> {
    if !unit_scale_m_per_unit.is_finite() || unit_scale_m_per_unit <= 0.0 {
        return Err(InputError::new(
            ErrorKind::InvalidValue,
            path,
            ddc_core::Location::File,
            "unit scale",
            format!("{unit_scale_m_per_unit} is not a positive length"),
        ));
    }
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end_matches('\r')).collect();
    let motion_line = lines.iter().position(|l| l.trim() == "MOTION");
    let hier_end = motion_line.unwrap_or(lines.len());
    let toks: Vec<(usize, &str)> = lines[..hier_end]
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)))
        .collect();
    let mut t = Tokens {
        toks,
        pos: 0,
        file: path,
        last_line: hier_end.max(1),
    };
    let (l0, first) = t.next("HIERARCHY").map_err(|e| InputError {
        kind: ErrorKind::BadHeader,
        ..e
    })?;
    if first != "HIERARCHY" {
        return Err(InputError::at_line(
            ErrorKind::BadHeader,
            path,
            l0,
            "HIERARCHY",
            format!("expected `HIERARCHY`, got `{first}`"),
        ));
    }
    let mut b = Builder {
        skel: Skeleton::default(),
        dof_is_rotation: Vec::new(),
        node_names: Vec::new(),
        node_parents: Vec::new(),
        joint_of_node: Vec::new(),
        end_sites: Vec::new(),
        scale: unit_scale_m_per_unit,
    };
    // Several ROOTs are allowed: each becomes a model root.
    while t.pos < t.toks.len() {
        t.expect("ROOT", "ROOT")?;
        let (_, name) = t.next("ROOT")?;
        b.node(&mut t, name, None, 0)?;
    }
    if b.node_names.is_empty() {
        return Err(InputError::at_line(
            ErrorKind::Truncated,
            path,
            hier_end.max(1),
            "ROOT",
            "no ROOT node",
        ));
    }
    let Some(ml) = motion_line else {
        return Err(InputError::at_line(
            ErrorKind::Truncated,
            path,
            lines.len().max(1),
            "MOTION",
            "file ends before the MOTION section",
        ));
    };
    let (frames, frame_time, first_frame_line) = motion_header(path, &lines, ml)?;
    let motion = read_frames(path, &lines, first_frame_line, frames, frame_time, &b)?;
    Ok(BvhClip {
        skeleton: b.skel,
        motion,
        node_names: b.node_names,
        node_parents: b.node_parents,
        joint_of_bvh_node: b.joint_of_node,
        end_sites: b.end_sites,
        frame_time,
    })
}

/// `Frames: N` and `Frame Time: dt` after `MOTION` (0-based index `ml`); returns the 0-based
/// index of the first frame line.
fn motion_header(
    path: &Path,
    lines: &[&str],
    ml: usize,
) -> Result<(usize, f32, usize), InputError> {
    let get = |i: usize, key: &str| -> Result<String, InputError> {
        let l = lines.get(i).ok_or_else(|| {
            InputError::at_line(
                ErrorKind::Truncated,
                path,
                i + 1,
                key,
                format!("file ends before `{key}`"),
            )
        })?;
        let rest = l.trim().strip_prefix(key).ok_or_else(|| {
            syntax(
                path,
                i + 1,
                key,
                format!("expected `{key}`, got `{}`", l.trim()),
            )
        })?;
        Ok(rest.trim().to_string())
    };
    let n = get(ml + 1, "Frames:")?;
    let frames: usize = n.parse().map_err(|_| {
        syntax(
            path,
            ml + 2,
            "Frames:",
            format!("`{n}` is not a frame count"),
        )
    })?;
    let dt = get(ml + 2, "Frame Time:")?;
    let frame_time = parse_num(path, ml + 3, "Frame Time:", &dt)?;
    if !(MIN_FRAME_TIME..=MAX_FRAME_TIME).contains(&frame_time) {
        return Err(InputError::at_line(
            ErrorKind::InvalidValue,
            path,
            ml + 3,
            "Frame Time:",
            format!(
                "{frame_time} s is outside {MIN_FRAME_TIME}–{MAX_FRAME_TIME} s \
                 (at most {} frames per second)",
                1.0 / MIN_FRAME_TIME
            ),
        ));
    }
    Ok((frames, frame_time, ml + 3))
}

fn read_frames(
    path: &Path,
    lines: &[&str],
    start: usize,
    frames: usize,
    frame_time: f32,
    b: &Builder,
) -> Result<Motion, InputError> {
    let nd = b.skel.dofs.len();
    // The declared count is untrusted: never reserve more than the file has lines.
    let mut out = Vec::with_capacity(frames.min(lines.len()));
    let mut i = start;
    while out.len() < frames {
        let Some(line) = lines.get(i) else {
            return Err(InputError::at_line(
                ErrorKind::Truncated,
                path,
                i.max(1),
                "frames",
                format!("{frames} frames declared, {} given", out.len()),
            ));
        };
        i += 1;
        if line.trim().is_empty() {
            continue;
        }
        let vals: Vec<&str> = line.split_whitespace().collect();
        if vals.len() != nd {
            return Err(InputError::at_line(
                ErrorKind::CountMismatch,
                path,
                i,
                "frame values",
                format!("{} values, {nd} channels", vals.len()),
            ));
        }
        let mut row = Vec::with_capacity(nd);
        for (d, v) in vals.iter().enumerate() {
            let x = parse_num(path, i, "frame values", v)?;
            let x = if b.dof_is_rotation[d] {
                x.to_radians()
            } else {
                x * b.scale
            };
            if !x.is_finite() {
                return Err(InputError::at_line(
                    ErrorKind::NonFinite,
                    path,
                    i,
                    "frame values",
                    format!("`{v}` overflows f32 in metres or radians"),
                ));
            }
            row.push(x);
        }
        out.push(row);
    }
    if let Some(k) = lines[i.min(lines.len())..]
        .iter()
        .position(|l| !l.trim().is_empty())
    {
        return Err(InputError::at_line(
            ErrorKind::CountMismatch,
            path,
            i + k + 1,
            "frames",
            format!("more frame lines than the {frames} declared"),
        ));
    }
    Ok(Motion {
        fps: fps_of(frame_time),
        frame_ids: (0..frames as i64).collect(),
        frames: out,
        dof_names: b.skel.dofs.iter().map(|d| d.name.clone()).collect(),
    })
}

/// `1 / frame_time`, snapped to the nearest integer within 0.01 %: files print the frame time
/// rounded (`.0083333` for 120 fps).
fn fps_of(frame_time: f32) -> f32 {
    let fps = 1.0 / frame_time as f64;
    let r = fps.round();
    if r > 0.0 && (fps - r).abs() < 1e-4 * r {
        r as f32
    } else {
        fps as f32
    }
}
