//! `ddc synth`: the synthetic capture studio.
//!
//! - `ddc synth --preset tiny|demo|paper --seed N --out DIR`: the studio's own character in a
//!   skirt, its motion library, cloth-simulated ground truth.
//! - `ddc synth --character FILE --motion FILE [--motion FILE …] [--test-motion FILE …] --out DIR`:
//!   films any rigged character (Skeletool `.character` or glTF) performing the given motions
//!   with the preset's cameras and appearance model; skinning-only ground truth unless the
//!   character's segmentation marks a skirt (12) or dress (6) for the cloth simulation, or
//!   `--garment skirt|dress [--garment-length M]` dresses it in one ([`ddc_character::dress`]).

use super::motion_arg::extension;
use crate::progress;
use anyhow::{bail, Context, Result};
use ddc_formats::capture::MotionSplit;
use ddc_formats::{gltf_import, skeletool};
use ddc_studio::cloth::ClothParams;
use ddc_studio::{FilmOptions, NamedMotion, Preset, Progress, Stage, SynthReport};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(clap::Args)]
pub struct Args {
    /// Size of character, cameras and images: tiny (~1,200 vertices, 10 cameras, 64²), demo
    /// (~2,000, 14, 128²), paper (~5,000, 50, 512²).
    #[arg(long, default_value = "demo")]
    preset: String,
    /// Seeds the character, motions, cameras and lighting; same seed, same bytes.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output capture folder; must be empty or absent unless --overwrite.
    #[arg(long)]
    out: PathBuf,
    /// Replace an earlier capture in a non-empty --out.
    #[arg(long)]
    overwrite: bool,
    /// Film this rigged character (`.character`, `.glb`, `.gltf`) instead of the studio's own.
    #[arg(long)]
    character: Option<PathBuf>,
    /// Training motions for --character: `.motion`, `.bvh` or `FILE.glb#CLIP`.
    #[arg(long)]
    motion: Vec<String>,
    /// Held-out test motions for --character.
    #[arg(long)]
    test_motion: Vec<String>,
    /// Metres per BVH unit (0.01 for centimetres).
    #[arg(long, default_value_t = ddc_formats::bvh::CENTIMETRES, value_parser = super::checks::bvh_scale)]
    bvh_scale: f32,
    /// A TOML joint map (`[joints] "source" = "bone"`) laid over the built-in maps, for
    /// motions of another rig (BVH, glTF clips, the studio's repertoire), which are
    /// retargeted onto --character.
    #[arg(long, requires = "character")]
    map: Option<PathBuf>,
    /// Add the preset's studio repertoire (its train, test and unseen-kind motions),
    /// retargeted from the studio's rig onto --character.
    #[arg(long, requires = "character")]
    repertoire: bool,
    /// The joint map for --repertoire (keys: the studio's bone names, `LeftHip`, …).
    #[arg(long, requires = "repertoire")]
    repertoire_map: Option<PathBuf>,
    /// Dress --character in a loose garment fitted to its hips and legs, simulated as cloth.
    #[arg(long, value_enum, requires = "character")]
    garment: Option<Garment>,
    /// The garment's length from its top ring to the hem, in the rig's units (default: from
    /// the leg length).
    #[arg(long, requires = "garment", value_parser = positive_length)]
    garment_length: Option<f32>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Garment {
    Skirt,
    Dress,
}

fn positive_length(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a positive length")),
    }
}

pub fn run(args: &Args) -> Result<()> {
    let preset = Preset::parse(&args.preset)
        .with_context(|| format!("unknown preset {:?} (tiny, demo, paper)", args.preset))?;
    let bars = Bars::default();
    let on_progress = |p: Progress| bars.update(p);
    let report = match &args.character {
        None => {
            if !args.motion.is_empty() || !args.test_motion.is_empty() {
                bail!("--motion and --test-motion need --character");
            }
            ddc_studio::synth(preset, args.seed, &args.out, args.overwrite, &on_progress)?
        }
        Some(path) => film_character(args, preset, path, &on_progress)?,
    };
    bars.finish();
    print_report(&report);
    Ok(())
}

fn film_character(
    args: &Args,
    preset: Preset,
    path: &Path,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SynthReport> {
    if args.motion.is_empty() && args.test_motion.is_empty() && !args.repertoire {
        bail!("--character needs at least one --motion, --test-motion or --repertoire");
    }
    let (mesh, skeleton, skin, segmentation, texture, rest) = match extension(path).as_str() {
        "character" => {
            let c = skeletool::read_character(path)?;
            let texture = c
                .mesh
                .texture_path
                .as_ref()
                .filter(|p| p.exists())
                .map(|p| image::open(p).map(|i| i.to_rgb8()))
                .transpose()
                .with_context(|| format!("{}: texture", path.display()))?;
            let rest = c.pose.and_then(|m| m.frames.into_iter().next());
            let seg = c.segmentation.unwrap_or_default();
            (c.mesh, c.skeleton, c.skin, seg, texture, rest)
        }
        "glb" | "gltf" => {
            let g = gltf_import::import(path)?;
            let texture = g
                .texture
                .map(|t| image::DynamicImage::ImageRgba8(t).to_rgb8());
            (g.mesh, g.skeleton, g.skin, Vec::new(), texture, None)
        }
        _ => bail!(
            "{}: expected a .character, .glb or .gltf file",
            path.display()
        ),
    };
    // A flat mid-grey albedo when the character has no texture of its own.
    let mut texture =
        texture.unwrap_or_else(|| image::RgbImage::from_pixel(4, 4, image::Rgb([160; 3])));
    let (mut mesh, mut skin, mut segmentation) = (mesh, skin, segmentation);
    if let Some(g) = args.garment {
        let bones = ddc_character::segment::segment_from_bones(
            &mesh,
            &skeleton,
            &skin,
            &Default::default(),
        )?;
        if segmentation.len() != mesh.vertex_count() {
            segmentation = bones.labels.clone();
        }
        let kind = match g {
            Garment::Skirt => ddc_character::dress::GarmentKind::Skirt,
            Garment::Dress => ddc_character::dress::GarmentKind::Dress,
        };
        let rest_dofs = rest
            .clone()
            .unwrap_or_else(|| vec![0.0; skeleton.dofs.len()]);
        let f = ddc_character::dress::dress(
            kind,
            args.garment_length,
            &mut mesh,
            &skeleton,
            &mut skin,
            &mut segmentation,
            &bones,
            &mut texture,
            &rest_dofs,
        )
        .with_context(|| format!("{}: fit a garment", path.display()))?;
        eprintln!(
            "garment: {} vertices from y {:.3} down {:.3} (leg length {:.3}), top half-widths {:.3} × {:.3}, hem {:.3} × {:.3}",
            f.vertices, f.top, f.length, f.leg_length, f.top_radius.x, f.top_radius.y, f.hem_radius.x, f.hem_radius.y
        );
    }
    let mut motions = Vec::new();
    for (spec, test) in args
        .motion
        .iter()
        .map(|m| (m, false))
        .chain(args.test_motion.iter().map(|m| (m, true)))
    {
        let fps = ddc_studio::motions::FPS;
        let motion = super::trained::motion_for_skeleton(
            &skeleton,
            fps,
            spec,
            args.map.as_deref(),
            args.bvh_scale,
        )
        .with_context(|| format!("motion {spec}"))?;
        let name = motion_name(spec, motions.len());
        let split = if test {
            MotionSplit::Test
        } else {
            MotionSplit::Train
        };
        motions.push(NamedMotion::new(&name, motion, split));
    }
    if args.repertoire {
        motions.extend(studio_repertoire(
            preset,
            args.seed,
            &skeleton,
            args.repertoire_map.as_deref(),
        )?);
    }
    let ch = ddc_studio::Character::from_parts(
        mesh,
        skeleton,
        skin,
        segmentation,
        texture,
        rest.as_deref(),
    )?;
    let p = preset.params();
    let opts = FilmOptions {
        seed: args.seed,
        cameras: p.cameras,
        test_cameras: p.test_cameras,
        image: p.image,
        supersample: if p.image <= 64 { 3 } else { 2 },
        cloth: ClothParams {
            substeps: p.substeps,
            ..ClothParams::default()
        },
        overwrite: args.overwrite,
        preset: preset.name().into(),
        fit_dome: true,
    };
    Ok(ddc_studio::synth_character(
        &ch, &motions, &args.out, &opts, progress,
    )?)
}

/// The studio's repertoire of `preset` (seed `seed`), each motion — with its pre-roll and
/// continuation — retargeted from the studio's rig onto `skeleton` through the built-in maps
/// and `map`, keeping its split, kind and speed.
fn studio_repertoire(
    preset: Preset,
    seed: u64,
    skeleton: &ddc_core::Skeleton,
    map: Option<&Path>,
) -> Result<Vec<NamedMotion>> {
    use ddc_character::retarget::{self, SourceClip};
    let rig = ddc_studio::rig::build_rig();
    let bones: Vec<(String, usize)> = rig
        .bones
        .iter()
        .map(|b| (b.name.clone(), b.joint))
        .collect();
    let fps = ddc_studio::motions::FPS;
    let mut out = Vec::new();
    for m in ddc_studio::library_motions(preset, &rig, seed) {
        let (pre, n) = (m.lead_in.len(), m.motion.frames.len());
        let frames: Vec<Vec<f32>> = (m.lead_in.iter().chain(&m.motion.frames).chain(&m.lead_out))
            .cloned()
            .collect();
        let label = format!("studio:{}", m.name);
        let source = SourceClip::from_skeleton(&label, &rig.skeleton, &bones, &frames, fps)?;
        let options = super::trained::retarget_options(&source, skeleton, map, fps)?;
        let r = retarget::retarget(&source, skeleton, &options)
            .with_context(|| format!("retarget the studio's {} onto the character", m.name))?;
        let mut motion = r.motion;
        let all = std::mem::take(&mut motion.frames);
        if all.len() != frames.len() {
            bail!(
                "{label}: retargeting changed the frame count ({} → {})",
                frames.len(),
                all.len()
            );
        }
        motion.frames = all[pre..pre + n].to_vec();
        motion.frame_ids = (0..n as i64).collect();
        out.push(NamedMotion {
            lead_in: all[..pre].to_vec(),
            lead_out: all[pre + n..].to_vec(),
            motion,
            ..m
        });
    }
    eprintln!(
        "the studio's {} repertoire: {} motions retargeted onto the character",
        preset.name(),
        out.len()
    );
    Ok(out)
}

/// A file-name-safe motion name: the file stem plus the clip, unique by position.
fn motion_name(spec: &str, index: usize) -> String {
    let (file, clip) = spec.rsplit_once('#').unwrap_or((spec, ""));
    let stem = Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let raw = if clip.is_empty() {
        stem
    } else {
        format!("{stem}_{clip}")
    };
    let safe: String = raw
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{index:02}_{safe}")
}

/// One indicatif bar per stage, created on its first report.
#[derive(Default)]
struct Bars {
    bars: Mutex<Vec<(Stage, ProgressBar)>>,
}

impl Bars {
    fn update(&self, p: Progress) {
        let mut bars = self.bars.lock().unwrap_or_else(|e| e.into_inner());
        if !bars.iter().any(|(s, _)| *s == p.stage) {
            let label = match p.stage {
                Stage::Simulate => "simulate",
                Stage::Render => "render",
            };
            bars.push((p.stage, progress::bar(label, p.total as u64)));
        }
        if let Some((_, b)) = bars.iter().find(|(s, _)| *s == p.stage) {
            b.set_length(p.total as u64);
            b.set_position(p.done as u64);
        }
    }

    fn finish(&self) {
        let bars = self.bars.lock().unwrap_or_else(|e| e.into_inner());
        for (_, b) in bars.iter() {
            b.finish();
        }
    }
}

fn print_report(r: &SynthReport) {
    println!("capture: {}", r.out_dir.display());
    println!(
        "character: {} vertices, {} faces, {} DOFs",
        r.vertices, r.faces, r.dofs
    );
    println!(
        "cameras: {} (train {:?}, test {:?})",
        r.cameras, r.train_cameras, r.test_cameras
    );
    let f = &r.framing;
    println!(
        "dome: {} around ({:.2}, {:.2}, {:.2}) m, radius {:.2} m, field of view {:.1}°; the actor is at least {:.0} % of the image height in every view and frame{}",
        if f.refitted { "refitted to the performance" } else { "the studio's" },
        f.centre.x,
        f.centre.y,
        f.centre.z,
        f.radius,
        f.fov.to_degrees(),
        100.0 * f.min_height_fraction,
        if f.outside > 0 {
            format!(", and within 2 % of the border or cut in {} views × frames", f.outside)
        } else {
            String::new()
        }
    );
    if f.min_height_fraction < ddc_studio::framing::MIN_HEIGHT_FRACTION {
        eprintln!(
            "warning: no dome keeps this actor inside every image at {:.0} % of its height (the performance is wide for the actor): the closest keeps it at {:.0} %",
            100.0 * ddc_studio::framing::MIN_HEIGHT_FRACTION,
            100.0 * f.min_height_fraction
        );
    }
    println!("frames: {}, images: {}", r.frames, r.images);
    println!(
        "garment deviation from skinning on the test motions: mean {:.1} cm, p95 {:.1} cm",
        r.test_deviation.0 * 100.0,
        r.test_deviation.1 * 100.0
    );
}
