//! `.skeleton` files (Skeletool Skeleton Definition V1.0).
//!
//! Units: the file is in millimetres; joint offsets, marker offsets and marker sizes become
//! metres. A DOF weight on a prismatic joint is divided by 1000 (the file's `Root_tx 1000`
//! maps a motion value in metres to millimetres; internally weight 1.0 gives metres) and
//! multiplied by the file's axis length, so the unit axis stored in [`Joint::axis`] yields the
//! same translation. Revolute axes are normalised and their weights kept.

use super::{fmt_f32, write_lines};
use crate::text::{m_to_mm, Line, LineReader};
use ddc_core::error::Result;
use ddc_core::glam::Vec3;
use ddc_core::{Dof, ErrorKind, InputError, Joint, JointKind, Marker, ScalingJoint, Skeleton};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str = "Skeletool Skeleton Definition V1.0";

/// Reads a `.skeleton` file into SI units (see the module docs for the conversions).
///
/// Errors: [`ErrorKind::BadHeader`] for a wrong header or section keyword,
/// [`ErrorKind::CountMismatch`] for a joint line without exactly 10 tokens or a section with
/// more or fewer entries than declared, [`ErrorKind::UnknownName`] for a parent, marker joint,
/// scaling joint or DOF joint that names no joint (a parent must be listed earlier or be
/// `none`), [`ErrorKind::InvalidValue`] for a zero-length axis or duplicate name,
/// [`ErrorKind::NonFinite`] / [`ErrorKind::Syntax`] for bad numbers, [`ErrorKind::Truncated`]
/// when the file ends early. The `textureEntries` section is validated and discarded.
pub fn read_skeleton(path: &Path) -> Result<Skeleton> {
    let text = crate::text::read_text(path)?;
    parse_skeleton(path, &text)
}

/// Parses the text of a `.skeleton` file; `file` names it in errors.
pub fn parse_skeleton(file: &Path, text: &str) -> Result<Skeleton> {
    let mut r = LineReader::new(file, text);
    r.expect_header(HEADER)?;
    let mut sk = Skeleton::default();
    let mut names: HashMap<&str, usize> = HashMap::new();
    // Length of each prismatic joint's axis in the file, folded into its DOF weights.
    let mut axis_len = Vec::new();

    let n = section_count(&mut r, &["joints:"], "joints")?;
    for i in 0..n {
        let l = entry_line(&mut r, "joints", n, i, is_section)?;
        l.expect_len(10, "joint")?;
        let name = l.tokens[0];
        let kind = match l.tokens[1] {
            "revolute" => JointKind::Revolute,
            "prismatic" => JointKind::Prismatic,
            t => {
                return Err(l.error(
                    ErrorKind::Syntax,
                    "joint.type",
                    format!("unknown joint type `{t}`"),
                ))
            }
        };
        let parent = match l.tokens[2] {
            p if p.eq_ignore_ascii_case("none") => None,
            p => Some(*names.get(p).ok_or_else(|| {
                l.error(
                    ErrorKind::UnknownName,
                    "joint.parent",
                    format!("parent `{p}` is not a joint listed before `{name}`"),
                )
            })?),
        };
        let offset = Vec3::new(
            l.mm(3, "joint.offset")?,
            l.mm(4, "joint.offset")?,
            l.mm(5, "joint.offset")?,
        );
        let axis = Vec3::new(
            l.f32(6, "joint.axis")?,
            l.f32(7, "joint.axis")?,
            l.f32(8, "joint.axis")?,
        );
        let len = axis.length();
        if !(len > 1e-12 && len.is_finite()) {
            return Err(l.error(
                ErrorKind::InvalidValue,
                "joint.axis",
                format!("axis {axis} has no direction"),
            ));
        }
        let scale = l.f32(9, "joint.scale")?;
        if names.insert(name, i).is_some() {
            return Err(l.error(
                ErrorKind::InvalidValue,
                "joint.name",
                format!("joint `{name}` defined twice"),
            ));
        }
        axis_len.push(len);
        sk.joints.push(Joint {
            name: name.to_string(),
            kind,
            parent,
            offset,
            axis: axis / len,
            scale,
        });
    }

    let n = section_count(&mut r, &["markers:"], "markers")?;
    for i in 0..n {
        let l = entry_line(&mut r, "markers", n, i, is_section)?;
        sk.markers.push(parse_marker(&l, &names)?);
    }

    let n = section_count(&mut r, &["scaling", "joints:"], "scaling joints")?;
    for i in 0..n {
        let l = entry_line(&mut r, "scaling joints", n, i, is_section)?;
        l.expect_len(2, "scaling joint")?;
        let count = l.usize(1, "scaling joint.count")?;
        let mut joints = Vec::new();
        for _ in 0..count {
            let m = r.expect_line("scaling joint.joint")?;
            m.expect_len(1, "scaling joint.joint")?;
            joints.push(lookup(&m, &names, m.tokens[0], "scaling joint.joint")?);
        }
        sk.scaling_joints.push(ScalingJoint {
            name: l.tokens[0].to_string(),
            joints,
        });
    }

    let n = section_count(&mut r, &["dofs:"], "dofs")?;
    // DOF names seen so far (a linear scan per DOF made a file of many DOFs quadratic).
    let mut dof_names: HashSet<String> = HashSet::new();
    for i in 0..n {
        let l = entry_line(&mut r, "dofs", n, i, |l| is_section(l) || is_limit(l))?;
        let prev = sk.dofs.last().map(|d| d.name.clone());
        let dof = parse_dof(&mut r, &l, prev.as_deref(), &names, &sk.joints, &axis_len)?;
        if !dof_names.insert(dof.name.clone()) {
            return Err(l.error(
                ErrorKind::InvalidValue,
                "dof.name",
                format!("DOF `{}` defined twice", dof.name),
            ));
        }
        sk.dofs.push(dof);
    }

    // `textureEntries:` is optional (older files end after the DOFs); anything else here means
    // the DOF count was too small.
    if let Some(l) = r.next_line() {
        if l.tokens[0] != "textureEntries:" {
            return Err(l.error(
                ErrorKind::CountMismatch,
                "dofs",
                format!("more DOF blocks than the declared {n}"),
            ));
        }
        l.expect_len(2, "textureEntries")?;
        let t = l.usize(1, "textureEntries")?;
        for _ in 0..t {
            let e = r.expect_line("texture entry")?;
            e.usize(0, "texture entry.id")?;
            if (e.len() - 1) % 3 != 0 {
                return Err(e.error(
                    ErrorKind::CountMismatch,
                    "texture entry",
                    "coefficients must come in RGB triples",
                ));
            }
            for k in 1..e.len() {
                e.f32(k, "texture entry.coefficient")?;
            }
        }
        if let Some(extra) = r.next_line() {
            return Err(extra.error(
                ErrorKind::CountMismatch,
                "textureEntries",
                format!("more texture entries than the declared {t}"),
            ));
        }
    }
    Ok(sk)
}

/// Reads a section keyword line such as `joints: N` / `scaling joints: N`, returns `N`.
fn section_count(r: &mut LineReader, keyword: &[&str], field: &str) -> Result<usize> {
    let l = r.expect_line(field)?;
    for (i, k) in keyword.iter().enumerate() {
        l.expect_keyword(i, k, field)?;
    }
    l.expect_len(keyword.len() + 1, field)?;
    l.usize(keyword.len(), field)
}

/// The `i`-th of `n` entry lines of `section`; a line that `starts_next` recognises as the
/// following section means the section holds fewer entries than declared.
fn entry_line<'a>(
    r: &mut LineReader<'a>,
    section: &str,
    n: usize,
    i: usize,
    starts_next: impl Fn(&Line) -> bool,
) -> Result<Line<'a>> {
    let l = r.expect_line(section)?;
    if starts_next(&l) {
        return Err(l.error(
            ErrorKind::CountMismatch,
            section,
            format!("declared {n} entries, found {i}"),
        ));
    }
    Ok(l)
}

fn is_section(l: &Line) -> bool {
    matches!(l.tokens[0], "markers:" | "dofs:" | "textureEntries:")
        || (l.tokens[0] == "scaling" && l.tokens.get(1) == Some(&"joints:"))
}

fn is_limit(l: &Line) -> bool {
    matches!(l.tokens[0], "limits" | "nolimits")
}

fn lookup(l: &Line, names: &HashMap<&str, usize>, name: &str, field: &str) -> Result<usize> {
    names.get(name).copied().ok_or_else(|| {
        l.error(
            ErrorKind::UnknownName,
            field,
            format!("`{name}` is not a joint"),
        )
    })
}

/// `name joint point ox oy oz [size [r g b]]` or `name joint oriented ox oy oz qw qx qy qz size`.
fn parse_marker(l: &Line, names: &HashMap<&str, usize>) -> Result<Marker> {
    l.expect_len_in(&[6, 7, 10, 11], "marker")?;
    let joint = lookup(l, names, l.tokens[1], "marker.joint")?;
    let offset = Vec3::new(
        l.mm(3, "marker.offset")?,
        l.mm(4, "marker.offset")?,
        l.mm(5, "marker.offset")?,
    );
    let mut m = Marker {
        name: l.tokens[0].to_string(),
        joint,
        offset,
        size: 0.0,
        color: Vec3::ONE,
        orientation: None,
    };
    match (l.tokens[2], l.len()) {
        ("point", 6 | 7 | 10) => {
            if l.len() >= 7 {
                m.size = l.mm(6, "marker.size")?;
            }
            if l.len() == 10 {
                m.color = Vec3::new(
                    l.f32(7, "marker.color")?,
                    l.f32(8, "marker.color")?,
                    l.f32(9, "marker.color")?,
                );
            }
        }
        ("oriented", 11) => {
            let mut q = [0.0; 4];
            for (k, v) in q.iter_mut().enumerate() {
                *v = l.f32(6 + k, "marker.orientation")?;
            }
            let n = q.iter().map(|v| v * v).sum::<f32>().sqrt();
            if !(n > 1e-12 && n.is_finite()) {
                return Err(l.error(
                    ErrorKind::InvalidValue,
                    "marker.orientation",
                    "zero quaternion",
                ));
            }
            m.orientation = Some(q.map(|v| v / n));
            m.size = l.mm(10, "marker.size")?;
        }
        (t, k) => {
            return Err(l.error(
                ErrorKind::CountMismatch,
                "marker",
                format!("marker type `{t}` with {k} tokens"),
            ));
        }
    }
    Ok(m)
}

/// A DOF block: `name n`, a limits line, `n` lines `joint weight`.
/// `prev` is the previous DOF's name, blamed when `head` turns out to be one of its joint lines.
fn parse_dof(
    r: &mut LineReader,
    head: &Line,
    prev: Option<&str>,
    names: &HashMap<&str, usize>,
    joints: &[Joint],
    axis_len: &[f32],
) -> Result<Dof> {
    head.expect_len(2, "dof")?;
    let name = head.tokens[0];
    let l = r.expect_line("dof.limits")?;
    if let (false, Some(prev), true) = (is_limit(&l), prev, names.contains_key(name)) {
        let msg = format!(
            "DOF `{prev}` has more joint lines than declared (no limits line after `{name}`)"
        );
        return Err(head.error(ErrorKind::CountMismatch, "dof.count", msg));
    }
    let n = head.usize(1, "dof.count")?;
    let limits = match (l.tokens[0], l.len()) {
        ("nolimits", 1) => None,
        ("limits", 3) => Some((l.f32(1, "dof.limits")?, l.f32(2, "dof.limits")?)),
        ("limits" | "nolimits", _) => {
            return Err(l.error(
                ErrorKind::CountMismatch,
                "dof.limits",
                "`limits lo hi` or `nolimits`",
            ))
        }
        (t, _) => {
            return Err(l.error(
                ErrorKind::Syntax,
                "dof.limits",
                format!("expected `limits` or `nolimits`, found `{t}`"),
            ))
        }
    };
    let mut out = Vec::new();
    for k in 0..n {
        let l = r.expect_line("dof.joint")?;
        // A DOF header has the same shape as a joint line; the limits line after it gives it away.
        if is_section(&l) || r.peek_line().is_some_and(is_limit) {
            return Err(l.error(
                ErrorKind::CountMismatch,
                "dof.count",
                format!("DOF `{name}` declares {n} joints, found {k}"),
            ));
        }
        l.expect_len(2, "dof.joint")?;
        let j = lookup(&l, names, l.tokens[0], "dof.joint")?;
        let w = l.f32(1, "dof.weight")?;
        let w = match joints[j].kind {
            JointKind::Revolute => w,
            JointKind::Prismatic => (f64::from(w) * 0.001 * f64::from(axis_len[j])) as f32,
        };
        out.push((j, w));
    }
    Ok(Dof {
        name: name.to_string(),
        limits,
        joints: out,
    })
}

/// Writes `skeleton` as a `.skeleton` file in millimetres (the inverse of [`read_skeleton`]).
/// Fails with [`ErrorKind::InvalidValue`] for a skeleton whose indices are inconsistent
/// (parent not before the child, DOF or marker joint out of range).
pub fn write_skeleton(path: &Path, skeleton: &Skeleton) -> Result<()> {
    let text = format_skeleton(skeleton).map_err(|m| {
        InputError::new(
            ErrorKind::InvalidValue,
            path,
            ddc_core::Location::File,
            "skeleton",
            m,
        )
    })?;
    write_lines(path, &text)
}

fn format_skeleton(sk: &Skeleton) -> std::result::Result<String, String> {
    let name = |j: usize| {
        sk.joints
            .get(j)
            .map(|j| j.name.as_str())
            .ok_or(format!("joint index {j} out of range"))
    };
    let mut s = format!("{HEADER}\njoints: {}\n", sk.joints.len());
    for (i, j) in sk.joints.iter().enumerate() {
        let parent = match j.parent {
            None => "none",
            Some(p) if p < i => name(p)?,
            Some(p) => return Err(format!("joint {i} has parent {p}, not listed before it")),
        };
        let kind = if j.kind == JointKind::Revolute {
            "revolute"
        } else {
            "prismatic"
        };
        let o = j.offset;
        let a = j.axis;
        let _ = writeln!(
            s,
            "{} {kind} {parent} {} {} {} {} {} {} {}",
            j.name,
            fmt_f32(m_to_mm(o.x)),
            fmt_f32(m_to_mm(o.y)),
            fmt_f32(m_to_mm(o.z)),
            fmt_f32(a.x),
            fmt_f32(a.y),
            fmt_f32(a.z),
            fmt_f32(j.scale)
        );
    }
    let _ = writeln!(s, "markers: {}", sk.markers.len());
    for m in &sk.markers {
        let o = m.offset.to_array().map(|v| fmt_f32(m_to_mm(v))).join(" ");
        let size = fmt_f32(m_to_mm(m.size));
        let _ = match m.orientation {
            None => {
                let c = m.color.to_array().map(fmt_f32).join(" ");
                writeln!(s, "{} {} point {o} {size} {c}", m.name, name(m.joint)?)
            }
            Some(q) => writeln!(
                s,
                "{} {} oriented {o} {} {size}",
                m.name,
                name(m.joint)?,
                q.map(fmt_f32).join(" ")
            ),
        };
    }
    let _ = writeln!(s, "scaling joints: {}", sk.scaling_joints.len());
    for g in &sk.scaling_joints {
        let _ = writeln!(s, "{} {}", g.name, g.joints.len());
        for &j in &g.joints {
            let _ = writeln!(s, "  {}", name(j)?);
        }
    }
    let _ = writeln!(s, "dofs: {}", sk.dofs.len());
    for d in &sk.dofs {
        let _ = writeln!(s, "{} {}", d.name, d.joints.len());
        let _ = match d.limits {
            Some((lo, hi)) => writeln!(s, "  limits {} {}", fmt_f32(lo), fmt_f32(hi)),
            None => writeln!(s, "  nolimits"),
        };
        for &(j, w) in &d.joints {
            let joint = sk
                .joints
                .get(j)
                .ok_or(format!("DOF `{}` names joint {j}, out of range", d.name))?;
            let w = match joint.kind {
                JointKind::Revolute => w,
                JointKind::Prismatic => m_to_mm(w),
            };
            let _ = writeln!(s, "  {} {}", joint.name, fmt_f32(w));
        }
    }
    s.push_str("textureEntries: 0\n");
    Ok(s)
}
