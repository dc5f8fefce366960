//! Deterministic `.safetensors` headers: the metadata spliced in with sorted keys.
//!
//! The `safetensors` crate writes its metadata from a `HashMap`, whose order changes from run
//! to run, so equal tensors and metadata would give different bytes (and seals). It writes the
//! tensors in a fixed order, so the weight files of the workspace are serialised without
//! metadata and the metadata spliced in here, keys in sorted order ([`with_metadata`]).

use std::collections::BTreeMap;

/// `bare` (safetensors bytes written without metadata) with `metadata` as the header's
/// `__metadata__` entry, first, keys in sorted order; the header padded with spaces to a
/// multiple of 8 bytes as the format asks. The tensor data is unchanged: its offsets are
/// relative to the end of the header.
pub fn with_metadata(bare: &[u8], metadata: &BTreeMap<String, String>) -> Result<Vec<u8>, String> {
    let n = bare
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
        .ok_or("no header length")?;
    let end = n.checked_add(8).ok_or("header length past the end")?;
    let header = bare.get(8..end).ok_or("header length past the end")?;
    let header = std::str::from_utf8(header).map_err(|e| e.to_string())?;
    let body = header
        .trim_end()
        .strip_prefix('{')
        .ok_or("header is not an object")?;
    let meta = serde_json::to_string(metadata).map_err(|e| e.to_string())?;
    let separator = if body.starts_with('}') { "" } else { "," };
    let mut spliced = format!("{{\"__metadata__\":{meta}{separator}{body}");
    while spliced.len() % 8 != 0 {
        spliced.push(' ');
    }
    let mut out = Vec::with_capacity(8 + spliced.len() + bare.len() - 8 - n);
    out.extend((spliced.len() as u64).to_le_bytes());
    out.extend(spliced.as_bytes());
    out.extend(&bare[8 + n..]);
    Ok(out)
}
