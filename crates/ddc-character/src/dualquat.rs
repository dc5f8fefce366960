//! Unit dual quaternions for rigid transforms (Kavan et al. 2007), used by dual-quaternion
//! skinning (paper Eq. 3, `eq:vi`).

use glam::{Affine3A, Mat4, Quat, Vec3};
use std::ops::{Add, Mul, Neg};

/// A dual quaternion q = real + ε·dual. A unit one encodes the rigid transform
/// p ↦ R(real)·p + t with t = 2·(dual · conj(real)).xyz.
///
/// Blending sums weighted dual quaternions component-wise ([`Add`], [`Mul<f32>`]) and then
/// [`DualQuat::normalize`]s; the sum is **not** a unit dual quaternion until then.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualQuat {
    /// Rotation part (unit after normalisation).
    pub real: Quat,
    /// Translation part: ½·t·real (as a pure quaternion t).
    pub dual: Quat,
}

impl DualQuat {
    /// The identity transform.
    pub const IDENTITY: DualQuat = DualQuat {
        real: Quat::IDENTITY,
        dual: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
    };
    /// All components zero: the neutral element of blending sums.
    pub const ZERO: DualQuat = DualQuat {
        real: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
        dual: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
    };

    /// The rigid transform p ↦ rotation·p + translation.
    pub fn from_rotation_translation(rotation: Quat, translation: Vec3) -> DualQuat {
        let t = Quat::from_xyzw(translation.x, translation.y, translation.z, 0.0);
        DualQuat {
            real: rotation,
            dual: (t * rotation) * 0.5,
        }
    }

    /// The rigid part of an affine transform. A linear part with scale (e.g. a glTF inverse
    /// bind matrix with scale) keeps only its rotation: dual quaternions carry no scale.
    pub fn from_affine(a: &Affine3A) -> DualQuat {
        let (_, rotation, translation) = a.to_scale_rotation_translation();
        DualQuat::from_rotation_translation(rotation.normalize(), translation)
    }

    /// The same transform from a 4×4 matrix (see [`DualQuat::from_affine`]).
    pub fn from_mat4(m: &Mat4) -> DualQuat {
        DualQuat::from_affine(&Affine3A::from_mat4(*m))
    }

    /// Divides by |real| and removes the dual part's component along real (so real·dual = 0),
    /// giving a unit dual quaternion. A zero real part yields the identity.
    pub fn normalize(self) -> DualQuat {
        let n = self.real.length();
        if n.is_nan() || n <= 1e-12 {
            return DualQuat::IDENTITY;
        }
        let real = self.real * (1.0 / n);
        let dual = self.dual * (1.0 / n);
        DualQuat {
            real,
            dual: dual - real * real.dot(dual),
        }
    }

    /// The rotation (of a unit dual quaternion).
    pub fn rotation(&self) -> Quat {
        self.real
    }

    /// The translation t = 2·(dual · conj(real)).xyz (of a unit dual quaternion).
    pub fn translation(&self) -> Vec3 {
        let t = (self.dual * self.real.conjugate()) * 2.0;
        Vec3::new(t.x, t.y, t.z)
    }

    /// R·p + t (of a unit dual quaternion).
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.real * p + self.translation()
    }

    /// R·v: directions and normals ignore the translation.
    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.real * v
    }

    /// The transform as an affine matrix (of a unit dual quaternion).
    pub fn to_affine(&self) -> Affine3A {
        Affine3A::from_rotation_translation(self.real, self.translation())
    }

    /// The transform as a 4×4 matrix (of a unit dual quaternion).
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from(self.to_affine())
    }

    /// Composition: `(a * b).transform_point(p) == a.transform_point(b.transform_point(p))`.
    pub fn compose(&self, other: &DualQuat) -> DualQuat {
        DualQuat {
            real: self.real * other.real,
            dual: self.real * other.dual + self.dual * other.real,
        }
    }

    /// Weighted blend of `(transform, weight)` pairs with the antipodality fix: each quaternion
    /// whose real part points away from the **first** one's (the sign reference) is negated
    /// before summing; the sum is normalised. An empty list gives the identity.
    pub fn blend(items: impl IntoIterator<Item = (DualQuat, f32)>) -> DualQuat {
        let mut it = items.into_iter();
        let Some((q0, w0)) = it.next() else {
            return DualQuat::IDENTITY;
        };
        let mut acc = q0 * w0;
        for (q, w) in it {
            let w = if q.real.dot(q0.real) < 0.0 { -w } else { w };
            acc = acc + q * w;
        }
        acc.normalize()
    }
}

impl Add for DualQuat {
    type Output = DualQuat;
    fn add(self, o: DualQuat) -> DualQuat {
        DualQuat {
            real: self.real + o.real,
            dual: self.dual + o.dual,
        }
    }
}

impl Mul<f32> for DualQuat {
    type Output = DualQuat;
    fn mul(self, s: f32) -> DualQuat {
        DualQuat {
            real: self.real * s,
            dual: self.dual * s,
        }
    }
}

impl Neg for DualQuat {
    type Output = DualQuat;
    /// The same rigid transform (q and −q are antipodal representatives).
    fn neg(self) -> DualQuat {
        self * -1.0
    }
}
