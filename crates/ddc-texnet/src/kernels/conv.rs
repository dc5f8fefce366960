//! The two convolutions of TexNet, 4×4 kernels, stride 2, padding 1, as indirect matrix
//! products ([`super::gemm`]) over zero-padded planes.
//!
//! * **Down** `[C_in, 2H, 2H] → [C_out, H, H]`, weight `[C_out, C_in, 4, 4]` (burn's `Conv2d`):
//!   the input is split into its four polyphase components `x[c, 2y+py, 2x+px]`, each a padded
//!   `(H+2)²` plane. Tap (ky, kx) of output (y, x) reads input row 2y + ky − 1 = 2(y + a) + py,
//!   i.e. row y + a of component py (ky = 0, 1, 2, 3 → (py, a) = (1, −1), (0, 0), (1, 0),
//!   (0, 1)), so 16 consecutive outputs of a row read 16 consecutive floats of one plane.
//! * **Up** (transposed) `[C_in, H, H] → [C_out, 2H, 2H]`, weight `[C_in, C_out, 4, 4]` (burn's
//!   `ConvTranspose2d`): output (2j + qy, 2i + qx) receives input (j + dy, i + dx) through tap
//!   ky with qy = 0: (ky, dy) ∈ {(1, 0), (3, −1)}, qy = 1: {(0, 1), (2, 0)} (and the same in
//!   x): four 2×2 stride-1 convolutions over one padded `(H+2)²` plane per channel, one per
//!   output parity.
//!
//! Each call first writes the activated input into the planes (the activation of the block,
//! [`Act`], is fused there; the borders stay zero, so padding is applied after it, as in the
//! network), then computes tiles in parallel over output rows and column blocks: every output
//! texel belongs to exactly one tile, and its sum runs over k in the same order whatever the
//! thread count, so the result does not depend on it.

use rayon::prelude::*;

use super::gemm::{self, Taps, Tile, MR, NR};
use super::Act;
use crate::arch::LayerShape;
use crate::isa::Isa;
use crate::{check_len, TexNetError};

/// (py, a) of kernel row ky of a down convolution (see the module docs).
const DOWN_TAP: [(usize, isize); 4] = [(1, -1), (0, 0), (1, 0), (0, 1)];
/// (ky, dy) of the two taps of output parity q of a transposed convolution.
const UP_TAP: [[(usize, isize); 2]; 2] = [[(1, 0), (3, -1)], [(0, 1), (2, 0)]];
/// Zero floats after the last plane: a tile of a row narrower than [`NR`] reads past its row.
const SLACK: usize = 2 * NR;

/// Which convolution a [`ConvLayer`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConvKind {
    /// 4×4 stride-2 convolution, weight `[C_out, C_in, 4, 4]`.
    Down,
    /// 4×4 stride-2 transposed convolution, weight `[C_in, C_out, 4, 4]`.
    Up,
}

/// The weights of one output parity (one for Down, four for Up) in the product's order.
#[derive(Clone, Debug)]
struct Parity {
    /// Output offset (qy, qx) of the parity (0, 0 for Down).
    q: (usize, usize),
    /// Packed weights: blocks of up to [`MR`] output channels, `[K, mr]` each, block m0 at
    /// `m0 · K`.
    packed: Vec<f32>,
    /// The indirection.
    taps: Taps,
}

/// One prepared convolution: packed weights, indirection and the scratch planes (allocated
/// once, so [`Self::run`] does not allocate).
#[derive(Clone, Debug)]
pub struct ConvLayer {
    kind: ConvKind,
    shape: LayerShape,
    /// Side of the grid of tiles: the output side (Down) or the input side (Up).
    grid: usize,
    /// Padded plane side `grid + 2`.
    pad: usize,
    /// Planes per input channel: 4 (Down) or 1 (Up).
    per_channel: usize,
    parities: Vec<Parity>,
    bias: Vec<f32>,
    planes: Vec<f32>,
}

impl ConvLayer {
    /// Prepares the convolution `kind` of `shape` (`side_out = side_in / 2` for Down,
    /// `2 · side_in` for Up) with `weight` (layout of `kind`) and `bias: [C_out]`.
    pub fn new(
        kind: ConvKind,
        shape: LayerShape,
        weight: &[f32],
        bias: &[f32],
    ) -> Result<ConvLayer, TexNetError> {
        let LayerShape {
            c_in,
            c_out,
            side_in,
            side_out,
            ..
        } = shape;
        let expected = match kind {
            ConvKind::Down => side_in / 2,
            ConvKind::Up => side_in * 2,
        };
        if c_in == 0 || c_out == 0 || side_in == 0 || side_out != expected || side_out == 0 {
            return Err(TexNetError::Arch {
                field: "layer",
                message: format!("unusable {kind:?} convolution {shape:?}"),
            });
        }
        check_len("weight", weight.len(), shape.weight_len())?;
        check_len("bias", bias.len(), c_out)?;
        let grid = side_in.min(side_out);
        let pad = grid + 2;
        let plane = (pad * pad) as isize;
        let row = pad as isize;
        let parities = match kind {
            ConvKind::Down => {
                let mut offsets = Vec::with_capacity(c_in * 16);
                for c in 0..c_in {
                    for &(py, ay) in &DOWN_TAP {
                        for &(px, ax) in &DOWN_TAP {
                            let p = (c * 4 + py * 2 + px) as isize;
                            offsets.push(p * plane + ay * row + ax);
                        }
                    }
                }
                // Tap k = (c·4 + ky)·4 + kx is the weight's own order.
                let a = |o: usize, k: usize| weight[o * c_in * 16 + k];
                vec![Parity {
                    q: (0, 0),
                    packed: pack(c_out, c_in * 16, a),
                    taps: Taps::new(offsets),
                }]
            }
            ConvKind::Up => {
                let mut v = Vec::with_capacity(4);
                for qy in 0..2 {
                    for qx in 0..2 {
                        let mut offsets = Vec::with_capacity(c_in * 4);
                        let mut index = Vec::with_capacity(c_in * 4);
                        for c in 0..c_in {
                            for &(ky, dy) in &UP_TAP[qy] {
                                for &(kx, dx) in &UP_TAP[qx] {
                                    offsets.push(c as isize * plane + dy * row + dx);
                                    index.push((c, ky * 4 + kx));
                                }
                            }
                        }
                        let a = |o: usize, k: usize| {
                            let (c, tap) = index[k];
                            weight[(c * c_out + o) * 16 + tap]
                        };
                        v.push(Parity {
                            q: (qy, qx),
                            packed: pack(c_out, c_in * 4, a),
                            taps: Taps::new(offsets),
                        });
                    }
                }
                v
            }
        };
        let per_channel = if kind == ConvKind::Down { 4 } else { 1 };
        let planes = vec![0.0; c_in * per_channel * pad * pad + SLACK];
        Ok(ConvLayer {
            kind,
            shape,
            grid,
            pad,
            per_channel,
            parities,
            bias: bias.to_vec(),
            planes,
        })
    }

    /// The layer's shape.
    pub fn shape(&self) -> LayerShape {
        self.shape
    }

    /// Multiply-adds per call ([`LayerShape::multiply_adds`]).
    pub fn multiply_adds(&self) -> u64 {
        self.shape.multiply_adds()
    }

    /// `out: [C_out, side_out, side_out] = conv(act([sources…]))`: the input is the channel
    /// concatenation of `sources`, each `[C_s, side_in, side_in]` (ΣC_s = C_in); `act` is
    /// applied to it before the (zero) padding. Runs on the current rayon pool.
    pub fn run(
        &mut self,
        isa: Isa,
        sources: &[&[f32]],
        act: Act,
        out: &mut [f32],
    ) -> Result<(), TexNetError> {
        let s = self.shape;
        let texels = s.side_in * s.side_in;
        let given: usize = sources.iter().map(|x| x.len()).sum();
        check_len("convolution input", given, s.input_len())?;
        if let Some(bad) = sources.iter().find(|x| x.len() % texels != 0) {
            return Err(TexNetError::Input {
                what: "convolution input (a source of whole channels)",
                expected: bad.len().div_ceil(texels) * texels,
                got: bad.len(),
            });
        }
        check_len("convolution output", out.len(), s.output_len())?;
        self.fill_planes(sources, act);
        self.products(isa, out);
        Ok(())
    }

    /// Writes `act(input)` into the interior of the planes (the borders and slack stay zero).
    fn fill_planes(&mut self, sources: &[&[f32]], act: Act) {
        let (side, pad, grid) = (self.shape.side_in, self.pad, self.grid);
        let texels = side * side;
        let chunk = self.per_channel * pad * pad;
        let body = self.shape.c_in * chunk;
        let kind = self.kind;
        self.planes[..body]
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, planes)| {
                let src = channel(sources, c, texels);
                match kind {
                    ConvKind::Up => {
                        for y in 0..side {
                            let dst = &mut planes[(y + 1) * pad + 1..][..side];
                            act.apply_into(&src[y * side..][..side], dst);
                        }
                    }
                    ConvKind::Down => {
                        for (p, plane) in planes.chunks_exact_mut(pad * pad).enumerate() {
                            let (py, px) = (p / 2, p % 2);
                            for y in 0..grid {
                                let row = &src[(2 * y + py) * side..][..side];
                                let dst = &mut plane[(y + 1) * pad + 1..][..grid];
                                act.apply_strided_into(&row[px..], 2, dst);
                            }
                        }
                    }
                }
            });
    }

    /// The tiles of every parity, in parallel.
    fn products(&self, isa: Isa, out: &mut [f32]) {
        let (grid, pad) = (self.grid, self.pad);
        let blocks = grid.div_ceil(NR);
        let per_parity = grid * blocks;
        let items = per_parity * self.parities.len();
        let groups = items.min(4 * rayon::current_num_threads()).max(1);
        let side_out = self.shape.side_out;
        let plane_out = side_out * side_out;
        let c_out = self.shape.c_out;
        let stride = if self.kind == ConvKind::Up { 2 } else { 1 };
        let shared = SharedOut::new(out);
        let planes = &self.planes[..];
        (0..groups).into_par_iter().for_each(|g| {
            let mut tile: Tile = [[0.0; NR]; MR];
            for w in items * g / groups..items * (g + 1) / groups {
                let parity = &self.parities[w / per_parity];
                let (j, block) = ((w % per_parity) / blocks, w % blocks);
                let i0 = block * NR;
                let valid = NR.min(grid - i0);
                let base = (j + 1) * pad + i0 + 1;
                let k = parity.taps.offsets.len();
                let (qy, qx) = parity.q;
                // Output index of texel t of this tile in channel 0.
                let first = (stride * j + qy) * side_out + stride * i0 + qx;
                for m0 in (0..c_out).step_by(MR) {
                    let mr = MR.min(c_out - m0);
                    let a = &parity.packed[m0 * k..(m0 + mr) * k];
                    gemm::tile(isa, mr, a, planes, base, &parity.taps, &mut tile);
                    for (r, row) in tile[..mr].iter().enumerate() {
                        let (m, b) = (m0 + r, self.bias[m0 + r]);
                        let at = m * plane_out + first;
                        for (t, &v) in row[..valid].iter().enumerate() {
                            // SAFETY: output (m, texel) belongs to this tile alone (tiles
                            // partition the texels of every parity, parities partition the
                            // output), so no other thread touches this index.
                            unsafe { shared.write(at + stride * t, v + b) };
                        }
                    }
                }
            }
        });
    }
}

/// Channel `c` (`[side, side]`) of the concatenation of `sources`.
fn channel<'a>(sources: &[&'a [f32]], mut c: usize, texels: usize) -> &'a [f32] {
    for s in sources {
        let n = s.len() / texels;
        if c < n {
            return &s[c * texels..(c + 1) * texels];
        }
        c -= n;
    }
    unreachable!("channel beyond the sources (lengths are checked by `run`)")
}

/// `[M, K]` weights `a(o, k)` in blocks of up to [`MR`] rows, each `[K, mr]`.
fn pack(m: usize, k: usize, a: impl Fn(usize, usize) -> f32) -> Vec<f32> {
    let mut packed = Vec::with_capacity(m * k);
    for m0 in (0..m).step_by(MR) {
        let mr = MR.min(m - m0);
        for kk in 0..k {
            for r in 0..mr {
                packed.push(a(m0 + r, kk));
            }
        }
    }
    packed
}

/// An output slice written from several threads at disjoint indices.
#[derive(Clone, Copy)]
struct SharedOut {
    ptr: *mut f32,
    len: usize,
}

// SAFETY: the pointer is only written through `write`, whose callers guarantee that no two
// threads write the same index; the slice outlives the parallel loop (borrowed by `products`).
unsafe impl Send for SharedOut {}
// SAFETY: as for `Send`.
unsafe impl Sync for SharedOut {}

impl SharedOut {
    fn new(out: &mut [f32]) -> SharedOut {
        SharedOut {
            ptr: out.as_mut_ptr(),
            len: out.len(),
        }
    }

    /// # Safety
    /// No other thread reads or writes index `i` while the slice is shared.
    unsafe fn write(self, i: usize, v: f32) {
        assert!(i < self.len, "output index {i} of {}", self.len);
        // SAFETY: in bounds (checked); exclusive per the caller's contract.
        unsafe { *self.ptr.add(i) = v };
    }
}
