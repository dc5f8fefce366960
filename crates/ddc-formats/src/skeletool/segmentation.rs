//! `segmentation.txt`: one human-parsing label (0–20) per template vertex.

use super::write_lines;
use crate::text::LineReader;
use ddc_core::error::Result;
use ddc_core::ErrorKind;
use std::path::Path;

/// Largest valid label.
pub const MAX_LABEL: u8 = 20;

/// Reads the labels in file order (one per line is usual; any whitespace separation is
/// accepted). [`ErrorKind::Syntax`] for a non-integer, [`ErrorKind::InvalidValue`] for a label
/// outside 0–20.
pub fn read_segmentation(path: &Path) -> Result<Vec<u8>> {
    let text = crate::text::read_text(path)?;
    let mut r = LineReader::new(path, &text);
    let mut out = Vec::new();
    while let Some(l) = r.next_line() {
        for k in 0..l.len() {
            let v = l.i64(k, "label")?;
            match u8::try_from(v) {
                Ok(v) if v <= MAX_LABEL => out.push(v),
                _ => {
                    return Err(l.error(
                        ErrorKind::InvalidValue,
                        "label",
                        format!("label {v} outside 0–{MAX_LABEL}"),
                    ))
                }
            }
        }
    }
    Ok(out)
}

/// Writes one label per line. [`ErrorKind::InvalidValue`] for a label above 20.
pub fn write_segmentation(path: &Path, labels: &[u8]) -> Result<()> {
    if let Some(i) = labels.iter().position(|&v| v > MAX_LABEL) {
        let msg = format!("label {} at vertex {i} outside 0–{MAX_LABEL}", labels[i]);
        return Err(ddc_core::InputError::new(
            ErrorKind::InvalidValue,
            path,
            ddc_core::Location::File,
            "label",
            msg,
        ));
    }
    let mut s = String::with_capacity(labels.len() * 3);
    for v in labels {
        s.push_str(&v.to_string());
        s.push('\n');
    }
    write_lines(path, &s)
}
