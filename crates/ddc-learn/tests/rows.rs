//! `rows::select` / `rows::select_add` equal burn's `select` / `select_assign(Add)` along
//! every dimension, in value and in gradient (repeated indices included).

use burn::tensor::{Device, Distribution, IndexingUpdateOp, Int, Tensor, TensorData};
use ddc_learn::rows;
use ddc_testkit::{assert_slices_close, Tol};

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32")
}

fn idx(v: &[i64], device: &Device) -> Tensor<1, Int> {
    Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), device)
}

/// Value and input gradient of `f(x) · w` summed, for a random `x` of `dims`.
fn value_and_grad<const D: usize>(
    x: &Tensor<D>,
    w: &Tensor<D>,
    f: impl Fn(Tensor<D>) -> Tensor<D>,
) -> (Vec<f32>, Vec<f32>) {
    let x = x.clone().require_grad();
    let y = f(x.clone());
    let g = (y.clone() * w.clone()).sum().backward();
    (values(y), values(x.grad(&g).expect("gradient")))
}

fn check<const D: usize>(dims: [usize; D], dim: usize, picks: &[i64]) {
    let device = Device::flex().autodiff();
    let x = Tensor::<D>::random(dims, Distribution::Normal(0.0, 1.0), &device);
    let mut out = dims;
    out[dim] = picks.len();
    let w = Tensor::<D>::random(out, Distribution::Normal(0.0, 1.0), &device);
    let i = idx(picks, &device);
    let what = format!("select {dims:?} dim {dim}");
    let (want, want_g) = value_and_grad(&x, &w, |x| x.select(dim, i.clone()));
    let (got, got_g) = value_and_grad(&x, &w, |x| rows::select(x, dim, i.clone()));
    assert_slices_close(&what, &got, &want, Tol::EXACT);
    assert_slices_close(
        &format!("{what}: gradient"),
        &got_g,
        &want_g,
        Tol::abs(1e-6),
    );

    // select_add onto a base of `dims` from values of `out`, gradients in both.
    let base = Tensor::<D>::random(dims, Distribution::Normal(0.0, 1.0), &device);
    let w2 = Tensor::<D>::random(dims, Distribution::Normal(0.0, 1.0), &device);
    let vals = w.clone();
    let run = |ours: bool| {
        let (b, v) = (base.clone().require_grad(), vals.clone().require_grad());
        let y = if ours {
            rows::select_add(b.clone(), dim, i.clone(), v.clone())
        } else {
            b.clone()
                .select_assign(dim, i.clone(), v.clone(), IndexingUpdateOp::Add)
        };
        let g = (y.clone() * w2.clone()).sum().backward();
        (
            values(y),
            values(b.grad(&g).expect("base gradient")),
            values(v.grad(&g).expect("values gradient")),
        )
    };
    let (want, want_b, want_v) = run(false);
    let (got, got_b, got_v) = run(true);
    let what = format!("select_add {dims:?} dim {dim}");
    assert_slices_close(&what, &got, &want, Tol::abs(1e-6));
    assert_slices_close(
        &format!("{what}: base gradient"),
        &got_b,
        &want_b,
        Tol::abs(1e-6),
    );
    assert_slices_close(
        &format!("{what}: values gradient"),
        &got_v,
        &want_v,
        Tol::abs(1e-6),
    );
}

#[test]
fn rows_select_and_select_add_equal_burns_along_every_dimension() {
    let picks = [2, 0, 2, 1, 3, 3, 0];
    check([4, 5, 3], 0, &picks);
    check([3, 4, 5], 1, &picks);
    check([3, 5, 4], 2, &picks);
    check([2, 4, 3, 3], 1, &picks);
    check([4, 3], 0, &picks);
    check([1, 4, 6], 1, &picks);
}
