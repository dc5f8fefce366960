//! `ddc animate --run RUN --motion FILE [--camera K | --orbit DEG_PER_S] [--size WxH] --out DIR`:
//! PNG frames of the trained character driven by any motion (retargeted when it is not on the
//! character's own skeleton), and `DIR/animation.mp4` when `ffmpeg` is on the PATH.
//!
//! Appearance ([`super::appearance`]): a run with a `tex` stage renders TexNet's dynamic
//! texture of each frame and view, unlit, as it was trained; any other run its static texture
//! under the camera's fitted light (the mean of the rows for `--orbit`, a view of no capture
//! camera).

use super::appearance::FrameRenderer;
use super::trained::DriveArgs;
use anyhow::{bail, Context, Result};
use ddc_core::glam::{Mat3, Mat4, Vec3};
use ddc_core::Camera;
use ddc_render::RenderOptions;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    drive: DriveArgs,
    /// View through training camera K of the capture (default 0).
    #[arg(long, conflicts_with = "orbit")]
    camera: Option<usize>,
    /// Orbit the character at this many degrees per second (a view of no capture camera).
    #[arg(long, allow_negative_numbers = true)]
    orbit: Option<f32>,
    /// Image size `WxH` (default: the camera's training resolution).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Output folder (must not exist or be empty): `frame_00000.png`, …, `animation.mp4`.
    #[arg(long)]
    out: PathBuf,
}

/// Parses `WxH` (each side 16–8192).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("--size {s:?}: expected WxH, e.g. 640x480"))?;
    let side = |v: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("--size {s:?}: {v:?} is not a whole number"))?;
        if !(16..=8192).contains(&n) {
            return Err(format!("--size {s:?}: {n} outside 16–8192"));
        }
        Ok(n)
    };
    Ok((side(w)?, side(h)?))
}

/// The mean horizontal distance from the vertical axis and the mean height of `cameras`'
/// centres (0, 0 for none): the ring new views are placed on.
pub fn camera_ring<'a>(cameras: impl ExactSizeIterator<Item = &'a Camera>) -> (f32, f32) {
    let n = cameras.len().max(1) as f32;
    let (radius, height) = cameras.fold((0.0, 0.0), |(r, h), c| {
        let p = c.center();
        (r + (p.x * p.x + p.z * p.z).sqrt(), h + p.y)
    });
    (radius / n, height / n)
}

/// The centre of the axis-aligned bounding box of `verts`.
pub fn box_centre(verts: &[Vec3]) -> Vec3 {
    let (lo, hi) = verts.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    (lo + hi) * 0.5
}

/// World→camera extrinsics (OpenCV axes) of a camera at `eye` looking at `at`, y up.
pub fn look_at(eye: Vec3, at: Vec3) -> Mat4 {
    let f = (at - eye).normalize_or(Vec3::NEG_Z);
    let r = f.cross(Vec3::Y).normalize_or(Vec3::X);
    let d = f.cross(r);
    let rot = Mat3::from_cols(r, d, f).transpose();
    let t = -(rot * eye);
    Mat4::from_cols(
        rot.x_axis.extend(0.0),
        rot.y_axis.extend(0.0),
        rot.z_axis.extend(0.0),
        t.extend(1.0),
    )
}

pub fn run(args: &Args) -> Result<()> {
    let out = &args.out;
    super::checks::empty_or_absent_folder(out)?;
    let run = args.drive.open()?;
    if let Some(data) = run.capture_dir() {
        super::checks::out_outside_capture(out, data)?;
    }
    let cams = run.cameras();
    let k = args.camera.unwrap_or(0);
    if k >= cams.len() {
        bail!(
            "--camera {k}: the character has {} training cameras (0–{})",
            cams.len(),
            cams.len().saturating_sub(1)
        );
    }
    let mut base = cams[k].clone();
    if let Some((w, h)) = args.size {
        base = base.rescaled(w, h);
    }
    let mut renderer = FrameRenderer::of(&run)?;
    let training_camera = args.orbit.is_none().then_some(k);
    let motion = args.drive.motion(&run, "ddc animate")?;
    let fps = if motion.fps > 0.0 {
        motion.fps
    } else {
        run.fps()
    };
    // Orbit: the mean distance and height of the capture's cameras around the origin.
    let (radius, height) = camera_ring(cams.iter());
    let c0 = base.center();
    let azimuth0 = c0.x.atan2(c0.z);

    // Frames go to a sibling temporary folder renamed at the end: no half-written output.
    let tmp = super::staging::Staged::new(out, "animate")?;
    let bar = crate::progress::bar("animate", motion.frame_count() as u64);
    let opts = RenderOptions {
        supersample: 2,
        ..RenderOptions::default()
    };
    for t in 0..motion.frame_count() {
        let camera_for = |verts: &[Vec3]| match args.orbit {
            None => base.clone(),
            Some(deg) => {
                let at = box_centre(verts);
                let a = azimuth0 + (deg * t as f32 / fps).to_radians();
                let eye = Vec3::new(at.x + radius * a.sin(), height, at.z + radius * a.cos());
                Camera {
                    extrinsic: look_at(eye, at),
                    ..base.clone()
                }
            }
        };
        let shaded = renderer.render(&motion.frames, t, &camera_for, training_camera, &opts)?;
        ddc_render::io::write_rgb_png(&tmp.path().join(format!("frame_{t:05}.png")), &shaded.rgb)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let video = encode_mp4(tmp.path(), fps);
    tmp.finish()?;
    eprintln!(
        "wrote {} frames ({}×{}, {}, {}) to {}{}",
        motion.frame_count(),
        base.width,
        base.height,
        run.networks(),
        match args.orbit {
            Some(d) => format!("orbit {d}°/s, {}", renderer.describe(None)),
            None => format!("camera {k}, {}", renderer.describe(training_camera)),
        },
        out.display(),
        match video {
            Ok(true) => " and animation.mp4",
            Ok(false) => " (no ffmpeg on the PATH: no animation.mp4)",
            Err(_) => " (ffmpeg failed: no animation.mp4)",
        }
    );
    if let Err(e) = video {
        eprintln!("warning: {e:#}");
    }
    Ok(())
}

/// `dir/animation.mp4` from `dir/frame_%05d.png` with ffmpeg; `Ok(false)` without ffmpeg.
fn encode_mp4(dir: &Path, fps: f32) -> Result<bool> {
    let tmp = dir.join(".animation.tmp.mp4");
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate"])
        .arg(format!("{fps}"))
        .arg("-i")
        .arg(dir.join("frame_%05d.png"))
        .args([
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
            "-f",
            "mp4",
        ])
        .arg(&tmp)
        .stdin(std::process::Stdio::null())
        .status();
    match status {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e).context("run ffmpeg"),
        Ok(s) if !s.success() => {
            let _ = std::fs::remove_file(&tmp);
            bail!("ffmpeg exited with {s}")
        }
        Ok(_) => {
            std::fs::rename(&tmp, dir.join("animation.mp4")).context("rename animation.mp4")?;
            Ok(true)
        }
    }
}
