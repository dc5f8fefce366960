//! The `.safetensors` form of [`SagcnWeights`]: one little-endian `f32` tensor per array, named
//! after the burn module's fields (`input.kernels [N, H_in, H1]`, `before.0.bn1.gamma [H1]`,
//! `before.0.conv1.bias [N, H1]`, …, `dense.conv.kernels`, `output.bias [N, H_out]`; each batch
//! norm's ε as `….epsilon [1]`), and the configuration in the header's metadata
//! (`format = ddc-sagcn`, `version`, `nodes`, `rings`, `input`, `hidden`, `output`,
//! `blocks_before`, `blocks_after`, `dense_block`, `dense_skip`, `batch_norm`, `elu_alpha`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::{BatchNormWeights, BlockWeights, DenseWeights, LayerWeights, SagcnWeights};

/// Value of the `format` metadata key.
const FORMAT: &str = "ddc-sagcn";
/// Value of the `version` metadata key.
const VERSION: &str = "1";

/// Errors of [`SagcnWeights`]: files that cannot be read or written, or that do not hold the
/// network their metadata describes; arrays whose sizes do not fit together.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// Reading or writing the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The failure.
        source: std::io::Error,
    },
    /// The file is not a safetensors file.
    #[error("{}: not a safetensors file: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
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
    /// A tensor the metadata implies is not in the file.
    #[error("{}: tensor `{tensor}` is missing", path.display())]
    MissingTensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// The file holds a tensor the metadata does not account for.
    #[error("{}: unexpected tensor `{tensor}` (the metadata describes another network)", path.display())]
    UnexpectedTensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// A tensor has the wrong shape.
    #[error("{}: tensor `{tensor}`: expected shape {expected:?}, got {got:?}", path.display())]
    Shape {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The shape the metadata implies.
        expected: Vec<usize>,
        /// The shape in the file.
        got: Vec<usize>,
    },
    /// A tensor is not `f32`.
    #[error("{}: tensor `{tensor}`: expected F32, got {got}", path.display())]
    Dtype {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The dtype in the file.
        got: String,
    },
    /// The arrays of an in-memory [`SagcnWeights`] do not fit its sizes
    /// ([`SagcnWeights::validate`]).
    #[error("inconsistent SAGCN weights: {tensor}: expected {expected:?}, got {got:?}")]
    Inconsistent {
        /// The array (tensor name) or quantity.
        tensor: String,
        /// What the sizes imply.
        expected: Vec<usize>,
        /// What is there.
        got: Vec<usize>,
    },
}

/// One tensor to write: its shape and little-endian bytes.
struct Raw {
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

fn raw(shape: Vec<usize>, values: &[f32]) -> Raw {
    Raw {
        shape,
        bytes: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
    }
}

impl SagcnWeights {
    /// The safetensors bytes of these weights (after [`Self::validate`]).
    pub fn to_bytes(&self) -> Result<Vec<u8>, WeightsError> {
        self.validate()?;
        let n = self.nodes;
        let mut tensors: Vec<(String, Raw)> = Vec::new();
        for (name, l) in self.layers() {
            let shape = vec![n, l.fin, l.fout];
            tensors.push((format!("{name}.kernels"), raw(shape, &l.kernels)));
            tensors.push((format!("{name}.bias"), raw(vec![n, l.fout], &l.bias)));
        }
        for (name, bn) in self.batch_norms() {
            let h = vec![self.hidden];
            tensors.push((format!("{name}.gamma"), raw(h.clone(), &bn.gamma)));
            tensors.push((format!("{name}.beta"), raw(h.clone(), &bn.beta)));
            let mean = raw(h.clone(), &bn.running_mean);
            tensors.push((format!("{name}.running_mean"), mean));
            tensors.push((format!("{name}.running_var"), raw(h, &bn.running_var)));
            tensors.push((format!("{name}.epsilon"), raw(vec![1], &[bn.epsilon])));
        }
        let views: Vec<(String, TensorView<'_>)> = tensors
            .iter()
            .map(|(name, r)| {
                TensorView::new(Dtype::F32, r.shape.clone(), &r.bytes)
                    .map(|v| (name.clone(), v))
                    .map_err(|e| WeightsError::Inconsistent {
                        tensor: format!("{name} ({e})"),
                        expected: r.shape.clone(),
                        got: vec![r.bytes.len() / 4],
                    })
            })
            .collect::<Result<_, _>>()?;
        let serialisation = |detail: String| WeightsError::Inconsistent {
            tensor: format!("serialisation ({detail})"),
            expected: vec![],
            got: vec![],
        };
        // The library writes its metadata from a `HashMap`, whose order changes from run to
        // run: equal weights would give different bytes (and seals). It writes the tensors in a
        // fixed order, so the header is written without metadata and the metadata spliced in
        // with sorted keys.
        let bare = safetensors::tensor::serialize(views, None)
            .map_err(|e| serialisation(e.to_string()))?;
        ddc_core::safetensors_header::with_metadata(&bare, &self.metadata()).map_err(serialisation)
    }

    fn metadata(&self) -> BTreeMap<String, String> {
        let entries = [
            ("format", FORMAT.to_string()),
            ("version", VERSION.to_string()),
            ("nodes", self.nodes.to_string()),
            ("rings", self.rings.to_string()),
            ("input", self.input.to_string()),
            ("hidden", self.hidden.to_string()),
            ("output", self.output.to_string()),
            ("blocks_before", self.before.len().to_string()),
            ("blocks_after", self.after.len().to_string()),
            ("dense_block", self.dense.is_some().to_string()),
            ("dense_skip", self.dense_skip.to_string()),
            ("batch_norm", self.batch_norm().to_string()),
            // Rust prints the shortest decimal that parses back to the same f32.
            ("elu_alpha", self.elu_alpha.to_string()),
        ];
        entries
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }

    /// Writes the weights to `path` (by convention `*.safetensors`) atomically: a temporary file
    /// beside it, renamed over it once complete.
    pub fn save(&self, path: &Path) -> Result<(), WeightsError> {
        let bytes = self.to_bytes()?;
        write_atomic(path, &bytes).map_err(|source| WeightsError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads weights written by [`Self::save`].
    pub fn load(path: &Path) -> Result<SagcnWeights, WeightsError> {
        let bytes = std::fs::read(path).map_err(|source| WeightsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses safetensors bytes; `origin` names them in errors (the file they came from).
    pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<SagcnWeights, WeightsError> {
        let path = origin.to_path_buf();
        let st = SafeTensors::deserialize(bytes).map_err(|e| WeightsError::Format {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| WeightsError::Format {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let empty = std::collections::HashMap::new();
        let meta = Meta {
            path: &path,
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
        let nodes: usize = meta.get("nodes")?;
        let (input, hidden, output): (usize, usize, usize) =
            (meta.get("input")?, meta.get("hidden")?, meta.get("output")?);
        let batch_norm: bool = meta.get("batch_norm")?;
        let mut reader = Reader {
            st: &st,
            path: &path,
            nodes,
            hidden,
            batch_norm,
            read: 0,
        };
        let block = |r: &mut Reader<'_>, name: String| -> Result<BlockWeights, WeightsError> {
            Ok(BlockWeights {
                bn1: r.norm(&format!("{name}.bn1"))?,
                conv1: r.layer(&format!("{name}.conv1"), hidden, hidden)?,
                bn2: r.norm(&format!("{name}.bn2"))?,
                conv2: r.layer(&format!("{name}.conv2"), hidden, hidden)?,
            })
        };
        let input_layer = reader.layer("input", input, hidden)?;
        let before = (0..meta.get::<usize>("blocks_before")?)
            .map(|i| block(&mut reader, format!("before.{i}")))
            .collect::<Result<Vec<_>, _>>()?;
        let dense = if meta.get::<bool>("dense_block")? {
            Some(DenseWeights {
                bn: reader.norm("dense.bn")?,
                conv: reader.layer("dense.conv", hidden, hidden)?,
            })
        } else {
            None
        };
        let after = (0..meta.get::<usize>("blocks_after")?)
            .map(|i| block(&mut reader, format!("after.{i}")))
            .collect::<Result<Vec<_>, _>>()?;
        let output_layer = reader.layer("output", hidden, output)?;
        if reader.read != st.len() {
            let names = st.names();
            let known = expected_names(&before, &after, dense.is_some(), batch_norm);
            let extra = names
                .into_iter()
                .find(|n| !known.iter().any(|k| k == n))
                .unwrap_or_default();
            return Err(WeightsError::UnexpectedTensor {
                path,
                tensor: extra.to_string(),
            });
        }
        let w = SagcnWeights {
            nodes,
            rings: meta.get("rings")?,
            input,
            hidden,
            output,
            dense_skip: meta.get("dense_skip")?,
            elu_alpha: meta.get("elu_alpha")?,
            input_layer,
            before,
            dense,
            after,
            output_layer,
        };
        w.validate()?;
        Ok(w)
    }
}

/// The tensor names a file of this structure holds.
fn expected_names(
    before: &[BlockWeights],
    after: &[BlockWeights],
    dense: bool,
    batch_norm: bool,
) -> Vec<String> {
    let mut layers = vec!["input".to_string(), "output".to_string()];
    let mut norms = Vec::new();
    for (stage, v) in [("before", before), ("after", after)] {
        for i in 0..v.len() {
            layers.push(format!("{stage}.{i}.conv1"));
            layers.push(format!("{stage}.{i}.conv2"));
            norms.push(format!("{stage}.{i}.bn1"));
            norms.push(format!("{stage}.{i}.bn2"));
        }
    }
    if dense {
        layers.push("dense.conv".into());
        norms.push("dense.bn".into());
    }
    let mut out: Vec<String> = layers
        .iter()
        .flat_map(|l| [format!("{l}.kernels"), format!("{l}.bias")])
        .collect();
    if batch_norm {
        for n in norms {
            for s in ["gamma", "beta", "running_mean", "running_var", "epsilon"] {
                out.push(format!("{n}.{s}"));
            }
        }
    }
    out
}

/// The metadata map of one file.
struct Meta<'a> {
    path: &'a Path,
    map: &'a std::collections::HashMap<String, String>,
}

impl Meta<'_> {
    fn error(&self, key: &str, message: String) -> WeightsError {
        WeightsError::Metadata {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            message,
        }
    }

    fn get<T: FromStr>(&self, key: &str) -> Result<T, WeightsError>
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

/// Reads the tensors of one file, counting them.
struct Reader<'a> {
    st: &'a SafeTensors<'a>,
    path: &'a Path,
    nodes: usize,
    hidden: usize,
    batch_norm: bool,
    read: usize,
}

impl Reader<'_> {
    /// The f32 values of `name`, which must have `shape`.
    fn tensor(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>, WeightsError> {
        let t = self
            .st
            .tensor(name)
            .map_err(|_| WeightsError::MissingTensor {
                path: self.path.to_path_buf(),
                tensor: name.to_string(),
            })?;
        if t.dtype() != Dtype::F32 {
            return Err(WeightsError::Dtype {
                path: self.path.to_path_buf(),
                tensor: name.to_string(),
                got: format!("{:?}", t.dtype()),
            });
        }
        if t.shape() != shape {
            return Err(WeightsError::Shape {
                path: self.path.to_path_buf(),
                tensor: name.to_string(),
                expected: shape.to_vec(),
                got: t.shape().to_vec(),
            });
        }
        self.read += 1;
        Ok(t.data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    fn layer(&mut self, name: &str, fin: usize, fout: usize) -> Result<LayerWeights, WeightsError> {
        let n = self.nodes;
        Ok(LayerWeights {
            fin,
            fout,
            kernels: self.tensor(&format!("{name}.kernels"), &[n, fin, fout])?,
            bias: self.tensor(&format!("{name}.bias"), &[n, fout])?,
        })
    }

    fn norm(&mut self, name: &str) -> Result<Option<BatchNormWeights>, WeightsError> {
        if !self.batch_norm {
            return Ok(None);
        }
        let h = [self.hidden];
        let epsilon = self.tensor(&format!("{name}.epsilon"), &[1])?;
        Ok(Some(BatchNormWeights {
            gamma: self.tensor(&format!("{name}.gamma"), &h)?,
            beta: self.tensor(&format!("{name}.beta"), &h)?,
            running_mean: self.tensor(&format!("{name}.running_mean"), &h)?,
            running_var: self.tensor(&format!("{name}.running_var"), &h)?,
            epsilon: epsilon[0],
        }))
    }
}

/// The one place this crate writes a file: through the workspace's one atomic writer
/// ([`ddc_core::atomic::write_atomic_bytes`]: temporary file, `fsync`, rename).
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    ddc_core::atomic::write_atomic_bytes(path, bytes)
        .map_err(|e| std::io::Error::other(e.to_string()))
}
