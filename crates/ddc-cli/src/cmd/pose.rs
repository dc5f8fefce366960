//! `ddc pose CHARACTER --motion FILE --frame N [--skinning dqs|lbs] --out FILE.ply|.obj`

use super::motion_arg::{extension, frame_dofs, read_motion};
use anyhow::{bail, Result};
use ddc_character::graph::GraphParams;
use ddc_character::load::LoadOptions;
use ddc_character::skinning::Skinning;
use ddc_character::Character;
use ddc_formats::{obj, ply};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// A `.character` (Skeletool) or `.glb`/`.gltf` file.
    character: PathBuf,
    /// `FILE.motion`, `FILE.bvh`, or `FILE.glb[#CLIP]` (a clip by name or index).
    #[arg(long)]
    motion: String,
    /// Frame index (0-based, in file order).
    #[arg(long, default_value_t = 0)]
    frame: usize,
    #[arg(long, value_enum, default_value_t = SkinningArg::Dqs)]
    skinning: SkinningArg,
    /// Metres per BVH unit (0.01 for centimetres).
    #[arg(long, default_value_t = ddc_formats::bvh::CENTIMETRES)]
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
    // Posing needs no embedded graph: build the smallest one to keep loading fast.
    let options = LoadOptions {
        graph_obj: None,
        graph_params: Some(GraphParams {
            target_nodes: 1,
            ..GraphParams::default()
        }),
    };
    let character = Character::load_with(&args.character, &options)?;
    let motion = read_motion(&args.motion, args.bvh_scale)?;
    let dofs = frame_dofs(&character, &motion, args.frame)?;
    let method = match args.skinning {
        SkinningArg::Dqs => Skinning::Dqs,
        SkinningArg::Lbs => Skinning::Lbs,
    };
    let mut mesh = character.mesh.clone();
    mesh.positions = character.pose(&dofs, method)?;
    if !mesh.normals.is_empty() {
        mesh.normals = mesh.vertex_normals(&mesh.positions);
    }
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
