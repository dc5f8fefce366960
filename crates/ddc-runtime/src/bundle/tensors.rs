//! The container layer of a bundle: named little-endian tensors (`F32`, `U32`, `U16`, `U8`)
//! and string metadata in one safetensors file, written with sorted metadata (equal bundles
//! give equal bytes) and read back with every tensor's dtype and shape checked, each failure
//! a [`BundleError`] naming the tensor or metadata key.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::de::DeserializeOwned;

use super::BundleError;

/// One tensor to write: dtype, shape and little-endian bytes.
pub(super) struct Raw {
    dtype: Dtype,
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

/// The tensors and metadata of a bundle being written.
#[derive(Default)]
pub(super) struct Writer {
    tensors: BTreeMap<String, Raw>,
    metadata: BTreeMap<String, String>,
}

impl Writer {
    fn put(&mut self, name: &str, dtype: Dtype, shape: Vec<usize>, bytes: Vec<u8>) {
        self.tensors.insert(
            name.to_string(),
            Raw {
                dtype,
                shape,
                bytes,
            },
        );
    }

    /// An `F32` tensor of `shape` (whose product is `values.len()`).
    pub(super) fn f32(&mut self, name: &str, shape: Vec<usize>, values: &[f32]) {
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.put(name, Dtype::F32, shape, bytes);
    }

    /// A `U32` tensor.
    pub(super) fn u32(&mut self, name: &str, shape: Vec<usize>, values: &[u32]) {
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.put(name, Dtype::U32, shape, bytes);
    }

    /// A `U16` tensor.
    pub(super) fn u16(&mut self, name: &str, shape: Vec<usize>, values: &[u16]) {
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.put(name, Dtype::U16, shape, bytes);
    }

    /// A `U8` tensor `[len]`.
    pub(super) fn u8(&mut self, name: &str, values: &[u8]) {
        self.put(name, Dtype::U8, vec![values.len()], values.to_vec());
    }

    /// Every tensor of the safetensors bytes `file` under `prefix.` (their dtypes kept), and
    /// the file's metadata as the JSON object of key `prefix`.
    pub(super) fn section(&mut self, prefix: &str, file: &[u8]) -> Result<(), BundleError> {
        let invalid = |m: String| BundleError::Invalid {
            what: prefix.to_string(),
            message: m,
        };
        let st = SafeTensors::deserialize(file).map_err(|e| invalid(e.to_string()))?;
        let (_, header) = SafeTensors::read_metadata(file).map_err(|e| invalid(e.to_string()))?;
        for (name, view) in st.tensors() {
            let shape = view.shape().to_vec();
            self.put(
                &format!("{prefix}.{name}"),
                view.dtype(),
                shape,
                view.data().to_vec(),
            );
        }
        let meta: BTreeMap<&String, &String> = header
            .metadata()
            .as_ref()
            .map(|m| m.iter().collect())
            .unwrap_or_default();
        self.json(prefix, &meta)
    }

    /// Metadata `key` = `value`.
    pub(super) fn meta(&mut self, key: &str, value: String) {
        self.metadata.insert(key.to_string(), value);
    }

    /// Metadata `key` = `value` as JSON.
    pub(super) fn json<T: serde::Serialize>(
        &mut self,
        key: &str,
        value: &T,
    ) -> Result<(), BundleError> {
        let text = serde_json::to_string(value).map_err(|e| BundleError::Invalid {
            what: key.to_string(),
            message: e.to_string(),
        })?;
        self.meta(key, text);
        Ok(())
    }

    /// The safetensors bytes: tensors in the library's fixed order (dtype, then name), the
    /// metadata first in the header with its keys sorted.
    pub(super) fn finish(self) -> Result<Vec<u8>, BundleError> {
        let invalid = |what: &str, m: String| BundleError::Invalid {
            what: what.to_string(),
            message: m,
        };
        let views = self
            .tensors
            .iter()
            .map(|(name, r)| {
                TensorView::new(r.dtype, r.shape.clone(), &r.bytes)
                    .map(|v| (name.clone(), v))
                    .map_err(|e| invalid(name, e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let bare = safetensors::tensor::serialize(views, None)
            .map_err(|e| invalid("tensors", e.to_string()))?;
        ddc_core::safetensors_header::with_metadata(&bare, &self.metadata)
            .map_err(|m| invalid("metadata", m))
    }
}

/// One expected dimension: a fixed size, or any.
#[derive(Clone, Copy)]
pub(super) enum Dim {
    /// Exactly this size.
    Is(usize),
    /// Any size.
    Any,
}

pub(super) use Dim::{Any, Is};

/// The parsed tensors and metadata of a bundle's bytes.
pub(super) struct Reader<'a> {
    st: SafeTensors<'a>,
    metadata: HashMap<String, String>,
    path: &'a Path,
}

/// A tensor's shape and values.
type Shaped<T> = (Vec<usize>, Vec<T>);

impl<'a> Reader<'a> {
    /// Parses the safetensors container of `bytes` (`path` names it in errors).
    pub(super) fn new(bytes: &'a [u8], path: &'a Path) -> Result<Reader<'a>, BundleError> {
        let format = |message: String| BundleError::Format {
            path: path.to_path_buf(),
            message,
        };
        let st = SafeTensors::deserialize(bytes).map_err(|e| format(e.to_string()))?;
        let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| format(e.to_string()))?;
        let metadata = header.metadata().clone().unwrap_or_default();
        Ok(Reader { st, metadata, path })
    }

    /// The file the bytes came from.
    pub(super) fn path(&self) -> &Path {
        self.path
    }

    fn tensor_error(&self, tensor: &str, message: String) -> BundleError {
        BundleError::Tensor {
            path: self.path.to_path_buf(),
            tensor: tensor.to_string(),
            message,
        }
    }

    /// The error of metadata `key`.
    pub(super) fn meta_error(&self, key: &str, message: impl Into<String>) -> BundleError {
        BundleError::Metadata {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// The error of tensor `tensor`.
    pub(super) fn error(&self, tensor: &str, message: impl Into<String>) -> BundleError {
        self.tensor_error(tensor, message.into())
    }

    /// Metadata `key`, when present.
    pub(super) fn meta_opt(&self, key: &str) -> Option<&str> {
        self.metadata.get(key).map(String::as_str)
    }

    /// Metadata `key`.
    pub(super) fn meta(&self, key: &str) -> Result<&str, BundleError> {
        self.meta_opt(key)
            .ok_or_else(|| self.meta_error(key, "missing"))
    }

    /// Metadata `key` parsed as JSON, when present.
    pub(super) fn json_opt<T: DeserializeOwned>(
        &self,
        key: &str,
    ) -> Result<Option<T>, BundleError> {
        match self.meta_opt(key) {
            None => Ok(None),
            Some(text) => serde_json::from_str(text)
                .map(Some)
                .map_err(|e| self.meta_error(key, e.to_string())),
        }
    }

    /// Metadata `key` parsed as JSON.
    pub(super) fn json<T: DeserializeOwned>(&self, key: &str) -> Result<T, BundleError> {
        self.json_opt(key)?
            .ok_or_else(|| self.meta_error(key, "missing"))
    }

    /// The raw view of `name` with its dtype and shape checked, or `None` when absent.
    fn view(
        &self,
        name: &str,
        dtype: Dtype,
        shape: Option<&[Dim]>,
    ) -> Result<Option<TensorView<'a>>, BundleError> {
        let Ok(t) = self.st.tensor(name) else {
            return Ok(None);
        };
        if t.dtype() != dtype {
            return Err(self.tensor_error(name, format!("expected {dtype:?}, got {:?}", t.dtype())));
        }
        let Some(shape) = shape else {
            return Ok(Some(t));
        };
        let fits = t.shape().len() == shape.len()
            && t.shape().iter().zip(shape).all(|(&got, want)| match want {
                Is(n) => got == *n,
                Any => true,
            });
        if !fits {
            let want: Vec<String> = shape
                .iter()
                .map(|d| match d {
                    Is(n) => n.to_string(),
                    Any => "_".to_string(),
                })
                .collect();
            return Err(self.tensor_error(
                name,
                format!("expected shape [{}], got {:?}", want.join(", "), t.shape()),
            ));
        }
        Ok(Some(t))
    }

    /// `F32` tensor `name` of `shape` (its actual shape and values), when present.
    pub(super) fn f32_opt(
        &self,
        name: &str,
        shape: &[Dim],
    ) -> Result<Option<Shaped<f32>>, BundleError> {
        Ok(self
            .view(name, Dtype::F32, Some(shape))?
            .map(|t| (t.shape().to_vec(), f32s(t.data()))))
    }

    /// `U32` tensor `name` of `shape`, when present.
    pub(super) fn u32_opt(
        &self,
        name: &str,
        shape: &[Dim],
    ) -> Result<Option<Shaped<u32>>, BundleError> {
        Ok(self.view(name, Dtype::U32, Some(shape))?.map(|t| {
            let v = t
                .data()
                .chunks_exact(4)
                .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            (t.shape().to_vec(), v)
        }))
    }

    /// `U16` tensor `name` of `shape`, when present.
    pub(super) fn u16_opt(
        &self,
        name: &str,
        shape: &[Dim],
    ) -> Result<Option<Shaped<u16>>, BundleError> {
        Ok(self.view(name, Dtype::U16, Some(shape))?.map(|t| {
            let v = t
                .data()
                .chunks_exact(2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]))
                .collect();
            (t.shape().to_vec(), v)
        }))
    }

    /// `U8` tensor `name` `[len]`, when present.
    pub(super) fn u8_opt(&self, name: &str) -> Result<Option<Vec<u8>>, BundleError> {
        Ok(self
            .view(name, Dtype::U8, Some(&[Any]))?
            .map(|t| t.data().to_vec()))
    }

    fn required<T>(&self, name: &str, v: Option<T>) -> Result<T, BundleError> {
        v.ok_or_else(|| self.tensor_error(name, "missing".into()))
    }

    /// `F32` tensor `name` of `shape`.
    pub(super) fn f32(
        &self,
        name: &str,
        shape: &[Dim],
    ) -> Result<(Vec<usize>, Vec<f32>), BundleError> {
        let t = self.f32_opt(name, shape)?;
        self.required(name, t)
    }

    /// `U32` tensor `name` of `shape`.
    pub(super) fn u32(
        &self,
        name: &str,
        shape: &[Dim],
    ) -> Result<(Vec<usize>, Vec<u32>), BundleError> {
        let t = self.u32_opt(name, shape)?;
        self.required(name, t)
    }

    /// `U16` tensor `name` of `shape`.
    pub(super) fn u16(
        &self,
        name: &str,
        shape: &[Dim],
    ) -> Result<(Vec<usize>, Vec<u16>), BundleError> {
        let t = self.u16_opt(name, shape)?;
        self.required(name, t)
    }

    /// The names of the tensors under `prefix.`, sorted.
    pub(super) fn names_under(&self, prefix: &str) -> Vec<String> {
        let p = format!("{prefix}.");
        let mut names: Vec<String> = self
            .st
            .names()
            .into_iter()
            .filter(|n| n.starts_with(&p))
            .map(str::to_string)
            .collect();
        names.sort();
        names
    }

    /// Section `prefix` as a standalone safetensors file: its tensors with `prefix.` removed
    /// from their names, and the metadata of the JSON object at key `prefix`; `None` when the
    /// bundle has no such key.
    pub(super) fn section(&self, prefix: &str) -> Result<Option<Vec<u8>>, BundleError> {
        let Some(meta) = self.json_opt::<HashMap<String, String>>(prefix)? else {
            return Ok(None);
        };
        let names = self.names_under(prefix);
        let mut views = Vec::with_capacity(names.len());
        for name in &names {
            let t = self
                .st
                .tensor(name)
                .map_err(|e| self.tensor_error(name, e.to_string()))?;
            let view = TensorView::new(t.dtype(), t.shape().to_vec(), t.data())
                .map_err(|e| self.tensor_error(name, e.to_string()))?;
            views.push((name[prefix.len() + 1..].to_string(), view));
        }
        let bytes = safetensors::tensor::serialize(views, Some(meta))
            .map_err(|e| self.meta_error(prefix, e.to_string()))?;
        Ok(Some(bytes))
    }

    /// `path#section`: how a section's own reader names it.
    pub(super) fn origin(&self, section: &str) -> PathBuf {
        PathBuf::from(format!("{}#{section}", self.path.display()))
    }
}

/// Little-endian `f32` values of `bytes`.
fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}
