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
//! network), then computes tiles in parallel over row segments of [`NR`] output texels: for
//! each chunk of [`KC`] taps, the segment's B operand is copied from the planes into a panel
//! on the stack, and every block of output channels accumulates from it. Every output texel
//! belongs to exactly one work item and its sum runs over k in the same order whatever the
//! thread count, so the result does not depend on it.

use rayon::prelude::*;

use super::gemm::{self, Rows, Taps, MR, NR};
use super::{wgrad, Act};
use crate::arch::LayerShape;
use crate::isa::Isa;
use crate::{check_len, TexNetError};

/// (py, a) of kernel row ky of a down convolution (see the module docs).
const DOWN_TAP: [(usize, isize); 4] = [(1, -1), (0, 0), (1, 0), (0, 1)];
/// (ky, dy) of the two taps of output parity q of a transposed convolution.
const UP_TAP: [[(usize, isize); 2]; 2] = [[(1, 0), (3, -1)], [(0, 1), (2, 0)]];
/// Zero floats after the last plane: a tile of a row narrower than [`NR`] reads past its row.
const SLACK: usize = 2 * NR;
/// Taps per panel: a panel of `KC × NR` floats (16 KiB) stays in L1 while every block of
/// output channels reads it.
const KC: usize = 256;
/// Output channels accumulated at once (a multiple of [`MR`]): their `[MC, NR]` sums (6 KiB per
/// parity) live on the stack across the tap chunks.
const MC: usize = 96;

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
                            let p = (c * 4 + px * 2 + py) as isize;
                            offsets.push(p * plane + ay * row + ax);
                        }
                    }
                }
                // Tap k = (c·4 + ky)·4 + kx is the weight's own order.
                let a = |o: usize, k: usize| weight[o * c_in * 16 + k];
                vec![Parity {
                    packed: pack(c_out, c_in * 16, a),
                    taps: Taps::new(offsets),
                }]
            }
            ConvKind::Up => {
                let mut v = Vec::with_capacity(4);
                for taps_y in &UP_TAP {
                    for taps_x in &UP_TAP {
                        let mut offsets = Vec::with_capacity(c_in * 4);
                        let mut index = Vec::with_capacity(c_in * 4);
                        for c in 0..c_in {
                            for &(ky, dy) in taps_y {
                                for &(kx, dx) in taps_x {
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

    /// Down layers only, for training: the weight gradient `dw: [C_out, C_in, 4, 4]` of this
    /// convolution at `input: [C_in, 2H, 2H]` (what the convolution saw, activation included)
    /// and output gradient `grad_out: [C_out, H, H]`:
    /// `dw[o, c, ky, kx] (+)= Σ_(y,x) grad_out[o, y, x] · input[c, 2y + ky − 1, 2x + kx − 1]`
    /// (`accumulate` adds to `dw`, for a batch). The weights are not used.
    ///
    /// A transposed convolution `[C_in, H] → [C_out, 2H]` (weight `[C_in, C_out, 4, 4]`) has the
    /// weight gradient of the Down layer `[C_out, 2H] → [C_in, H]` called with its output
    /// gradient as `input` and its input as `grad_out`: the two sums are the same.
    pub fn weight_grad(
        &mut self,
        isa: Isa,
        input: &[f32],
        grad_out: &[f32],
        dw: &mut [f32],
        accumulate: bool,
    ) -> Result<(), TexNetError> {
        let s = self.shape;
        if self.kind != ConvKind::Down {
            return Err(TexNetError::Arch {
                field: "layer",
                message: "the weight gradient is computed by a Down layer".into(),
            });
        }
        check_len("weight gradient input", input.len(), s.input_len())?;
        check_len(
            "weight gradient output gradient",
            grad_out.len(),
            s.output_len(),
        )?;
        check_len("weight gradient", dw.len(), s.weight_len())?;
        self.fill_planes(&[input], Act::Identity);
        let planes = wgrad::Planes {
            planes: &self.planes,
            taps: &self.parities[0].taps,
            pad: self.pad,
            grid: self.grid,
        };
        wgrad::weight_grad(isa, planes, grad_out, dw, accumulate);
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
                        // Planes (py, 0) and (py, 1) from the even and odd texels of the
                        // source rows 2y + py.
                        let (even, odd) = planes.split_at_mut(2 * pad * pad);
                        for py in 0..2 {
                            let p0 = &mut even[py * pad * pad..][..pad * pad];
                            let p1 = &mut odd[py * pad * pad..][..pad * pad];
                            for y in 0..grid {
                                let row = &src[(2 * y + py) * side..][..side];
                                let d0 = &mut p0[(y + 1) * pad + 1..][..grid];
                                let d1 = &mut p1[(y + 1) * pad + 1..][..grid];
                                act.deinterleave_into(row, d0, d1);
                            }
                        }
                    }
                }
            });
    }

    /// The tiles of every parity, in parallel. A work item is one row segment of [`NR`]
    /// tiles' texels: `(j, block)` for Down; `(qy, j, block)` for Up, whose two parities qx = 0, 1
    /// interleave into one contiguous segment of output row 2j + qy.
    fn products(&self, isa: Isa, out: &mut [f32]) {
        let grid = self.grid;
        let blocks = grid.div_ceil(NR);
        let rows = if self.kind == ConvKind::Up {
            2 * grid
        } else {
            grid
        };
        let items = rows * blocks;
        let groups = items.min(4 * rayon::current_num_threads()).max(1);
        let shared = SharedOut::new(out);
        (0..groups).into_par_iter().for_each(|g| {
            let mut panel = [0f32; KC * NR];
            let mut acc = [[[0f32; NR]; MC]; 2];
            for w in items * g / groups..items * (g + 1) / groups {
                let (row, block) = (w / blocks, w % blocks);
                self.item(isa, row, block, &mut panel, &mut acc, shared);
            }
        });
    }

    /// One work item of [`Self::products`] (`row` = j for Down, qy · grid + j for Up).
    fn item(
        &self,
        isa: Isa,
        row: usize,
        block: usize,
        panel: &mut [f32; KC * NR],
        acc: &mut [[[f32; NR]; MC]; 2],
        out: SharedOut,
    ) {
        let (grid, pad) = (self.grid, self.pad);
        let (qy, j) = (row / grid, row % grid);
        let i0 = block * NR;
        let valid = NR.min(grid - i0);
        let base = (j + 1) * pad + i0 + 1;
        let (c_out, side_out) = (self.shape.c_out, self.shape.side_out);
        let parities: &[Parity] = match self.kind {
            ConvKind::Down => &self.parities,
            ConvKind::Up => &self.parities[2 * qy..2 * qy + 2],
        };
        for mc in (0..c_out).step_by(MC) {
            let rows = MC.min(c_out - mc);
            for (parity, acc) in parities.iter().zip(acc.iter_mut()) {
                acc[..rows].iter_mut().for_each(|r| *r = [0.0; NR]);
                let k = parity.taps.offsets.len();
                for k0 in (0..k).step_by(KC) {
                    let kc = KC.min(k - k0);
                    // One block of output channels reads B once: straight from the planes.
                    let rows_of_b = if c_out <= MR {
                        Rows::Planes {
                            planes: &self.planes,
                            base,
                            taps: &parity.taps,
                            k0,
                            k1: k0 + kc,
                        }
                    } else {
                        let panel = &mut panel[..kc * NR];
                        parity.taps.gather(isa, &self.planes, base, k0, panel);
                        Rows::Panel(panel)
                    };
                    for m0 in (mc..mc + rows).step_by(MR) {
                        let mr = MR.min(c_out - m0);
                        let a = &parity.packed[m0 * k + k0 * mr..m0 * k + (k0 + kc) * mr];
                        gemm::accumulate(isa, mr, a, rows_of_b, &mut acc[m0 - mc..]);
                    }
                }
            }
            for (r, &b) in self.bias[mc..mc + rows].iter().enumerate() {
                let m = mc + r;
                match self.kind {
                    ConvKind::Down => {
                        let at = (m * side_out + j) * side_out + i0;
                        // SAFETY: texels i0..i0 + valid of output row j of channel m belong to
                        // this work item alone.
                        let dst = unsafe { out.segment(at, valid) };
                        for (d, &v) in dst.iter_mut().zip(&acc[0][r]) {
                            *d = v + b;
                        }
                    }
                    ConvKind::Up => {
                        let at = (m * side_out + 2 * j + qy) * side_out + 2 * i0;
                        // SAFETY: texels 2·i0 .. 2·(i0 + valid) of output row 2j + qy of
                        // channel m belong to this work item alone.
                        let dst = unsafe { out.segment(at, 2 * valid) };
                        for (t, d) in dst.chunks_exact_mut(2).enumerate() {
                            d[0] = acc[0][r][t] + b;
                            d[1] = acc[1][r][t] + b;
                        }
                    }
                }
            }
        }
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

    /// The output values `at .. at + len`.
    ///
    /// # Safety
    /// No other thread reads or writes them while the returned slice lives.
    #[allow(clippy::mut_from_ref)]
    unsafe fn segment(&self, at: usize, len: usize) -> &mut [f32] {
        assert!(
            at + len <= self.len,
            "output segment {at}..{} of {}",
            at + len,
            self.len
        );
        // SAFETY: in bounds (checked); exclusive per the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(at), len) }
    }
}
