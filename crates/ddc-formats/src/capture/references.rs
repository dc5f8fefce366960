//! The files a capture's character names, checked by the [`PathGuard`] before any reader
//! opens them: for a Skeletool `.character` every keyword's path, `segmentation.txt` beside
//! it, the template's `mtllib` files and every texture those materials name; for a glTF
//! character (`.gltf`, `.glb`) every external buffer and image URI. Each is refused under
//! `groundTruth/` ([`CaptureLayoutError::GroundTruth`]) and, unless the guard allows it,
//! outside the capture ([`CaptureLayoutError::OutsideCapture`]), symlinks and `..` resolved.
//!
//! [`CaptureLayoutError::GroundTruth`]: super::CaptureLayoutError::GroundTruth
//! [`CaptureLayoutError::OutsideCapture`]: super::CaptureLayoutError::OutsideCapture

use super::error::Result;
use super::guard::PathGuard;
use std::path::{Path, PathBuf};

/// Checks every file the character at `character` names (see the module docs) with
/// `guard` ([`PathGuard::check_named`]: the ground truth and, unless the guard allows them,
/// paths outside the capture are refused), so a character pointing into `groundTruth/` is
/// refused before its reader opens anything. Files that do not exist are left for the reader
/// to report. Returns the rest-pose `.motion` a Skeletool character names, if any.
pub fn guard_character(character: &Path, guard: &PathGuard) -> Result<Option<PathBuf>> {
    guard_references(character, guard, true)
}

/// [`guard_character`]; `contain: false` checks only the ground truth (discovery, which
/// finds the rest pose before the loader's own, containing, check).
pub(crate) fn guard_references(
    character: &Path,
    guard: &PathGuard,
    contain: bool,
) -> Result<Option<PathBuf>> {
    let named = |p: &Path, by: &Path| -> Result<PathBuf> {
        if contain {
            guard.check_named(p, by)
        } else {
            guard.check(p)
        }
    };
    let ext = character
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext == "gltf" || ext == "glb" {
        for uri in gltf_refs(character, guard)? {
            named(&uri, character)?;
        }
        return Ok(None);
    }
    let text = guard.read_text(character)?;
    let dir = character.parent().unwrap_or(Path::new(""));
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .skip(1);
    let mut pose = None;
    while let (Some(key), Some(rel)) = (lines.next(), lines.next()) {
        let p = dir.join(rel.replace('\\', "/"));
        named(&p, character)?;
        let key = key.to_ascii_lowercase();
        if key == "mesh" && p.is_file() {
            for mtl in obj_refs(&p, &["mtllib"], guard)? {
                named(&mtl, &p)?;
                if mtl.is_file() {
                    for tex in obj_refs(&mtl, MTL_MAPS, guard)? {
                        named(&tex, &mtl)?;
                    }
                }
            }
        }
        if key == "pose" {
            pose = Some(p);
        }
    }
    named(&dir.join(crate::skeletool::SEGMENTATION_FILE), character)?;
    Ok(pose)
}

/// The MTL statements that name a texture file.
const MTL_MAPS: &[&str] = &[
    "map_Ka", "map_Kd", "map_Ks", "map_Ke", "map_Ns", "map_d", "map_bump", "map_Bump", "bump",
    "disp", "decal", "norm", "refl", "map_Pr", "map_Pm", "map_Ps",
];

/// Paths named after any of `keywords` in an OBJ or MTL file, resolved against its folder.
/// Options (`-s 1 1 1`, …) may precede the file name: then the name is the last token, as
/// the OBJ reader takes it.
fn obj_refs(path: &Path, keywords: &[&str], guard: &PathGuard) -> Result<Vec<PathBuf>> {
    let text = guard.read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    Ok(text
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let rest = keywords.iter().find_map(|k| {
                let rest = l.strip_prefix(k)?;
                rest.starts_with([' ', '\t']).then_some(rest.trim())
            })?;
            let name = if rest.starts_with('-') {
                rest.split_whitespace().last()?
            } else {
                rest
            };
            (!name.is_empty()).then(|| dir.join(name.replace('\\', "/")))
        })
        .collect())
}

/// The `uri` fields of a glTF document (JSON or GLB) that name files: every buffer's and
/// image's URI that is not a `data:` URI, percent-decoded and resolved against the file's
/// folder. A file whose JSON does not parse names nothing here: the importer reports it.
fn gltf_refs(path: &Path, guard: &PathGuard) -> Result<Vec<PathBuf>> {
    #[derive(serde::Deserialize)]
    struct Uri {
        uri: Option<String>,
    }
    #[derive(serde::Deserialize)]
    struct Doc {
        #[serde(default)]
        buffers: Vec<Uri>,
        #[serde(default)]
        images: Vec<Uri>,
    }
    let bytes = guard.read(path)?;
    let json = match bytes.get(..4) {
        Some(b"glTF") => match crate::gltf_import::load::check_glb(path, &bytes) {
            Ok((json, _)) => &bytes[json],
            Err(_) => return Ok(Vec::new()),
        },
        _ => &bytes[..],
    };
    let Ok(doc) = gltf::json::deserialize::from_slice::<Doc>(json) else {
        return Ok(Vec::new());
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    Ok(doc
        .buffers
        .iter()
        .chain(&doc.images)
        .filter_map(|u| u.uri.as_deref())
        .filter(|u| !u.starts_with("data:"))
        .map(|u| {
            let rel = crate::gltf_import::load::percent_decode(u).unwrap_or_else(|| u.into());
            dir.join(rel.replace('\\', "/"))
        })
        .collect())
}
