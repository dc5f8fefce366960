//! Size presets of the synthetic capture (ARCHITECTURE.md, "Presets").

use serde::{Deserialize, Serialize};

/// A preset: how big the character, the camera dome, the images and the motions are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// ~1,200 vertices, 10 cameras (8 train / 2 test), 64² images: tests, about a minute.
    Tiny,
    /// ~2,000 vertices, 14 cameras (12/2), 128² images: the README's demo, minutes on 2 cores.
    Demo,
    /// ~5,000 vertices, 50 cameras (44/6), 512² images: the paper's setting.
    Paper,
}

impl Preset {
    /// Lowercase name (`tiny`, `demo`, `paper`).
    pub fn name(self) -> &'static str {
        match self {
            Preset::Tiny => "tiny",
            Preset::Demo => "demo",
            Preset::Paper => "paper",
        }
    }

    /// Parses `tiny`, `demo` or `paper`.
    pub fn parse(s: &str) -> Option<Preset> {
        match s {
            "tiny" => Some(Preset::Tiny),
            "demo" => Some(Preset::Demo),
            "paper" => Some(Preset::Paper),
            _ => None,
        }
    }

    /// Numeric parameters of the preset.
    pub fn params(self) -> PresetParams {
        match self {
            // The skirt needs 20 columns and 6 cm rows to fold and swing away from skinning
            // by pixels (test motions at seed 1: 4.0 cm mean, 13 cm p95); with 12 columns of
            // 12 cm rows (362 vertices) walks and runs moved it 2.5 cm and the trained EGNet
            // lost to skinning, with 16 columns it still did. 8 training cameras (4 before)
            // let EGNet's gain carry over to the 2 held-out ones.
            Preset::Tiny => PresetParams {
                ring: 20,
                spacing: 0.06,
                cameras: 10,
                test_cameras: 2,
                image: 64,
                texture: 64,
                motion_seconds: 1.6,
                substeps: 8,
            },
            Preset::Demo => PresetParams {
                ring: 24,
                spacing: 0.04,
                cameras: 14,
                test_cameras: 2,
                image: 128,
                texture: 256,
                motion_seconds: 3.2,
                substeps: 10,
            },
            Preset::Paper => PresetParams {
                ring: 36,
                spacing: 0.024,
                cameras: 50,
                test_cameras: 6,
                image: 512,
                texture: 1024,
                motion_seconds: 6.0,
                substeps: 12,
            },
        }
    }
}

/// The numbers a [`Preset`] stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresetParams {
    /// Vertices per torso ring (a multiple of 4).
    pub ring: usize,
    /// Target spacing of rings along the body, metres.
    pub spacing: f32,
    /// Cameras in the dome, test cameras included.
    pub cameras: usize,
    /// Cameras held out for testing.
    pub test_cameras: usize,
    /// Square image side, pixels.
    pub image: u32,
    /// Square texture side, pixels.
    pub texture: u32,
    /// Duration of each motion, seconds (25 fps).
    pub motion_seconds: f32,
    /// Cloth substeps per frame.
    pub substeps: usize,
}
