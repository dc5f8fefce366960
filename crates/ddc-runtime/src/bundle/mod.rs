//! A trained character as one versioned file, `.ddcb` ([`Bundle`]): everything the runtime
//! needs to pose it without the run folder or the capture — the character (template, skeleton,
//! skin, embedded graph, rigidity, static texture), EGNet and DeltaNet as plain weights, the
//! runtime settings they were trained with, the training cameras with their fitted lighting,
//! the input standardisations, TexNet (the dynamic texture) when the run trained one, and the
//! run's configuration — written by `ddc export --format bundle`.
//!
//! ```
//! use ddc_runtime::bundle::Bundle;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let dir = tempfile::tempdir()?;
//! # std::env::set_current_dir(dir.path())?;
//! # let spec = ddc_runtime::synth::SynthSpec::tiny();
//! # ddc_runtime::synth::bundle(spec, 7)?.write("character.ddcb".as_ref())?;
//! let bundle = Bundle::read("character.ddcb".as_ref())?;
//! let mut runtime = bundle.runtime()?;
//! let pose = vec![0.0; bundle.character.dof_count()]; // DOF values [D]: metres, radians
//! let vertices = runtime.push(&pose)?; // the posed template [N], metres
//! let faces = &bundle.character.mesh.faces; // its triangles [F]
//! # assert_eq!(vertices.len(), bundle.character.vertex_count());
//! # assert!(!faces.is_empty() && vertices.iter().all(|v| v.is_finite()));
//! # Ok(())
//! # }
//! ```
//!
//! [`GeometryRuntime::push`] streams one pose per frame (the previous F poses make the motion
//! window); [`GeometryRuntime::frame`] poses frame t of a whole motion `[T][D]`.
//!
//! # Format (version 1.0)
//!
//! One [safetensors](https://github.com/huggingface/safetensors) file: an 8-byte little-endian
//! header length, a JSON header (the string metadata under `__metadata__`, first, keys sorted;
//! then every tensor's dtype, shape and byte range), the tensor bytes (little-endian). Equal
//! bundles give equal bytes; the file is written atomically (temporary file, `fsync`, rename).
//!
//! Metadata (every value a string; JSON where noted; `f32` values in JSON are exact, non-finite
//! ones `"inf"`, `"-inf"`, `"nan"`):
//!
//! | key | value |
//! | --- | --- |
//! | `format` | `ddc-bundle` |
//! | `ddc_bundle_version` | `MAJOR.MINOR`, here `1.0`. A reader refuses another major version ([`BundleError::Version`]); minor versions only add keys and tensors, which older readers ignore |
//! | `name` | the character's name |
//! | `character` | JSON: `skeleton` (`joints` `[{name, kind: revolute\|prismatic, parent, offset [3] m, axis [3], scale}]` parents first, `markers`, `scaling_joints`, `dofs` `[{name, limits: null\|[lo, hi], joints: [[joint, weight]]}]`), `skin_bones` `[B]` names, `skin_bone_joints` `[B]` (or empty: resolved by name) |
//! | `runtime` | JSON: `frames_before` F, `translation_frame` (`World`\|`Heading`), `wrap_rotation_y`, `input_skinning`, `rotation`, `node_translation` (how M_eg / M_delta are built), `skinning` (`dqs`\|`lbs`, Eq. 3), `fps` of the training motions |
//! | `egnet` | JSON object: EGNet's own weight-file metadata (`format = ddc-sagcn`, `version`, `nodes`, `rings`, `input`, `hidden`, `output`, `blocks_before`, `blocks_after`, `dense_block`, `dense_skip`, `batch_norm`, `elu_alpha`) |
//! | `deltanet` | the same for DeltaNet; absent for an EGNet-only character |
//! | `texnet` | JSON object: TexNet's own weight-file metadata (`format = ddc-texnet`, `version`, `in_channels` = 3(F+1) + 6, `size` S, `base_width`, `max_width`, `depth`, `dropout`, `up_dropout_blocks`); absent without a dynamic texture |
//! | `cameras` | JSON `[{name, sensor [2] mm, width, height}]`: the training cameras at training resolution, in the order of the lighting rows; absent without cameras |
//! | `config` | the run's `config.toml` (informational); absent when unknown |
//!
//! Tensors (N template vertices, F faces, U uvs, B skin bones, D DOFs, K graph nodes, E graph
//! edges, C cameras; matrices row-major):
//!
//! | tensor | dtype, shape | |
//! | --- | --- | --- |
//! | `mesh.positions` | F32 `[N, 3]` | template in the canonical pose, metres |
//! | `mesh.faces` | U32 `[F, 3]` | counter-clockwise from outside |
//! | `mesh.normals`, `mesh.colors` | F32 `[N, 3]` | optional |
//! | `mesh.uvs`, `mesh.face_uvs` | F32 `[U, 2]`, U32 `[F, 3]` | optional, together: uvs per face corner |
//! | `skin.offsets`, `skin.bones`, `skin.weights` | U32 `[N+1]`, U16 `[nnz]`, F32 `[nnz]` | influences per vertex (CSR) in source order, weights as given |
//! | `skin.inverse_bind` | F32 `[B, 4, 4]` | optional (glTF skins) |
//! | `rest_pose` | F32 `[D]` | |
//! | `graph.positions`, `graph.node_vertex`, `graph.radius` | F32 `[K, 3]`, U32 `[K]`, F32 `[K]` | the embedded graph as trained |
//! | `graph.edges` | U32 `[E, 2]` | k < l, sorted |
//! | `graph.neighbor_offsets`, `graph.neighbor_indices` | U32 `[K+1]`, U32 `[2E]` | node adjacency (CSR) |
//! | `graph.weight_offsets`, `graph.weight_nodes`, `graph.weights` | U32 `[N+1]`, U32 `[nnz]`, F32 `[nnz]` | w_ik (CSR) |
//! | `segmentation` | U8 `[N]` | optional: human-parsing labels |
//! | `rigidity` | F32 `[N]` | s_i as trained |
//! | `texture.png` | U8 `[bytes]` | optional: the static texture, an 8-bit RGB PNG |
//! | `egnet.*` | F32 | EGNet's tensors with the names of its own `.safetensors` file (`egnet.input.kernels [K, 6(F+1), H]`, `egnet.before.0.bn1.gamma [H]`, …, `egnet.output.bias [K, 6]`): plain weights for raw inputs, batch norm with running statistics |
//! | `deltanet.*` | F32 | the same for DeltaNet (`[N, …]`, output `[N, 3]`) |
//! | `texnet.*` | F32 | TexNet's tensors with the names of its own `.safetensors` file (`texnet.down.0.conv.weight [C_out, C_in, 4, 4]`, …, `texnet.up.0.conv.bias [3]`); needs the static texture and uvs |
//! | `cameras.intrinsics`, `cameras.extrinsics` | F32 `[C, 3, 3]`, `[C, 4, 4]` | K (OpenCV), world → camera (metres) |
//! | `lighting.sh` | F32 `[C, 27]` | optional: each camera's fitted SH lighting (9 coefficients × RGB, as `lighting.json`) |
//! | `standardisation.egnet.mean`, `.scale` | F32 `[K, 6(F+1)]` | optional: μ, σ EGNet was trained with — already folded into `egnet.input`, never applied again |
//! | `standardisation.deltanet.mean`, `.scale` | F32 `[N, 3(F+1)]` | optional: the same for DeltaNet |
//!
//! Reading is bounded ([`ddc_core::input`]: a regular file of at most 4 GiB, a texture of at
//! most 16,384 pixels a side) and every malformed part is a [`BundleError`] naming the file
//! and the tensor, metadata key or section.

mod character;
mod json;
mod sections;
mod tensors;

use std::path::{Path, PathBuf};

use ddc_character::Character;
use ddc_core::Camera;
use ddc_sagc::{InputStandardisation, SagcnWeights};

use ddc_texnet::TexNetWeights;

use crate::{GeometryRuntime, NetSource, RuntimeOptions, TexturedRuntime};
pub use sections::MAX_FRAMES_BEFORE;

/// Value of the `format` metadata key.
pub const FORMAT: &str = "ddc-bundle";
/// The major version this crate writes and reads.
pub const VERSION_MAJOR: u32 = 1;
/// The minor version this crate writes.
pub const VERSION_MINOR: u32 = 0;
/// The file extension of bundles (`character.ddcb`).
pub const EXTENSION: &str = "ddcb";
/// Largest bundle [`Bundle::read`] accepts, bytes.
pub const MAX_BUNDLE_BYTES: u64 = ddc_core::input::MAX_BINARY_BYTES;

/// Errors of reading and writing bundles; each names the file and the part of it.
#[derive(Debug, thiserror::Error)]
pub enum BundleError {
    /// The file could not be read or written (names it).
    #[error(transparent)]
    Input(#[from] ddc_core::InputError),
    /// The bytes are not a safetensors file, or not a bundle.
    #[error("{}: not a ddc bundle: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A bundle of a major version this reader does not know.
    #[error("{}: bundle format version {found}: this reader reads version {VERSION_MAJOR}.x", path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// The version the file states.
        found: String,
    },
    /// A metadata key is missing or its value unusable.
    #[error("{}: metadata `{key}`: {message}", path.display())]
    Metadata {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A tensor is missing or has the wrong dtype, shape or values.
    #[error("{}: tensor `{tensor}`: {message}", path.display())]
    Tensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// What is wrong with it.
        message: String,
    },
    /// A network section does not hold the network its metadata describes (the error names
    /// `FILE#section` and the tensor or key).
    #[error("network `{section}`: {source}")]
    Network {
        /// `egnet` or `deltanet`.
        section: &'static str,
        /// The weight reader's error.
        source: Box<ddc_sagc::WeightsError>,
    },
    /// TexNet's section is not valid TexNet weights (its reader's error names
    /// `FILE#texnet` and the tensor or key).
    #[error("network `texnet`: {source}")]
    TexNet {
        /// The weight reader's error (boxed: it is large).
        source: Box<ddc_texnet::TexNetError>,
    },
    /// The character's parts do not fit together.
    #[error("{}: character: {source}", path.display())]
    Character {
        /// The file.
        path: PathBuf,
        /// What the character refused.
        source: Box<ddc_character::CharacterError>,
    },
    /// The skeleton cannot drive the networks' inputs with the bundle's runtime settings (e.g.
    /// it has no root chain the window normalisation needs).
    #[error("{}: the network inputs of this character: {source}", path.display())]
    Inputs {
        /// The file.
        path: PathBuf,
        /// What the input builder refused.
        source: Box<ddc_motion::MotionError>,
    },
    /// A bundle in memory that cannot be written as it is.
    #[error("cannot write the bundle: {what}: {message}")]
    Invalid {
        /// The part.
        what: String,
        /// What is wrong.
        message: String,
    },
}

/// The input standardisations the networks were trained with (already folded into their
/// plain weights: kept for the record, never applied again).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Standardisation {
    /// EGNet's, `[K · 6(F+1)]` each.
    pub egnet: Option<InputStandardisation>,
    /// DeltaNet's, `[N · 3(F+1)]` each.
    pub deltanet: Option<InputStandardisation>,
}

/// A trained character in one file (module docs: the format).
#[derive(Clone, Debug)]
pub struct Bundle {
    /// The character's name.
    pub name: String,
    /// The character (template `[N]`, skeleton, skin, embedded graph `[K]`, texture).
    pub character: Character,
    /// EGNet (`[K, 6(F+1)]` → `[K, 6]`), plain weights for raw inputs.
    pub egnet: SagcnWeights,
    /// DeltaNet (`[N, 3(F+1)]` → `[N, 3]`), when the character has one.
    pub deltanet: Option<SagcnWeights>,
    /// TexNet (the dynamic texture, `[3(F+1) + 6, S, S]` → `[3, S, S]`), when the run trained
    /// one; it refines [`Character::texture`] and needs the template's uvs.
    pub texnet: Option<TexNetWeights>,
    /// How the networks' inputs are built and the pose is skinned. Read back with f32 weights
    /// and the best instruction set (the machine's choices, not stored).
    pub options: RuntimeOptions,
    /// Frames per second of the training motions.
    pub fps: f32,
    /// The training cameras at training resolution (may be empty).
    pub cameras: Vec<Camera>,
    /// The fitted SH lighting, one row of 27 per camera of [`Self::cameras`].
    pub lighting: Option<Vec<[f32; 27]>>,
    /// The input standardisations (informational).
    pub standardisation: Standardisation,
    /// The run's configuration (`config.toml`), informational.
    pub config: Option<String>,
}

impl Bundle {
    /// A runtime posing the bundle's networks on its character with its options.
    pub fn runtime(&self) -> crate::Result<GeometryRuntime> {
        self.runtime_with(self.options)
    }

    /// A runtime with other machine choices (`options.precision`, `options.isa`); the window,
    /// features, normalisation and skinning must stay those of [`Self::options`] (the
    /// networks were trained with them).
    pub fn runtime_with(&self, options: RuntimeOptions) -> crate::Result<GeometryRuntime> {
        GeometryRuntime::new(
            self.character.clone(),
            NetSource::Weights(&self.egnet),
            self.deltanet.as_ref().map(NetSource::Weights),
            options,
        )
    }

    /// The textured runtime (geometry + TexNet, [`TexturedRuntime`]) when the bundle has a
    /// TexNet and a DeltaNet (the dynamic texture was trained on `delta`-stage geometry);
    /// `None` otherwise.
    pub fn textured_runtime(&self) -> crate::Result<Option<TexturedRuntime>> {
        let (Some(weights), Some(_)) = (&self.texnet, &self.deltanet) else {
            return Ok(None);
        };
        TexturedRuntime::with_texnet(self.runtime()?, weights)
    }

    /// `EGNet + DeltaNet` or `EGNet`, for messages.
    pub fn networks(&self) -> &'static str {
        if self.deltanet.is_some() {
            "EGNet + DeltaNet"
        } else {
            "EGNet"
        }
    }

    /// The bundle's bytes (deterministic: equal bundles give equal bytes). Errors: networks
    /// that do not fit the character or the window, lighting rows that are not one per camera,
    /// a texture that does not encode.
    pub fn to_bytes(&self) -> Result<Vec<u8>, BundleError> {
        sections::check_nets(
            &self.character,
            &self.options,
            &self.egnet,
            self.deltanet.as_ref(),
        )?;
        if let Some(t) = &self.texnet {
            sections::check_texnet(&self.character, t, "texnet")?;
        }
        let mut w = tensors::Writer::default();
        w.meta("format", FORMAT.to_string());
        w.meta(
            "ddc_bundle_version",
            format!("{VERSION_MAJOR}.{VERSION_MINOR}"),
        );
        w.meta("name", self.name.clone());
        if let Some(c) = &self.config {
            w.meta("config", c.clone());
        }
        character::write(&mut w, &self.character)?;
        sections::write_runtime(&mut w, &self.options, self.fps)?;
        sections::write_net(&mut w, "egnet", &self.egnet)?;
        if let Some(d) = &self.deltanet {
            sections::write_net(&mut w, "deltanet", d)?;
        }
        if let Some(t) = &self.texnet {
            sections::write_texnet(&mut w, t)?;
        }
        sections::write_cameras(&mut w, &self.cameras, self.lighting.as_deref())?;
        sections::write_standardisation(&mut w, &self.standardisation)?;
        w.finish()
    }

    /// Writes the bundle to `path` (by convention `*.ddcb`) atomically.
    pub fn write(&self, path: &Path) -> Result<(), BundleError> {
        let bytes = self.to_bytes()?;
        ddc_core::atomic::write_atomic_bytes(path, &bytes)?;
        Ok(())
    }

    /// Reads the bundle at `path` (a regular file of at most [`MAX_BUNDLE_BYTES`]).
    pub fn read(path: &Path) -> Result<Bundle, BundleError> {
        let bytes = ddc_core::input::read_bounded(path, MAX_BUNDLE_BYTES)?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses a bundle's bytes; `origin` names them in errors (the file they came from).
    pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<Bundle, BundleError> {
        let r = tensors::Reader::new(bytes, origin)?;
        let format = r.meta_opt("format");
        if format != Some(FORMAT) {
            return Err(BundleError::Format {
                path: origin.to_path_buf(),
                message: format!("metadata `format` is {format:?}, not {FORMAT:?}"),
            });
        }
        check_version(&r)?;
        let name = r.meta("name")?.to_string();
        let config = r.meta_opt("config").map(str::to_string);
        let character = character::read(&r)?;
        let (options, fps) = sections::read_runtime(&r)?;
        let o = &options;
        ddc_motion::MotionInputs::new(&character, o.frames_before, o.features, o.normalise)
            .map_err(|source| BundleError::Inputs {
                path: origin.to_path_buf(),
                source: Box::new(source),
            })?;
        let f1 = options.frames_before + 1;
        let (k, n) = (character.graph.node_count(), character.vertex_count());
        let egnet = sections::read_net(&r, "egnet", ("graph nodes K", k), 6 * f1, 6)?
            .ok_or_else(|| r.meta_error("egnet", "missing"))?;
        let deltanet = sections::read_net(&r, "deltanet", ("template vertices N", n), 3 * f1, 3)?;
        let texnet = sections::read_texnet(&r)?;
        if let Some(t) = &texnet {
            let origin = r.origin("texnet").display().to_string();
            sections::check_texnet(&character, t, &origin)?;
        }
        let (cameras, lighting) = sections::read_cameras(&r)?;
        let standardisation = sections::read_standardisation(&r, &egnet, deltanet.as_ref())?;
        Ok(Bundle {
            name,
            character,
            egnet,
            deltanet,
            texnet,
            options,
            fps,
            cameras,
            lighting,
            standardisation,
            config,
        })
    }
}

/// Refuses a `ddc_bundle_version` of another major version, or one that is not `MAJOR.MINOR`.
fn check_version(r: &tensors::Reader<'_>) -> Result<(), BundleError> {
    let key = "ddc_bundle_version";
    let v = r.meta(key)?;
    let parsed = v
        .split_once('.')
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)));
    match parsed {
        None => Err(r.meta_error(key, format!("`{v}` is not MAJOR.MINOR"))),
        Some((major, _)) if major != VERSION_MAJOR => Err(BundleError::Version {
            path: r.path().to_path_buf(),
            found: v.to_string(),
        }),
        Some(_) => Ok(()),
    }
}
