//! The model the tests serve: the runtime's synthetic tube character (66 vertices, 11 DOFs)
//! with EGNet and DeltaNet at random initialisation (with the training stages' output gain,
//! so that the deformation stays small), and two motions.

#![allow(dead_code)]

use std::sync::Arc;

use burn::tensor::Device;
use ddc_learn::nets::{Sagcn, SagcnConfig};
use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::{deltanet_adjacency, egnet_adjacency, RuntimeOptions};
use ddc_serve::{Model, MotionClip, ServeOptions, ServerHandle};

/// Frames of the test walk.
pub const WALK_FRAMES: usize = 40;

/// The test model (see the module docs).
pub fn tiny_model() -> Model {
    let character = synth::character(SynthSpec::tiny()).expect("synthetic character");
    let device = Device::flex();
    let gain = |c: SagcnConfig| SagcnConfig {
        output_gain: 1e-3,
        ..c
    };
    let eg_cfg = gain(SagcnConfig::egnet(2));
    let eg = Sagcn::from_adjacency(&eg_cfg, &egnet_adjacency(&character), &device).expect("EGNet");
    let adjacency = deltanet_adjacency(&character).expect("DeltaNet adjacency");
    let delta_cfg = gain(SagcnConfig::deltanet(2));
    let delta = Sagcn::from_adjacency(&delta_cfg, &adjacency, &device).expect("DeltaNet");
    let eg = eg.plain_weights().expect("EGNet weights");
    let delta = delta.plain_weights().expect("DeltaNet weights");
    let motions = vec![
        MotionClip {
            name: "walk".into(),
            split: "train".into(),
            fps: 25.0,
            frames: synth::walk(WALK_FRAMES),
        },
        MotionClip {
            name: "still".into(),
            split: "test".into(),
            fps: 25.0,
            frames: vec![vec![0.0; synth::SYNTH_DOFS]; 5],
        },
    ];
    Model::new(
        character,
        eg,
        Some(delta),
        RuntimeOptions::default(),
        motions,
    )
    .expect("model")
}

/// A server of the test model on an ephemeral loopback port.
pub fn start() -> (Arc<Model>, ServerHandle) {
    let model = Arc::new(tiny_model());
    let options = ServeOptions {
        addr: "127.0.0.1:0".parse().expect("address"),
        ..ServeOptions::default()
    };
    let server = ddc_serve::spawn(Arc::clone(&model), options).expect("server");
    (model, server)
}
