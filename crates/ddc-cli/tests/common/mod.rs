//! What the `ddc` binary's test files share.

use std::process::Command;

/// Runs the `ddc` binary with `args`: `(success, stdout, stderr)`.
pub fn ddc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ddc"))
        .args(args)
        .output()
        .expect("run ddc");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
