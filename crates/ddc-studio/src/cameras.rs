//! The camera dome and per-camera lighting.

use ddc_core::rng::SplitMix64;
use ddc_core::Camera;
use glam::{Mat3, Mat4, Vec3, Vec4};

/// Point every camera looks at, metres.
pub const TARGET: Vec3 = Vec3::new(0.0, 0.9, 0.0);

/// A world→camera camera at `eye` looking at `target` (OpenCV axes: x right, y down, z
/// forward), square `size` pixels, vertical field of view `fov` radians.
pub fn look_at(name: &str, eye: Vec3, target: Vec3, size: u32, fov: f32) -> Camera {
    let z = (target - eye).normalize_or(Vec3::Z);
    let x = z.cross(Vec3::Y).normalize_or(Vec3::X);
    let y = z.cross(x);
    let r = Mat3::from_cols(x, y, z).transpose();
    let t = -(r * eye);
    let extrinsic = Mat4::from_cols(
        r.x_axis.extend(0.0),
        r.y_axis.extend(0.0),
        r.z_axis.extend(0.0),
        Vec4::new(t.x, t.y, t.z, 1.0),
    );
    let f = 0.5 * size as f32 / (0.5 * fov).tan();
    let c = 0.5 * size as f32;
    Camera {
        name: name.to_string(),
        sensor: [size as f32 * 0.00345, size as f32 * 0.00345],
        width: size,
        height: size,
        intrinsic: Mat3::from_cols(
            Vec3::new(f, 0.0, 0.0),
            Vec3::new(0.0, f, 0.0),
            Vec3::new(c, c, 1.0),
        ),
        extrinsic,
    }
}

/// `count` cameras on a dome (rings of elevation 5°–55°, radius ≈ 4.2 m, seeded jitter),
/// named `0 … count−1`, each framing the 3 m-wide capture volume. Returns the cameras and the
/// indices held out for testing (`test` of them, spread over the dome).
pub fn dome(count: usize, test: usize, size: u32, seed: u64) -> (Vec<Camera>, Vec<usize>) {
    dome_at(count, test, size, seed, TARGET, 1.0, 40f32.to_radians())
}

/// [`dome`] looking at `centre` instead of [`TARGET`], every distance (and the jitter of the
/// camera heights) multiplied by `scale`, with vertical field of view `fov` radians: the
/// same rings, azimuths and seeded jitter. `dome_at(…, TARGET, 1.0, 40°)` is [`dome`].
pub fn dome_at(
    count: usize,
    test: usize,
    size: u32,
    seed: u64,
    centre: Vec3,
    scale: f32,
    fov: f32,
) -> (Vec<Camera>, Vec<usize>) {
    let mut rng = SplitMix64::for_stream(seed, 7);
    let count = count.max(1);
    let rings = count.div_ceil(12).clamp(1, 5);
    let mut cams = Vec::with_capacity(count);
    let mut k = 0;
    for ring in 0..rings {
        let in_ring = (count - k).div_ceil(rings - ring);
        let elev = if rings == 1 {
            12f32
        } else {
            5.0 + 50.0 * ring as f32 / (rings - 1) as f32
        }
        .to_radians();
        for i in 0..in_ring {
            let az = std::f32::consts::TAU * (i as f32 + 0.5 * ring as f32) / in_ring as f32
                + rng.range_f32(-0.08, 0.08);
            let dist = (4.2 + rng.range_f32(-0.2, 0.2)) * scale;
            let eye = Vec3::new(
                centre.x + dist * elev.cos() * az.sin(),
                centre.y + dist * elev.sin() + rng.range_f32(-0.1, 0.1) * scale,
                centre.z + dist * elev.cos() * az.cos(),
            );
            let target =
                centre + Vec3::new(rng.range_f32(-0.05, 0.05), rng.range_f32(-0.05, 0.05), 0.0);
            cams.push(look_at(&k.to_string(), eye, target, size, fov));
            k += 1;
        }
    }
    let test = test.min(count.saturating_sub(1));
    let held: Vec<usize> = (0..test)
        .map(|i| (i * count) / test.max(1) + count / (2 * test.max(1)))
        .collect();
    (cams, held)
}

/// Lighting of one camera: 27 SH coefficients (`[9][3]`, ddc-render's basis order) of a sky
/// light with a key light from above-front, scaled per channel by the camera's white balance,
/// plus a specular key light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraLight {
    /// SH coefficients `[9][3]` (basis j, channel c), white balance applied.
    pub sh: [[f32; 3]; 9],
    /// Per-channel white-balance gains applied to the lighting.
    pub white_balance: [f32; 3],
    /// Direction towards the specular key light (world, unit).
    pub key_dir: Vec3,
    /// Specular strength and Blinn–Phong exponent.
    pub specular: f32,
    /// Blinn–Phong exponent.
    pub shininess: f32,
    /// Background colour of the camera's images.
    pub background: [f32; 3],
}

/// Per-camera lighting for `count` cameras: one studio light, seen through cameras with
/// different white balance (gains within ±8 %) and exposure.
pub fn lights(count: usize, seed: u64) -> Vec<CameraLight> {
    let mut rng = SplitMix64::for_stream(seed, 9);
    let key = Vec3::new(0.3, 0.9, 0.35).normalize();
    let base = sh_of_light(key);
    (0..count)
        .map(|_| {
            let exposure = rng.range_f32(0.92, 1.08);
            let wb = [
                exposure * rng.range_f32(0.92, 1.08),
                exposure,
                exposure * rng.range_f32(0.92, 1.08),
            ];
            let mut sh = base;
            for c in sh.iter_mut() {
                for ch in 0..3 {
                    c[ch] *= wb[ch];
                }
            }
            let g = rng.range_f32(0.25, 0.4);
            CameraLight {
                sh,
                white_balance: wb,
                key_dir: key,
                specular: 0.12,
                shininess: 24.0,
                background: [g * wb[0], g * wb[1], g * wb[2]],
            }
        })
        .collect()
}

/// SH coefficients of ambient light plus a broad light from `dir` (irradiance ≈ 0.55 on the
/// dark side, ≈ 1.15 facing the light).
fn sh_of_light(dir: Vec3) -> [[f32; 3]; 9] {
    // Fit the band-limited irradiance E(n) = a + b·max(n·d, 0)-like lobe by projecting
    // a + b·(n·d) + c·(3(n·d)² − 1) onto the basis.
    let (c0, c1, c2, c3, c4) = (
        0.282_094_8f32,
        0.488_602_5f32,
        1.092_548_4f32,
        0.315_391_57f32,
        0.546_274_2f32,
    );
    let (a, b, q) = (0.85f32, 0.32f32, 0.04f32);
    let d = dir;
    // (n·d) = (4π/3)/... expressed with Y_1m: n·d = (x dx + y dy + z dz) = (Y3 dx + Y1 dy + Y2 dz)/c1.
    let mut l = [0.0f32; 9];
    l[0] = a / c0;
    l[1] = b * d.y / c1;
    l[2] = b * d.z / c1;
    l[3] = b * d.x / c1;
    // 3(n·d)² − 1 in the band-2 basis: 3 Σ_ij d_i d_j n_i n_j − 1.
    l[4] = q * 3.0 * 2.0 * d.x * d.y / c2;
    l[5] = q * 3.0 * 2.0 * d.y * d.z / c2;
    l[7] = q * 3.0 * 2.0 * d.x * d.z / c2;
    // Diagonal terms: 3(dx² x² + dy² y² + dz² z²) − 1, with x² + y² + z² = 1.
    l[6] = q * (3.0 * d.z * d.z - 0.5 * 3.0 * (d.x * d.x + d.y * d.y)) / (3.0 * c3);
    l[8] = q * 1.5 * (d.x * d.x - d.y * d.y) / c4;
    l.map(|x| [x; 3])
}
