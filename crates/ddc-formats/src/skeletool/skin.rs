//! `.skin` files (Skeletool character skinning file V1.0) and the bone → joint rule.

use super::{fmt_f32, write_lines};
use crate::text::LineReader;
use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError, Location, Skeleton, Skin};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str = "Skeletool character skinning file V1.0";

/// Most `(bone, weight)` pairs one vertex may carry.
pub const MAX_INFLUENCES: usize = 6;

/// Reads a `.skin` file. `bone_joints` stays empty (see [`resolve_bones`]).
///
/// Each vertex line is `vid b0 w0 b1 w1 …` with `vid` counting up from 0 and at most
/// [`MAX_INFLUENCES`] pairs. Errors: [`ErrorKind::BadHeader`] (header, `bones:` or
/// `vertex weights:` missing), [`ErrorKind::CountMismatch`] (unpaired token, too many pairs),
/// [`ErrorKind::InvalidValue`] (vertex id out of sequence), [`ErrorKind::IndexOutOfRange`]
/// (bone index not in the bone list), [`ErrorKind::Syntax`] / [`ErrorKind::NonFinite`].
pub fn read_skin(path: &Path) -> Result<Skin> {
    read_skin_with_line(path).map(|(s, _)| s)
}

/// [`read_skin`], also returning the line number of the bone names (for error reports).
pub(crate) fn read_skin_with_line(path: &Path) -> Result<(Skin, usize)> {
    let text = crate::text::read_text(path)?;
    let mut r = LineReader::new(path, &text);
    r.expect_header(HEADER)?;
    let l = r.expect_line("bones:")?;
    if l.text.trim() != "bones:" {
        return Err(l.error(
            ErrorKind::BadHeader,
            "bones:",
            format!("expected `bones:`, found `{}`", l.text.trim()),
        ));
    }
    let names = r.expect_line("bones")?;
    let bones_line = names.number;
    let bones: Vec<String> = names.tokens.iter().map(|s| s.to_string()).collect();
    if bones.len() > usize::from(u16::MAX) + 1 {
        return Err(names.error(ErrorKind::Unsupported, "bones", "more than 65536 bones"));
    }
    let l = r.expect_line("vertex weights:")?;
    if !crate::text::header_matches(l.text, "vertex weights:") {
        return Err(l.error(
            ErrorKind::BadHeader,
            "vertex weights:",
            format!("expected `vertex weights:`, found `{}`", l.text.trim()),
        ));
    }
    let mut influences = Vec::new();
    while let Some(l) = r.next_line() {
        let vid = l.usize(0, "vertex id")?;
        if vid != influences.len() {
            let msg = format!("vertex id {vid}, expected {}", influences.len());
            return Err(l.error(ErrorKind::InvalidValue, "vertex id", msg));
        }
        if l.len() % 2 == 0 {
            return Err(l.error(
                ErrorKind::CountMismatch,
                "vertex weights",
                "bone index without a weight",
            ));
        }
        let pairs = (l.len() - 1) / 2;
        if pairs > MAX_INFLUENCES {
            let msg = format!("{pairs} influences, at most {MAX_INFLUENCES} supported");
            return Err(l.error(ErrorKind::CountMismatch, "vertex weights", msg));
        }
        let mut v = Vec::with_capacity(pairs);
        for p in 0..pairs {
            let b = l.usize(1 + 2 * p, "bone")?;
            if b >= bones.len() {
                let msg = format!("bone index {b}, the file lists {} bones", bones.len());
                return Err(l.error(ErrorKind::IndexOutOfRange, "bone", msg));
            }
            v.push((b as u16, l.f32(2 + 2 * p, "weight")?));
        }
        influences.push(v);
    }
    Ok((
        Skin {
            bones,
            influences,
            ..Skin::default()
        },
        bones_line,
    ))
}

/// Writes a `.skin` file from `skin.bones` and `skin.influences` (the other fields are not part
/// of the format). [`ErrorKind::InvalidValue`] for a bone index outside `bones`.
pub fn write_skin(path: &Path, skin: &Skin) -> Result<()> {
    let mut s = format!(
        "{HEADER}\nbones:\n{}\nvertex weights:\n",
        skin.bones.join(" ")
    );
    for (i, v) in skin.influences.iter().enumerate() {
        let _ = write!(s, "{i}");
        for &(b, w) in v {
            if usize::from(b) >= skin.bones.len() {
                let msg = format!("vertex {i} names bone {b}, only {} bones", skin.bones.len());
                return Err(InputError::new(
                    ErrorKind::InvalidValue,
                    path,
                    Location::File,
                    "influences",
                    msg,
                ));
            }
            let _ = write!(s, " {b} {}", fmt_f32(w));
        }
        s.push('\n');
    }
    write_lines(path, &s)
}

/// The joint each skin bone follows: the **last** joint whose name before its first `_` equals
/// the bone name (bone `Spine4` → joint `Spine4_rx` when `Spine4_rz`… precede it), because that
/// joint carries the bone's full transform. [`ErrorKind::UnknownName`] (field `bones`) for a
/// bone no joint matches.
pub fn resolve_bones(skin: &Skin, skeleton: &Skeleton) -> Result<Vec<usize>> {
    resolve_bones_at(skin, skeleton, Path::new(""), Location::File)
}

pub(crate) fn resolve_bones_at(
    skin: &Skin,
    skeleton: &Skeleton,
    file: &Path,
    at: Location,
) -> Result<Vec<usize>> {
    // The last joint of each name prefix, built once (a scan of all joints per bone made a
    // skin of many bones on a skeleton of many joints quadratic).
    let mut last: HashMap<&str, usize> = HashMap::with_capacity(skeleton.joints.len());
    for (i, j) in skeleton.joints.iter().enumerate() {
        last.insert(j.name.split('_').next().unwrap_or(""), i);
    }
    skin.bones
        .iter()
        .map(|bone| {
            last.get(bone.as_str()).copied().ok_or_else(|| {
                let msg = format!("bone `{bone}` matches no joint name before `_`");
                InputError::new(ErrorKind::UnknownName, file, at.clone(), "bones", msg)
            })
        })
        .collect()
}
