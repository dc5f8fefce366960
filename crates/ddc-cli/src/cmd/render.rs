//! `ddc render --run RUN --motion FILE --frame N (--camera K | --azimuth DEG [--elevation DEG])
//! [--size WxH] --out F.png`: one textured frame of any pose from any view — geometry runtime →
//! TexNet → rasterised with the dynamic texture, unlit (a run without `tex`: its static texture
//! under the fitted light, see [`super::appearance`]).
//!
//! `--camera K` is camera K of the capture's calibration (training or held-out); `--azimuth`
//! places a camera on the circle of the capture's cameras (their mean distance from the origin
//! and mean height), at DEG degrees about the vertical axis (0: looking along −z from +z),
//! raised by `--elevation` degrees, looking at the centre of the posed character.

use super::animate::{box_centre, camera_ring, look_at, parse_size};
use super::appearance::FrameRenderer;
use super::trained::{DriveArgs, Trained};
use anyhow::{bail, Context, Result};
use ddc_core::glam::Vec3;
use ddc_core::Camera;
use ddc_render::RenderOptions;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("view").required(true).args(["camera", "azimuth"])))]
pub struct Args {
    #[command(flatten)]
    drive: DriveArgs,
    /// The frame of the motion to render (0-based).
    #[arg(long)]
    frame: usize,
    /// Camera K of the capture's calibration (training or held-out).
    #[arg(long, conflicts_with = "azimuth")]
    camera: Option<usize>,
    /// A new view: degrees about the vertical axis on the capture cameras' circle.
    #[arg(long, allow_negative_numbers = true)]
    azimuth: Option<f32>,
    /// With --azimuth: degrees above the cameras' mean height (default 0).
    #[arg(long, allow_negative_numbers = true, requires = "azimuth")]
    elevation: Option<f32>,
    /// Image size `WxH` (default: the training resolution).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<()> {
    if super::motion_arg::extension(&args.out) != "png" {
        bail!("--out {}: write a .png", args.out.display());
    }
    let trained = args.drive.open()?;
    let motion = args.drive.motion(&trained, "ddc render")?;
    let Trained::Run(run) = &trained else {
        bail!("ddc render needs --run: a bundle has no calibration of held-out cameras (ddc animate --bundle renders its training cameras)");
    };
    super::checks::out_outside_capture(&args.out, &run.data)?;
    if args.frame >= motion.frame_count() {
        bail!(
            "--frame {}: the motion has {} frames",
            args.frame,
            motion.frame_count()
        );
    }
    let cams = run.capture.cameras();
    let (w, h) = run.capture.resolution();
    let (w, h) = args.size.unwrap_or((w, h));
    // The calibration: training cameras and held-out ones, by calibration index.
    let calibration_path = run
        .capture
        .guard()
        .check(&run.capture.layout().calibration)?;
    let calibration = ddc_formats::skeletool::read_calibration(&calibration_path)?;
    let (base, training_camera) = match args.camera {
        Some(k) => {
            let Some(c) = calibration.get(k) else {
                bail!(
                    "--camera {k}: the calibration has {} cameras (0–{})",
                    calibration.len(),
                    calibration.len().saturating_sub(1)
                );
            };
            (c.rescaled(w, h), cams.iter().position(|c| c.index == k))
        }
        None => {
            let Some(first) = cams.first() else {
                bail!("the capture has no training camera to take the image size from");
            };
            (first.full.rescaled(w, h), None)
        }
    };
    let (radius, height) = camera_ring(cams.iter().map(|c| &c.camera));
    let azimuth = args.azimuth;
    let elevation = args.elevation.unwrap_or(0.0).to_radians();
    let camera_for = |verts: &[Vec3]| match azimuth {
        None => base.clone(),
        Some(deg) => {
            let at = box_centre(verts);
            let a = deg.to_radians();
            let flat = Vec3::new(radius * a.sin(), height - at.y, radius * a.cos());
            // Raise the view by `elevation` about the character's centre, keeping the distance.
            let d = flat.length();
            let horizontal = Vec3::new(flat.x, 0.0, flat.z).normalize_or(Vec3::Z);
            let base_elevation = (flat.y / d.max(1e-6)).asin();
            let e = base_elevation + elevation;
            let eye = at + (horizontal * e.cos() + Vec3::Y * e.sin()) * d;
            Camera {
                extrinsic: look_at(eye, at),
                ..base.clone()
            }
        }
    };
    let mut renderer = FrameRenderer::of(&trained)?;
    let opts = RenderOptions {
        supersample: 2,
        ..RenderOptions::default()
    };
    let shaded = renderer.render(
        &motion.frames,
        args.frame,
        &camera_for,
        training_camera,
        &opts,
    )?;
    ddc_render::io::write_rgb_png(&args.out, &shaded.rgb)
        .with_context(|| format!("write {}", args.out.display()))?;
    eprintln!(
        "wrote {} ({w}×{h}, frame {} of {}, {}, {})",
        args.out.display(),
        args.frame,
        motion.frame_count(),
        run.networks(),
        renderer.describe(training_camera)
    );
    Ok(())
}
