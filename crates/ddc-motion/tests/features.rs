//! M_eg / M_delta layouts, the rest pose, `_into` against allocating versions, streaming,
//! and the standardisation statistics.

mod common;

use common::{character, walk, D};
use ddc_motion::{
    delta_features, eg_features, geometry_features_into, FeatureConfig, FeatureStats,
    FeatureWorkspace, MotionError, MotionInputs, NodeTranslation, NormaliseConfig,
    StatsAccumulator, Window,
};
use ddc_testkit::max_abs_diff;

#[test]
fn rest_pose_gives_template_and_graph_repeated() {
    let c = character();
    let w = Window::from_frames(&[vec![0.0; D]], 0, 2, D).unwrap();
    let cfg = FeatureConfig::default();
    let delta = delta_features(&c, &w, &cfg).unwrap();
    assert_eq!(delta.len(), c.vertex_count() * 9, "M_delta is [N, 3(F+1)]");
    let want: Vec<f32> = c
        .mesh
        .positions
        .iter()
        .flat_map(|p| [p.to_array(); 3].concat())
        .collect();
    let (d, i) = max_abs_diff(&delta, &want);
    println!("rest pose: M_delta vs template repeated: {d:e} (at {i})");
    assert!(d < 1e-5, "M_delta differs from the template by {d} at {i}");

    let eg = eg_features(&c, &w, &cfg).unwrap();
    assert_eq!(eg.len(), c.graph.node_count() * 18, "M_eg is [K, 6(F+1)]");
    let want: Vec<f32> = c
        .graph
        .positions
        .iter()
        .flat_map(|p| {
            (0..3)
                .flat_map(|_| [[0.0; 3], p.to_array()].concat())
                .collect::<Vec<_>>()
        })
        .collect();
    let (d, i) = max_abs_diff(&eg, &want);
    println!("rest pose: M_eg vs (zero rotation, node position) repeated: {d:e} (at {i})");
    assert!(d < 1e-5, "M_eg differs by {d} at {i}");
    let skin_t = FeatureConfig {
        node_translation: NodeTranslation::SkinTranslation,
        ..cfg
    };
    let (d, i) = max_abs_diff(&eg_features(&c, &w, &skin_t).unwrap(), &vec![0.0; eg.len()]);
    assert!(d < 1e-5, "rest pose t_sk should be zero, got {d} at {i}");
}

#[test]
fn layout_is_frame_major_inside_each_row() {
    let c = character();
    let frames = walk(6, true);
    let m = MotionInputs::new(&c, 2, FeatureConfig::default(), NormaliseConfig::default()).unwrap();
    let (eg, delta) = m.geometry(&c, &frames, 4).unwrap();
    // Column block f of the window equals the F = 0 features of that normalised row alone.
    let mut ws = m.workspace(&c);
    ws.raw.fill(&frames, 4).unwrap();
    let geo = m
        .normaliser()
        .normalise(&ws.raw, ddc_motion::Target::Geometry)
        .unwrap();
    let (k, n) = (c.graph.node_count(), c.vertex_count());
    for f in 0..3 {
        let single = Window::from_frames(&[geo.frame(f).unwrap().to_vec()], 0, 0, D).unwrap();
        let eg1 = eg_features(&c, &single, m.feature_config()).unwrap();
        let d1 = delta_features(&c, &single, m.feature_config()).unwrap();
        for node in 0..k {
            for j in 0..6 {
                let (a, b) = (eg[node * 18 + f * 6 + j], eg1[node * 6 + j]);
                assert!(
                    (a - b).abs() < 1e-6,
                    "M_eg node {node} frame {f} feature {j}: {a} vs {b}"
                );
            }
        }
        for v in 0..n {
            for j in 0..3 {
                let (a, b) = (delta[v * 9 + f * 3 + j], d1[v * 3 + j]);
                assert!(
                    (a - b).abs() < 1e-6,
                    "M_delta vertex {v} frame {f} coord {j}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn into_variants_equal_allocating_ones() {
    let c = character();
    let frames = walk(7, true);
    let m = MotionInputs::new(&c, 2, FeatureConfig::default(), NormaliseConfig::default()).unwrap();
    let mut ws = m.workspace(&c);
    let mut stream = m.workspace(&c);
    let mut eg = vec![f32::NAN; m.eg_len(&c)];
    let mut delta = vec![f32::NAN; m.delta_len(&c)];
    let (mut seg, mut sdelta) = (eg.clone(), delta.clone());
    let mut worst = 0.0f64;
    // Offline in reverse order (the workspace must carry no state between frames); the
    // streaming path in order.
    for t in (0..frames.len()).rev() {
        let (a, b) = m.geometry(&c, &frames, t).unwrap();
        m.geometry_into(&c, &frames, t, &mut ws, &mut eg, &mut delta)
            .unwrap();
        let (d1, i1) = max_abs_diff(&a, &eg);
        let (d2, i2) = max_abs_diff(&b, &delta);
        assert!(
            d1 == 0.0 && d2 == 0.0,
            "t = {t}: M_eg {d1} at {i1}, M_delta {d2} at {i2}"
        );
        let geo = m
            .normaliser()
            .normalise(&ws.raw, ddc_motion::Target::Geometry)
            .unwrap();
        let (d3, i3) = max_abs_diff(&eg_features(&c, &geo, m.feature_config()).unwrap(), &a);
        let (d4, i4) = max_abs_diff(&delta_features(&c, &geo, m.feature_config()).unwrap(), &b);
        assert!(
            d3 == 0.0 && d4 == 0.0,
            "t = {t}: separate M_eg {d3} at {i3}, M_delta {d4} at {i4}"
        );
        worst = worst.max(d1).max(d2).max(d3).max(d4);
    }
    for (t, f) in frames.iter().enumerate() {
        stream.push(f).unwrap();
        m.geometry_from_workspace_into(&c, &mut stream, &mut seg, &mut sdelta)
            .unwrap();
        let (a, b) = m.geometry(&c, &frames, t).unwrap();
        let (d1, _) = max_abs_diff(&a, &seg);
        let (d2, _) = max_abs_diff(&b, &sdelta);
        assert!(d1 == 0.0 && d2 == 0.0, "streaming t = {t}: {d1}, {d2}");
    }
    println!("_into vs allocating: max difference {worst:e}");
    let mut fc = vec![0.0; m.fc_len()];
    m.fc_into(&frames, 3, &mut ws, &mut fc).unwrap();
    assert_eq!(fc.len(), 3 * (D - 4));
}

#[test]
fn wrong_buffers_are_errors_not_panics() {
    let c = character();
    let w = Window::new(2, D);
    let cfg = FeatureConfig::default();
    let mut ws = FeatureWorkspace::new(&c);
    let mut eg = vec![0.0; 5];
    let mut delta = vec![0.0; ddc_motion::delta_len(&c, 2)];
    let err = geometry_features_into(&c, &w, &cfg, &mut ws, &mut eg, &mut delta).unwrap_err();
    assert!(matches!(err, MotionError::Length { .. }), "{err}");
    let short = Window::new(2, D - 1);
    assert!(
        eg_features(&c, &short, &cfg).is_err(),
        "window of the wrong D"
    );
    ws.vertices.pop();
    let mut eg = vec![0.0; ddc_motion::eg_len(&c, 2)];
    assert!(geometry_features_into(&c, &w, &cfg, &mut ws, &mut eg, &mut delta).is_err());
}

#[test]
fn standardisation_statistics() {
    let c = character();
    let frames = walk(12, true);
    let m = MotionInputs::new(&c, 2, FeatureConfig::default(), NormaliseConfig::default()).unwrap();
    let mut acc = StatsAccumulator::new(18);
    let mut all = Vec::new();
    for t in 0..frames.len() {
        let (eg, _) = m.geometry(&c, &frames, t).unwrap();
        acc.add_rows(&eg).unwrap();
        all.extend(eg);
    }
    let stats = acc.finish(1e-6).unwrap();
    assert_eq!(acc.count() as usize, frames.len() * c.graph.node_count());
    let json = serde_json::to_string(&stats).unwrap();
    let back: FeatureStats = serde_json::from_str(&json).unwrap();
    assert_eq!(back, stats, "serde round trip");
    let mut z = all.clone();
    back.standardise(&mut z).unwrap();
    let mut check = StatsAccumulator::new(18);
    check.add_rows(&z).unwrap();
    let s2 = check.finish(1e-6).unwrap();
    for col in 0..18 {
        assert!(
            s2.mean[col].abs() < 1e-4,
            "column {col}: standardised mean {}",
            s2.mean[col]
        );
        assert!(
            (s2.std[col] - 1.0).abs() < 1e-3,
            "column {col}: standardised std {}",
            s2.std[col]
        );
    }
    back.unstandardise(&mut z).unwrap();
    let (d, i) = max_abs_diff(&z, &all);
    println!("standardise/unstandardise round trip: {d:e} (at {i})");
    assert!(d < 1e-4, "round trip differs by {d} at {i}");
    assert!(
        acc.add_rows(&[0.0; 5]).is_err(),
        "not a multiple of the width"
    );
    assert!(StatsAccumulator::new(3).finish(0.0).is_err(), "empty");
    let bad = FeatureStats {
        mean: vec![0.0],
        std: vec![0.0],
        count: 1,
    };
    assert!(bad.standardise(&mut [1.0]).is_err(), "zero std");
}
