//! The project's one atomic file writer: write a temporary file beside the target, flush and
//! `fsync` it, then rename it over the target.
//!
//! A reader therefore sees either the old file or the complete new one, never a half-written
//! file, and a crash leaves at most a stray `.<name>.<pid>.<n>.tmp` beside the target. The
//! temporary name is unique per process and per call (process id plus a process-wide counter,
//! and the file is created with `create_new`, retrying on a clash), so any number of threads
//! may write the same path at once: each call succeeds and the last rename wins.
//!
//! Errors are [`InputError`]s naming the *target* path (kind [`Io`](crate::ErrorKind::Io), or
//! [`MissingFile`](crate::ErrorKind::MissingFile) when its folder does not exist); on any
//! error the temporary file is removed and the target is untouched.

use crate::InputError;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `path` atomically from `fill`, which streams the content into a buffered writer
/// over the temporary file. The target is replaced only when `fill` returns `Ok`; the file is
/// `fsync`ed before the rename, so it survives a power loss once this returns.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), InputError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    write_with(path, fill, true)
}

/// Writes `bytes` to `path` atomically (the whole content already in memory), `fsync`ed.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> Result<(), InputError> {
    write_with(path, |w| w.write_all(bytes), true)
}

/// Writes `bytes` to `path` atomically but without `fsync`: readers and a crash of this
/// process still see the old file or the whole new one (temporary file + rename), but a power
/// loss may leave an empty file. For bulk output that can be made again — the studio's capture
/// images, the distance-transform cache — where one `fsync` per file dominated the run time
/// (measured: the tiny capture's 8,833 files took 42 s with `fsync`, 14 s without).
pub fn write_atomic_bytes_unsynced(path: &Path, bytes: &[u8]) -> Result<(), InputError> {
    write_with(path, |w| w.write_all(bytes), false)
}

fn write_with<F>(path: &Path, fill: F, sync: bool) -> Result<(), InputError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let (tmp, file) = create_temp(path).map_err(|e| InputError::io(path, &e))?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        if sync {
            file.sync_all()?;
        }
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        InputError::io(path, &e)
    })
}

/// The temporary path `dir/.<name>.<pid>.<n>.tmp` for the `n`-th attempt of this process.
pub fn temp_path(path: &Path, n: u64) -> PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Creates a fresh temporary file beside `path` that no other call (of this process or,
/// thanks to `create_new`, of another one) is using.
fn create_temp(path: &Path) -> std::io::Result<(PathBuf, File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    loop {
        let tmp = temp_path(path, COUNTER.fetch_add(1, Ordering::Relaxed));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(file) => return Ok((tmp, file)),
            // A stale file of an earlier process with the same id: take the next number.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ErrorKind;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "ddc-core-atomic-{name}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn failed_fill_leaves_neither_target_nor_temporary_file() {
        let dir = scratch("fail");
        let p = dir.join("x.txt");
        let r = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("boom"))
        });
        let e = r.unwrap_err();
        assert_eq!(e.file, p, "the error names the target");
        assert_eq!(e.kind, ErrorKind::Io);
        assert!(!p.exists());
        assert_eq!(entries(&dir), Vec::<String>::new());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_fill_keeps_the_old_content() {
        let dir = scratch("keep");
        let p = dir.join("x.txt");
        write_atomic_bytes(&p, b"old").unwrap();
        assert!(write_atomic(&p, |_| Err(std::io::Error::other("boom"))).is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(entries(&dir), vec!["x.txt".to_string()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn successful_write_replaces_the_target() {
        let dir = scratch("replace");
        let p = dir.join("x.txt");
        write_atomic(&p, |w| w.write_all(b"one")).unwrap();
        write_atomic_bytes(&p, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        assert_eq!(entries(&dir), vec!["x.txt".to_string()]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_folder_is_a_missing_file_error_naming_the_target() {
        let dir = scratch("missing");
        let p = dir.join("no/such/folder/x.txt");
        let e = write_atomic_bytes(&p, b"x").unwrap_err();
        assert_eq!((e.kind, e.file.clone()), (ErrorKind::MissingFile, p));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_temporary_file_of_the_same_name_is_skipped() {
        let dir = scratch("stale");
        let p = dir.join("x.txt");
        // Occupy the next few names this process would pick.
        let stale: Vec<PathBuf> = (0..64).map(|n| temp_path(&p, n)).collect();
        for s in &stale {
            std::fs::write(s, b"stale").unwrap();
        }
        write_atomic_bytes(&p, b"fresh").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"fresh");
        for s in &stale {
            assert_eq!(
                std::fs::read(s).unwrap(),
                b"stale",
                "{} was touched",
                s.display()
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
