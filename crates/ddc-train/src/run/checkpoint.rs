//! The checkpoint layout of a stage: `checkpoints/<stage>/step_<n>/`, one folder per
//! checkpoint, written by the stage itself (its modules as burnpack, its optimiser state and
//! step counter; see `crate::stages`) into a hidden temporary folder renamed into place, so a
//! folder named `step_<n>` is always complete.
//!
//! Before the rename the folder is sealed ([`seal_checkpoint`]): `checkpoint.sum` lists each
//! file's length and hash. A checkpoint damaged later (a truncated or overwritten file, one
//! deleted) fails [`verify_checkpoint`], and resuming falls back to the newest intact one
//! with a warning ([`newest_intact_checkpoint`]). Checkpoints written before seals existed
//! have none and count as intact.

use super::error::{Result, TrainError};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The seal file inside a checkpoint folder.
pub const SEAL_FILE: &str = "checkpoint.sum";

/// The first line of [`SEAL_FILE`].
const SEAL_HEADER: &str = "ddc-checkpoint-sum-1";

/// The folder of the checkpoint after `step`.
pub fn checkpoint_path(stage_dir: &Path, step: u64) -> PathBuf {
    stage_dir.join(format!("step_{step:08}"))
}

/// The complete checkpoints of a stage folder, `(step, folder)` ascending.
pub fn list_checkpoints(stage_dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    if !stage_dir.is_dir() {
        return Ok(Vec::new());
    }
    let rd = std::fs::read_dir(stage_dir).map_err(|e| TrainError::io(stage_dir, e))?;
    let mut v: Vec<(u64, PathBuf)> = rd
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let step = name.strip_prefix("step_")?.parse().ok()?;
            Some((step, e.path()))
        })
        .collect();
    v.sort();
    Ok(v)
}

/// The newest checkpoint of a stage folder that passes [`verify_checkpoint`]; each newer one
/// that fails is reported on stderr as a warning and skipped.
pub fn newest_intact_checkpoint(stage_dir: &Path) -> Result<Option<(u64, PathBuf)>> {
    let all = list_checkpoints(stage_dir)?;
    for (step, dir) in all.into_iter().rev() {
        match verify_checkpoint(&dir) {
            Ok(()) => return Ok(Some((step, dir))),
            Err(why) => eprintln!(
                "warning: checkpoint {} is damaged ({why}); using the one before it",
                dir.display()
            ),
        }
    }
    Ok(None)
}

/// Writes [`SEAL_FILE`] into the checkpoint folder `dir`: one line per regular file of the
/// folder (sorted by name), `<length> <hash> <name>`.
pub fn seal_checkpoint(dir: &Path) -> Result<()> {
    let mut text = format!("{SEAL_HEADER}\n");
    for (name, path) in files(dir)? {
        let (len, hash) = digest(&path).map_err(|e| TrainError::io(&path, e))?;
        text.push_str(&format!("{len} {hash:016x} {name}\n"));
    }
    let seal = dir.join(SEAL_FILE);
    ddc_core::atomic::write_atomic_bytes(&seal, text.as_bytes())
        .map_err(|e| TrainError::io(&seal, e))
}

/// `Ok` when the checkpoint folder `dir` has no seal (written before seals existed) or every
/// file its seal lists has the length and hash recorded; otherwise what is wrong.
pub fn verify_checkpoint(dir: &Path) -> std::result::Result<(), String> {
    let seal = dir.join(SEAL_FILE);
    if !seal.exists() {
        return Ok(());
    }
    let text = ddc_core::input::read_text_bounded(&seal, 1 << 20)
        .map_err(|e| format!("{SEAL_FILE}: {}", e.message))?;
    let mut lines = text.lines();
    if lines.next() != Some(SEAL_HEADER) {
        return Err(format!("{SEAL_FILE}: not a checkpoint seal"));
    }
    for line in lines {
        let mut parts = line.splitn(3, ' ');
        let (Some(len), Some(hash), Some(name)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(format!("{SEAL_FILE}: malformed line `{line}`"));
        };
        if name.contains('/') || name.contains('\\') || name == ".." {
            return Err(format!("{SEAL_FILE}: bad file name `{name}`"));
        }
        let path = dir.join(name);
        let (got_len, got_hash) = digest(&path).map_err(|e| format!("{name}: {e}"))?;
        if got_len.to_string() != len || format!("{got_hash:016x}") != hash {
            return Err(format!(
                "{name}: {got_len} bytes, hash {got_hash:016x}; sealed as {len} bytes, hash {hash}"
            ));
        }
    }
    Ok(())
}

/// The regular files of `dir` except the seal, `(name, path)` sorted by name.
fn files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let rd = std::fs::read_dir(dir).map_err(|e| TrainError::io(dir, e))?;
    let mut v: Vec<(String, PathBuf)> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .filter(|(n, _)| n != SEAL_FILE && !n.contains(' '))
        .collect();
    v.sort();
    Ok(v)
}

/// Length and a 64-bit hash (FNV-1a over 8-byte words) of a file, streamed. The words are
/// hashed straight from the read buffer; only a read's last 1–7 bytes are carried over.
fn digest(path: &Path) -> std::io::Result<(u64, u64)> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    let mut f = std::fs::File::open(path)?;
    // 8 bytes of room before the read for the carried bytes.
    let mut buf = vec![0u8; 8 + (1 << 20)];
    let (mut len, mut h) = (0u64, 0xcbf2_9ce4_8422_2325u64);
    let mut carried = 0usize;
    loop {
        let n = f.read(&mut buf[8..])?;
        if n == 0 {
            break;
        }
        len += n as u64;
        let start = 8 - carried;
        let data = &buf[start..8 + n];
        let words = data.chunks_exact(8);
        let rest = words.remainder().len();
        for w in words {
            let word = u64::from_le_bytes(w.try_into().expect("8 bytes"));
            h = (h ^ word).wrapping_mul(0x0100_0000_01b3);
            h ^= h >> 29;
        }
        buf.copy_within(8 + n - rest..8 + n, 8 - rest);
        carried = rest;
    }
    for &b in &buf[8 - carried..8] {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    Ok((len, h ^ len))
}

#[cfg(test)]
mod tests {
    use super::digest;

    /// The seal's hash over a whole file in memory: 8-byte words, then the last bytes one by one.
    fn reference(bytes: &[u8]) -> (u64, u64) {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let words = bytes.chunks_exact(8);
        let tail = words.remainder();
        for w in words {
            h = (h ^ u64::from_le_bytes(w.try_into().unwrap())).wrapping_mul(0x0100_0000_01b3);
            h ^= h >> 29;
        }
        for &b in tail {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        (bytes.len() as u64, h ^ bytes.len() as u64)
    }

    #[test]
    fn streamed_digest_matches_the_whole_file_hash() {
        let dir = tempfile::tempdir().unwrap();
        let mib = 1 << 20;
        for len in (0..20).chain([mib - 3, mib, mib + 5, 2 * mib + 7, 3 * mib + 1]) {
            let bytes: Vec<u8> = (0..len)
                .map(|i| ((i * 2654435761usize) >> 7) as u8)
                .collect();
            let path = dir.path().join(format!("f{len}"));
            std::fs::write(&path, &bytes).unwrap();
            let (got, want) = (digest(&path).unwrap(), reference(&bytes));
            assert_eq!(got, want, "length {len}: {got:x?} vs {want:x?}");
        }
    }
}
