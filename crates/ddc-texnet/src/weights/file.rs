//! The `.safetensors` form of [`TexNetWeights`]: one little-endian `f32` tensor per array
//! (names and shapes in the module docs of [`super`]), the architecture in the header's
//! metadata (`format = ddc-texnet`, `version`, `in_channels`, `size`, `base_width`,
//! `max_width`, `depth`, `dropout`, `up_dropout_blocks`), keys sorted so that equal weights give
//! equal bytes ([`ddc_core::safetensors_header::with_metadata`]).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::str::FromStr;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::{kernel_shape, stage_shape, BlockWeights, ConvWeights, NormWeights, TexNetWeights};
use crate::arch::TexNetArch;
use crate::TexNetError;

/// Value of the `format` metadata key.
const FORMAT: &str = "ddc-texnet";
/// Value of the `version` metadata key.
const VERSION: &str = "1";

impl TexNetWeights {
    /// The safetensors bytes of these weights (after [`Self::validate`]).
    pub fn to_bytes(&self) -> Result<Vec<u8>, TexNetError> {
        self.validate()?;
        let tensors: Vec<(String, Vec<usize>, Vec<u8>)> = self
            .tensors()
            .into_iter()
            .map(|(name, shape, v)| {
                (
                    name,
                    shape,
                    v.iter().flat_map(|x| x.to_le_bytes()).collect(),
                )
            })
            .collect();
        let serialisation = |tensor: String, detail: String| TexNetError::Inconsistent {
            tensor: format!("{tensor} (serialisation: {detail})"),
            expected: vec![],
            got: vec![],
        };
        let views: Vec<(String, TensorView<'_>)> = tensors
            .iter()
            .map(|(name, shape, bytes)| {
                TensorView::new(Dtype::F32, shape.clone(), bytes)
                    .map(|v| (name.clone(), v))
                    .map_err(|e| serialisation(name.clone(), e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        let bare = safetensors::tensor::serialize(views, None)
            .map_err(|e| serialisation("*".into(), e.to_string()))?;
        ddc_core::safetensors_header::with_metadata(&bare, &metadata(&self.arch))
            .map_err(|e| serialisation("header".into(), e))
    }

    /// Writes the weights to `path` (by convention `*.safetensors`) atomically: a temporary file
    /// beside it, renamed over it once complete.
    pub fn save(&self, path: &Path) -> Result<(), TexNetError> {
        let bytes = self.to_bytes()?;
        ddc_core::atomic::write_atomic_bytes(path, &bytes).map_err(|e| TexNetError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Reads weights written by [`Self::save`].
    pub fn load(path: &Path) -> Result<TexNetWeights, TexNetError> {
        let bytes = std::fs::read(path).map_err(|e| TexNetError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses safetensors bytes; `origin` names them in errors (the file they came from).
    pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<TexNetWeights, TexNetError> {
        let path = origin.to_path_buf();
        let format_error = |e: safetensors::SafeTensorError| TexNetError::Format {
            path: path.clone(),
            message: e.to_string(),
        };
        let st = SafeTensors::deserialize(bytes).map_err(format_error)?;
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(format_error)?;
        let empty = HashMap::new();
        let meta = Meta {
            path: origin,
            map: header.metadata().as_ref().unwrap_or(&empty),
        };
        let format: String = meta.get("format")?;
        if format != FORMAT {
            return Err(meta.error("format", format!("expected {FORMAT}, got {format}")));
        }
        let version: String = meta.get("version")?;
        if version != VERSION {
            return Err(meta.error("version", format!("expected {VERSION}, got {version}")));
        }
        let arch = TexNetArch {
            in_channels: meta.get("in_channels")?,
            size: meta.get("size")?,
            base_width: meta.get("base_width")?,
            max_width: meta.get("max_width")?,
            depth: meta.get("depth")?,
            dropout: meta.get("dropout")?,
            up_dropout_blocks: meta.get("up_dropout_blocks")?,
        };
        arch.validate()
            .map_err(|e| meta.error("architecture", e.to_string()))?;
        let mut reader = Reader {
            st: &st,
            path: origin,
            read: Vec::new(),
        };
        let mut stage = |stage: &str| -> Result<Vec<BlockWeights>, TexNetError> {
            (0..arch.depth)
                .map(|i| {
                    let s = stage_shape(&arch, stage, i);
                    let name = |t: &str| format!("{stage}.{i}.{t}");
                    let conv = ConvWeights {
                        weight: reader.tensor(&name("conv.weight"), &kernel_shape(stage, s))?,
                        bias: reader.tensor(&name("conv.bias"), &[s.c_out])?,
                    };
                    let norm = if s.norm {
                        Some(NormWeights {
                            gamma: reader.tensor(&name("norm.gamma"), &[s.c_out])?,
                            beta: reader.tensor(&name("norm.beta"), &[s.c_out])?,
                        })
                    } else {
                        None
                    };
                    Ok(BlockWeights { conv, norm })
                })
                .collect()
        };
        let down = stage("down")?;
        let up = stage("up")?;
        if reader.read.len() != st.len() {
            let mut names = st.names();
            names.sort();
            let extra = names
                .into_iter()
                .find(|n| !reader.read.iter().any(|r| r == *n))
                .unwrap_or_default();
            return Err(TexNetError::UnexpectedTensor {
                path,
                tensor: extra.to_string(),
            });
        }
        let w = TexNetWeights { arch, down, up };
        w.validate()?;
        Ok(w)
    }
}

/// The metadata of a file of `arch`.
fn metadata(arch: &TexNetArch) -> BTreeMap<String, String> {
    let entries = [
        ("format", FORMAT.to_string()),
        ("version", VERSION.to_string()),
        ("in_channels", arch.in_channels.to_string()),
        ("size", arch.size.to_string()),
        ("base_width", arch.base_width.to_string()),
        ("max_width", arch.max_width.to_string()),
        ("depth", arch.depth.to_string()),
        // Rust prints the shortest decimal that parses back to the same f64.
        ("dropout", arch.dropout.to_string()),
        ("up_dropout_blocks", arch.up_dropout_blocks.to_string()),
    ];
    entries
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

/// The metadata map of one file.
struct Meta<'a> {
    path: &'a Path,
    map: &'a HashMap<String, String>,
}

impl Meta<'_> {
    fn error(&self, key: &str, message: String) -> TexNetError {
        TexNetError::Metadata {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            message,
        }
    }

    fn get<T: FromStr>(&self, key: &str) -> Result<T, TexNetError>
    where
        T::Err: std::fmt::Display,
    {
        let v = self
            .map
            .get(key)
            .ok_or_else(|| self.error(key, "missing".into()))?;
        v.parse()
            .map_err(|e: T::Err| self.error(key, format!("`{v}`: {e}")))
    }
}

/// Reads the tensors of one file, recording their names.
struct Reader<'a> {
    st: &'a SafeTensors<'a>,
    path: &'a Path,
    read: Vec<String>,
}

impl Reader<'_> {
    /// The f32 values of `name`, which must have `shape`.
    fn tensor(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>, TexNetError> {
        let t = self
            .st
            .tensor(name)
            .map_err(|_| TexNetError::MissingTensor {
                path: self.path.to_path_buf(),
                tensor: name.to_string(),
            })?;
        if t.dtype() != Dtype::F32 {
            return Err(TexNetError::Dtype {
                path: self.path.to_path_buf(),
                tensor: name.to_string(),
                got: format!("{:?}", t.dtype()),
            });
        }
        if t.shape() != shape {
            return Err(TexNetError::Shape {
                path: self.path.to_path_buf(),
                tensor: name.to_string(),
                expected: shape.to_vec(),
                got: t.shape().to_vec(),
            });
        }
        self.read.push(name.to_string());
        Ok(t.data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }
}
