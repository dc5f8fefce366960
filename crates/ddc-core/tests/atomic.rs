//! The atomic writer under concurrent writers of one path.

use ddc_core::atomic::{write_atomic, write_atomic_bytes};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Writer `t`'s content: a header naming `t` and a length that differs per writer, then
/// `t`'s byte repeated, so a mix of two contents or a truncated one is detectable.
fn content(t: usize) -> Vec<u8> {
    let len = 20_000 + 997 * t;
    let mut v = format!("writer {t:02} len {len:06}\n").into_bytes();
    v.resize(len, b'a' + t as u8);
    v
}

/// Which writer's complete content `bytes` is, if any.
fn whose(bytes: &[u8], writers: usize) -> Option<usize> {
    (0..writers).find(|&t| bytes == content(t).as_slice())
}

fn leftovers(dir: &Path, keep: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != keep)
        .collect()
}

/// Before the fix the streaming writer named its temporary file by process id only: two
/// threads writing one path shared (and truncated, and renamed away) one temporary file.
#[test]
fn regression_two_threads_writing_one_path_do_not_collide() {
    let dir = std::env::temp_dir().join(format!("ddc-core-atomic-threads-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("shared.bin");
    let (writers, rounds) = (8usize, 150usize);
    let done = AtomicBool::new(false);
    let mut reads = 0usize;
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..writers)
            .map(|t| {
                let path = &path;
                s.spawn(move || {
                    let want = content(t);
                    for round in 0..rounds {
                        // Alternate the streaming and the in-memory form; the streaming one
                        // writes in small pieces so the writes interleave.
                        let r = if round % 2 == 0 {
                            write_atomic(path, |w| {
                                for chunk in want.chunks(1000) {
                                    w.write_all(chunk)?;
                                }
                                Ok(())
                            })
                        } else {
                            write_atomic_bytes(path, &want)
                        };
                        if let Err(e) = r {
                            panic!("writer {t}, round {round}: {e}");
                        }
                    }
                })
            })
            .collect();
        // Read while they write: every read sees one writer's complete content.
        let reader = s.spawn(|| {
            let mut n = 0usize;
            while !done.load(Ordering::Acquire) {
                if let Ok(bytes) = std::fs::read(&path) {
                    assert!(
                        whose(&bytes, writers).is_some(),
                        "read {n}: {} bytes that are no writer's complete content (starts {:?})",
                        bytes.len(),
                        String::from_utf8_lossy(&bytes[..bytes.len().min(24)])
                    );
                    n += 1;
                }
            }
            n
        });
        // Stop the reader before reporting a failed writer, so a failure cannot hang.
        let results: Vec<_> = handles.into_iter().map(|h| h.join()).collect();
        done.store(true, Ordering::Release);
        let read_result = reader.join();
        for r in results {
            if let Err(e) = r {
                std::panic::resume_unwind(e);
            }
        }
        reads = match read_result {
            Ok(n) => n,
            Err(e) => std::panic::resume_unwind(e),
        };
    });
    let last = std::fs::read(&path).unwrap();
    assert!(
        whose(&last, writers).is_some(),
        "final file ({} bytes) is no writer's complete content",
        last.len()
    );
    let left = leftovers(&dir, "shared.bin");
    assert!(left.is_empty(), "temporary files left behind: {left:?}");
    assert!(reads > 0, "the reader never saw the file");
    std::fs::remove_dir_all(&dir).unwrap();
}
