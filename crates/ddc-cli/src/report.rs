//! The `--json` convention shared by every report subcommand: one JSON object on stdout;
//! without `--json`, aligned `key: value` lines.

use serde_json::{Map, Value};

/// Prints `fields` as one JSON object (`json`) or as aligned text lines.
pub fn print(fields: &Map<String, Value>, json: bool) {
    if json {
        println!("{}", Value::Object(fields.clone()));
        return;
    }
    let width = fields.keys().map(String::len).max().unwrap_or(0);
    for (k, v) in fields {
        if v.is_null() {
            continue;
        }
        let text = match v {
            Value::String(s) => s.clone(),
            Value::Array(a) => a
                .iter()
                .map(|x| match x.as_f64() {
                    Some(f) => format!("{f:.4}"),
                    None => x.to_string(),
                })
                .collect::<Vec<_>>()
                .join(" "),
            other => other.to_string(),
        };
        println!("{k:>width$}: {text}");
    }
}
