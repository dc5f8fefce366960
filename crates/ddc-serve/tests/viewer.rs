//! The viewer in headless Chromium (`web/viewer_test.mjs`, playwright-core driving the system's
//! chromium): the page loads with no console error, the canvas inside the mesh's projected box
//! differs from the background, moving a DOF slider changes those pixels, and while a motion
//! plays the DOF sliders show the streamed frame's DOF values.
//!
//! Needs node, `/usr/bin/chromium` (or `$CHROMIUM`) and `npm ci` in `crates/ddc-serve/web`.
//! Without them the test prints `skipped: …` and passes, unless `DDC_REQUIRE_WEB=1` (set by
//! `.ci/run`), where a missing piece is a failure.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What is missing to run the browser test, if anything.
fn missing(web: &Path, chromium: &Path) -> Option<String> {
    let node = Command::new("node")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    if !node.is_ok_and(|s| s.success()) {
        return Some("node is not installed".into());
    }
    if !chromium.is_file() {
        return Some(format!(
            "{} is missing (apt-get install chromium)",
            chromium.display()
        ));
    }
    let pw = web.join("node_modules/playwright-core/package.json");
    if !pw.is_file() {
        return Some(format!(
            "{} is missing (npm ci in {})",
            pw.display(),
            web.display()
        ));
    }
    None
}

#[test]
fn viewer_renders_the_mesh_a_slider_changes_it_and_the_sliders_follow_a_playing_motion() {
    let web = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("web");
    let chromium = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if let Some(why) = missing(&web, &chromium) {
        if std::env::var("DDC_REQUIRE_WEB").as_deref() == Ok("1") {
            panic!("DDC_REQUIRE_WEB=1 but {why}");
        }
        println!("skipped: the browser test needs node, chromium and playwright-core: {why}");
        return;
    }
    let (_model, server) = common::start();
    let url = format!("{}/", server.url());
    let mut cmd = Command::new("node");
    cmd.current_dir(&web)
        .arg("viewer_test.mjs")
        .arg(&url)
        .arg("spine1_rx")
        .env("CHROMIUM", &chromium)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(shot) = std::env::var_os("DDC_VIEWER_SCREENSHOT") {
        cmd.arg(shot);
    }
    let mut child = cmd.spawn().expect("starting node");
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for node") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the browser test ran over 60 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = child.wait_with_output().expect("node output");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(
        status.success(),
        "viewer test failed ({status}):\n{stdout}\n{stderr}"
    );
}
