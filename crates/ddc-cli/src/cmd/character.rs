//! `ddc character build --from FILE.glb|.gltf|.character --out DIR [--config FILE.toml]`: the
//! trainable character in the Skeletool layout ([`ddc_character::build`]): `.character`,
//! `.skeleton`, `.skin`, `.obj` with uvs and its texture, the rest pose, the embedded graph
//! (`.graph`) and `segmentation.txt`. The folder is filled under a temporary name and renamed,
//! then read back as training would read it.

use anyhow::{bail, Context, Result};
use ddc_character::build::{build_character, write_built, BuildConfig, Origin};
use ddc_character::Character;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Build the trainable character files from a rigged glTF or a `.character`.
    Build(BuildArgs),
}

#[derive(clap::Args)]
struct BuildArgs {
    /// The rigged character: `.glb`, `.gltf` (a skinned mesh) or `.character`.
    #[arg(long)]
    from: PathBuf,
    /// The folder to write (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    /// TOML laid over the defaults: `name`, `[graph] nodes`, `[segmentation] from_names`,
    /// `[segmentation.bones] "BONE" = "left_leg" | LABEL`, `[texture] size`.
    #[arg(long)]
    config: Option<PathBuf>,
}

pub fn run(args: &Args) -> Result<()> {
    match &args.command {
        Command::Build(b) => build(b),
    }
}

fn build(args: &BuildArgs) -> Result<()> {
    super::checks::empty_or_absent_folder(&args.out)?;
    let config = match &args.config {
        Some(p) => {
            let text = ddc_core::input::read_text_bounded(p, 1 << 20)?;
            BuildConfig::from_toml(p, &text)?
        }
        None => BuildConfig::default(),
    };
    let built = build_character(&args.from, &config)
        .with_context(|| format!("build a character from {}", args.from.display()))?;
    let out = &args.out;
    let tmp = super::staging::Staged::new(out, "character")?;
    let written = write_built(tmp.path(), &built)?;
    // Read back as training reads it: every file parses, the graph is the one built.
    let back =
        Character::load(&written).with_context(|| format!("read back {}", written.display()))?;
    let graph = built.files.graph.as_ref().map_or(0, |g| g.positions.len());
    if back.graph.node_count() != graph || back.vertex_count() != built.files.mesh.vertex_count() {
        bail!(
            "{}: read back {} vertices and {} graph nodes, built {} and {graph}",
            written.display(),
            back.vertex_count(),
            back.graph.node_count(),
            built.files.mesh.vertex_count()
        );
    }
    tmp.finish()?;
    report(&args.from, out, &built, &back);
    Ok(())
}

fn report(from: &Path, out: &Path, built: &ddc_character::build::BuiltCharacter, c: &Character) {
    let origin = |o: Origin, kept: &str, made: &str| match o {
        Origin::Kept => kept.to_string(),
        Origin::Generated => made.to_string(),
    };
    eprintln!(
        "built {} from {}: {} vertices, {} faces, {} joints, {} DOFs, {} skin bones",
        out.join(format!("{}.character", built.name)).display(),
        from.display(),
        c.vertex_count(),
        c.mesh.faces.len(),
        c.skeleton.joints.len(),
        c.dof_count(),
        built.files.skin.bones.len()
    );
    eprintln!(
        "  embedded graph: {} nodes, {} edges; uvs {}; texture {} ({}×{})",
        c.graph.node_count(),
        c.graph.edges.len(),
        origin(built.uvs, "kept", "generated (one chart per triangle)"),
        origin(
            built.texture_origin,
            "kept",
            "painted per segmentation label"
        ),
        built.texture.width(),
        built.texture.height()
    );
    match &built.segmentation {
        None => eprintln!("  segmentation: kept from the source"),
        Some(s) => {
            let hist: Vec<String> = s
                .histogram()
                .iter()
                .map(|(l, n)| format!("{l}: {n}"))
                .collect();
            eprintln!(
                "  segmentation from the bones (label: vertices): {}",
                hist.join(", ")
            );
            for b in &s.bones {
                eprintln!(
                    "    {:<24} → {:<10} label {:>2} ({:?})",
                    b.bone,
                    b.part.map_or("-", |p| p.name()),
                    b.label,
                    b.source
                );
            }
        }
    }
}
