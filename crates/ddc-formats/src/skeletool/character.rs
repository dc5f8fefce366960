//! `.character` files: keyword lines (`skeleton`, `mesh`, `skin`, `pose`, and ddc's `graph`)
//! each followed by a path relative to the `.character` file's folder, plus `segmentation.txt`
//! beside it.

use super::graph::{read_graph, write_graph, GraphFile};
use super::skin::{read_skin_with_line, resolve_bones_at, write_skin};
use super::{
    read_motion, read_segmentation, read_skeleton, write_lines, write_motion, write_segmentation,
    write_skeleton,
};
use crate::obj::{read_obj_scaled, write_obj_scaled, SKELETOOL_OBJ_SCALE};
use crate::text::LineReader;
use ddc_core::error::Result;
use ddc_core::{ErrorKind, InputError, Location, Mesh, Motion, Skeleton, Skin};
use std::path::{Path, PathBuf};

/// Header written by [`write_character`]; `v0.3` and `v0.1` are read too.
const HEADER: &str = "skeletool character file v1.0";

/// Name of the per-vertex label file looked for beside a `.character` file.
pub const SEGMENTATION_FILE: &str = "segmentation.txt";

/// Everything a `.character` file references, in SI units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CharacterFiles {
    /// The skeleton (metres).
    pub skeleton: Skeleton,
    /// The template mesh (metres; Skeletool OBJs are millimetres).
    pub mesh: Mesh,
    /// Skinning weights, with `bone_joints` resolved against `skeleton` ([`super::resolve_bones`]).
    pub skin: Skin,
    /// The rest pose (DOF values), when the file names one.
    pub pose: Option<Motion>,
    /// Per-vertex labels from `segmentation.txt` beside the `.character` file, if present.
    pub segmentation: Option<Vec<u8>>,
    /// The embedded graph (`graph` keyword, a `.graph` file), when the file names one.
    pub graph: Option<GraphFile>,
    /// Where each part was read from (empty for a character built in memory).
    pub paths: CharacterPaths,
}

/// The files a `.character` resolved to.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CharacterPaths {
    /// The `.character` file itself.
    pub character: PathBuf,
    /// Its header line, e.g. `skeletool character file v1.0`.
    pub version: String,
    /// The `.skeleton` file.
    pub skeleton: PathBuf,
    /// The template `.obj` file.
    pub mesh: PathBuf,
    /// The `.skin` file.
    pub skin: PathBuf,
    /// The rest-pose `.motion` file.
    pub pose: Option<PathBuf>,
    /// `segmentation.txt`, when present.
    pub segmentation: Option<PathBuf>,
    /// The `.graph` file, when named.
    pub graph: Option<PathBuf>,
}

/// Reads a `.character` file and everything it references: skeleton, mesh (millimetres →
/// metres), skin (bones resolved to joints), optional rest pose, optional `segmentation.txt`.
///
/// Errors: [`ErrorKind::BadHeader`]; [`ErrorKind::MissingFile`] at the line naming a file that
/// does not exist, [`ErrorKind::Io`] there for one that is not a regular file (a device, a
/// folder) (field: its keyword); [`ErrorKind::Truncated`] when `skeleton`, `mesh` or
/// `skin` is not named, or the pose file holds no frame; [`ErrorKind::InvalidValue`] for a
/// keyword given twice;
/// [`ErrorKind::UnknownName`] in the `.skin` for a bone no joint matches;
/// [`ErrorKind::CountMismatch`] when skin, segmentation or pose disagree with the mesh's vertex
/// count or the skeleton's DOF count; and any error of the part readers.
pub fn read_character(path: &Path) -> Result<CharacterFiles> {
    let text = crate::text::read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut r = LineReader::new(path, &text);
    let head = r.expect_line("header")?;
    if !head
        .text
        .trim()
        .to_ascii_lowercase()
        .starts_with("skeletool character file")
    {
        let msg = format!("expected `{HEADER}`, found `{}`", head.text.trim());
        return Err(head.error(ErrorKind::BadHeader, "header", msg));
    }
    let mut found: [Option<PathBuf>; 5] = Default::default();
    const KEYS: [&str; 5] = ["skeleton", "mesh", "skin", "pose", "graph"];
    while let Some(k) = r.next_line() {
        let key = k.text.trim().to_ascii_lowercase();
        let p = r.expect_line(&key)?;
        // Files written on Windows use `\`; a `\` in a real file name is far rarer.
        let rel = PathBuf::from(p.text.trim().replace('\\', "/"));
        let full = dir.join(rel);
        let Some(slot) = KEYS.iter().position(|&x| x == key) else {
            continue; // Keywords of other versions name files this model does not use.
        };
        if found[slot].is_some() {
            return Err(k.error(
                ErrorKind::InvalidValue,
                KEYS[slot],
                format!("`{key}` given twice"),
            ));
        }
        match std::fs::metadata(&full) {
            Ok(m) if m.is_file() => {}
            Ok(_) => {
                let msg = format!("{} is not a regular file", full.display());
                return Err(p.error(ErrorKind::Io, KEYS[slot], msg));
            }
            Err(_) => {
                let msg = format!("{} does not exist", full.display());
                return Err(p.error(ErrorKind::MissingFile, KEYS[slot], msg));
            }
        }
        found[slot] = Some(full);
    }
    let [skeleton, mesh, skin, pose, graph] = found;
    let need = |p: Option<PathBuf>, key: &str| {
        p.ok_or_else(|| r.eof_error(key, format!("no `{key}` entry")))
    };
    let paths = CharacterPaths {
        character: path.to_path_buf(),
        version: head.text.trim().to_string(),
        skeleton: need(skeleton, "skeleton")?,
        mesh: need(mesh, "mesh")?,
        skin: need(skin, "skin")?,
        pose,
        // Present when anything of that name exists: a device or folder there is an error.
        segmentation: Some(dir.join(SEGMENTATION_FILE)).filter(|p| p.exists()),
        graph,
    };

    let skeleton = read_skeleton(&paths.skeleton)?;
    let mesh = read_obj_scaled(&paths.mesh, SKELETOOL_OBJ_SCALE)?;
    let (mut skin, bones_line) = read_skin_with_line(&paths.skin)?;
    skin.bone_joints = resolve_bones_at(&skin, &skeleton, &paths.skin, Location::Line(bones_line))?;
    let n = mesh.vertex_count();
    if skin.influences.len() != n {
        let msg = format!(
            "{} weight lines for {n} mesh vertices",
            skin.influences.len()
        );
        return Err(InputError::new(
            ErrorKind::CountMismatch,
            &paths.skin,
            Location::File,
            "vertex weights",
            msg,
        ));
    }
    let pose = match &paths.pose {
        Some(p) => {
            let m = read_motion(p)?;
            if m.frames.is_empty() {
                let msg = "the rest-pose file holds no frame";
                return Err(InputError::new(
                    ErrorKind::Truncated,
                    p,
                    Location::File,
                    "frame",
                    msg,
                ));
            }
            let d = skeleton.dofs.len();
            if let Some((k, f)) = m.frames.iter().enumerate().find(|(_, f)| f.len() != d) {
                let msg = format!(
                    "frame {k} has {} values, the skeleton has {d} DOFs",
                    f.len()
                );
                return Err(InputError::new(
                    ErrorKind::CountMismatch,
                    p,
                    Location::File,
                    "frame",
                    msg,
                ));
            }
            Some(m)
        }
        None => None,
    };
    let segmentation = match &paths.segmentation {
        Some(p) => {
            let s = read_segmentation(p)?;
            if s.len() != n {
                let msg = format!("{} labels for {n} mesh vertices", s.len());
                return Err(InputError::new(
                    ErrorKind::CountMismatch,
                    p,
                    Location::File,
                    "label",
                    msg,
                ));
            }
            Some(s)
        }
        None => None,
    };
    let graph = match &paths.graph {
        Some(p) => {
            let g = read_graph(p)?;
            if let Some((k, v)) = g
                .node_vertex
                .iter()
                .enumerate()
                .find(|(_, &v)| v as usize >= n)
            {
                let msg = format!("node {k} sits on vertex {v} of a template of {n} vertices");
                return Err(InputError::new(
                    ErrorKind::IndexOutOfRange,
                    p,
                    Location::File,
                    "vertex",
                    msg,
                ));
            }
            Some(g)
        }
        None => None,
    };
    Ok(CharacterFiles {
        skeleton,
        mesh,
        skin,
        pose,
        segmentation,
        graph,
        paths,
    })
}

/// Writes `dir/stem.character` with `stem.skeleton`, `stem.obj` (millimetres; plus
/// `stem.obj.mtl` when the mesh has a texture), `stem.skin`, `stem.motion` (when `pose` is
/// set), `segmentation.txt` (when `segmentation` is set) and `stem.graph` (when `graph` is
/// set). `files.paths` is ignored. The
/// `.character` file is written last, so it never names a file that is not there yet.
pub fn write_character(dir: &Path, stem: &str, files: &CharacterFiles) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| InputError::io(dir, &e))?;
    let name = |ext: &str| format!("{stem}.{ext}");
    write_skeleton(&dir.join(name("skeleton")), &files.skeleton)?;
    write_obj_scaled(&dir.join(name("obj")), &files.mesh, SKELETOOL_OBJ_SCALE)?;
    write_skin(&dir.join(name("skin")), &files.skin)?;
    let mut s = format!(
        "{HEADER}\nskeleton\n  {}\nmesh\n  {}\nskin\n  {}\n",
        name("skeleton"),
        name("obj"),
        name("skin")
    );
    if let Some(pose) = &files.pose {
        write_motion(&dir.join(name("motion")), pose)?;
        s.push_str(&format!("pose\n  {}\n", name("motion")));
    }
    if let Some(seg) = &files.segmentation {
        write_segmentation(&dir.join(SEGMENTATION_FILE), seg)?;
    }
    if let Some(graph) = &files.graph {
        write_graph(&dir.join(name("graph")), graph)?;
        s.push_str(&format!("graph\n  {}\n", name("graph")));
    }
    write_lines(&dir.join(name("character")), &s)
}
