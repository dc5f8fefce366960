//! The floor under a retargeted clip and the ground-contact correction of its root.

use super::solve;
use glam::DVec3;

/// Root corrections `[F]` from the foot contact points `points: [F][feet]` (each relative to
/// its own height at rest, so 0 is on the floor): vertically, a foot whose clearance `c` is
/// under 2 cm is put on the floor (the correction fades out linearly between 2 and 6 cm, so a
/// jump keeps its height); horizontally, the lowest contact point on the floor stays where it
/// touched down until another point takes over (the root follows the stance foot: no sliding
/// from proportions the source does not share).
pub(super) fn ground_contact(points: &[Vec<DVec3>]) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(points.len());
    let mut offset = DVec3::ZERO;
    let mut anchor: Option<(usize, DVec3)> = None;
    for pts in points {
        let Some((k, low)) = pts
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.y.total_cmp(&b.1.y))
        else {
            out.push(DVec3::ZERO);
            continue;
        };
        let c = low.y;
        let dy = if c <= 0.02 {
            -c
        } else if c < 0.06 {
            -c * (0.06 - c) / 0.04
        } else {
            0.0
        };
        if c <= 0.02 {
            let here = DVec3::new(low.x, 0.0, low.z) + DVec3::new(offset.x, 0.0, offset.z);
            match anchor {
                Some((a, at)) if a == k => {
                    offset.x += at.x - here.x;
                    offset.z += at.z - here.z;
                }
                _ => anchor = Some((k, here)),
            }
        } else {
            anchor = None;
        }
        out.push(DVec3::new(offset.x, dy, offset.z));
    }
    out
}

/// The plane `y = a·x + b·z + c` through `points` by least squares, refitted three times to the
/// points no more than 1 cm above the previous fit (the lower envelope); level (`a = b = 0`)
/// when the points do not span an area.
pub(super) fn floor_plane(points: &[DVec3]) -> impl Fn(&DVec3) -> f64 {
    let mut coef = [0.0f64; 3];
    let mut keep: Vec<bool> = vec![true; points.len()];
    for _ in 0..4 {
        let mut a = [0.0f64; 9];
        let mut b = [0.0f64; 3];
        for (p, _) in points.iter().zip(&keep).filter(|(_, k)| **k) {
            let r = [p.x, p.z, 1.0];
            for i in 0..3 {
                for j in 0..3 {
                    a[i * 3 + j] += r[i] * r[j];
                }
                b[i] += r[i] * p.y;
            }
        }
        let mut m = a;
        let mut v = b;
        for i in 0..2 {
            m[i * 3 + i] += 1e-6 * (1.0 + m[8]);
        }
        if !solve::solve_dense(&mut m, &mut v, 3) {
            // No area: a level floor through the mean height.
            v = [0.0, 0.0, if a[8] > 0.0 { b[2] / a[8] } else { 0.0 }];
        }
        coef = v;
        for (p, k) in points.iter().zip(keep.iter_mut()) {
            *k = p.y <= coef[0] * p.x + coef[1] * p.z + coef[2] + 0.01;
        }
    }
    move |p: &DVec3| coef[0] * p.x + coef[1] * p.z
}
