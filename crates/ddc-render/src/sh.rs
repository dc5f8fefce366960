//! Second-order real spherical harmonics and the Lambertian SH lighting of Sec. 3.4 (Eq. 8–10).
//!
//! Basis, for a unit normal `n = (x, y, z)`, index `j` in this order:
//!
//! | j | (l, m) | `Y_j(n)` |
//! |---|--------|----------|
//! | 0 | (0, 0)  | `C0` |
//! | 1 | (1, −1) | `C1 · y` |
//! | 2 | (1, 0)  | `C1 · z` |
//! | 3 | (1, 1)  | `C1 · x` |
//! | 4 | (2, −2) | `C2 · x y` |
//! | 5 | (2, −1) | `C2 · y z` |
//! | 6 | (2, 0)  | `C3 · (3 z² − 1)` |
//! | 7 | (2, 1)  | `C2 · x z` |
//! | 8 | (2, 2)  | `C4 · (x² − y²)` |
//!
//! with `C0 = 1/(2√π)`, `C1 = √(3/(4π))`, `C2 = √(15/(4π))`, `C3 = √(5/(16π))`,
//! `C4 = √(15/(16π))` (orthonormal on the sphere). The lighting is the paper's: per colour
//! channel `c`, irradiance `E_c(n) = Σ_j l_{j,c} Y_j(n)` — the coefficients are used
//! directly, with no cosine-lobe convolution factors (they are absorbed into the learned
//! `l`) — and a pixel's colour is `albedo_c · E_c(n)`, unclamped.
//!
//! The normal's frame is the caller's choice ([`crate::shade::NormalSpace`]); world space
//! is the default in this crate.

use glam::Vec3;

/// `1 / (2√π)`: the constant band.
pub const SH_C0: f32 = 0.282_094_8;
/// `√(3 / (4π))`: band 1.
pub const SH_C1: f32 = 0.488_602_5;
/// `√(15 / (4π))`: `xy`, `yz`, `xz` of band 2.
pub const SH_C2: f32 = 1.092_548_4;
/// `√(5 / (16π))`: `3z² − 1` of band 2.
pub const SH_C3: f32 = 0.315_391_57;
/// `√(15 / (16π))`: `x² − y²` of band 2.
pub const SH_C4: f32 = 0.546_274_2;

/// The 9 basis values `Y_j(n)` in the order of the module table. `n` is normalised first;
/// a zero (or non-finite) normal gives `Y_j(0)`, i.e. only the constant and `−C3` terms.
pub fn sh_basis(n: Vec3) -> [f32; 9] {
    let n = n.normalize_or_zero();
    let (x, y, z) = (n.x, n.y, n.z);
    [
        SH_C0,
        SH_C1 * y,
        SH_C1 * z,
        SH_C1 * x,
        SH_C2 * x * y,
        SH_C2 * y * z,
        SH_C3 * (3.0 * z * z - 1.0),
        SH_C2 * x * z,
        SH_C4 * (x * x - y * y),
    ]
}

/// The 27 lighting coefficients of one camera: `coeffs[j][c]` is `l_{j,c}` (basis `j`,
/// channel `c` in R, G, B order), the paper's `l_c ∈ R^{9×3}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShLighting {
    /// `[9][3]`: coefficient-major, channel-minor.
    pub coeffs: [[f32; 3]; 9],
}

impl Default for ShLighting {
    fn default() -> Self {
        ShLighting::identity()
    }
}

impl ShLighting {
    /// Irradiance 1 in every direction and channel (`l_0 = 1/C0`, the rest 0), so the pixel
    /// colour is the albedo: the "identity lighting" of TexNet's stage.
    pub fn identity() -> Self {
        let mut coeffs = [[0.0; 3]; 9];
        coeffs[0] = [1.0 / SH_C0; 3];
        ShLighting { coeffs }
    }

    /// From 27 numbers laid out `[j * 3 + c]` (the flat form of `coeffs`).
    pub fn from_flat(flat: &[f32; 27]) -> Self {
        let mut coeffs = [[0.0; 3]; 9];
        for (j, row) in coeffs.iter_mut().enumerate() {
            row.copy_from_slice(&flat[j * 3..j * 3 + 3]);
        }
        ShLighting { coeffs }
    }

    /// The 27 numbers laid out `[j * 3 + c]`.
    pub fn to_flat(&self) -> [f32; 27] {
        let mut flat = [0.0; 27];
        for (j, row) in self.coeffs.iter().enumerate() {
            flat[j * 3..j * 3 + 3].copy_from_slice(row);
        }
        flat
    }

    /// `E_c(n) = Σ_j l_{j,c} Y_j(n)` per channel.
    pub fn irradiance(&self, n: Vec3) -> [f32; 3] {
        let y = sh_basis(n);
        let mut e = [0.0f32; 3];
        for (yj, l) in y.iter().zip(&self.coeffs) {
            for c in 0..3 {
                e[c] += yj * l[c];
            }
        }
        e
    }
}
