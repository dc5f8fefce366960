//! Mutation fuzzing of the bundle reader (the format readers' fuzzer,
//! `ddc-formats/tests/support/fuzz.rs`: no panic, no allocation over 256 MiB, no execution
//! over 5 s): mutants of two small bundles (the synthetic tube with random networks, one with
//! every optional part), each read and, when it reads, posed for one frame. Every refusal must
//! be a typed error naming the bundle. A long pass:
//!
//! ```text
//! DDC_FUZZ_EXECS=200000 cargo test --release -p ddc-runtime --test bundle_fuzz -- --nocapture
//! ```

#[path = "../../ddc-formats/tests/support/fuzz.rs"]
mod fuzz;

use std::path::Path;

use ddc_runtime::synth::{self, SynthSpec};
use ddc_runtime::Bundle;

/// Executions of the short pass (what `cargo test` runs).
const SHORT: usize = 5_000;

#[test]
fn fuzz_bundle() {
    let small = synth::bundle(
        SynthSpec {
            rings: 4,
            segments: 4,
            nodes: 4,
            shuffle: None,
        },
        5,
    )
    .expect("bundle");
    let mut egnet_only = small.clone();
    egnet_only.deltanet = None;
    egnet_only.character.texture = Some(image::RgbImage::from_pixel(4, 2, image::Rgb([9, 8, 7])));
    egnet_only.character.segmentation = Some(vec![3; egnet_only.character.vertex_count()]);
    let corpus = vec![
        small.to_bytes().expect("bytes"),
        egnet_only.to_bytes().expect("bytes"),
    ];
    println!("corpus: {} and {} bytes", corpus[0].len(), corpus[1].len());
    let origin = Path::new("fuzz.ddcb");
    let target = |bytes: &[u8]| match Bundle::from_bytes(bytes, origin) {
        Ok(b) => {
            // A bundle that reads must pose (or refuse to, typed).
            match b.runtime() {
                Ok(mut rt) => match rt.push(&vec![0.2; b.character.dof_count()]) {
                    Ok(_) => Ok(true),
                    Err(e) => Err(format!("a read bundle does not pose: {e}")),
                },
                Err(e) => Err(format!("a read bundle builds no runtime: {e}")),
            }
        }
        Err(e) => {
            let m = e.to_string();
            if m.contains("fuzz.ddcb") {
                Ok(false)
            } else {
                Err(format!("the error names no file: {m}"))
            }
        }
    };
    fuzz::check("bundle", &corpus, false, SHORT, &target);
}
