//! What a folder holds, for tests that assert a failed command wrote nothing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file and folder under `dir` (recursively, links not followed) with its length and
/// modification time: equal snapshots before and after a call mean it wrote nothing there.
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, std::time::SystemTime)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let m = std::fs::symlink_metadata(&p).unwrap();
            if m.is_dir() {
                stack.push(p.clone());
            }
            out.insert(p, (m.len(), m.modified().unwrap()));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_file_deep_down_changes_the_snapshot() {
        let dir = std::env::temp_dir().join(format!("ddc-testkit-files-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("a/b")).unwrap();
        std::fs::write(dir.join("a/x.txt"), b"x").unwrap();
        let before = snapshot(&dir);
        assert_eq!(before.len(), 3, "{before:?}");
        assert_eq!(snapshot(&dir), before);
        std::fs::write(dir.join("a/b/y.txt"), b"yy").unwrap();
        let after = snapshot(&dir);
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(after.len(), 4, "{after:?}");
        assert_ne!(after, before);
    }
}
