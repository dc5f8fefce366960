//! Driving a trained character: `ddc export` (OBJ/PLY sequences, glTF with morph targets) and
//! `ddc animate`, on one tiny run trained once for this test binary.

mod common;
use common::ddc;
use ddc_core::glam::Vec3;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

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

/// Every file of folder `a` has a byte-identical twin in folder `b` (and `b` no other file).
fn same_files(a: &Path, b: &Path) -> usize {
    let names = |d: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    let (na, nb) = (names(a), names(b));
    assert_eq!(
        na,
        nb,
        "{} and {} hold other files",
        a.display(),
        b.display()
    );
    for n in &na {
        let (x, y) = (
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
        );
        let at = x.iter().zip(&y).position(|(p, q)| p != q);
        assert!(
            x == y,
            "{n:?}: {} vs {} bytes, first difference at byte {at:?}",
            x.len(),
            y.len()
        );
    }
    na.len()
}

#[test]
fn a_bundle_poses_exports_and_animates_as_its_run_folder_does() {
    use ddc_runtime::{Bundle, GeometryRuntime, NetSource, RuntimeOptions};
    use ddc_train::pipeline::{open_training_capture, trained_texnet, trained_weights};

    let (dir, cap, run) = tiny_run();
    let run_s = run.to_str().unwrap();
    let out = tempfile::tempdir_in(dir.path()).unwrap();
    let o = |name: &str| out.path().join(name).to_str().unwrap().to_string();
    let file = o("tiny.ddcb");
    let (ok, _, e) = ddc(&[
        "export", "--run", run_s, "--format", "bundle", "--out", &file,
    ]);
    assert!(ok, "export bundle: {e}");
    println!("{}", e.trim());
    assert!(
        e.contains("EGNet + DeltaNet + TexNet") && e.contains("with their lighting"),
        "{e}"
    );
    let again = o("again.ddcb");
    let (ok, _, e) = ddc(&[
        "export", "--run", run_s, "--format", "bundle", "--out", &again,
    ]);
    assert!(ok, "export bundle again: {e}");
    assert!(
        std::fs::read(&file).unwrap() == std::fs::read(&again).unwrap(),
        "two exports of one run differ"
    );

    // Refusals, each naming what is wrong, writing nothing.
    for (args, needle) in [
        (
            vec!["--run", run_s, "--format", "obj", "--out", &o("no-motion")],
            "needs --motion",
        ),
        (
            vec!["--run", run_s, "--format", "bundle", "--out", &o("b.glb")],
            ".ddcb",
        ),
        (
            vec![
                "--bundle",
                &file,
                "--format",
                "bundle",
                "--out",
                &o("c.ddcb"),
            ],
            "--run",
        ),
        (
            vec![
                "--bundle",
                &file,
                "--format",
                "ply",
                "--out",
                &file,
                "--motion",
                &cmu_walk(),
            ],
            "folder",
        ),
    ] {
        let mut a = vec!["export"];
        a.extend(args.iter().map(|s| &**s));
        let (ok, _, e) = ddc(&a);
        assert!(!ok && e.contains(needle), "{args:?}: want {needle:?}: {e}");
    }
    for name in ["no-motion", "b.glb", "c.ddcb"] {
        assert!(!out.path().join(name).exists(), "{name} written");
    }

    // The library: the bundle's character, options and networks are the run's, and posing the
    // frames of a training motion through both gives the same bits.
    let bundle = Bundle::read(Path::new(&file)).unwrap();
    let run_dir = ddc_train::run::RunDir::open(run).unwrap();
    let capture = open_training_capture(cap, &run_dir).unwrap();
    let weights = trained_weights(&capture, &run_dir).unwrap().unwrap();
    let options = RuntimeOptions {
        normalise: run_dir.config().inputs.normalise(),
        ..RuntimeOptions::default()
    };
    assert_eq!(bundle.options, options);
    assert!(bundle.egnet == weights.egnet && bundle.deltanet == weights.deltanet);
    let texnet = trained_texnet(&run_dir).unwrap();
    assert!(
        texnet.is_some() && bundle.texnet == texnet,
        "the bundle's TexNet is not the run's"
    );
    let mut character = weights.character.clone();
    character.mesh.texture_path = None;
    assert!(
        format!("{character:?}") == format!("{:?}", bundle.character),
        "the bundle's character is not the run's"
    );
    let motion_file = std::fs::read_dir(cap.join("motions"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "motion"))
        .expect("a training motion");
    let frames = ddc_formats::skeletool::read_motion(&motion_file)
        .unwrap()
        .frames;
    let mut from_run = GeometryRuntime::new(
        weights.character.clone(),
        NetSource::Weights(&weights.egnet),
        weights.deltanet.as_ref().map(NetSource::Weights),
        options,
    )
    .unwrap();
    let mut from_bundle = bundle.runtime().unwrap();
    for t in 0..frames.len() {
        let a = from_run.frame(&frames, t).unwrap().to_vec();
        let b = from_bundle.frame(&frames, t).unwrap();
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits),
                "frame {t} vertex {i}: run {x} vs bundle {y} (|Δ| {:e} m)",
                (*x - *y).abs().max_element()
            );
        }
    }
    println!(
        "bundle vs run folder: {} frames bit-identical",
        frames.len()
    );

    // The commands: a retargeted BVH exported as PLY, one pose, and an animation.
    let walk = cmu_walk();
    let motion = motion_file.to_str().unwrap();
    let (ra, rb) = (o("run-ply"), o("bundle-ply"));
    for (src, path, out) in [("--run", run_s, &ra), ("--bundle", &*file, &rb)] {
        let a = [
            "export", src, path, "--motion", &walk, "--format", "ply", "--out", out,
        ];
        let (ok, _, e) = ddc(&a);
        assert!(ok, "export {src}: {e}");
    }
    let n = same_files(Path::new(&ra), Path::new(&rb));
    println!("export --format ply of the CMU walk: {n} frames byte-identical");
    for (src, path, out) in [
        ("--run", run_s, o("run.ply")),
        ("--bundle", &*file, o("bundle.ply")),
    ] {
        let a = [
            "pose", src, path, "--motion", motion, "--frame", "7", "--out", &out,
        ];
        let (ok, _, e) = ddc(&a);
        assert!(ok, "pose {src}: {e}");
    }
    assert!(std::fs::read(o("run.ply")).unwrap() == std::fs::read(o("bundle.ply")).unwrap());
    let (aa, ab) = (o("run-anim"), o("bundle-anim"));
    for (src, path, out) in [("--run", run_s, &aa), ("--bundle", &*file, &ab)] {
        let a = [
            "animate", src, path, "--motion", motion, "--camera", "1", "--size", "40x30", "--out",
            out,
        ];
        let (ok, _, e) = ddc(&a);
        assert!(ok, "animate {src}: {e}");
        assert!(e.contains("dynamic texture (TexNet)"), "animate {src}: {e}");
    }
    let n = same_files(Path::new(&aa), Path::new(&ab));
    println!("animate --camera 1 (dynamic texture): {n} files byte-identical");
    let png = o("bundle-render.png");
    let a = [
        "render", "--bundle", &*file, "--motion", motion, "--frame", "1", "--camera", "0", "--out",
        &png,
    ];
    let (ok, _, e) = ddc(&a);
    assert!(!ok && e.contains("needs --run"), "render --bundle: {e}");
    assert!(!Path::new(&png).exists(), "render --bundle wrote {png}");
}
