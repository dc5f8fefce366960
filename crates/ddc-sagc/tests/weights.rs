//! The plain weight file: round trips, atomic writes (also from several threads at once), and a
//! typed error naming the file and tensor for every way a file can be wrong.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{weights, Shape};
use ddc_sagc::{SagcnWeights, WeightsError};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

const SHAPE: Shape = Shape {
    nodes: 12,
    rings: 3,
    input: 9,
    hidden: 16,
    output: 3,
    before: 1,
    after: 2,
    dense: true,
    batch_norm: true,
};

#[test]
fn weights_round_trip_through_a_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (i, shape) in [
        SHAPE,
        Shape {
            dense: false,
            batch_norm: false,
            ..SHAPE
        },
    ]
    .into_iter()
    .enumerate()
    {
        let mut w = weights(shape, i as u64);
        w.elu_alpha = 0.7;
        w.dense_skip = false;
        let path = dir.path().join(format!("net{i}.safetensors"));
        w.save(&path).expect("save");
        let back = SagcnWeights::load(&path).expect("load");
        assert_eq!(back, w, "round trip of {shape:?}");
        assert_eq!(back.batch_norm(), shape.batch_norm);
        assert_eq!(back.blocks(), 3);
        // Saving again replaces the file.
        w.rings = 2;
        w.save(&path).expect("save again");
        assert_eq!(SagcnWeights::load(&path).expect("load").rings, 2);
    }
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "temporary files left behind: {names:?}");
}

#[test]
fn concurrent_saves_to_one_path_leave_one_whole_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("egnet.safetensors");
    let nets: Vec<SagcnWeights> = (0..4).map(|i| weights(SHAPE, 10 + i)).collect();
    std::thread::scope(|s| {
        for w in &nets {
            let path = &path;
            s.spawn(move || {
                for _ in 0..5 {
                    w.save(path).expect("concurrent save");
                }
            });
        }
    });
    let back = SagcnWeights::load(&path).expect("load");
    assert!(
        nets.contains(&back),
        "the file is none of the written networks"
    );
    let count = std::fs::read_dir(dir.path()).expect("dir").count();
    assert_eq!(count, 1, "temporary files left behind");
}

/// The file's tensors and metadata, to be edited and written back.
struct Parts {
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    meta: HashMap<String, String>,
}

fn parts(w: &SagcnWeights) -> Parts {
    let bytes = w.to_bytes().expect("bytes");
    let st = SafeTensors::deserialize(&bytes).expect("safetensors");
    let (_, header) = SafeTensors::read_metadata(&bytes).expect("header");
    let meta = header.metadata().clone().expect("metadata");
    let tensors = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    Parts { tensors, meta }
}

fn write(p: &Parts, path: &Path) {
    let views: Vec<(String, TensorView<'_>)> = p
        .tensors
        .iter()
        .map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).expect("view")))
        .collect();
    let bytes = safetensors::tensor::serialize(views, Some(p.meta.clone())).expect("serialize");
    std::fs::write(path, bytes).expect("write");
}

#[test]
fn bad_files_are_typed_errors_naming_file_and_tensor() {
    let dir = tempfile::tempdir().expect("tempdir");
    let w = weights(SHAPE, 20);
    let path = dir.path().join("bad.safetensors");
    let named = |e: &WeightsError| e.to_string().contains("bad.safetensors");

    let missing = SagcnWeights::load(&dir.path().join("absent.safetensors"));
    assert!(
        matches!(missing, Err(WeightsError::Io { .. })),
        "{missing:?}"
    );

    std::fs::write(&path, b"not a safetensors file").expect("write");
    let e = SagcnWeights::load(&path).expect_err("garbage");
    assert!(matches!(e, WeightsError::Format { .. }) && named(&e), "{e}");

    let mut p = parts(&w);
    p.tensors.retain(|t| t.0 != "after.1.conv2.kernels");
    write(&p, &path);
    let e = SagcnWeights::load(&path).expect_err("missing tensor");
    assert!(
        matches!(&e, WeightsError::MissingTensor { tensor, .. } if tensor == "after.1.conv2.kernels")
            && named(&e),
        "{e}"
    );

    let mut p = parts(&w);
    let t = p
        .tensors
        .iter_mut()
        .find(|t| t.0 == "dense.bn.gamma")
        .expect("gamma");
    t.2 = vec![8, 2];
    write(&p, &path);
    let e = SagcnWeights::load(&path).expect_err("wrong shape");
    assert!(
        matches!(&e, WeightsError::Shape { tensor, expected, got, .. }
            if tensor == "dense.bn.gamma" && expected == &[16] && got == &[8, 2]),
        "{e}"
    );

    let mut p = parts(&w);
    let t = p
        .tensors
        .iter_mut()
        .find(|t| t.0 == "input.bias")
        .expect("bias");
    t.1 = Dtype::I32;
    write(&p, &path);
    let e = SagcnWeights::load(&path).expect_err("wrong dtype");
    assert!(
        matches!(&e, WeightsError::Dtype { tensor, .. } if tensor == "input.bias") && named(&e),
        "{e}"
    );

    // The metadata says 13 nodes: every tensor has the wrong shape, the first read names it.
    let mut p = parts(&w);
    p.meta.insert("nodes".into(), "13".into());
    write(&p, &path);
    let e = SagcnWeights::load(&path).expect_err("node count");
    assert!(
        matches!(&e, WeightsError::Shape { tensor, .. } if tensor == "input.kernels"),
        "{e}"
    );

    for (key, value) in [
        ("hidden", Some("sixteen")),
        ("format", Some("something-else")),
        ("dense_skip", None),
    ] {
        let mut p = parts(&w);
        match value {
            Some(v) => p.meta.insert(key.into(), v.into()),
            None => p.meta.remove(key),
        };
        write(&p, &path);
        let e = SagcnWeights::load(&path).expect_err("metadata");
        assert!(
            matches!(&e, WeightsError::Metadata { key: k, .. } if k == key) && named(&e),
            "{key}: {e}"
        );
    }

    // One block fewer in the metadata than in the file.
    let mut p = parts(&w);
    p.meta.insert("blocks_after".into(), "1".into());
    write(&p, &path);
    let e = SagcnWeights::load(&path).expect_err("extra tensors");
    assert!(
        matches!(&e, WeightsError::UnexpectedTensor { tensor, .. } if tensor.starts_with("after.1.")),
        "{e}"
    );
}

#[test]
fn inconsistent_weights_are_not_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("net.safetensors");
    let mut w = weights(SHAPE, 30);
    w.before[0].conv2.kernels.pop();
    let e = w.save(&path).expect_err("short kernels");
    assert!(
        matches!(&e, WeightsError::Inconsistent { tensor, .. } if tensor == "before.0.conv2.kernels"),
        "{e}"
    );
    let mut w = weights(SHAPE, 30);
    w.after[1].bn2 = None;
    let e = w.save(&path).expect_err("mixed batch norm");
    assert!(matches!(e, WeightsError::Inconsistent { .. }), "{e}");
    let mut w = weights(SHAPE, 30);
    w.output_layer.fin = 8;
    assert!(w.validate().is_err(), "layers that do not chain");
    assert!(!path.exists(), "nothing may be written");
}

/// The safetensors library writes its metadata from a `HashMap`: before the fix, equal weights
/// gave different bytes from one save to the next (so checkpoint seals and file hashes of
/// identical runs differed).
#[test]
fn regression_weights_file_bytes_do_not_depend_on_hash_order() {
    let w = weights(SHAPE, 3);
    let first = w.to_bytes().expect("bytes");
    for i in 1..32 {
        let again = w.to_bytes().expect("bytes");
        let at = first.iter().zip(&again).position(|(a, b)| a != b);
        assert!(
            first.len() == again.len() && at.is_none(),
            "save {i}: {} vs {} bytes, first difference at byte {at:?}",
            first.len(),
            again.len()
        );
    }
    let n = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
    assert_eq!(n % 8, 0, "header length {n} is not a multiple of 8");
    let header = std::str::from_utf8(&first[8..8 + n]).expect("utf-8 header");
    assert!(
        header.starts_with("{\"__metadata__\":{\"batch_norm\":"),
        "metadata not first or keys not sorted: {}",
        &header[..header.len().min(80)]
    );
    let back = SagcnWeights::from_bytes(&first, Path::new("mem")).expect("parse");
    assert!(
        back == w,
        "the spliced file does not read back as the network written"
    );
}
