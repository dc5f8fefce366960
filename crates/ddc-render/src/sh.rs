//! Second-order real spherical harmonics and the Lambertian SH lighting of the paper's
//! lighting section (`sec:lighting`): the rendering function, Eq. 10 (`eq:renderingfunction`),
//! the albedo, Eq. 11 (unlabelled), and the SH irradiance, Eq. 12 (unlabelled).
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
//!
//! This is the project's one table of SH constants: the differentiable shading of
//! `ddc-learn` takes [`SH_C0`]…[`SH_C4`], [`SH_QUADRATIC_TO_BASIS`] and
//! [`SH_IDENTITY_L0`] from here.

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

/// Number of basis functions of order ≤ 2.
pub const SH_COUNT: usize = 9;

/// The coefficient `l_0` of irradiance 1 in every direction: `1 / C0` (the identity
/// lighting `I_sh` of Eq. 18, `eq:lossTexture`, has `l_0 = SH_IDENTITY_L0` per channel and
/// every other coefficient 0).
pub const SH_IDENTITY_L0: f32 = 1.0 / SH_C0;

/// Number of quadratic features of a normal, `(1, x, y, z, n_a n_b)`: see
/// [`SH_QUADRATIC_TO_BASIS`].
pub const SH_QUADRATIC_FEATURES: usize = 13;

/// The linear map `[13, 9]` from the quadratic features of a unit normal to its SH basis:
/// `Y_j(n) = Σ_f q_f(n) · SH_QUADRATIC_TO_BASIS[f][j]`, with features
/// `q = (1, x, y, z, xx, xy, xz, yx, yy, yz, zx, zy, zz)` (constant, the normal, then its
/// outer product row-major: `q[4 + 3a + b] = n_a n_b`). Every entry not listed in the module
/// table is zero; `3z² − 1` uses the constant feature for its `−C3`. Exact for unit normals
/// only (no normalisation happens), so a batched, differentiable evaluator can be one matrix
/// product.
pub const SH_QUADRATIC_TO_BASIS: [[f32; SH_COUNT]; SH_QUADRATIC_FEATURES] = {
    let mut m = [[0.0f32; SH_COUNT]; SH_QUADRATIC_FEATURES];
    const fn nn(a: usize, b: usize) -> usize {
        4 + 3 * a + b
    }
    m[0][0] = SH_C0;
    m[2][1] = SH_C1; // y
    m[3][2] = SH_C1; // z
    m[1][3] = SH_C1; // x
    m[nn(0, 1)][4] = SH_C2;
    m[nn(1, 2)][5] = SH_C2;
    m[nn(2, 2)][6] = 3.0 * SH_C3;
    m[0][6] = -SH_C3;
    m[nn(0, 2)][7] = SH_C2;
    m[nn(0, 0)][8] = SH_C4;
    m[nn(1, 1)][8] = -SH_C4;
    m
};

/// The 9 basis values `Y_j(n)` in the order of the module table. `n` is normalised first;
/// a zero (or non-finite) normal gives `Y_j(0)`, i.e. only the constant and `−C3` terms.
pub fn sh_basis(n: Vec3) -> [f32; SH_COUNT] {
    sh_basis_unit(n.normalize_or_zero().to_array())
}

/// The 9 basis values `Y_j(n)` of a normal `n = [x, y, z]` taken as it is (the caller has
/// normalised it), in the order of the module table.
pub fn sh_basis_unit(n: [f32; 3]) -> [f32; SH_COUNT] {
    let [x, y, z] = n;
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
    /// colour is the albedo: the identity lighting `I_sh` of Eq. 18 (`eq:lossTexture`).
    pub fn identity() -> Self {
        let mut coeffs = [[0.0; 3]; 9];
        coeffs[0] = [SH_IDENTITY_L0; 3];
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

    /// The mean of the rows of a light table (27 numbers per camera, as [`Self::from_flat`]):
    /// the light of a view of no fitted camera. `None` for an empty table.
    pub fn mean_of(table: &[[f32; 27]]) -> Option<Self> {
        if table.is_empty() {
            return None;
        }
        let mut mean = [0.0f32; 27];
        for row in table {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v / table.len() as f32;
            }
        }
        Some(ShLighting::from_flat(&mean))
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
