//! The inference loops per instruction set: the bodies of [`super::simd`] compiled for the
//! baseline target, AVX2 + FMA and AVX-512, the register-blocked kernels of `super::avx2` and
//! `super::avx512`,
//! picked by the [`Isa`] the network runs with, with constant feature counts for the 16-wide
//! layers that dominate the networks (so that each row is one or two vector registers).

use crate::{Isa, IsaLevel, SagcGraph, SagcTopology};

use super::simd::{self, Bf16, Elem, PreAct};
#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512};

/// A stored weight type every kernel handles.
#[cfg(target_arch = "x86_64")]
pub(crate) trait Weight: Elem + avx2::Load8 + avx512::Load16 {}
/// A stored weight type every kernel handles.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) trait Weight: Elem {}
impl Weight for f32 {}
impl Weight for Bf16 {}

/// Picks the const-generic instance for the common feature counts (the hidden width 16 and
/// the output widths).
macro_rules! specialised {
    ($fi:expr, $fo:expr, $f:ident [$($g:ty),*] ($($arg:expr),*)) => {
        match ($fi, $fo) {
            (16, 16) => $f::<16, 16, $($g),*>($($arg),*),
            // The input layers: DeltaNet's 3(F+1) and EGNet's 6(F+1) at F = 2 (a constant
            // width keeps each row's copy and pre-activation inline, not a memcpy call).
            (9, 16) => $f::<9, 16, $($g),*>($($arg),*),
            (18, 16) => $f::<18, 16, $($g),*>($($arg),*),
            (_, 16) => $f::<0, 16, $($g),*>($($arg),*),
            // The output layers: 6 (EGNet's A, T) and 3 (DeltaNet's D).
            (16, 6) => $f::<16, 6, $($g),*>($($arg),*),
            (16, 3) => $f::<16, 3, $($g),*>($($arg),*),
            (16, _) => $f::<16, 0, $($g),*>($($arg),*),
            _ => $f::<0, 0, $($g),*>($($arg),*),
        }
    };
}

macro_rules! product_variant {
    ($name:ident, $($feat:literal)?) => {
        $(#[target_feature(enable = $feat)])?
        #[allow(clippy::too_many_arguments)]
        fn $name<const FI: usize, const FO: usize, W: Elem>(
            first: usize,
            fin: usize,
            fout: usize,
            batch: usize,
            x: &[f32],
            w: &[W],
            pre: Option<&PreAct>,
            h: &mut [f32],
        ) {
            simd::product::<FI, FO, W>(first, fin, fout, batch, x, w, pre, h)
        }
    };
}

macro_rules! mix_variant {
    ($name:ident, $($feat:literal)?) => {
        $(#[target_feature(enable = $feat)])?
        #[allow(clippy::too_many_arguments)]
        fn $name<const FI: usize, const FO: usize>(
            first: usize,
            fout: usize,
            batch: usize,
            graph: &SagcGraph,
            bias: &[f32],
            h: &[f32],
            y: &mut [f32],
            add: bool,
        ) {
            simd::mix::<FO>(first, fout, batch, graph, bias, h, y, add)
        }
    };
}

product_variant!(product_base,);
mix_variant!(mix_base,);
#[cfg(target_arch = "x86_64")]
product_variant!(product_avx2, "avx2,fma");
#[cfg(target_arch = "x86_64")]
mix_variant!(mix_avx2, "avx2,fma");
#[cfg(target_arch = "x86_64")]
product_variant!(product_avx512, "avx512f,avx512vl,avx512bw,avx2,fma");
#[cfg(target_arch = "x86_64")]
mix_variant!(mix_avx512, "avx512f,avx512vl,avx512bw,avx2,fma");

/// [`simd::product`] with the instruction set `isa`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn product<W: Weight>(
    isa: Isa,
    first: usize,
    fin: usize,
    fout: usize,
    batch: usize,
    x: &[f32],
    w: &[W],
    pre: Option<&PreAct>,
    h: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    match isa.level() {
        IsaLevel::Portable => {}
        // SAFETY: an `Isa` at this level exists only where AVX2 and FMA were detected
        // (`crate::isa`), every feature the target-feature function is compiled with.
        // SAFETY: an `Isa` at this level exists only where AVX2 and FMA were detected
        // (`crate::isa`), every feature `avx2::product16` is compiled with.
        IsaLevel::Avx2 if fin == 16 && fout == 16 => unsafe {
            return avx2::product16(first, batch, x, w, pre, h);
        },
        // SAFETY: as in the arm above, for the target-feature function.
        IsaLevel::Avx2 => unsafe {
            return specialised!(
                fin,
                fout,
                product_avx2[W](first, fin, fout, batch, x, w, pre, h)
            );
        },
        // SAFETY: an `Isa` at this level exists only where AVX-512 F/VL/BW, AVX2 and FMA were
        // detected, every feature `avx512::product16` is compiled with.
        IsaLevel::Avx512 | IsaLevel::Amx if fin == 16 && fout == 16 => unsafe {
            return avx512::product16(first, batch, x, w, pre, h);
        },
        // SAFETY: as in the arm above, for the target-feature function.
        IsaLevel::Avx512 | IsaLevel::Amx => unsafe {
            return specialised!(
                fin,
                fout,
                product_avx512[W](first, fin, fout, batch, x, w, pre, h)
            );
        },
    }
    let _ = isa;
    specialised!(
        fin,
        fout,
        product_base[W](first, fin, fout, batch, x, w, pre, h)
    )
}

/// [`simd::mix`] with the instruction set `isa` (`topology` sparse).
#[allow(clippy::too_many_arguments)]
pub(crate) fn mix(
    isa: Isa,
    first: usize,
    fout: usize,
    batch: usize,
    topology: &SagcTopology,
    bias: &[f32],
    h: &[f32],
    y: &mut [f32],
    add: bool,
) {
    let Some(graph) = topology.graph() else {
        return;
    };
    #[cfg(target_arch = "x86_64")]
    match isa.level() {
        IsaLevel::Portable => {}
        // SAFETY: as in `product`; `graph` is the validated graph of a `SagcTopology`, which
        // `avx2::mix16` requires.
        IsaLevel::Avx2 if fout == 16 => unsafe {
            return avx2::mix16::<f32>(first, batch, topology, bias, h, y, add, true, None);
        },
        // SAFETY: as in `product`.
        IsaLevel::Avx2 => unsafe {
            return specialised!(16, fout, mix_avx2 [] (first, fout, batch, graph, bias, h, y, add));
        },
        // SAFETY: as in `product`; `graph` is the validated graph of a `SagcTopology`, which
        // `avx512::mix16` requires.
        IsaLevel::Avx512 | IsaLevel::Amx if fout == 16 => unsafe {
            return avx512::mix16::<f32>(first, batch, topology, bias, h, y, add, true, None);
        },
        // SAFETY: as in `product`.
        IsaLevel::Avx512 | IsaLevel::Amx => unsafe {
            return specialised!(16, fout, mix_avx512 [] (first, fout, batch, graph, bias, h, y, add));
        },
    }
    let _ = isa;
    specialised!(16, fout, mix_base [] (first, fout, batch, graph, bias, h, y, add))
}

/// Whether [`mix_product16`] runs on this instruction set (AVX2 and above).
pub(crate) fn fused(isa: Isa) -> bool {
    cfg!(target_arch = "x86_64") && isa.has(IsaLevel::Avx2)
}

/// The 16-wide neighbour sum fused with the next 16 → 16 layer's pre-activation and product
/// (see `avx2::mix16`, `avx512::mix16`); does nothing unless [`fused`] holds (callers check it
/// first).
#[allow(clippy::too_many_arguments)]
pub(crate) fn mix_product16<W: Weight>(
    isa: Isa,
    first: usize,
    batch: usize,
    topology: &SagcTopology,
    bias: &[f32],
    h: &[f32],
    y: &mut [f32],
    add: bool,
    store: bool,
    w: &[W],
    pre: Option<&PreAct>,
    hn: &mut [f32],
) {
    if !fused(isa) {
        debug_assert!(false, "no fused kernel for {isa}");
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if isa.has(IsaLevel::Avx512) {
        let next = avx512::Next { w, pre, h: hn };
        // SAFETY: an `Isa` at AVX-512 or above exists only where AVX-512 F/VL/BW, AVX2 and FMA
        // were detected; the graph is a validated `SagcTopology`'s.
        unsafe { avx512::mix16(first, batch, topology, bias, h, y, add, store, Some(next)) }
    } else {
        let next = avx2::Next { w, pre, h: hn };
        // SAFETY: `fused` holds only for an `Isa` at AVX2 or above, which exists only where
        // AVX2 and FMA were detected; the graph is a validated `SagcTopology`'s.
        unsafe { avx2::mix16(first, batch, topology, bias, h, y, add, store, Some(next)) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (first, batch, topology, bias, h, y, add, store, w, pre, hn);
}
