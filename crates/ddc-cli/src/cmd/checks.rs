//! Checks of command-line values before anything runs: numeric flags in their ranges (the
//! same wording as the config's range errors), and output paths that would overwrite an
//! input (`ddc pose --out` onto a file it reads, `ddc train --out` inside the capture or its
//! `groundTruth/`). Each refusal is a typed [`InputError`] naming the path and the flag.

use ddc_core::{ErrorKind, InputError, Location};
use ddc_formats::capture::{guard_character, PathGuard, GROUND_TRUTH_DIR};
use std::path::{Component, Path, PathBuf};

/// Largest `--every` accepted.
pub const MAX_EVERY: u64 = 1_000_000;

/// Largest `--bvh-scale` accepted (metres per BVH unit).
pub const MAX_BVH_SCALE: f32 = 1e3;

fn out_of_range(key: &str, value: &str, range: &str) -> String {
    format!("`{key}` = {value} is outside the allowed range {range}")
}

/// `--every N`: an integer in 1–[`MAX_EVERY`].
pub fn every(s: &str) -> Result<usize, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`--every` = {s} is not a whole number"))?;
    if !(1..=MAX_EVERY).contains(&v) {
        return Err(out_of_range("--every", s, &format!("1–{MAX_EVERY}")));
    }
    usize::try_from(v).map_err(|_| out_of_range("--every", s, &format!("1–{MAX_EVERY}")))
}

/// `--bvh-scale M`: a finite number in (0, [`MAX_BVH_SCALE`]].
pub fn bvh_scale(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("`--bvh-scale` = {s} is not a number"))?;
    if !(v.is_finite() && v > 0.0 && v <= MAX_BVH_SCALE) {
        return Err(out_of_range(
            "--bvh-scale",
            s,
            &format!("(0, {MAX_BVH_SCALE}]"),
        ));
    }
    Ok(v)
}

/// `path` absolute, `.`/`..` resolved lexically, and symlinks resolved in the longest part
/// of it that exists (the rest does not exist yet).
pub fn resolve(path: &Path) -> PathBuf {
    let base = if path.is_absolute() {
        PathBuf::new()
    } else {
        std::env::current_dir().unwrap_or_default()
    };
    let mut lexical = PathBuf::new();
    for c in base.components().chain(path.components()) {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                lexical.pop();
            }
            other => lexical.push(other),
        }
    }
    let mut rest = Vec::new();
    let mut head = lexical.clone();
    loop {
        if let Ok(canon) = std::fs::canonicalize(&head) {
            return rest
                .iter()
                .rev()
                .fold(canon, |p, c: &std::ffi::OsString| p.join(c));
        }
        match (head.file_name().map(|n| n.to_os_string()), head.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name);
                head = parent.to_path_buf();
            }
            _ => return lexical,
        }
    }
}

fn refuse(out: &Path, flag: &str, message: String) -> InputError {
    InputError::new(ErrorKind::InvalidValue, out, Location::File, flag, message)
}

/// Refuses an output folder `out` that exists and is not empty (frames of another run would
/// mix with the new ones).
pub fn empty_or_absent_folder(out: &Path) -> Result<(), InputError> {
    let full = out.exists()
        && std::fs::read_dir(out)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true);
    if full {
        let msg = "the output folder exists and is not empty".to_string();
        return Err(refuse(out, "--out", msg));
    }
    Ok(())
}

/// Refuses an output `out` inside the capture `data` (its `groundTruth/` above all): a run
/// folder would get checkpoints, metrics and caches written into its own input, `ddc animate`
/// and `ddc export` frames and meshes.
pub fn out_outside_capture(out: &Path, data: &Path) -> Result<(), InputError> {
    let (o, d) = (resolve(out), resolve(data));
    let gt = d.join(GROUND_TRUTH_DIR);
    let lower = |p: &Path| p.to_string_lossy().to_ascii_lowercase();
    if Path::new(&lower(&o)).starts_with(lower(&gt)) {
        let msg = format!(
            "lies inside the capture's {GROUND_TRUTH_DIR}/ ({}): evaluation data, never written",
            gt.display()
        );
        return Err(refuse(out, "--out", msg));
    }
    if o.starts_with(&d) {
        let msg = format!(
            "lies inside the capture {}: outputs are never written into their input",
            d.display()
        );
        return Err(refuse(out, "--out", msg));
    }
    Ok(())
}

/// The files `ddc pose` reads for `character` (the file and everything it names) and for
/// the motion `spec` (`FILE[#CLIP]`).
pub fn pose_inputs(character: Option<&Path>, motion_spec: &str) -> Vec<PathBuf> {
    let file = motion_spec.rsplit_once('#').map_or(motion_spec, |(f, _)| f);
    let mut out = vec![PathBuf::from(file)];
    if let Some(c) = character {
        out.push(c.to_path_buf());
        let dir = c.parent().filter(|d| !d.as_os_str().is_empty());
        if let Ok(guard) = PathGuard::new(dir.unwrap_or(Path::new("."))) {
            let guard = guard.allowing_outside(true);
            // What the character names; a malformed character is the reader's to report.
            let _ = guard_character(c, &guard);
            out.extend(guard.approved());
        }
    }
    out
}

/// Refuses an output `out` that is one of `inputs` (after resolving `..` and symlinks).
pub fn out_not_an_input(out: &Path, inputs: &[PathBuf]) -> Result<(), InputError> {
    let o = resolve(out);
    if let Some(i) = inputs.iter().find(|i| resolve(i) == o) {
        let msg = format!("is the input {}: writing it would destroy it", i.display());
        return Err(refuse(out, "--out", msg));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_outside_its_range_names_flag_and_range() {
        for bad in ["0", "1000001", "-1", "x", ""] {
            let e = every(bad).expect_err(bad);
            assert!(e.contains("`--every`"), "{bad}: {e}");
        }
        assert!(every("0").unwrap_err().contains("1–1000000"));
        assert_eq!(every("7"), Ok(7));
    }

    #[test]
    fn bvh_scale_outside_its_range_names_flag_and_range() {
        for bad in ["0", "-0.01", "nan", "inf", "1e9", "cm"] {
            let e = bvh_scale(bad).expect_err(bad);
            assert!(e.contains("`--bvh-scale`"), "{bad}: {e}");
        }
        assert_eq!(bvh_scale("0.01"), Ok(0.01));
    }

    #[test]
    fn resolve_handles_missing_tails_and_dotdot() {
        let dir = tempfile::tempdir().unwrap();
        let real = std::fs::canonicalize(dir.path()).unwrap();
        let p = dir.path().join("a/../b/c.ply");
        assert_eq!(resolve(&p), real.join("b/c.ply"));
    }
}
