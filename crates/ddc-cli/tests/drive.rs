//! Driving a trained character: `ddc export` (OBJ/PLY sequences, glTF with morph targets) and
//! `ddc animate`, on one tiny run trained once for this test binary.

use ddc_core::glam::Vec3;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn ddc(args: &[&str]) -> (bool, String, String) {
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

fn cmu_walk() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../ddc-formats/tests/data/cmu_mocap_bvh/cmu_12_01_walk.bvh")
        .display()
        .to_string()
}

/// `(folder, capture, run)`: the `tiny` capture and a run of every stage, a few steps each.
fn tiny_run() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static RUN: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let cap = dir.path().join("capture");
        let run = dir.path().join("run");
        let (ok, _, e) = ddc(&[
            "synth",
            "--preset",
            "tiny",
            "--seed",
            "3",
            "--out",
            cap.to_str().unwrap(),
        ]);
        assert!(ok, "synth: {e}");
        let config = dir.path().join("short.toml");
        std::fs::write(
            &config,
            "preset = \"tiny\"\n[egnet]\niterations = 2\n[lighting]\niterations = 2\n\
             [deltanet]\niterations = 2\n[texnet]\niterations = 2\n",
        )
        .unwrap();
        let (ok, _, e) = ddc(&[
            "train",
            "--data",
            cap.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
            "--config",
            config.to_str().unwrap(),
        ]);
        assert!(ok, "train: {e}");
        (dir, cap, run)
    })
}

fn floats_le(path: &Path, values: &[f32]) {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn export_gltf_reimports_with_the_obj_sequence_positions_and_passes_the_web_checks() {
    let (dir, _, run) = tiny_run();
    let run = run.to_str().unwrap();
    let out = tempfile::tempdir_in(dir.path()).unwrap();
    let glb = out.path().join("walk.glb");
    let objs = out.path().join("walk-obj");
    let walk = cmu_walk();
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &walk,
        "--format",
        "gltf",
        "--out",
        glb.to_str().unwrap(),
    ]);
    assert!(ok, "export gltf: {e}");
    assert!(e.contains("retargeted") && e.contains("cmu"), "{e}");
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &walk,
        "--format",
        "obj",
        "--out",
        objs.to_str().unwrap(),
    ]);
    assert!(ok, "export obj: {e}");
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &walk,
        "--format",
        "ply",
        "--out",
        out.path().join("walk-ply").to_str().unwrap(),
    ]);
    assert!(ok, "export ply: {e}");
    assert!(objs.join("texture.png").is_file());

    let clip = ddc_formats::gltf_morph::read_morph_glb(&glb).unwrap();
    let frames = clip.frames.len();
    assert!(frames > 30, "{frames} frames");
    let mut expected = Vec::new();
    let mut worst = (0usize, 0usize, 0.0f32);
    for (k, got) in clip.frames.iter().enumerate() {
        let mesh = ddc_formats::obj::read_obj(&objs.join(format!("frame_{k:05}.obj"))).unwrap();
        let (verts, _) = ddc_formats::gltf_morph::corner_vertices(&mesh);
        assert_eq!(verts.len(), got.len(), "frame {k}: glTF vertex count");
        for (i, (&(v, _), p)) in verts.iter().zip(got).enumerate() {
            let want: Vec3 = mesh.positions[v as usize];
            let d = (want - *p).abs().max_element();
            if d > worst.2 {
                worst = (k, i, d);
            }
            expected.extend_from_slice(&p.to_array());
        }
    }
    println!("glTF re-import vs OBJ sequence: max |Δ| {:.2e} m (frame {}, vertex {}) over {frames} frames", worst.2, worst.0, worst.1);
    assert!(
        worst.2 <= 1e-5,
        "frame {} vertex {}: |Δ| {} m",
        worst.0,
        worst.1,
        worst.2
    );

    // The Khronos validator and three.js playback (node + Chromium).
    let web = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/web-export");
    let require = std::env::var("DDC_REQUIRE_WEB").is_ok_and(|v| v == "1");
    let chromium = std::env::var("DDC_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let missing = if Command::new("node").arg("--version").output().is_err() {
        Some("node is not on the PATH".to_string())
    } else if !Path::new(&chromium).is_file() {
        Some(format!("{chromium} is missing (apt-get install chromium)"))
    } else if !web.join("node_modules/gltf-validator").is_dir()
        || !web.join("node_modules/three").is_dir()
        || !web.join("node_modules/playwright-core").is_dir()
    {
        Some(format!(
            "node packages missing: run `npm ci` in {}",
            web.display()
        ))
    } else {
        None
    };
    if let Some(why) = missing {
        assert!(!require, "DDC_REQUIRE_WEB=1 but {why}");
        println!("skipped: glTF validator and three.js playback: {why}");
        return;
    }
    let exp = out.path().join("expected.f32");
    floats_le(&exp, &expected);
    let verts = expected.len() / 3 / frames;
    let o = Command::new("node")
        .current_dir(&web)
        .args([
            web.join("check.mjs").to_str().unwrap(),
            glb.to_str().unwrap(),
            exp.to_str().unwrap(),
            &frames.to_string(),
            &verts.to_string(),
        ])
        .env("DDC_CHROMIUM", &chromium)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "check.mjs: {stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(stdout.trim().lines().last().unwrap_or("")).unwrap();
    println!("glTF validator: {} errors, {} warnings; three.js GLTFLoader playback: max |Δ| {} m over {} frames", v["errors"], v["warnings"], v["max_diff"], v["frames"]);
    assert_eq!(v["errors"], 0, "{v}");
    assert_eq!(v["frames"], frames, "{v}");
    let d = v["max_diff"].as_f64().unwrap_or(f64::INFINITY);
    assert!(d <= 1e-4, "three.js positions differ by {d} m: {v}");
}

#[test]
fn animate_writes_one_png_per_frame_and_rejects_bad_arguments_without_output() {
    let (dir, cap, run) = tiny_run();
    let run = run.to_str().unwrap();
    let motion = std::fs::read_dir(cap.join("motions"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "motion"))
        .expect("a training motion");
    let out = dir.path().join("anim");
    let (ok, _, e) = ddc(&[
        "animate",
        "--run",
        run,
        "--motion",
        motion.to_str().unwrap(),
        "--camera",
        "1",
        "--size",
        "40x30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "animate: {e}");
    let pngs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    let frames = ddc_formats::skeletool::read_motion(&motion)
        .unwrap()
        .frame_count();
    assert_eq!(pngs, frames, "{e}");
    assert!(
        e.contains("dynamic texture (TexNet)"),
        "the run has tex: {e}"
    );
    let img = image::open(out.join("frame_00000.png")).unwrap();
    assert_eq!((img.width(), img.height()), (40, 30));
    assert!(
        img.to_rgb8().pixels().any(|p| p.0 != [0, 0, 0]),
        "frame 0 is black"
    );
    println!("animate: {pngs} frames; {}", e.lines().last().unwrap_or(""));

    let orbit = dir.path().join("orbit");
    let (ok, _, e) = ddc(&[
        "animate",
        "--run",
        run,
        "--motion",
        &cmu_walk(),
        "--orbit",
        "90",
        "--size",
        "32x24",
        "--out",
        orbit.to_str().unwrap(),
    ]);
    assert!(
        ok && orbit.join("frame_00000.png").is_file(),
        "animate --orbit: {e}"
    );

    for (args, needle) in [
        (vec!["--camera", "99"], "--camera 99"),
        (vec!["--size", "10x10"], "--size"),
        (vec!["--size", "axb"], "--size"),
    ] {
        let bad = dir.path().join("bad");
        let mut a = vec![
            "animate",
            "--run",
            run,
            "--motion",
            motion.to_str().unwrap(),
            "--out",
            bad.to_str().unwrap(),
        ];
        a.extend(args);
        let (ok, _, e) = ddc(&a);
        assert!(!ok && e.contains(needle), "{needle}: {e}");
        assert!(!bad.exists(), "{needle}: output written");
    }
}

#[test]
fn render_writes_a_textured_frame_from_a_calibration_camera_and_a_new_view() {
    let (dir, cap, run) = tiny_run();
    let run = run.to_str().unwrap();
    let motion = std::fs::read_dir(cap.join("motions"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "motion"))
        .expect("a training motion");
    let motion = motion.to_str().unwrap();
    for (name, view) in [
        ("calibration-camera", vec!["--camera", "9"]),
        ("new-view", vec!["--azimuth", "45", "--elevation", "15"]),
    ] {
        let out = dir.path().join(format!("render-{name}.png"));
        let mut args = vec![
            "render", "--run", run, "--motion", motion, "--frame", "5", "--size", "48x40", "--out",
        ];
        args.push(out.to_str().unwrap());
        args.extend(view);
        let (ok, _, e) = ddc(&args);
        assert!(ok, "render {name}: {e}");
        assert!(e.contains("dynamic texture (TexNet)"), "{name}: {e}");
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (48, 40), "{name}");
        let lit = img.pixels().filter(|p| p.0 != [0, 0, 0]).count();
        assert!(lit > 20, "{name}: {lit} pixels show the character");
    }
    for (args, needle) in [
        (vec!["--frame", "100000", "--camera", "0"], "--frame 100000"),
        (vec!["--frame", "0", "--camera", "99"], "--camera 99"),
        (vec!["--frame", "0"], "--azimuth"),
    ] {
        let bad = dir.path().join("bad-render.png");
        let mut a = vec!["render", "--run", run, "--motion", motion, "--out"];
        a.push(bad.to_str().unwrap());
        a.extend(args);
        let (ok, _, e) = ddc(&a);
        assert!(!ok && e.contains(needle), "{needle}: {e}");
        assert!(!bad.exists(), "{needle}: output written");
    }
}

#[test]
fn export_rejects_a_bad_map_or_format_naming_it_and_writes_nothing() {
    let (dir, _, run) = tiny_run();
    let run = run.to_str().unwrap();
    let map = dir.path().join("bad-map.toml");
    std::fs::write(&map, "[joints]\nLeftUpLeg = \"NoSuchBone\"\n").unwrap();
    let out = dir.path().join("bad.glb");
    let walk = cmu_walk();
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &walk,
        "--map",
        map.to_str().unwrap(),
        "--format",
        "gltf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !ok && e.contains("NoSuchBone") && e.contains("LeftUpLeg"),
        "{e}"
    );
    std::fs::write(&map, "[joints]\nNoSuchJoint = \"LeftHip\"\n").unwrap();
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &walk,
        "--map",
        map.to_str().unwrap(),
        "--format",
        "gltf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && e.contains("NoSuchJoint"), "{e}");
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &walk,
        "--format",
        "fbx",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && e.contains("fbx"), "{e}");
    assert!(!out.exists(), "output written");
}

/// `ddc serve --run` on loopback: the page and the character's description load, a motion
/// frame posed through `POST /api/pose` equals `ddc pose --run` on the same frame of the same
/// motion file, a bad request is a 4xx with a JSON message, and SIGINT stops the server.
#[test]
fn serve_poses_a_motion_frame_as_pose_run_does_and_stops_on_sigint() {
    use ddc_serve::client::HttpClient;
    use std::io::{BufRead, BufReader};
    use std::time::Duration;

    let (dir, cap, run) = tiny_run();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ddc"))
        .args([
            "serve",
            "--run",
            run.to_str().unwrap(),
            "--addr",
            "127.0.0.1:0",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn ddc serve");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let addr = loop {
        let line = lines.next().expect("serve exited").unwrap();
        if let Some(rest) = line.strip_prefix("serving http://") {
            break rest.split('/').next().unwrap().parse().unwrap();
        }
    };
    let mut http = HttpClient::new(addr, Duration::from_secs(30));
    assert_eq!(http.get("/").unwrap().status, 200, "the page");
    let info = http
        .get("/api/character")
        .unwrap()
        .json()
        .expect("character JSON");
    let motion = info["motions"][0]["name"]
        .as_str()
        .expect("a motion")
        .to_string();
    let vertices = info["vertices"].as_u64().unwrap() as usize;
    let body = format!("{{\"motion\": \"{motion}\", \"frame\": 3}}");
    let posed = http.post_json("/api/pose", body.as_bytes()).unwrap();
    assert_eq!(
        posed.status,
        200,
        "{}",
        String::from_utf8_lossy(&posed.body)
    );
    let served: Vec<f32> = posed.json().unwrap()["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(served.len(), 3 * vertices);
    let bad = http.post_json("/api/pose", b"{\"dofs\": [1.0]}").unwrap();
    assert!(
        (400..500).contains(&bad.status),
        "wrong DOF count: {}",
        bad.status
    );
    assert!(
        bad.json().is_some_and(|j| j["error"].is_string()),
        "JSON message"
    );

    let out = dir
        .path()
        .join(format!("serve-pose-{}.ply", std::process::id()));
    let file = cap.join("motions").join(format!("{motion}.motion"));
    let (ok, _, e) = ddc(&[
        "pose",
        "--run",
        run.to_str().unwrap(),
        "--motion",
        file.to_str().unwrap(),
        "--frame",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "pose --run: {e}");
    let mesh = ddc_formats::ply::read_ply(&out).unwrap();
    assert_eq!(mesh.positions.len(), vertices);
    let worst = mesh
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = Vec3::new(served[3 * i], served[3 * i + 1], served[3 * i + 2]);
            (i, (s - *p).abs().max_element())
        })
        .fold((0, 0f32), |m, x| if x.1 > m.1 { x } else { m });
    println!(
        "serve vs pose --run, motion {motion} frame 3: max |Δ| {:.2e} m at vertex {}",
        worst.1, worst.0
    );
    assert!(worst.1 <= 1e-6, "vertex {}: |Δ| {} m", worst.0, worst.1);

    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let status = child.wait().unwrap();
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    assert!(status.success(), "exit after SIGINT: {status:?}, {rest:?}");
    assert!(rest.iter().any(|l| l.contains("stopped")), "{rest:?}");
}

/// Outputs never clobber inputs: `ddc export` and `ddc animate` refuse an output inside the
/// run's capture (its `groundTruth/` above all), and `ddc export` one that is its own motion
/// file; nothing is written.
#[test]
fn export_and_animate_refuse_outputs_inside_the_capture_or_onto_their_motion() {
    let (dir, cap, run) = tiny_run();
    let run = run.to_str().unwrap();
    let gt = cap.join("groundTruth").join("export-here");
    let (ok, _, e) = ddc(&[
        "export",
        "--run",
        run,
        "--motion",
        &cmu_walk(),
        "--format",
        "obj",
        "--out",
        gt.to_str().unwrap(),
    ]);
    assert!(
        !ok && e.contains("--out") && e.contains("groundTruth"),
        "{e}"
    );
    assert!(!gt.exists(), "nothing written into groundTruth/");
    let frames = cap.join("frames-here");
    let (ok, _, e) = ddc(&[
        "animate",
        "--run",
        run,
        "--motion",
        &cmu_walk(),
        "--out",
        frames.to_str().unwrap(),
    ]);
    assert!(!ok && e.contains("inside the capture"), "{e}");
    assert!(!frames.exists(), "nothing written into the capture");
    // A glTF clip as the motion and the output: the input would be overwritten.
    let clip = dir.path().join("own-motion.glb");
    std::fs::copy(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../ddc-formats/tests/data/rigged_figure/RiggedFigure.glb"),
        &clip,
    )
    .unwrap();
    let before = std::fs::read(&clip).unwrap();
    let c = clip.to_str().unwrap();
    let (ok, _, e) = ddc(&[
        "export", "--run", run, "--motion", c, "--format", "gltf", "--out", c,
    ]);
    assert!(!ok && e.contains("is the input"), "{e}");
    assert_eq!(
        std::fs::read(&clip).unwrap(),
        before,
        "the motion file is unchanged"
    );
}
