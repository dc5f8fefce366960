//! Writing a capture to disk: the Skeletool character, calibration and motions, images and
//! masks per camera and frame, `capture.toml`, and the separate `groundTruth/` folder.

use crate::cameras::lights;
use crate::character::{procedural_character, Character};
use crate::cloth::{Capsule, Cloth, ClothParams};
use crate::dynamics::{mean_p95, GroundTruth};
use crate::framing::{framed_dome, Framing};
use crate::motions::{generate_frames, library, MotionKind, FPS};
use crate::output::{mkdir, prepare, write_gray, write_rgb};
use crate::performance::{frames_of, simulate_take, take, BLEND_SECONDS, PRE_ROLL_SECONDS};
use crate::preset::Preset;
use crate::render::{film, float_texture, fold_occlusion, Scene};
use crate::rig::{build_rig, Rig};
use crate::{Result, StudioError};
use ddc_core::Motion;
use ddc_formats::capture::{
    view_file_name, write_manifest, CaptureManifest, ManifestMotion, MotionSplit, GROUND_TRUTH_DIR,
    IMAGES_DIR, MANIFEST_FILE, MANIFEST_FORMAT, MASKS_DIR,
};
use ddc_formats::skeletool::{write_calibration, write_character, write_motion, CharacterFiles};
use ddc_groundtruth::{
    CapsuleRecord, ClothRecord, GroundTruthLight, GroundTruthManifest, GroundTruthMotion,
    MESH_EXTENSION,
};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A motion to film.
#[derive(Debug, Clone)]
pub struct NamedMotion {
    /// File stem of the motion (`motions/<name>.motion`).
    pub name: String,
    /// DOF values per frame, as many DOFs as the character's skeleton.
    pub motion: Motion,
    /// The split whose take it is part of.
    pub split: MotionSplit,
    /// Kind recorded in the manifest, for library motions.
    pub kind: Option<MotionKind>,
    /// Speed recorded in the manifest, in the kind's unit.
    pub speed: Option<f32>,
    /// The motion's own frames before the filmed ones `[L][D]`, oldest first (may be empty):
    /// the pre-roll of a take that starts with it ([`crate::performance::take`]).
    pub lead_in: Vec<Vec<f32>>,
    /// The motion's own continuation after its last filmed frame `[L][D]` (may be empty):
    /// what the actor keeps doing while blending into the next motion.
    pub lead_out: Vec<Vec<f32>>,
}

impl NamedMotion {
    /// A motion of `split` without a kind, a speed, a lead-in or a lead-out.
    pub fn new(name: &str, motion: Motion, split: MotionSplit) -> NamedMotion {
        NamedMotion {
            name: name.to_string(),
            motion,
            split,
            kind: None,
            speed: None,
            lead_in: Vec::new(),
            lead_out: Vec::new(),
        }
    }
}

/// How to film a character.
#[derive(Debug, Clone)]
pub struct FilmOptions {
    /// Seeds camera jitter and lighting.
    pub seed: u64,
    /// Cameras in the dome, test cameras included.
    pub cameras: usize,
    /// Cameras held out for testing.
    pub test_cameras: usize,
    /// Square image side, pixels.
    pub image: u32,
    /// Supersampling factor of the RGB images.
    pub supersample: u32,
    /// Cloth parameters of the garment simulation.
    pub cloth: ClothParams,
    /// Replace the files of an earlier capture in a non-empty `out_dir`.
    pub overwrite: bool,
    /// Recorded in `capture.toml`.
    pub preset: String,
    /// Refit the dome to the performance when the studio's fixed dome does not frame it
    /// ([`crate::framing`]); off for the studio's own captures, whose dome is pinned with the
    /// rest of the studio so that every figure measured on them stays comparable.
    pub fit_dome: bool,
}

/// Which part of the work a progress report is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Cloth simulation of the motions (units: motions).
    Simulate,
    /// Rendering the images and masks (units: frames).
    Render,
}

/// Progress: `done` of `total` units of `stage` (motions, or frames).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// What is being done.
    pub stage: Stage,
    /// Units finished.
    pub done: usize,
    /// Units in all.
    pub total: usize,
}

/// What a synth run wrote and measured.
#[derive(Debug, Clone)]
pub struct SynthReport {
    /// The capture folder.
    pub out_dir: PathBuf,
    /// Template vertices.
    pub vertices: usize,
    /// Template triangles.
    pub faces: usize,
    /// Skeleton DOFs.
    pub dofs: usize,
    /// Cameras in the dome.
    pub cameras: usize,
    /// Training camera indices.
    pub train_cameras: Vec<usize>,
    /// Held-out camera indices.
    pub test_cameras: Vec<usize>,
    /// Frames over all motions.
    pub frames: usize,
    /// RGB images written (masks are as many).
    pub images: usize,
    /// Per motion, as in `groundTruth/ground_truth.toml`.
    pub motions: Vec<GroundTruthMotion>,
    /// Garment deviation from skinning pooled over the test motions: mean, 95th percentile (m).
    pub test_deviation: (f32, f32),
    /// Where the dome is and how it frames the actor.
    pub framing: Framing,
}

/// Writes the synthetic capture of `preset` with `seed` to `out_dir` (see the crate docs for
/// the layout). Same preset and seed give byte-identical files.
pub fn synth(
    preset: Preset,
    seed: u64,
    out_dir: &Path,
    overwrite: bool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SynthReport> {
    prepare(out_dir, overwrite)?;
    let p = preset.params();
    let ch = procedural_character(preset, seed);
    let rig = build_rig();
    let motions = library_motions(preset, &rig, seed);
    let opts = FilmOptions {
        seed,
        cameras: p.cameras,
        test_cameras: p.test_cameras,
        image: p.image,
        supersample: if p.image <= 64 { 3 } else { 2 },
        cloth: ClothParams {
            substeps: p.substeps,
            ..ClothParams::default()
        },
        overwrite: true,
        preset: preset.name().into(),
        fit_dome: false,
    };
    film_capture(&ch, &motions, out_dir, &opts, progress)
}

/// The motions of `preset`'s repertoire ([`library`]) for `rig`, split by split in take order,
/// each with a pre-roll's worth of its curve before the filmed frames and a blend's worth
/// after them ([`NamedMotion::lead_in`], [`NamedMotion::lead_out`]).
pub fn library_motions(preset: Preset, rig: &Rig, seed: u64) -> Vec<NamedMotion> {
    let repertoire = library(preset);
    let (pre, blend) = (frames_of(PRE_ROLL_SECONDS), frames_of(BLEND_SECONDS));
    (repertoire.train.iter().map(|s| (s, MotionSplit::Train)))
        .chain(repertoire.test.iter().map(|s| (s, MotionSplit::Test)))
        .chain((repertoire.unseen_kind.iter()).map(|s| (s, MotionSplit::UnseenKind)))
        .map(|(s, split)| {
            // The curve from the template pose: a pre-roll's worth before the filmed frames,
            // a blend's worth after them.
            let n = s.frames();
            let curve = generate_frames(rig, s, seed, pre + n + blend);
            let mut motion = curve.clone();
            motion.frames = curve.frames[pre..pre + n].to_vec();
            motion.frame_ids = (0..n as i64).collect();
            NamedMotion {
                name: s.name.clone(),
                motion,
                split,
                kind: Some(s.kind),
                speed: Some(s.speed),
                lead_in: curve.frames[..pre].to_vec(),
                lead_out: curve.frames[pre + n..].to_vec(),
            }
        })
        .collect()
}

/// Films any rigged character doing `motions` into `out_dir`. Ground truth is skinning (plus
/// the character's correctives) unless its segmentation marks a garment, which is then
/// simulated as cloth. The motions of each split are one continuous take, in the order given
/// ([`crate::performance::take`]); the capture holds the train take, then the test take, then
/// the unseen-kind take.
pub fn synth_character(
    character: &Character,
    motions: &[NamedMotion],
    out_dir: &Path,
    options: &FilmOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SynthReport> {
    prepare(out_dir, options.overwrite)?;
    film_capture(character, motions, out_dir, options, progress)
}

fn film_capture(
    ch: &Character,
    motions: &[NamedMotion],
    out: &Path,
    o: &FilmOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SynthReport> {
    if motions.is_empty() {
        return Err(StudioError::Invalid("no motions to film".into()));
    }
    let dofs = ch.skeleton.dofs.len();
    for m in motions {
        if m.motion.frames.is_empty() || m.motion.frames.iter().any(|f| f.len() != dofs) {
            return Err(StudioError::Invalid(format!(
                "motion {} needs {dofs} DOFs per frame",
                m.name
            )));
        }
        if m.name.is_empty() || m.name.contains(['/', '\\']) || m.name.starts_with('.') {
            return Err(StudioError::Invalid(format!(
                "bad motion name {:?}",
                m.name
            )));
        }
    }
    // Character folder.
    let cdir = out.join("character");
    mkdir(&cdir)?;
    let tex_path = cdir.join("actor.png");
    write_rgb(&tex_path, &ch.texture)?;
    let mut mesh = ch.mesh.clone();
    mesh.texture_path = Some(tex_path);
    let rest_pose = Motion {
        fps: FPS,
        frame_ids: vec![0],
        frames: vec![vec![0.0; dofs]],
        dof_names: Vec::new(),
    };
    write_character(
        &cdir,
        "actor",
        &CharacterFiles {
            skeleton: ch.skeleton.clone(),
            mesh,
            skin: ch.skin.clone(),
            pose: Some(rest_pose),
            segmentation: Some(ch.segmentation.clone()),
            ..CharacterFiles::default()
        },
    )?;
    // Motions and ground truth: one continuous take per split (takes are independent:
    // simulated in parallel), filmed frames numbered take after take.
    mkdir(&out.join("motions"))?;
    let gdir = out.join(GROUND_TRUTH_DIR);
    mkdir(&gdir)?;
    let takes: Vec<_> = MotionSplit::ALL
        .iter()
        .map(|&split| {
            let group: Vec<NamedMotion> = motions
                .iter()
                .filter(|m| m.split == split)
                .cloned()
                .collect();
            take(&group, &ch.skeleton, &ch.rest_dofs)
        })
        .filter(|t| !t.motions.is_empty())
        .collect();
    let done = AtomicUsize::new(0);
    let simulated: Vec<Vec<GroundTruth>> = takes
        .par_iter()
        .map(|t| {
            let g = simulate_take(ch, t, &o.cloth);
            let d = done.fetch_add(t.motions.len(), Ordering::Relaxed) + t.motions.len();
            progress(Progress {
                stage: Stage::Simulate,
                done: d,
                total: motions.len(),
            });
            g
        })
        .collect();
    let motions: Vec<&NamedMotion> = takes.iter().flat_map(|t| &t.motions).collect();
    let gts: Vec<GroundTruth> = simulated.into_iter().flatten().collect();
    // Cameras: the studio's dome when it frames the performance, else one refitted to it
    // (crate::framing); a performance no dome frames is an error before anything is filmed.
    let filmed: Vec<&[glam::Vec3]> = gts
        .iter()
        .flat_map(|g| g.frames.iter().map(Vec::as_slice))
        .collect();
    let (cams, test_cams, framing) = framed_dome(
        o.cameras,
        o.test_cameras,
        o.image,
        o.seed,
        &filmed,
        o.fit_dome,
    )?;
    let light = lights(cams.len(), o.seed);
    write_calibration(&out.join("cameras.calibration"), &cams)?;
    let train_cams: Vec<usize> = (0..cams.len()).filter(|c| !test_cams.contains(c)).collect();
    let mut first = Vec::with_capacity(motions.len());
    let mut total = 0usize;
    for m in &motions {
        first.push(total);
        total += m.motion.frames.len();
    }
    let garment = ch.garment();
    let mut reports = Vec::new();
    let mut test_dev = Vec::new();
    let mut mm = Vec::new();
    for ((m, g), &f0) in motions.iter().zip(&gts).zip(&first) {
        let mut motion = m.motion.clone();
        motion.frame_ids = (f0 as i64..(f0 + motion.frames.len()) as i64).collect();
        let file = format!("motions/{}.motion", m.name);
        write_motion(&out.join(&file), &motion)?;
        let gfile = format!("{GROUND_TRUTH_DIR}/{}.{MESH_EXTENSION}", m.name);
        ddc_groundtruth::write_mesh(&out.join(&gfile), &g.frames, f0 as u32)?;
        let dev = g.garment_deviations(&garment);
        let (mean, p95) = mean_p95(&dev);
        if m.split == MotionSplit::Test {
            test_dev.extend(dev);
        }
        let split = m.split.name().to_string();
        reports.push(GroundTruthMotion {
            name: m.name.clone(),
            split: split.clone(),
            file: gfile,
            first_frame: f0,
            frame_count: motion.frames.len(),
            garment_deviation_mean: mean,
            garment_deviation_p95: p95,
            stretch_residual_mean: g.stretch_residual.iter().map(|x| x.0).fold(0.0, f32::max),
            stretch_residual_max: g.stretch_residual.iter().map(|x| x.1).fold(0.0, f32::max),
            max_penetration: g.max_penetration.iter().copied().fold(0.0, f32::max),
        });
        mm.push(ManifestMotion {
            name: m.name.clone(),
            split,
            file,
            first_frame: f0,
            frame_count: motion.frames.len(),
            kind: m.kind.map(|k| k.name().to_string()),
            speed: m.speed,
        });
    }
    // Images and masks, one task per frame.
    for c in &cams {
        mkdir(&out.join(IMAGES_DIR).join(&c.name))?;
        mkdir(&out.join(MASKS_DIR).join(&c.name))?;
    }
    let texture = float_texture(&ch.texture);
    let adj = ch.mesh.adjacency();
    let frames: Vec<(usize, &Vec<glam::Vec3>)> = gts
        .iter()
        .zip(&first)
        .flat_map(|(g, &f0)| g.frames.iter().enumerate().map(move |(k, p)| (f0 + k, p)))
        .collect();
    let done = AtomicUsize::new(0);
    frames.par_iter().try_for_each(|&(f, pos)| -> Result<()> {
        let normals = ch.mesh.vertex_normals(pos);
        let occlusion = fold_occlusion(&adj, pos, &normals, &garment);
        let scene = Scene {
            mesh: &ch.mesh,
            positions: pos,
            normals: &normals,
            occlusion: &occlusion,
            texture: &texture,
        };
        for (c, cam) in cams.iter().enumerate() {
            let (rgb, mask) = film(cam, &scene, &light[c], o.supersample);
            let name = view_file_name(&cam.name, f as i64, "png");
            write_rgb(&out.join(IMAGES_DIR).join(&cam.name).join(&name), &rgb)?;
            write_gray(&out.join(MASKS_DIR).join(&cam.name).join(&name), &mask)?;
        }
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(Progress {
            stage: Stage::Render,
            done: d,
            total: frames.len(),
        });
        Ok(())
    })?;
    // Manifests.
    let cloth = Cloth::new(&ch.cloth_rest, &ch.mesh.faces, &garment);
    let gman = GroundTruthManifest {
        format: ddc_groundtruth::MANIFEST_FORMAT.into(),
        vertices: ch.mesh.positions.len(),
        garment_vertices: (0..garment.len() as u32)
            .filter(|&i| garment[i as usize])
            .collect(),
        pinned_vertices: cloth
            .vertex
            .iter()
            .zip(&cloth.pinned)
            .filter(|x| *x.1)
            .map(|x| *x.0)
            .collect(),
        cloth: cloth_record(&o.cloth),
        capsules: ch.capsules.iter().map(capsule_record).collect(),
        motions: reports.clone(),
        lighting: light
            .iter()
            .enumerate()
            .map(|(c, l)| GroundTruthLight {
                camera: c,
                sh: l.sh.iter().flatten().copied().collect(),
                white_balance: l.white_balance,
                key_dir: l.key_dir.to_array(),
                specular: l.specular,
                shininess: l.shininess,
            })
            .collect(),
    };
    ddc_groundtruth::write_manifest(&gdir.join(ddc_groundtruth::MANIFEST_FILE), &gman)?;
    let manifest = CaptureManifest {
        format: MANIFEST_FORMAT.into(),
        preset: o.preset.clone(),
        seed: o.seed,
        fps: FPS,
        character: "character/actor.character".into(),
        calibration: "cameras.calibration".into(),
        images: IMAGES_DIR.into(),
        masks: MASKS_DIR.into(),
        image_width: o.image,
        image_height: o.image,
        frames: total,
        train_cameras: train_cams.clone(),
        test_cameras: test_cams.clone(),
        motions: mm,
    };
    write_manifest(&out.join(MANIFEST_FILE), &manifest)?;
    Ok(SynthReport {
        out_dir: out.to_path_buf(),
        vertices: ch.mesh.positions.len(),
        faces: ch.mesh.faces.len(),
        dofs,
        cameras: cams.len(),
        train_cameras: train_cams,
        test_cameras: test_cams,
        frames: total,
        images: total * cams.len(),
        motions: reports,
        test_deviation: mean_p95(&test_dev),
        framing,
    })
}

/// The cloth parameters as `ground_truth.toml` records them.
fn cloth_record(c: &ClothParams) -> ClothRecord {
    ClothRecord {
        gravity: c.gravity,
        drag: c.drag,
        stretch_compliance: c.stretch_compliance,
        bend_compliance: c.bend_compliance,
        substeps: c.substeps,
        iterations: c.iterations,
        collision_margin: c.collision_margin,
        friction: c.friction,
    }
}

/// A collision capsule as `ground_truth.toml` records it.
fn capsule_record(c: &Capsule) -> CapsuleRecord {
    CapsuleRecord {
        bone: c.bone,
        a: c.a,
        b: c.b,
        r: c.r,
    }
}
