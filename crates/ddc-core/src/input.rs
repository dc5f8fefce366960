//! The project's one bounded file reader: every reader of untrusted input opens its file
//! through [`read_bounded`], so a file that is not a regular file (a device such as
//! `/dev/zero`, a FIFO, a folder) or that is larger than the reader accepts is a typed
//! [`InputError`] before anything is allocated, never a hang or an out-of-memory abort.
//!
//! The limit is checked twice: against the file's length before reading, and while reading
//! (at most `limit + 1` bytes are read, so a file that grows meanwhile cannot slip past it).

use crate::{ErrorKind, InputError, Location};
use std::io::Read;
use std::path::Path;

/// Largest text file a reader accepts (1 GiB): Skeletool files, OBJ, BVH, TOML.
pub const MAX_TEXT_BYTES: u64 = 1 << 30;

/// Largest binary file a reader accepts (4 GiB, the largest length a GLB header can state):
/// PLY, GLB, images, ground-truth meshes.
pub const MAX_BINARY_BYTES: u64 = 1 << 32;

/// Reads the whole regular file `path`, at most `limit` bytes.
///
/// Errors (each naming `path`, field `file`): [`ErrorKind::MissingFile`] when it does not
/// exist; [`ErrorKind::Io`] when it cannot be opened or read, or is not a regular file;
/// [`ErrorKind::TooLarge`] when it holds more than `limit` bytes.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    // Checked before opening too: opening a FIFO for reading blocks until a writer comes.
    let meta = std::fs::metadata(path).map_err(|e| InputError::io(path, &e))?;
    if !meta.is_file() {
        return Err(not_regular(path, &meta));
    }
    let file = std::fs::File::open(path).map_err(|e| InputError::io(path, &e))?;
    let meta = file.metadata().map_err(|e| InputError::io(path, &e))?;
    if !meta.is_file() {
        return Err(not_regular(path, &meta));
    }
    if meta.len() > limit {
        return Err(too_large(path, meta.len(), limit));
    }
    // The length is at most `limit`, so this reservation is bounded too.
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::io(path, &e))?;
    if bytes.len() as u64 > limit {
        return Err(too_large(path, bytes.len() as u64, limit));
    }
    Ok(bytes)
}

/// Reads at most `limit` bytes of the regular file `path` as UTF-8 text.
///
/// Errors as [`read_bounded`], plus [`ErrorKind::Syntax`] at the line holding the first byte
/// that is not UTF-8.
pub fn read_text_bounded(path: &Path, limit: u64) -> Result<String, InputError> {
    let bytes = read_bounded(path, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        InputError::at_line(ErrorKind::Syntax, path, line, "text", "invalid UTF-8")
    })
}

/// The [`ErrorKind::Io`] error for a path that exists but is not a regular file.
pub fn not_regular(path: &Path, meta: &std::fs::Metadata) -> InputError {
    let what = if meta.is_dir() {
        "a folder"
    } else {
        "a device, FIFO or socket"
    };
    InputError::new(
        ErrorKind::Io,
        path,
        Location::File,
        "file",
        format!("not a regular file ({what})"),
    )
}

fn too_large(path: &Path, len: u64, limit: u64) -> InputError {
    InputError::new(
        ErrorKind::TooLarge,
        path,
        Location::File,
        "file",
        format!("{len} bytes, more than the {limit} this reader accepts"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "ddc-core-input-{name}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn reads_a_regular_file_up_to_the_limit() {
        let dir = scratch("limit");
        let p = dir.join("x.txt");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_bounded(&p, 10).unwrap(), b"0123456789");
        let e = read_bounded(&p, 9).unwrap_err();
        assert_eq!((e.kind, e.file.clone()), (ErrorKind::TooLarge, p.clone()));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn regression_dev_zero_is_refused_before_reading() {
        let t = std::time::Instant::now();
        let e = read_bounded(Path::new("/dev/zero"), MAX_TEXT_BYTES).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Io, "{e}");
        assert!(e.message.contains("not a regular file"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 0.5, "took {:?}", t.elapsed());
    }

    #[test]
    fn folders_and_missing_files_are_typed() {
        let dir = scratch("kinds");
        let e = read_bounded(&dir, MAX_TEXT_BYTES).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Io, "{e}");
        let e = read_bounded(&dir.join("none"), MAX_TEXT_BYTES).unwrap_err();
        assert_eq!(e.kind, ErrorKind::MissingFile, "{e}");
        let bad = dir.join("bad.txt");
        std::fs::write(&bad, b"ok\n\xff").unwrap();
        let e = read_text_bounded(&bad, 100).unwrap_err();
        assert_eq!((e.kind, e.location), (ErrorKind::Syntax, Location::Line(2)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
