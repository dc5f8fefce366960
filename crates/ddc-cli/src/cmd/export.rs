//! `ddc export --run RUN --motion FILE --format obj|ply|gltf|bundle --out PATH`: the trained character
//! driven by a motion (retargeted when it is not on the character's own skeleton); `--bundle
//! FILE.ddcb` instead of `--run` drives the character of a bundle.
//!
//! - `obj`, `ply`: a folder `PATH` of one mesh per frame (`frame_00000.obj`, …), uvs kept, the
//!   static texture beside them (`texture.png`, named by each OBJ's material);
//! - `gltf`: one glTF 2.0 binary `PATH` (`.glb`): the mesh at the first frame, the learned
//!   per-frame deformation as morph targets with a step-interpolated weight track, the texture
//!   embedded ([`ddc_formats::gltf_morph`]);
//! - `bundle` (`ddc export --run RUN --format bundle --out FILE.ddcb`, no motion): the trained
//!   character itself as one versioned file the runtime loads without the run folder
//!   ([`ddc_runtime::bundle`]).
//!
//! Nothing is written until every frame is posed; folders are filled under a temporary name
//! and renamed.

use super::trained::{pose_frames, DriveArgs, Trained};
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
    /// Output: a folder (obj, ply; must not exist or be empty), a `.glb` file (gltf) or a
    /// `.ddcb` file (bundle).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    Obj,
    Ply,
    Gltf,
    Bundle,
}

impl Format {
    fn name(self) -> &'static str {
        match self {
            Format::Obj => "obj",
            Format::Ply => "ply",
            Format::Gltf => "gltf",
            Format::Bundle => "bundle",
        }
    }
}

/// The character's texture as PNG bytes.
fn texture_png(run: &Trained) -> Result<Option<Vec<u8>>> {
    let Some(t) = run.character().texture.as_ref() else {
        return Ok(None);
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    t.write_to(&mut bytes, image::ImageFormat::Png)
        .context("encode the texture as PNG")?;
    Ok(Some(bytes.into_inner()))
}

/// Refuses an `out` of the wrong extension (`what` the format's file) or that is a folder.
fn out_file(out: &Path, ext: &str, what: &str) -> Result<()> {
    if super::motion_arg::extension(out) != ext {
        bail!("{}: {what}: --out must end in .{ext}", out.display());
    }
    if out.is_dir() {
        bail!("{}: is a folder", out.display());
    }
    Ok(())
}

pub fn run(args: &Args) -> Result<()> {
    let out = &args.out;
    let what = format!("--format {}", args.format.name());
    match args.format {
        Format::Gltf => out_file(out, "glb", "--format gltf writes a binary glTF")?,
        Format::Bundle => {
            out_file(
                out,
                ddc_runtime::bundle::EXTENSION,
                "--format bundle writes a bundle",
            )?;
            if args.drive.bundle.is_some() {
                bail!("--format bundle writes the bundle of a run: give --run RUN, not --bundle");
            }
        }
        Format::Obj | Format::Ply => super::checks::empty_or_absent_folder(out)?,
    }
    if args.format != Format::Bundle {
        args.drive.motion_spec(&what)?;
    }
    let run = args.drive.open()?;
    if let Some(data) = run.capture_dir() {
        super::checks::out_outside_capture(out, data)?;
    }
    super::checks::out_not_an_input(out, &args.drive.inputs())?;
    if args.format == Format::Bundle {
        return write_bundle(&run, args);
    }
    let motion = args.drive.motion(&run, &what)?;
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
    let mesh = &run.character().mesh;
    let png = texture_png(&run)?;
    match args.format {
        // Written above, before any posing.
        Format::Bundle => {}
        Format::Gltf => {
            gltf_morph::write_morph_glb(out, mesh, png.as_deref(), &frames, fps)?;
        }
        Format::Obj | Format::Ply => {
            let tmp = super::staging::Staged::new(out, "export")?;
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
            tmp.finish()?;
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

/// `--format bundle`: the run's trained character as one file.
fn write_bundle(run: &Trained, args: &Args) -> Result<()> {
    let Trained::Run(trained) = run else {
        bail!("--format bundle writes the bundle of a run: give --run RUN");
    };
    if args.drive.motion.is_some() || args.drive.map.is_some() {
        eprintln!(
            "note: --format bundle writes the character itself: --motion and --map are not used"
        );
    }
    let bundle = trained.bundle()?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("create {}", parent.display()))?;
    }
    bundle.write(&args.out)?;
    let bytes = std::fs::metadata(&args.out).map(|m| m.len()).unwrap_or(0);
    let c = &bundle.character;
    let networks = match &bundle.texnet {
        Some(t) => format!("{} + TexNet {}²", bundle.networks(), t.arch.size),
        None => bundle.networks().to_string(),
    };
    eprintln!(
        "wrote {} ({:.1} MB, format {}.{}: {}, {} vertices, {} graph nodes, {} DOFs, {} cameras{})",
        args.out.display(),
        bytes as f64 / 1e6,
        ddc_runtime::bundle::VERSION_MAJOR,
        ddc_runtime::bundle::VERSION_MINOR,
        networks,
        c.vertex_count(),
        c.graph.node_count(),
        c.dof_count(),
        bundle.cameras.len(),
        if bundle.lighting.is_some() {
            " with their lighting"
        } else {
            ", no lighting"
        }
    );
    Ok(())
}
