//! Animation channels: reading and sampling node TRS at arbitrary times.
//!
//! LINEAR interpolates translations and scales linearly and rotations by shortest-path slerp;
//! STEP holds the key at or before `t`; CUBICSPLINE evaluates the Hermite spline of the glTF
//! specification (rotations renormalised). Before the first key the first value holds, after
//! the last key the last. Morph-target weight channels are ignored (no morph targets here).

use super::access::{acc_err, decode, ROTATION_TYPES};
use super::load::Loaded;
use super::Trs64;
use ddc_core::{ErrorKind, InputError};
use glam::{DQuat, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::animation::{Interpolation, Property};
use std::path::Path;

/// Which TRS component a track drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Target {
    Translation,
    Rotation,
    Scale,
}

/// One animation channel, decoded.
pub(crate) struct Track {
    pub node: usize,
    pub target: Target,
    pub interp: Interpolation,
    pub times: Vec<f64>,
    /// Per key: `[x, y, z, w]` (vectors leave `w` at 0). CUBICSPLINE keeps the spec's
    /// `(in-tangent, value, out-tangent)` triplets.
    pub values: Vec<[f64; 4]>,
    /// Output accessor, for errors raised later (e.g. animated scale).
    pub output_accessor: usize,
    /// Input (key time) accessor, for errors raised later (e.g. a clip too long).
    pub input_accessor: usize,
}

/// Decodes the node TRS channels of `anim`.
pub(crate) fn read_tracks(
    file: &Path,
    buffers: &Loaded,
    anim: &gltf::Animation,
) -> Result<Vec<Track>, InputError> {
    let mut tracks = Vec::new();
    for ch in anim.channels() {
        let target = match ch.target().property() {
            Property::Translation => Target::Translation,
            Property::Rotation => Target::Rotation,
            Property::Scale => Target::Scale,
            Property::MorphTargetWeights => continue,
        };
        let sampler = ch.sampler();
        let (input, output) = (sampler.input(), sampler.output());
        let times = decode(
            file,
            buffers,
            &input,
            &[DataType::F32],
            Dimensions::Scalar,
            "animation input",
        )?
        .values;
        if times.is_empty() {
            return Err(acc_err(
                ErrorKind::CountMismatch,
                file,
                input.index(),
                "animation input",
                "no keyframes",
            ));
        }
        if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(acc_err(
                ErrorKind::InvalidValue,
                file,
                input.index(),
                "animation input",
                format!(
                    "key times not increasing at key {}: {} then {}",
                    k + 1,
                    times[k],
                    times[k + 1]
                ),
            ));
        }
        let (types, dims) = match target {
            Target::Rotation => (ROTATION_TYPES, Dimensions::Vec4),
            _ => (&[DataType::F32][..], Dimensions::Vec3),
        };
        let out = decode(file, buffers, &output, types, dims, "animation output")?;
        let interp = sampler.interpolation();
        let per_key = if interp == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if out.count() != times.len() * per_key {
            return Err(acc_err(
                ErrorKind::CountMismatch,
                file,
                output.index(),
                "animation output",
                format!(
                    "{} outputs for {} keys ({interp:?})",
                    out.count(),
                    times.len()
                ),
            ));
        }
        let values = (0..out.count())
            .map(|i| {
                let v = out.get(i);
                [v[0], v[1], v[2], v.get(3).copied().unwrap_or(0.0)]
            })
            .collect();
        tracks.push(Track {
            node: ch.target().node().index(),
            target,
            interp,
            times,
            values,
            output_accessor: output.index(),
            input_accessor: input.index(),
        });
    }
    Ok(tracks)
}

fn quat(v: [f64; 4]) -> DQuat {
    DQuat::from_xyzw(v[0], v[1], v[2], v[3])
}

impl Track {
    /// The value at time `t` as `[x, y, z, w]` (rotations normalised).
    pub fn sample(&self, t: f64) -> [f64; 4] {
        let n = self.times.len();
        let cubic = self.interp == Interpolation::CubicSpline;
        let key = |k: usize| {
            if cubic {
                self.values[3 * k + 1]
            } else {
                self.values[k]
            }
        };
        if t <= self.times[0] || n == 1 {
            return self.finish(key(0));
        }
        if t >= self.times[n - 1] {
            return self.finish(key(n - 1));
        }
        // Last key with time ≤ t.
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let s = (t - t0) / (t1 - t0);
        let v = match self.interp {
            Interpolation::Step => key(k),
            Interpolation::Linear if self.target == Target::Rotation => {
                let (a, mut b) = (quat(key(k)), quat(key(k + 1)));
                if a.dot(b) < 0.0 {
                    b = -b;
                }
                let q = a.slerp(b, s);
                [q.x, q.y, q.z, q.w]
            }
            Interpolation::Linear => lerp4(key(k), key(k + 1), s),
            Interpolation::CubicSpline => {
                let dt = t1 - t0;
                let (v0, b0) = (self.values[3 * k + 1], self.values[3 * k + 2]);
                let (a1, v1) = (self.values[3 * (k + 1)], self.values[3 * (k + 1) + 1]);
                let (s2, s3) = (s * s, s * s * s);
                let h = [
                    2.0 * s3 - 3.0 * s2 + 1.0,
                    (s3 - 2.0 * s2 + s) * dt,
                    -2.0 * s3 + 3.0 * s2,
                    (s3 - s2) * dt,
                ];
                std::array::from_fn(|c| h[0] * v0[c] + h[1] * b0[c] + h[2] * v1[c] + h[3] * a1[c])
            }
        };
        self.finish(v)
    }

    fn finish(&self, v: [f64; 4]) -> [f64; 4] {
        if self.target != Target::Rotation {
            return v;
        }
        let q = quat(v).normalize();
        [q.x, q.y, q.z, q.w]
    }

    /// Writes the sampled value into `trs`.
    pub fn apply(&self, t: f64, trs: &mut Trs64) {
        let v = self.sample(t);
        match self.target {
            Target::Translation => trs.t = DVec3::new(v[0], v[1], v[2]),
            Target::Rotation => trs.r = quat(v),
            Target::Scale => trs.s = DVec3::new(v[0], v[1], v[2]),
        }
    }
}

fn lerp4(a: [f64; 4], b: [f64; 4], s: f64) -> [f64; 4] {
    std::array::from_fn(|c| a[c] + (b[c] - a[c]) * s)
}

/// Most frames one clip is sampled at (an hour at 25 fps is 90 000).
pub const MAX_CLIP_FRAMES: usize = 100_000;

/// Most node poses (frames × nodes) sampled over all clips of one file: each is kept in
/// `f64` and `f32` (about 120 bytes), so 2²² of them are about 500 MB.
pub const MAX_CLIP_SAMPLES: usize = 1 << 22;

/// Sample times of clip `clip`: from its first to its last key at `fps` (the file's own rate
/// when `fps` is `None` and its keys lie on a regular grid of 10–240 fps, else
/// [`super::DEFAULT_FPS`]). Returns `(fps, times)`. [`ErrorKind::TooLarge`] (before anything
/// is allocated) when the clip needs more than [`MAX_CLIP_FRAMES`] frames or its `nodes`
/// poses per frame would bring `samples`, the poses of the clips before it, past
/// [`MAX_CLIP_SAMPLES`].
pub(crate) fn sample_times(
    file: &Path,
    clip: usize,
    tracks: &[Track],
    fps: Option<f32>,
    nodes: usize,
    samples: &mut usize,
) -> Result<(f32, Vec<f64>), InputError> {
    let all = || tracks.iter().flat_map(|t| t.times.iter().copied());
    let lo = all().fold(f64::INFINITY, f64::min);
    let hi = all().fold(f64::NEG_INFINITY, f64::max);
    let fps = if lo.is_finite() {
        fps.map(f64::from)
            .unwrap_or_else(|| native_fps(tracks).unwrap_or(super::DEFAULT_FPS as f64))
    } else {
        f64::from(fps.unwrap_or(super::DEFAULT_FPS))
    };
    let frames = if lo.is_finite() {
        ((hi - lo) * fps + 1e-6).floor() + 1.0
    } else {
        1.0
    };
    let total = frames * nodes.max(1) as f64 + *samples as f64;
    if !(frames <= MAX_CLIP_FRAMES as f64 && total <= MAX_CLIP_SAMPLES as f64) {
        let (acc, longest) = tracks
            .iter()
            .map(|t| (t.input_accessor, t.times[t.times.len() - 1]))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        let msg = format!(
            "clip {clip}: keys from {lo} s to {hi} s at {fps} fps are {frames} frames of {nodes} \
             nodes; at most {MAX_CLIP_FRAMES} frames and {MAX_CLIP_SAMPLES} node poses over all \
             clips are sampled (the last key, {longest} s, is in this accessor)"
        );
        return Err(acc_err(
            ErrorKind::TooLarge,
            file,
            acc,
            "animation input",
            msg,
        ));
    }
    let n = frames as usize;
    *samples += n * nodes.max(1);
    if !lo.is_finite() {
        return Ok((fps as f32, vec![0.0]));
    }
    Ok((fps as f32, (0..n).map(|k| lo + k as f64 / fps).collect()))
}

/// The rate of a regular key grid shared by all tracks, if one exists within 10–240 fps.
fn native_fps(tracks: &[Track]) -> Option<f64> {
    let dt = tracks
        .iter()
        .flat_map(|t| t.times.windows(2).map(|w| w[1] - w[0]))
        .fold(f64::INFINITY, f64::min);
    if !dt.is_finite() || dt <= 0.0 {
        return None;
    }
    let t0 = tracks
        .iter()
        .map(|t| t.times[0])
        .fold(f64::INFINITY, f64::min);
    let on_grid = tracks.iter().flat_map(|t| t.times.iter()).all(|&x| {
        let k = (x - t0) / dt;
        (k - k.round()).abs() < 1e-3
    });
    let mut fps = 1.0 / dt;
    if (fps - fps.round()).abs() < 1e-3 * fps {
        fps = fps.round();
    }
    (on_grid && (10.0..=240.0).contains(&fps)).then_some(fps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(
        target: Target,
        interp: Interpolation,
        times: Vec<f64>,
        values: Vec<[f64; 4]>,
    ) -> Track {
        Track {
            node: 0,
            target,
            interp,
            times,
            values,
            output_accessor: 0,
            input_accessor: 0,
        }
    }

    #[test]
    fn cubic_spline_follows_the_hermite_basis() {
        // Keys at t = 0 and 2: values 0 → 1, out-tangent of key 0 is 1, all others 0.
        let v = |x: f64| [x, 0.0, 0.0, 0.0];
        let t = track(
            Target::Translation,
            Interpolation::CubicSpline,
            vec![0.0, 2.0],
            vec![v(0.0), v(0.0), v(1.0), v(0.0), v(1.0), v(0.0)],
        );
        // s = 0.5: h00 = h01 = 0.5, h10·dt = (0.125 − 0.5 + 0.5)·2 = 0.25.
        assert!(
            (t.sample(1.0)[0] - 0.75).abs() < 1e-12,
            "{:?}",
            t.sample(1.0)
        );
        assert_eq!(t.sample(-1.0)[0], 0.0);
        assert_eq!(t.sample(5.0)[0], 1.0);
    }

    #[test]
    fn linear_rotation_slerps_the_short_way() {
        let q = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        for sign in [1.0, -1.0] {
            let key1 = [q.x * sign, q.y * sign, q.z * sign, q.w * sign];
            let t = track(
                Target::Rotation,
                Interpolation::Linear,
                vec![0.0, 1.0],
                vec![[0.0, 0.0, 0.0, 1.0], key1],
            );
            let r = t.sample(0.5);
            let got = DQuat::from_xyzw(r[0], r[1], r[2], r[3]);
            let want = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_4);
            assert!(got.dot(want).abs() > 1.0 - 1e-12, "sign {sign}: {got:?}");
        }
        let step = track(
            Target::Rotation,
            Interpolation::Step,
            vec![0.0, 1.0],
            vec![[0.0, 0.0, 0.0, 1.0], [q.x, q.y, q.z, q.w]],
        );
        assert_eq!(step.sample(0.999)[3], 1.0);
    }
}
