//! `ddc pose CHARACTER --motion FILE --frame N [--skinning dqs|lbs] --out FILE.ply|.obj`: the
//! skinned template (no learned deformation).
//!
//! `ddc pose --run RUN [--data DIR] --motion FILE --frame N --out FILE.ply|.obj`: the trained
//! character — EGNet and, when the run has a `delta` checkpoint, DeltaNet from the run's newest
//! checkpoints, evaluated by the runtime on the motion window of frame N (first-frame
//! padding), then Eq. 2–3 with DQS.
//!
//! `ddc pose --bundle FILE.ddcb --motion FILE --frame N --out FILE`: the same for the trained
//! character of a bundle (`ddc export --format bundle`).

use super::motion_arg::{extension, frame_dofs, read_motion};
use super::trained::{Trained, TrainedRun};
use anyhow::{bail, Result};
use ddc_character::graph::GraphParams;
use ddc_character::load::LoadOptions;
use ddc_character::skinning::Skinning;
use ddc_character::Character;
use ddc_core::{Mesh, Motion};
use ddc_formats::{obj, ply};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// A `.character` (Skeletool) or `.glb`/`.gltf` file (skinning only; or give `--run` or
    /// `--bundle`).
    #[arg(required_unless_present_any = ["run", "bundle"], conflicts_with_all = ["run", "bundle"])]
    character: Option<PathBuf>,
    /// A run folder written by `ddc train`: pose the trained character instead.
    #[arg(long, conflicts_with = "bundle")]
    run: Option<PathBuf>,
    /// A bundle written by `ddc export --format bundle`: pose its trained character.
    #[arg(long)]
    bundle: Option<PathBuf>,
    /// The run's capture folder (default: the one the run was trained on).
    #[arg(long, requires = "run")]
    data: Option<PathBuf>,
    /// `FILE.motion`, `FILE.bvh`, or `FILE.glb[#CLIP]` (a clip by name or index).
    #[arg(long)]
    motion: String,
    /// Frame index (0-based, in file order).
    #[arg(long, default_value_t = 0)]
    frame: usize,
    /// Skinning of the template (without `--run`; a trained character uses DQS, as trained).
    #[arg(long, value_enum, default_value_t = SkinningArg::Dqs)]
    skinning: SkinningArg,
    /// Metres per BVH unit (0.01 for centimetres).
    #[arg(long, default_value_t = ddc_formats::bvh::CENTIMETRES, value_parser = super::checks::bvh_scale)]
    bvh_scale: f32,
    /// Output mesh: `.ply` (binary) or `.obj` (with uvs).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SkinningArg {
    Dqs,
    Lbs,
}

pub fn run(args: &Args) -> Result<()> {
    let out_ext = extension(&args.out);
    if out_ext != "ply" && out_ext != "obj" {
        bail!("{}: --out must end in .ply or .obj", args.out.display());
    }
    let mut inputs = super::checks::pose_inputs(args.character.as_deref(), &args.motion);
    inputs.extend(args.bundle.iter().cloned());
    super::checks::out_not_an_input(&args.out, &inputs)?;
    let motion = read_motion(&args.motion, args.bvh_scale)?;
    let mesh = match (&args.run, &args.bundle, &args.character) {
        (Some(run), _, _) => {
            let trained = Trained::Run(TrainedRun::open(run, args.data.as_deref())?);
            trained_pose(&trained, &motion, args.frame)?
        }
        (None, Some(bundle), _) => {
            trained_pose(&Trained::open_bundle(bundle)?, &motion, args.frame)?
        }
        (None, None, Some(path)) => skinned_pose(path, &motion, args.frame, args.skinning)?,
        (None, None, None) => bail!("give a CHARACTER, --run or --bundle"),
    };
    if out_ext == "ply" {
        ply::write_ply(&args.out, &mesh, ply::PlyEncoding::BinaryLittleEndian)?;
    } else {
        obj::write_obj(&args.out, &mesh)?;
    }
    eprintln!(
        "wrote {} ({} vertices, frame {} of {})",
        args.out.display(),
        mesh.vertex_count(),
        args.frame,
        motion.frame_count()
    );
    Ok(())
}

fn skinned_pose(path: &Path, motion: &Motion, frame: usize, skinning: SkinningArg) -> Result<Mesh> {
    // Posing needs no embedded graph: build the smallest one to keep loading fast.
    let options = LoadOptions {
        graph_obj: None,
        graph_params: Some(GraphParams {
            target_nodes: 1,
            ..GraphParams::default()
        }),
    };
    let character = Character::load_with(path, &options)?;
    let dofs = frame_dofs(&character, motion, frame)?;
    let method = match skinning {
        SkinningArg::Dqs => Skinning::Dqs,
        SkinningArg::Lbs => Skinning::Lbs,
    };
    let mut mesh = character.mesh.clone();
    mesh.positions = character.pose(&dofs, method)?;
    if !mesh.normals.is_empty() {
        mesh.normals = mesh.vertex_normals(&mesh.positions);
    }
    Ok(mesh)
}

/// The trained character of `trained` at `frame` of `motion`, through the runtime.
fn trained_pose(trained: &Trained, motion: &Motion, frame: usize) -> Result<Mesh> {
    let character = trained.character();
    let first = frame.saturating_sub(trained.frames_before());
    let window = (first..=frame)
        .map(|f| frame_dofs(character, motion, f))
        .collect::<Result<Vec<_>>>()?;
    let mut runtime = trained.runtime()?;
    let mut mesh = character.mesh.clone();
    mesh.positions = runtime.frame(&window, window.len() - 1)?.to_vec();
    if !mesh.normals.is_empty() {
        mesh.normals = mesh.vertex_normals(&mesh.positions);
    }
    eprintln!("trained character: {}", trained.networks());
    Ok(mesh)
}
