//! A tiny hand-made capture for the loader tests: 3 cameras (2 training, 1 test) of 32 × 24
//! pixels, a 3-frame training motion and a 2-frame test motion, a cube character, and a
//! `groundTruth/` folder full of poisoned files.

#![allow(dead_code)]

use ddc_core::glam::{Mat3, Mat4, Vec3};
use ddc_core::{Camera, Dof, Joint, JointKind, Mesh, Motion, Skeleton, Skin};
use ddc_formats::skeletool::{write_calibration, write_character, write_motion, CharacterFiles};
use ddc_render::{Image, Mask, RgbImage};
use std::path::Path;

pub const W: u32 = 32;
pub const H: u32 = 24;

/// The mask of camera `c`, frame `f`: a rectangle that moves with the frame.
pub fn mask(c: usize, f: i64) -> Mask {
    let x0 = 8 + f as u32 + c as u32;
    Image::from_fn(W, H, |x, y| {
        (x0..x0 + 12).contains(&x) && (6..18).contains(&y)
    })
}

/// The image of camera `c`, frame `f`: a colour ramp.
pub fn image(c: usize, f: i64) -> RgbImage {
    Image::from_fn(W, H, |x, y| {
        [
            x as f32 / W as f32,
            y as f32 / H as f32,
            (c as f32 + f as f32) / 8.0,
        ]
    })
}

pub fn cameras() -> Vec<Camera> {
    let k = Mat3::from_cols(
        Vec3::new(30.0, 0.0, 0.0),
        Vec3::new(0.0, 30.0, 0.0),
        Vec3::new(16.0, 12.0, 1.0),
    );
    let rots = [
        Mat4::IDENTITY,
        Mat4::from_rotation_y(std::f32::consts::PI),
        Mat4::from_rotation_y(1.0),
    ];
    rots.iter()
        .enumerate()
        .map(|(i, r)| Camera {
            name: format!("cam{i}"),
            sensor: [10.0, 7.5],
            width: W,
            height: H,
            intrinsic: k,
            extrinsic: Mat4::from_translation(Vec3::new(0.0, 0.0, 3.0)) * *r,
        })
        .collect()
}

fn cube_character() -> CharacterFiles {
    let p = [-0.3f32, 0.3];
    let positions = (0..8)
        .map(|i| Vec3::new(p[i & 1], p[(i >> 1) & 1], p[(i >> 2) & 1]))
        .collect();
    let faces = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let joints = vec![Joint {
        name: "root_ry".into(),
        kind: JointKind::Revolute,
        parent: None,
        offset: Vec3::ZERO,
        axis: Vec3::Y,
        scale: 1.0,
    }];
    CharacterFiles {
        skeleton: Skeleton {
            joints,
            dofs: vec![Dof {
                name: "root_ry".into(),
                limits: None,
                joints: vec![(0, 1.0)],
            }],
            ..Skeleton::default()
        },
        mesh: Mesh {
            positions,
            faces,
            ..Mesh::default()
        },
        skin: Skin {
            bones: vec!["root".into()],
            bone_joints: vec![0],
            influences: vec![vec![(0, 1.0)]; 8],
            inverse_bind: Vec::new(),
        },
        pose: Some(Motion {
            fps: 25.0,
            frame_ids: vec![0],
            frames: vec![vec![0.0]],
            dof_names: Vec::new(),
        }),
        ..CharacterFiles::default()
    }
}

fn motion(first: i64, n: usize) -> Motion {
    Motion {
        fps: 25.0,
        frame_ids: (first..first + n as i64).collect(),
        frames: (0..n)
            .map(|i| vec![0.1 * (first as f32 + i as f32)])
            .collect(),
        dof_names: Vec::new(),
    }
}

pub const MANIFEST: &str = r#"format = "ddc-capture-1"
preset = "tiny"
seed = 3
fps = 25.0
character = "character/actor.character"
calibration = "cameras.calibration"
images = "images"
masks = "foregroundSegmentation"
image_width = 32
image_height = 24
frames = 5
train_cameras = [0, 1]
test_cameras = [2]

[[motions]]
name = "walk"
split = "train"
file = "motions/walk.motion"
first_frame = 0
frame_count = 3
kind = "walk"

[[motions]]
name = "spin"
split = "test"
file = "motions/spin.motion"
first_frame = 3
frame_count = 2
"#;

/// Writes the capture into `root`; `manifest` false leaves out `capture.toml` (DynaCap style).
pub fn write_capture(root: &Path, manifest: bool) {
    write_character(&root.join("character"), "actor", &cube_character()).expect("character");
    write_calibration(&root.join("cameras.calibration"), &cameras()).expect("calibration");
    std::fs::create_dir_all(root.join("motions")).unwrap();
    write_motion(&root.join("motions/walk.motion"), &motion(0, 3)).unwrap();
    write_motion(&root.join("motions/spin.motion"), &motion(3, 2)).unwrap();
    for c in 0..3 {
        let (idir, mdir) = (
            root.join(format!("images/cam{c}")),
            root.join(format!("foregroundSegmentation/cam{c}")),
        );
        std::fs::create_dir_all(&idir).unwrap();
        std::fs::create_dir_all(&mdir).unwrap();
        for f in 0..5 {
            let name = format!("image_c_cam{c}_f_{f}.png");
            ddc_render::io::write_rgb_png(&idir.join(&name), &image(c, f)).unwrap();
            ddc_render::io::write_mask_png(&mdir.join(&name), &mask(c, f)).unwrap();
        }
    }
    if manifest {
        std::fs::write(root.join("capture.toml"), MANIFEST).unwrap();
    }
    poison_ground_truth(root);
}

/// Files a loader that strayed into `groundTruth/` would trip over: invalid Skeletool files
/// with the extensions discovery looks for, and image folders named like the cameras.
pub fn poison_ground_truth(root: &Path) {
    let gt = root.join("groundTruth");
    std::fs::create_dir_all(gt.join("images/cam0")).unwrap();
    for (name, text) in [
        ("ground_truth.toml", "POISON"),
        ("walk.gtmesh", "POISON"),
        ("walk.motion", "POISON"),
        ("actor.character", "POISON"),
        ("cameras.calibration", "POISON"),
        ("actor.obj", "POISON"),
        ("capture.toml", "POISON"),
        ("images/cam0/image_c_cam0_f_0.png", "POISON"),
    ] {
        std::fs::write(gt.join(name), text).unwrap();
    }
}

/// A temporary folder removed on drop (the `tempfile` crate would change the feature set of
/// shared dependencies and force a rebuild of burn).
pub struct TempDir(std::path::PathBuf);

impl TempDir {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn tempdir() -> TempDir {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let p = std::env::temp_dir().join(format!("ddc-train-test-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).expect("temp dir");
    TempDir(p)
}
