//! `ddc export --run RUN --motion FILE --format obj|ply|gltf --out PATH`: the trained character
//! driven by a motion (retargeted when it is not on the character's own skeleton).
//!
//! - `obj`, `ply`: a folder `PATH` of one mesh per frame (`frame_00000.obj`, …), uvs kept, the
//!   static texture beside them (`texture.png`, named by each OBJ's material);
//! - `gltf`: one glTF 2.0 binary `PATH` (`.glb`): the mesh at the first frame, the learned
//!   per-frame deformation as morph targets with a step-interpolated weight track, the texture
//!   embedded ([`ddc_formats::gltf_morph`]).
//!
//! Nothing is written until every frame is posed; folders are filled under a temporary name
//! and renamed.

use super::trained::{pose_frames, DriveArgs, TrainedRun};
use anyhow::{bail, Context, Result};
use ddc_core::glam::Vec3;
use ddc_formats::{gltf_morph, obj, ply};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    drive: DriveArgs,
    /// Output format.
    #[arg(long, value_enum)]
    format: Format,
    /// Output: a folder (obj, ply; must not exist or be empty) or a `.glb` file (gltf).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    Obj,
    Ply,
    Gltf,
}

/// The character's texture as PNG bytes.
fn texture_png(run: &TrainedRun) -> Result<Option<Vec<u8>>> {
    let Some(t) = run.weights.character.texture.as_ref() else {
        return Ok(None);
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    t.write_to(&mut bytes, image::ImageFormat::Png)
        .context("encode the texture as PNG")?;
    Ok(Some(bytes.into_inner()))
}

pub fn run(args: &Args) -> Result<()> {
    let out = &args.out;
    match args.format {
        Format::Gltf => {
            let ext = super::motion_arg::extension(out);
            if ext != "glb" {
                bail!(
                    "{}: --format gltf writes a binary glTF: --out must end in .glb",
                    out.display()
                );
            }
            if out.is_dir() {
                bail!("{}: is a folder", out.display());
            }
        }
        Format::Obj | Format::Ply => super::checks::empty_or_absent_folder(out)?,
    }
    let run = args.drive.open_run()?;
    super::checks::out_outside_capture(out, &run.data)?;
    super::checks::out_not_an_input(out, &super::checks::pose_inputs(None, &args.drive.motion))?;
    let motion = args.drive.motion(&run)?;
    let fps = if motion.fps > 0.0 {
        motion.fps
    } else {
        run.fps()
    };
    let bar = crate::progress::bar("pose", motion.frame_count() as u64);
    let mut frames: Vec<Vec<Vec3>> = Vec::with_capacity(motion.frame_count());
    pose_frames(&run, &motion, |_, v| {
        frames.push(v.to_vec());
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    let mesh = &run.weights.character.mesh;
    let png = texture_png(&run)?;
    match args.format {
        Format::Gltf => {
            gltf_morph::write_morph_glb(out, mesh, png.as_deref(), &frames, fps)?;
        }
        Format::Obj | Format::Ply => {
            let parent = out
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            std::fs::create_dir_all(parent)
                .with_context(|| format!("create {}", parent.display()))?;
            let tmp = tempfile::Builder::new()
                .prefix(".export-")
                .tempdir_in(parent)
                .with_context(|| format!("temporary folder in {}", parent.display()))?;
            let mut posed = mesh.clone();
            if let Some(png) = &png {
                ddc_core::atomic::write_atomic_bytes(&tmp.path().join("texture.png"), png)?;
                posed.texture_path = Some(PathBuf::from("texture.png"));
            }
            let bar = crate::progress::bar("write", frames.len() as u64);
            for (t, f) in frames.iter().enumerate() {
                posed.positions.clone_from(f);
                if !posed.normals.is_empty() {
                    posed.normals = posed.vertex_normals(f);
                }
                if args.format == Format::Obj {
                    obj::write_obj(&tmp.path().join(format!("frame_{t:05}.obj")), &posed)?;
                } else {
                    let path = tmp.path().join(format!("frame_{t:05}.ply"));
                    ply::write_ply(&path, &posed, ply::PlyEncoding::BinaryLittleEndian)?;
                }
                bar.inc(1);
            }
            bar.finish_and_clear();
            if out.exists() {
                std::fs::remove_dir(out).with_context(|| format!("replace {}", out.display()))?;
            }
            let kept = tmp.keep();
            std::fs::rename(&kept, out)
                .with_context(|| format!("move the meshes to {}", out.display()))?;
        }
    }
    eprintln!(
        "wrote {} ({} frames at {fps} fps, {} vertices, {})",
        out.display(),
        frames.len(),
        mesh.vertex_count(),
        run.networks()
    );
    Ok(())
}
