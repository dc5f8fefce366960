//! The per-band kernels of the parallel rasterizer: coverage and depth test of every
//! triangle binned to a band, then one resolve pass per pixel.

use super::setup::TriSetup;
use super::BACKGROUND;

/// Coverage and depth test of the band starting at row `y0`; `depth` holds inverse depth
/// (0 = empty) until [`resolve_band`].
pub(super) fn raster_band(
    setups: &[Option<TriSetup>],
    list: &[u32],
    y0: u32,
    w: u32,
    inv_near: f64,
    ids: &mut [u32],
    izbuf: &mut [f32],
) {
    ids.fill(BACKGROUND);
    izbuf.fill(0.0);
    // Pixel-centre x coordinates as a table: a loaded value instead of a floating-point
    // induction variable, which keeps the span loop vectorisable.
    let pxs: Vec<f64> = (0..w).map(|x| x as f64 + 0.5).collect();
    let rows = (ids.len() / w as usize) as u32;
    let y_end = y0 + rows - 1;
    for &f in list {
        let Some(t) = &setups[f as usize] else {
            continue;
        };
        let r = &t.rows;
        for y in t.y0.max(y0)..=t.y1.min(y_end) {
            let py = y as f64 + 0.5;
            let row = [
                r[0][1] * py + r[0][2],
                r[1][1] * py + r[1][2],
                r[2][1] * py + r[2][2],
            ];
            let base = ((y - y0) * w) as usize;
            // Whole bounding-box rows: narrowing each row to the covered span analytically
            // (three divisions' worth of bounds per row) measured 25 % slower on rows this short.
            let (x0, x1) = (t.x0 as usize, t.x1 as usize);
            let id_row = &mut ids[base + x0..=base + x1];
            let iz_row = &mut izbuf[base + x0..=base + x1];
            span(t, row, &pxs[x0..=x1], f, inv_near, id_row, iz_row);
        }
    }
}

/// One row of one triangle, branch-free so that it vectorises: the same arithmetic as
/// [`TriSetup::edges`] and [`TriSetup::fragment`] (so results match the reference bit for
/// bit), with the depth compared at f32 precision (0.2 µm at 3 m).
#[inline(always)]
fn span(
    t: &TriSetup,
    row: [f64; 3],
    pxs: &[f64],
    f: u32,
    inv_near: f64,
    ids: &mut [u32],
    izs: &mut [f32],
) {
    let r = &t.rows;
    let (a0, a1, a2) = (r[0][0], r[1][0], r[2][0]);
    let (t0, t1, t2) = (t.thr[0], t.thr[1], t.thr[2]);
    for ((id, iz), &px) in ids.iter_mut().zip(izs.iter_mut()).zip(pxs) {
        let e0 = a0 * px + row[0];
        let e1 = a1 * px + row[1];
        let e2 = a2 * px + row[2];
        let inside = (e0 > t0) & (e1 > t1) & (e2 > t2);
        let z = (e0 + e1 + e2) * t.inv_d;
        let z32 = z as f32;
        // `z32 > *iz ≥ 0` implies the `z > 0` of `TriSetup::fragment`.
        let ok = inside & (z <= inv_near) & (z32 > *iz);
        // Select through bit masks: keeps the loop free of unpredictable branches.
        let m = (ok as u32).wrapping_neg();
        *iz = f32::from_bits((iz.to_bits() & !m) | (z32.to_bits() & m));
        *id = (*id & !m) | (f & m);
    }
}

/// Turns inverse depth into depth and computes the winning triangle's barycentrics.
pub(super) fn resolve_band(
    setups: &[Option<TriSetup>],
    y0: u32,
    w: u32,
    ids: &[u32],
    depth: &mut [f32],
    bary: &mut [[f32; 3]],
) {
    let w = w as usize;
    for (r, ((ids, depth), bary)) in ids
        .chunks(w)
        .zip(depth.chunks_mut(w))
        .zip(bary.chunks_mut(w))
        .enumerate()
    {
        let y = (y0 as usize + r) as f64 + 0.5;
        let mut x = 0.5;
        for ((&id, d), b) in ids.iter().zip(depth.iter_mut()).zip(bary.iter_mut()) {
            match setups.get(id as usize) {
                Some(Some(t)) => {
                    let e = t.edges(x, y);
                    *b = TriSetup::bary(e);
                    *d = (1.0 / ((e[0] + e[1] + e[2]) * t.inv_d)) as f32;
                }
                _ => {
                    *b = [0.0; 3];
                    *d = f32::INFINITY;
                }
            }
            x += 1.0;
        }
    }
}
