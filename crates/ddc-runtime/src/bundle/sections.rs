//! The sections of a bundle besides the character: the networks (`egnet`, `deltanet`,
//! `texnet`), the runtime settings, the training cameras with their fitted lighting,
//! and the input standardisations.

use ddc_character::Character;
use ddc_core::camera::MAX_IMAGE_SIDE;
use ddc_core::Camera;
use ddc_motion::{FeatureConfig, NormaliseConfig};
use ddc_sagc::{InputStandardisation, SagcnWeights};
use ddc_texnet::TexNetWeights;
use glam::Mat3;

use super::character::mat4s;
use super::json::{CameraJson, RuntimeJson, SkinningName, F};
use super::tensors::{Any, Is, Reader, Writer};
use super::{BundleError, Standardisation};
use crate::textured::MAX_TEXNET_WINDOW;
use crate::RuntimeOptions;

/// The training cameras and their fitted lighting rows (one of 27 per camera).
type CamerasAndLighting = (Vec<Camera>, Option<Vec<[f32; 27]>>);

/// Most frames before the current one a bundle may ask for (the paper: 2).
pub const MAX_FRAMES_BEFORE: usize = 64;

/// Writes network `name` (`egnet`, `deltanet`): its tensors under `name.`, its own metadata
/// (architecture) as the JSON object of key `name`.
pub(super) fn write_net(w: &mut Writer, name: &str, net: &SagcnWeights) -> Result<(), BundleError> {
    let file = net.to_bytes().map_err(|e| BundleError::Invalid {
        what: name.to_string(),
        message: e.to_string(),
    })?;
    w.section(name, &file)
}

/// Network section `name`, when the bundle has it; its nodes and feature sizes checked
/// against `nodes` and `input` → `output` (`what` names the node count in errors).
pub(super) fn read_net(
    r: &Reader<'_>,
    name: &'static str,
    (what, nodes): (&str, usize),
    input: usize,
    output: usize,
) -> Result<Option<SagcnWeights>, BundleError> {
    let Some(file) = r.section(name)? else {
        return Ok(None);
    };
    let net = SagcnWeights::from_bytes(&file, &r.origin(name)).map_err(|source| {
        BundleError::Network {
            section: name,
            source: Box::new(source),
        }
    })?;
    let checks = [
        (what, nodes, net.nodes),
        ("input features", input, net.input),
        ("output features", output, net.output),
    ];
    for (quantity, want, got) in checks {
        if want != got {
            return Err(r.meta_error(name, format!("{quantity}: expected {want}, got {got}")));
        }
    }
    Ok(Some(net))
}

/// Writes TexNet's section: its tensors under `texnet.`, its own metadata (architecture) as
/// the JSON object of key `texnet`.
pub(super) fn write_texnet(w: &mut Writer, net: &TexNetWeights) -> Result<(), BundleError> {
    let file = net.to_bytes().map_err(|e| BundleError::Invalid {
        what: "texnet".into(),
        message: e.to_string(),
    })?;
    w.section("texnet", &file)
}

/// TexNet's section, when the bundle has one (read by TexNet's own weight reader).
pub(super) fn read_texnet(r: &Reader<'_>) -> Result<Option<TexNetWeights>, BundleError> {
    let Some(file) = r.section("texnet")? else {
        return Ok(None);
    };
    TexNetWeights::from_bytes(&file, &r.origin("texnet"))
        .map(Some)
        .map_err(|e| BundleError::TexNet {
            source: Box::new(e),
        })
}

/// TexNet fits the character: a window input of `3(F+1) + 6` channels with F + 1 at most
/// [`MAX_TEXNET_WINDOW`], a static texture to refine and uvs to sample it (`what` names the
/// section in errors).
pub(super) fn check_texnet(
    character: &Character,
    net: &TexNetWeights,
    what: &str,
) -> Result<(), BundleError> {
    let invalid = |message: String| BundleError::Invalid {
        what: what.to_string(),
        message,
    };
    let cameras = ddc_render::uvmaps::CAMERA_CHANNELS;
    let c = net.arch.in_channels;
    let window = c
        .checked_sub(cameras)
        .filter(|w| w % 3 == 0 && *w > 0)
        .map(|w| w / 3);
    match window {
        None => {
            return Err(invalid(format!(
                "input channels {c} are not 3(F+1) + {cameras}"
            )))
        }
        Some(w) if w > MAX_TEXNET_WINDOW => {
            return Err(invalid(format!(
                "a window of {w} frames is more than {MAX_TEXNET_WINDOW}"
            )))
        }
        Some(_) => {}
    }
    if character.texture.is_none() {
        return Err(invalid(
            "the character has no static texture to refine".into(),
        ));
    }
    if !character.mesh.has_uvs() {
        return Err(invalid("the template has no uvs".into()));
    }
    Ok(())
}

/// Writes metadata `runtime` of `options` and `fps`.
pub(super) fn write_runtime(
    w: &mut Writer,
    options: &RuntimeOptions,
    fps: f32,
) -> Result<(), BundleError> {
    w.json(
        "runtime",
        &RuntimeJson {
            frames_before: options.frames_before,
            translation_frame: options.normalise.translation_frame,
            wrap_rotation_y: options.normalise.wrap_rotation_y,
            input_skinning: SkinningName::of(options.features.skinning),
            rotation: options.features.rotation,
            node_translation: options.features.node_translation,
            skinning: SkinningName::of(options.skinning),
            fps: F(fps),
        },
    )
}

/// The runtime options (f32 weights, the best instruction set) and the training motions'
/// frame rate.
pub(super) fn read_runtime(r: &Reader<'_>) -> Result<(RuntimeOptions, f32), BundleError> {
    let j: RuntimeJson = r.json("runtime")?;
    if j.frames_before > MAX_FRAMES_BEFORE {
        return Err(r.meta_error(
            "runtime",
            format!(
                "frames_before {} is more than {MAX_FRAMES_BEFORE}",
                j.frames_before
            ),
        ));
    }
    if !(j.fps.0.is_finite() && j.fps.0 > 0.0) {
        return Err(r.meta_error("runtime", format!("fps {} is not positive", j.fps.0)));
    }
    let options = RuntimeOptions {
        frames_before: j.frames_before,
        features: FeatureConfig {
            skinning: j.input_skinning.skinning(),
            rotation: j.rotation,
            node_translation: j.node_translation,
        },
        normalise: NormaliseConfig {
            translation_frame: j.translation_frame,
            wrap_rotation_y: j.wrap_rotation_y,
        },
        skinning: j.skinning.skinning(),
        ..RuntimeOptions::default()
    };
    Ok((options, j.fps.0))
}

/// Row-major 3×3 values.
fn flat_mat3(m: &Mat3) -> [f32; 9] {
    m.transpose().to_cols_array()
}

/// Writes metadata `cameras` and tensors `cameras.intrinsics [C, 3, 3]`,
/// `cameras.extrinsics [C, 4, 4]` (row-major), and `lighting.sh [C, 27]`.
pub(super) fn write_cameras(
    w: &mut Writer,
    cameras: &[Camera],
    lighting: Option<&[[f32; 27]]>,
) -> Result<(), BundleError> {
    if cameras.is_empty() && lighting.is_none() {
        return Ok(());
    }
    let c = cameras.len();
    let meta: Vec<CameraJson> = cameras
        .iter()
        .map(|cam| CameraJson {
            name: cam.name.clone(),
            sensor: cam.sensor.map(F),
            width: cam.width,
            height: cam.height,
        })
        .collect();
    let k: Vec<f32> = cameras
        .iter()
        .flat_map(|c| flat_mat3(&c.intrinsic))
        .collect();
    let e: Vec<f32> = cameras
        .iter()
        .flat_map(|c| c.extrinsic.transpose().to_cols_array())
        .collect();
    w.f32("cameras.intrinsics", vec![c, 3, 3], &k);
    w.f32("cameras.extrinsics", vec![c, 4, 4], &e);
    if let Some(rows) = lighting {
        if rows.len() != c {
            return Err(BundleError::Invalid {
                what: "lighting".into(),
                message: format!("{} rows for {c} cameras", rows.len()),
            });
        }
        let flat: Vec<f32> = rows.iter().flatten().copied().collect();
        w.f32("lighting.sh", vec![c, 27], &flat);
    }
    w.json("cameras", &meta)
}

/// The training cameras and, where the bundle has it, one lighting row per camera.
pub(super) fn read_cameras(r: &Reader<'_>) -> Result<CamerasAndLighting, BundleError> {
    let meta: Vec<CameraJson> = r.json_opt("cameras")?.unwrap_or_default();
    let c = meta.len();
    let lighting = r.f32_opt("lighting.sh", &[Is(c), Is(27)])?.map(|(_, v)| {
        v.chunks_exact(27)
            .map(|row| <[f32; 27]>::try_from(row).unwrap_or([0.0; 27]))
            .collect::<Vec<_>>()
    });
    if c == 0 {
        return Ok((Vec::new(), lighting));
    }
    let (_, k) = r.f32("cameras.intrinsics", &[Is(c), Is(3), Is(3)])?;
    let (_, e) = r.f32("cameras.extrinsics", &[Is(c), Is(4), Is(4)])?;
    let extrinsics = mat4s(&e);
    let mut cameras = Vec::with_capacity(c);
    for (i, ((m, k), extrinsic)) in meta
        .into_iter()
        .zip(k.chunks_exact(9))
        .zip(extrinsics)
        .enumerate()
    {
        let side = 1..=MAX_IMAGE_SIDE;
        if !side.contains(&m.width) || !side.contains(&m.height) {
            return Err(r.meta_error(
                "cameras",
                format!(
                    "camera {i}: {}×{} pixels, each side must be 1–{MAX_IMAGE_SIDE}",
                    m.width, m.height
                ),
            ));
        }
        let mut a = [0.0f32; 9];
        a.copy_from_slice(k);
        cameras.push(Camera {
            name: m.name,
            sensor: m.sensor.map(|x| x.0),
            width: m.width,
            height: m.height,
            intrinsic: Mat3::from_cols_array(&a).transpose(),
            extrinsic,
        });
    }
    Ok((cameras, lighting))
}

/// Writes tensors `standardisation.<net>.mean` and `.scale`, `[nodes, features]` each.
pub(super) fn write_standardisation(
    w: &mut Writer,
    s: &Standardisation,
) -> Result<(), BundleError> {
    for (net, st) in [("egnet", &s.egnet), ("deltanet", &s.deltanet)] {
        let Some(st) = st else { continue };
        let h = st.features;
        if h == 0 || st.mean.len() % h != 0 || st.scale.len() != st.mean.len() {
            return Err(BundleError::Invalid {
                what: format!("standardisation.{net}"),
                message: format!(
                    "{} means and {} scales of {h} features",
                    st.mean.len(),
                    st.scale.len()
                ),
            });
        }
        let shape = vec![st.mean.len() / h, h];
        w.f32(
            &format!("standardisation.{net}.mean"),
            shape.clone(),
            &st.mean,
        );
        w.f32(&format!("standardisation.{net}.scale"), shape, &st.scale);
    }
    Ok(())
}

/// The input standardisations, each `[nodes, features]` of its network where present.
pub(super) fn read_standardisation(
    r: &Reader<'_>,
    egnet: &SagcnWeights,
    deltanet: Option<&SagcnWeights>,
) -> Result<Standardisation, BundleError> {
    let one = |net: &str,
               w: Option<&SagcnWeights>|
     -> Result<Option<InputStandardisation>, BundleError> {
        let (mean, scale) = (
            format!("standardisation.{net}.mean"),
            format!("standardisation.{net}.scale"),
        );
        let shape = match w {
            Some(w) => [Is(w.nodes), Is(w.input)],
            None => [Any, Any],
        };
        let m = r.f32_opt(&mean, &shape)?;
        let s = r.f32_opt(&scale, &shape)?;
        match (m, s, w) {
            (None, None, _) => Ok(None),
            (Some(_), Some(_), None) => Err(r.error(&mean, format!("the bundle has no {net}"))),
            (Some((shape, mean)), Some((_, scale)), Some(_)) => Ok(Some(InputStandardisation {
                features: shape[1],
                mean,
                scale,
            })),
            (Some(_), None, _) => Err(r.error(&scale, "missing (the mean is there)")),
            (None, Some(_), _) => Err(r.error(&mean, "missing (the scale is there)")),
        }
    };
    Ok(Standardisation {
        egnet: one("egnet", Some(egnet))?,
        deltanet: one("deltanet", deltanet)?,
    })
}

/// Checks that the networks fit the character and the window (writing: the same checks as
/// reading).
pub(super) fn check_nets(
    character: &Character,
    options: &RuntimeOptions,
    egnet: &SagcnWeights,
    deltanet: Option<&SagcnWeights>,
) -> Result<(), BundleError> {
    let f1 = options.frames_before + 1;
    let (k, n) = (character.graph.node_count(), character.vertex_count());
    let mut checks = vec![
        ("egnet", "graph nodes K", k, egnet.nodes),
        ("egnet", "input features 6(F+1)", 6 * f1, egnet.input),
        ("egnet", "output features", 6, egnet.output),
    ];
    if let Some(d) = deltanet {
        checks.push(("deltanet", "template vertices N", n, d.nodes));
        checks.push(("deltanet", "input features 3(F+1)", 3 * f1, d.input));
        checks.push(("deltanet", "output features", 3, d.output));
    }
    for (net, what, want, got) in checks {
        if want != got {
            return Err(BundleError::Invalid {
                what: net.into(),
                message: format!("{what}: expected {want}, got {got}"),
            });
        }
    }
    if options.frames_before > MAX_FRAMES_BEFORE {
        return Err(BundleError::Invalid {
            what: "runtime".into(),
            message: format!(
                "frames_before {} is more than {MAX_FRAMES_BEFORE}",
                options.frames_before
            ),
        });
    }
    Ok(())
}
