//! The HTTP and WebSocket API on an ephemeral loopback port: poses equal the runtime's, bad
//! requests get JSON 4xx, the stream plays in order, and a bounded load test.

mod common;

use std::time::{Duration, Instant};

use ddc_serve::client::{f32s_le, stream_frames, HttpClient};
use ddc_serve::PoseInput;
use serde_json::Value;

const TIMEOUT: Duration = Duration::from_secs(10);

/// Largest |a − b| over two flat arrays, with its index.
fn max_diff(a: &[f32], b: &[f32]) -> (usize, f32) {
    assert_eq!(a.len(), b.len(), "lengths");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .enumerate()
        .fold((0, 0.0), |m, (i, d)| if d > m.1 { (i, d) } else { m })
}

fn direct(model: &ddc_serve::Model, input: &PoseInput) -> Vec<f32> {
    let mut rt = model.runtime().expect("runtime");
    let v = model.pose(&mut rt, input).expect("pose");
    v.iter().flat_map(|p| p.to_array()).collect()
}

#[test]
fn pose_answers_equal_the_runtime_in_json_and_binary() {
    let (model, server) = common::start();
    let mut c = HttpClient::new(server.addr(), TIMEOUT);
    let dofs: Vec<f32> = ddc_runtime::synth::walk(7)[6].clone();
    let body = serde_json::json!({ "dofs": dofs }).to_string();
    let expected = direct(&model, &PoseInput::Dofs(dofs.clone()));

    let r = c
        .post_json("/api/pose", body.as_bytes())
        .expect("json pose");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json().expect("json body");
    assert_eq!(v["vertices"], 66);
    assert!(v["frame"].is_null());
    let got: Vec<f32> = (v["positions"].as_array().expect("positions").iter())
        .map(|x| x.as_f64().expect("number") as f32)
        .collect();
    let (i, d) = max_diff(&got, &expected);
    assert!(d < 1e-6, "JSON positions differ at {i} by {d}");

    let r = c
        .post_json_for_binary("/api/pose", body.as_bytes())
        .expect("binary pose");
    assert_eq!(r.status, 200);
    assert_eq!(r.header("content-type"), Some("application/octet-stream"));
    assert_eq!(r.header("x-ddc-vertices"), Some("66"));
    let (i, d) = max_diff(&f32s_le(&r.body), &expected);
    assert_eq!(d, 0.0, "binary positions differ at {i} by {d}");
}

#[test]
fn motion_pose_uses_the_motion_window() {
    let (model, server) = common::start();
    let mut c = HttpClient::new(server.addr(), TIMEOUT);
    let walk = ddc_runtime::synth::walk(common::WALK_FRAMES);
    let r = c
        .post_json_for_binary("/api/pose", br#"{"motion": "walk", "frame": 10}"#)
        .expect("pose");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let got = f32s_le(&r.body);
    let windowed = direct(
        &model,
        &PoseInput::Motion {
            motion: 0,
            frame: 10,
        },
    );
    let (i, d) = max_diff(&got, &windowed);
    assert_eq!(d, 0.0, "motion pose differs from the runtime at {i} by {d}");
    // The same DOFs as a still pose (no motion history) give other network inputs.
    let still = direct(&model, &PoseInput::Dofs(walk[10].clone()));
    let (i, d) = max_diff(&got, &still);
    assert!(
        d > 1e-7,
        "the window made no difference (largest at {i}: {d})"
    );
}

#[test]
fn character_mesh_motions_and_assets_are_served() {
    let (model, server) = common::start();
    let mut c = HttpClient::new(server.addr(), TIMEOUT);
    let info = c
        .get("/api/character")
        .expect("character")
        .json()
        .expect("json");
    assert_eq!(info["vertices"], 66);
    assert_eq!(info["dofs"].as_array().map(Vec::len), Some(11));
    assert_eq!(info["dofs"][6]["name"], "spine1_rx");
    let (min, max) = (
        info["dofs"][6]["min"].as_f64(),
        info["dofs"][6]["max"].as_f64(),
    );
    assert!(
        min < Some(-3.0) && max > Some(3.0),
        "revolute range {min:?}..{max:?}"
    );
    assert_eq!(info["dofs"][0]["translation"], true);
    assert_eq!(info["motions"][0]["name"], "walk");
    assert_eq!(info["motions"][0]["frames"], common::WALK_FRAMES);
    assert_eq!(info["texture"], false);
    let mesh = c.get("/api/mesh").expect("mesh").json().expect("json");
    let faces = mesh["faces"].as_array().expect("faces");
    assert_eq!(faces.len() % 3, 0);
    assert_eq!(
        faces.len() / 3,
        info["faces"].as_u64().unwrap_or(0) as usize
    );
    assert!(faces.iter().all(|f| f.as_u64().is_some_and(|i| i < 66)));
    assert_eq!(c.get("/api/texture.png").expect("texture").status, 404);
    // A motion's DOF frames, as the model holds them.
    let walk = c
        .get("/api/motion?name=walk")
        .expect("motion")
        .json()
        .expect("json");
    let clip = &model.motions()[0];
    assert_eq!(walk["name"], "walk");
    let frames = walk["frames"].as_array().expect("frames");
    assert_eq!(frames.len(), clip.frames.len());
    for (t, (got, want)) in frames.iter().zip(&clip.frames).enumerate() {
        let got: Vec<f32> = got
            .as_array()
            .expect("a frame")
            .iter()
            .map(|v| v.as_f64().unwrap_or(f64::NAN) as f32)
            .collect();
        assert!(got == *want, "frame {t}: {got:?} vs {want:?}");
    }
    for (path, kind) in [
        ("/", "text/html"),
        ("/app.js", "text/javascript"),
        ("/assets/three.module.min.js", "text/javascript"),
        ("/assets/three.core.min.js", "text/javascript"),
        ("/assets/OrbitControls.js", "text/javascript"),
        ("/assets/three-LICENSE", "text/plain"),
    ] {
        let r = c.get(path).expect(path);
        assert_eq!(r.status, 200, "{path}");
        assert!(
            r.header("content-type")
                .is_some_and(|t| t.starts_with(kind)),
            "{path}: {:?}",
            r.header("content-type")
        );
        assert!(!r.body.is_empty(), "{path}");
    }
}

/// Every bad request: expected status, and a JSON body with an `error` string.
#[test]
fn bad_requests_get_json_4xx() {
    let (_model, server) = common::start();
    let mut c = HttpClient::new(server.addr(), TIMEOUT);
    let big = format!("{{\"dofs\": [{}0]}}", "0,".repeat(600_000));
    let nan = r#"{"dofs": [NaN,0,0,0,0,0,0,0,0,0,0]}"#;
    let cases: Vec<(&str, &str, &[u8], u16)> = vec![
        ("malformed JSON", "/api/pose", b"{\"dofs\": [1, 2", 400),
        ("not JSON", "/api/pose", b"hello", 400),
        ("empty body", "/api/pose", b"", 400),
        ("NaN literal", "/api/pose", nan.as_bytes(), 400),
        ("unknown field", "/api/pose", br#"{"dof": [0]}"#, 400),
        ("string DOF", "/api/pose", br#"{"dofs": ["a"]}"#, 400),
        (
            "wrong DOF count",
            "/api/pose",
            br#"{"dofs": [0, 0, 0]}"#,
            422,
        ),
        (
            "beyond f32",
            "/api/pose",
            br#"{"dofs": [1e39,0,0,0,0,0,0,0,0,0,0]}"#,
            422,
        ),
        ("neither field", "/api/pose", b"{}", 422),
        (
            "both fields",
            "/api/pose",
            br#"{"dofs": [0,0,0,0,0,0,0,0,0,0,0], "motion": "walk"}"#,
            422,
        ),
        (
            "frame with dofs",
            "/api/pose",
            br#"{"dofs": [0,0,0,0,0,0,0,0,0,0,0], "frame": 1}"#,
            422,
        ),
        ("unknown motion", "/api/pose", br#"{"motion": "fly"}"#, 404),
        (
            "frame out of range",
            "/api/pose",
            br#"{"motion": "walk", "frame": 40}"#,
            422,
        ),
        (
            "negative frame",
            "/api/pose",
            br#"{"motion": "walk", "frame": -1}"#,
            422,
        ),
        ("oversized body", "/api/pose", big.as_bytes(), 413),
        ("unknown path", "/api/nothing", b"", 404),
    ];
    for (what, path, body, status) in cases {
        let r = c
            .post_json(path, body)
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        let text = String::from_utf8_lossy(&r.body);
        assert_eq!(r.status, status, "{what}: {text}");
        let v: Value = r
            .json()
            .unwrap_or_else(|| panic!("{what}: not JSON: {text}"));
        assert!(v["error"].is_string(), "{what}: {v}");
    }
    for (what, path, status) in [
        ("GET of the pose", "/api/pose", 405),
        ("plain GET of the stream", "/api/stream?motion=walk", 400),
        ("stream of an unknown motion", "/api/stream?motion=fly", 404),
        (
            "stream past the end",
            "/api/stream?motion=walk&start=99",
            422,
        ),
        (
            "stream at a negative rate",
            "/api/stream?motion=walk&rate=-1",
            422,
        ),
        ("stream without a motion", "/api/stream", 400),
        ("motion without a name", "/api/motion", 400),
        ("unknown motion's frames", "/api/motion?name=fly", 404),
        (
            "motion with an unknown key",
            "/api/motion?name=walk&x=1",
            400,
        ),
        ("unknown asset", "/assets/secret", 404),
    ] {
        let r = c.get(path).unwrap_or_else(|e| panic!("{what}: {e}"));
        let text = String::from_utf8_lossy(&r.body);
        assert_eq!(r.status, status, "{what}: {text}");
        assert!(
            r.json().is_some_and(|v| v["error"].is_string()),
            "{what}: {text}"
        );
    }
    // Still answering.
    assert_eq!(c.get("/api/character").expect("after").status, 200);
}

#[test]
fn stream_sends_consecutive_frames_with_their_windows() {
    let (model, server) = common::start();
    let s = stream_frames(
        server.addr(),
        "/api/stream?motion=walk&start=35&rate=0&frames=10",
        100,
        TIMEOUT,
    )
    .expect("stream");
    let expected: Vec<u32> = (35..40).chain(0..5).collect();
    assert_eq!(s.frames, expected);
    assert_eq!(s.message_bytes, 4 + 66 * 12);
    let first = direct(
        &model,
        &PoseInput::Motion {
            motion: 0,
            frame: 35,
        },
    );
    let (i, d) = max_diff(&s.first, &first);
    assert_eq!(d, 0.0, "streamed frame 35 differs at {i} by {d}");

    // Without looping the stream ends at the last frame.
    let s = stream_frames(
        server.addr(),
        "/api/stream?motion=still&rate=0&loop=false",
        100,
        TIMEOUT,
    )
    .expect("stream");
    assert_eq!(s.frames, vec![0, 1, 2, 3, 4]);

    // At 50 fps, 10 frames take at least 9 periods.
    let t = Instant::now();
    let s = stream_frames(
        server.addr(),
        "/api/stream?motion=walk&rate=50&frames=10",
        100,
        TIMEOUT,
    )
    .expect("throttled stream");
    let secs = t.elapsed().as_secs_f64();
    assert_eq!(s.frames.len(), 10);
    assert!(secs >= 0.17, "10 frames at 50 fps in {secs:.3} s");
}

/// Regression (`shutdown_ends_an_endless_stream` failed about one run in ten with "Connection
/// reset without closing handshake"): the graceful shutdown did not wait for upgraded
/// WebSockets, so the runtime could drop a stream before it sent its close frame. Several
/// streams, shut down several times, each end with a close frame.
#[test]
fn regression_a_shutdown_sends_every_stream_its_close_frame() {
    for round in 0..6 {
        let (_model, server) = common::start();
        let addr = server.addr();
        let readers: Vec<_> = (0..3)
            .map(|_| {
                std::thread::spawn(move || {
                    stream_frames(addr, "/api/stream?motion=walk", usize::MAX, TIMEOUT)
                })
            })
            .collect();
        std::thread::sleep(Duration::from_millis(150));
        server.shutdown().expect("shutdown");
        for r in readers {
            let stats = r.join().expect("reader thread");
            assert!(stats.is_ok(), "round {round}: {:?}", stats.err());
        }
    }
}

#[test]
fn shutdown_ends_an_endless_stream() {
    let (_model, server) = common::start();
    let addr = server.addr();
    let reader = std::thread::spawn(move || {
        stream_frames(addr, "/api/stream?motion=walk", usize::MAX, TIMEOUT)
    });
    std::thread::sleep(Duration::from_millis(300));
    let t = Instant::now();
    server.shutdown().expect("shutdown");
    let stats = reader.join().expect("reader thread").expect("stream");
    assert!(!stats.frames.is_empty(), "no frame before the shutdown");
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "shutdown took {:?}",
        t.elapsed()
    );
    assert!(
        HttpClient::new(addr, Duration::from_secs(1))
            .get("/api/character")
            .is_err(),
        "still answering after shutdown"
    );
}

#[test]
fn default_address_is_loopback() {
    let o = ddc_serve::ServeOptions::default();
    assert!(ddc_serve::server::is_loopback(&o.addr), "{}", o.addr);
    assert!(!ddc_serve::server::is_loopback(
        &"0.0.0.0:8000".parse().expect("address")
    ));
}

/// 2,000 requests over 8 connections, a third of them malformed: no 5xx, every good request
/// answered 200, every malformed one 4xx, and the server still answers afterwards.
#[test]
fn load_test_2000_requests_over_8_connections() {
    const CONNECTIONS: usize = 8;
    const REQUESTS: usize = 2000;
    let (_model, server) = common::start();
    let addr = server.addr();
    let good = serde_json::json!({ "dofs": ddc_runtime::synth::walk(3)[2] }).to_string();
    let big = format!("{{\"dofs\": [{}0]}}", "0,".repeat(600_000));
    let bad: Vec<Vec<u8>> = vec![
        b"{\"dofs\": [1, 2".to_vec(),
        br#"{"dofs": [0, 0]}"#.to_vec(),
        br#"{"dofs": [NaN,0,0,0,0,0,0,0,0,0,0]}"#.to_vec(),
        br#"{"motion": "fly", "frame": 0}"#.to_vec(),
        br#"{"motion": "walk", "frame": 1000}"#.to_vec(),
        big.into_bytes(),
    ];
    let t0 = Instant::now();
    let results: Vec<(usize, usize, Vec<String>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..CONNECTIONS)
            .map(|k| {
                let (good, bad) = (&good, &bad);
                s.spawn(move || {
                    let mut c = HttpClient::new(addr, TIMEOUT);
                    let (mut ok, mut rejected, mut wrong) = (0, 0, Vec::new());
                    for i in (k..REQUESTS).step_by(CONNECTIONS) {
                        let malformed = i % 3 == 2;
                        let body: &[u8] = if malformed {
                            &bad[(i / 3) % bad.len()]
                        } else {
                            good.as_bytes()
                        };
                        let motion = br#"{"motion": "walk", "frame": 7}"#;
                        let body = if !malformed && i % 2 == 0 {
                            motion
                        } else {
                            body
                        };
                        match c.post_json("/api/pose", body) {
                            Ok(r) if malformed && (400..500).contains(&r.status) => rejected += 1,
                            Ok(r) if !malformed && r.status == 200 => ok += 1,
                            Ok(r) => wrong.push(format!("request {i}: status {}", r.status)),
                            Err(e) => wrong.push(format!("request {i}: {e}")),
                        }
                    }
                    (ok, rejected, wrong)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("client thread"))
            .collect()
    });
    let secs = t0.elapsed().as_secs_f64();
    let ok: usize = results.iter().map(|r| r.0).sum();
    let rejected: usize = results.iter().map(|r| r.1).sum();
    let wrong: Vec<&String> = results.iter().flat_map(|r| &r.2).collect();
    println!("{REQUESTS} requests in {secs:.2} s: {ok} answered, {rejected} rejected");
    assert!(
        wrong.is_empty(),
        "{} unexpected: {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(10)]
    );
    assert_eq!(rejected, REQUESTS / 3, "malformed requests rejected");
    assert_eq!(ok + rejected, REQUESTS);
    let mut c = HttpClient::new(addr, TIMEOUT);
    assert_eq!(c.get("/api/character").expect("after the load").status, 200);
}

/// `ddc serve --bundle`: a bundle's character is served without motions, and a pose through
/// the server equals the bundle's own runtime.
#[test]
fn a_bundle_is_served_without_motions_and_poses_as_its_runtime() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tiny.ddcb");
    let bundle = ddc_runtime::synth::bundle(ddc_runtime::synth::SynthSpec::tiny(), 3).unwrap();
    bundle.write(&path).unwrap();
    let model = std::sync::Arc::new(ddc_serve::Model::from_bundle(&path).unwrap());
    assert!(model.motions().is_empty());
    let options = ddc_serve::ServeOptions {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..ddc_serve::ServeOptions::default()
    };
    let server = ddc_serve::spawn(std::sync::Arc::clone(&model), options).unwrap();
    let mut c = HttpClient::new(server.addr(), TIMEOUT);
    let info = c.get("/api/character").unwrap().json().unwrap();
    assert_eq!(info["vertices"], bundle.character.vertex_count());
    assert_eq!(info["motions"].as_array().map(Vec::len), Some(0));
    let dofs: Vec<f32> = ddc_runtime::synth::walk(5)[4].clone();
    let body = serde_json::json!({ "dofs": dofs }).to_string();
    let r = c
        .post_json_for_binary("/api/pose", body.as_bytes())
        .unwrap();
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let mut rt = bundle.runtime().unwrap();
    let window = vec![dofs; bundle.options.frames_before + 1];
    let want: Vec<f32> = rt
        .frame(&window, window.len() - 1)
        .unwrap()
        .iter()
        .flat_map(|v| v.to_array())
        .collect();
    let (i, d) = max_diff(&f32s_le(&r.body), &want);
    assert_eq!(
        d, 0.0,
        "served pose differs from the bundle's runtime at {i} by {d}"
    );
}
