//! The AMX path of [`PlainSagcn::run_batch`] at [`super::Precision::Bf16Amx`]: the residual
//! blocks' 16 → 16 layers on tiles (see [`super::amx`]), the other layers on the vector units.

use std::sync::Arc;

use super::amx::kernels::{self, NextTiles};
use super::amx::{self, TileGraph};
use super::layer::{dense_block, Layer};
use super::PlainSagcn;
use crate::{Isa, IsaLevel};

/// The blocks' shared tile graph and the two pair-layout product buffers
/// (`amx::pair_buffer_len`) of [`PlainSagcn::run_batch`] on AMX.
pub(super) struct AmxState {
    /// An [`Isa`] at [`IsaLevel::Amx`]: the proof the tile kernels need.
    isa: Isa,
    pub(super) tiles: TileGraph,
    hv: Vec<u16>,
    hv2: Vec<u16>,
}

impl AmxState {
    /// The tile path for the residual blocks' `layers` when `isa` runs AMX, every layer has
    /// pair-layout kernels over one shared graph, the hidden width is 16 and the node order is
    /// local enough ([`amx::MAX_WINDOWS`]); buffers for batches of `capacity`.
    pub(super) fn new<'a>(
        isa: Isa,
        mut layers: impl Iterator<Item = &'a Layer>,
        hidden: usize,
        capacity: usize,
    ) -> Option<Self> {
        if !isa.has(IsaLevel::Amx) {
            return None;
        }
        let first = layers.next()?;
        let topology = &first.topology;
        let shared = first.tiles.is_some()
            && layers.all(|l| l.tiles.is_some() && Arc::ptr_eq(&l.topology, topology));
        if hidden != 16 || !shared {
            return None;
        }
        let tiles = TileGraph::new(topology.graph()?);
        if tiles.mean_windows() > amx::MAX_WINDOWS {
            return None;
        }
        let len = amx::pair_buffer_len(tiles.pairs(), capacity);
        Some(Self {
            isa,
            tiles,
            hv: vec![0; len],
            hv2: vec![0; len],
        })
    }

    /// Grows the product buffers for batches of `capacity`.
    pub(super) fn reserve(&mut self, capacity: usize) {
        let len = amx::pair_buffer_len(self.tiles.pairs(), capacity);
        self.hv.resize(len, 0);
        self.hv2.resize(len, 0);
    }
}

impl PlainSagcn {
    /// [`Self::run_batch`] with the 16 → 16 sparse layers on AMX tiles: the input, dense and
    /// output layers on the vector units, each block's neighbour sums fused with the next
    /// layer's product in pair layout.
    pub(super) fn run_tiles(&mut self, input: &[f32], batch: usize) {
        let (n, b, isa) = (self.nodes, batch, self.isa);
        let nb = n * b;
        let a = self.amx.as_mut().expect("tile path");
        let s = &mut self.stream[..nb * self.hidden];
        let t = &mut self.t[..nb * self.hidden];
        let out = &mut self.out[..nb * self.output];
        let h = &mut self.h[..];
        let (tiles, tile_isa) = (&a.tiles, a.isa);
        let (pairs, half) = (tiles.pairs(), n.div_ceil(2));
        let full = amx::pair_buffer_len(pairs, b);
        // Windows may read pairs past the last node: keep them zero (a stale NaN times a zero
        // weight would still be NaN).
        for g in (0..b).step_by(4) {
            let pad = amx::pair_at(pairs, half, g)..amx::pair_at(pairs, pairs, g);
            a.hv[pad.clone()].fill(0);
            a.hv2[pad].fill(0);
        }
        let (hv, hv2) = (&mut a.hv[..full], &mut a.hv2[..full]);
        self.first
            .run(isa, b, input, h, false, s, false, true, None);
        let after_dense = self.after.first().map_or(&self.last, |[c1, _]| c1);
        let after_before = self.dense.as_ref().unwrap_or(after_dense);
        let mut ready = false;
        for (stage, list, then) in [
            (0, &self.before, after_before),
            (1, &self.after, &self.last),
        ] {
            for (i, [c1, c2]) in list.iter().enumerate() {
                let (k1, k2) = (c1.tiles.as_deref(), c2.tiles.as_deref());
                let (k1, k2) = (k1.expect("tile kernels"), k2.expect("tile kernels"));
                if !ready {
                    kernels::product(tile_isa, tiles, b, s, k1, c1.pre.as_ref(), hv);
                }
                let next = NextTiles {
                    kernels: k2,
                    pre: c2.pre.as_ref(),
                    hv: &mut *hv2,
                };
                kernels::mix(
                    tile_isa,
                    tiles,
                    b,
                    &c1.bias,
                    hv,
                    t,
                    false,
                    false,
                    Some(next),
                );
                let then = list.get(i + 1).map_or(then, |[n1, _]| n1);
                let next = then.tiles.as_deref().map(|k| NextTiles {
                    kernels: k,
                    pre: then.pre.as_ref(),
                    hv: &mut *hv,
                });
                ready = next.is_some();
                kernels::mix(tile_isa, tiles, b, &c2.bias, hv2, s, true, true, next);
            }
            if stage == 0
                && dense_block(self.dense.as_ref(), self.dense_skip, isa, b, s, h, false, t)
            {
                ready = false;
            }
        }
        self.last.run(isa, b, s, h, false, out, false, true, None);
    }
}
