//! The two normalisations of a motion window (paper Sec. 3.2).
//!
//! With S_f = {θ_f, α_f, z_f} and the current frame t (the window's last row):
//! - **geometry** (M̂, input of EGNet and DeltaNet): ẑ_t = 0, ẑ_t' = z_t' − z_t and
//!   α̂_y,t = 0, α̂_y,t' = α_y,t' − α_y,t, all other DOFs unchanged;
//! - **texture** (M̃, input of TexNet): translation only, ẑ_t' = z_t' − z_t; the heading is
//!   kept because view- and light-dependent appearance depends on it.
//!
//! Both act on DOF values (the paper's α and z are DOFs of the skeleton). A DOF weight w (e.g.
//! Skeletool's `Root_ry 3`) is linear, so subtracting DOF values subtracts joint angles.
//!
//! **Translation frame.** The paper only subtracts translations
//! ([`TranslationFrame::World`], the default). Then the geometry input is invariant to a global
//! translation of the whole motion, and to a global y rotation only while the root does not
//! move within the window: rotating a walking motion by φ about y rotates the relative
//! translations z_t' − z_t by φ too, while α̂_y is already invariant. [`TranslationFrame::Heading`]
//! additionally expresses the relative translation in the heading frame of frame t,
//! ẑ_t' = R_y(α_y,t)⁻¹ (z_t' − z_t), which makes the geometry input invariant to any global
//! y rotation; it needs the y joint to be the outermost root rotation
//! ([`RootDofs::y_is_outermost`]) and an invertible DOF→translation map. The texture
//! normalisation never rotates (its heading is meant to stay).
//!
//! **Wrapping.** The paper does not wrap α̂_y. With [`NormaliseConfig::wrap_rotation_y`] the
//! difference is wrapped to (−π, π] (DOF units): for integer DOF weights the posed skeleton is
//! the same, and networks fed raw DOFs (the FC baseline) see no 2π jumps from wrapped capture
//! angles.

use crate::error::{MotionError, Result};
use crate::root::RootDofs;
use crate::window::{check_shape, Window};
use ddc_core::{JointKind, Skeleton};
use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::f32::consts::{PI, TAU};

/// Which normalisation to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Target {
    /// M̂: translation and y rotation relative to the current frame (EGNet, DeltaNet).
    Geometry,
    /// M̃: translation only (TexNet).
    Texture,
}

/// The frame the geometry normalisation expresses relative translations in (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TranslationFrame {
    /// ẑ_t' = z_t' − z_t in world axes, as the paper does.
    #[default]
    World,
    /// ẑ_t' = R_y(α_y,t)⁻¹ (z_t' − z_t): relative to the current heading.
    Heading,
}

/// Options of the normalisation; the default is the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct NormaliseConfig {
    /// How relative translations are expressed (geometry only).
    pub translation_frame: TranslationFrame,
    /// Wrap α̂_y to (−π, π] (DOF units).
    pub wrap_rotation_y: bool,
}

/// The DOF ↔ world maps [`TranslationFrame::Heading`] needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HeadingMap {
    /// World translation per unit of the three translation DOFs (columns x, y, z DOFs).
    dof_to_world: Mat3,
    world_to_dof: Mat3,
    /// The y joint's unit axis (±y) and the DOF weight: heading = R(axis, weight · dof).
    axis: Vec3,
    weight: f32,
}

/// Normalises windows of one skeleton (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Normaliser {
    root: RootDofs,
    config: NormaliseConfig,
    dof_count: usize,
    heading: Option<HeadingMap>,
}

impl Normaliser {
    /// Checks `root` against `skeleton` and, for [`TranslationFrame::Heading`], that the
    /// heading is the outermost root rotation and the translation DOFs are invertible.
    pub fn new(skeleton: &Skeleton, root: RootDofs, config: NormaliseConfig) -> Result<Self> {
        root.validate(skeleton)?;
        let heading = match config.translation_frame {
            TranslationFrame::World => None,
            TranslationFrame::Heading => Some(heading_map(skeleton, &root)?),
        };
        Ok(Normaliser {
            root,
            config,
            dof_count: skeleton.dofs.len(),
            heading,
        })
    }

    /// The root DOFs it normalises.
    pub fn root(&self) -> &RootDofs {
        &self.root
    }

    /// Its options.
    pub fn config(&self) -> NormaliseConfig {
        self.config
    }

    /// Normalises `raw` into `out` (same F and D = the skeleton's DOF count; no allocation).
    pub fn normalise_into(&self, raw: &Window, target: Target, out: &mut Window) -> Result<()> {
        check_shape(raw, out)?;
        crate::error::check_len("window dofs vs skeleton", self.dof_count, raw.dof_count())?;
        out.copy_from(raw)?;
        let cur = raw.current();
        let tr = self.root.translation;
        let ry = self.root.rotation_y;
        let cur_t = Vec3::new(cur[tr[0]], cur[tr[1]], cur[tr[2]]);
        let cur_ry = cur[ry];
        // Inverse heading of frame t, as a rotation of world vectors, when asked for.
        let unrotate = match (target, self.heading) {
            (Target::Geometry, Some(h)) => {
                Some((h, Quat::from_axis_angle(h.axis, -h.weight * cur_ry)))
            }
            _ => None,
        };
        let d = raw.dof_count();
        for row in out.values_mut().chunks_exact_mut(d) {
            let mut dt = Vec3::new(row[tr[0]], row[tr[1]], row[tr[2]]) - cur_t;
            if let Some((h, q)) = unrotate {
                dt = h.world_to_dof * (q * (h.dof_to_world * dt));
            }
            for a in 0..3 {
                row[tr[a]] = dt[a];
            }
            if target == Target::Geometry {
                let mut da = row[ry] - cur_ry;
                if self.config.wrap_rotation_y {
                    da = wrap_pi(da);
                }
                row[ry] = da;
            }
        }
        Ok(())
    }

    /// [`Normaliser::normalise_into`], allocating the result.
    pub fn normalise(&self, raw: &Window, target: Target) -> Result<Window> {
        let mut out = Window::new(raw.frames_before(), raw.dof_count());
        self.normalise_into(raw, target, &mut out)?;
        Ok(out)
    }
}

/// x wrapped to (−π, π].
fn wrap_pi(x: f32) -> f32 {
    let y = x - TAU * (x / TAU).round();
    if y <= -PI {
        y + TAU
    } else {
        y
    }
}

fn heading_map(skeleton: &Skeleton, root: &RootDofs) -> Result<HeadingMap> {
    if !root.y_is_outermost(skeleton) {
        return Err(MotionError::Root(
            "heading-frame translation needs the y rotation to be the outermost root rotation"
                .into(),
        ));
    }
    let (j, weight) = root
        .heading_joint(skeleton)
        .ok_or_else(|| MotionError::Root("rotation_y drives no single ±y joint".into()))?;
    let mut cols = [Vec3::ZERO; 3];
    for (a, &d) in root.translation.iter().enumerate() {
        for &(jj, w) in &skeleton.dofs[d].joints {
            let joint = &skeleton.joints[jj];
            if joint.kind != JointKind::Prismatic {
                return Err(MotionError::Root(format!(
                    "translation dof {d} drives revolute joint `{}`",
                    joint.name
                )));
            }
            cols[a] += joint.axis.normalize_or_zero() * w;
        }
    }
    let dof_to_world = Mat3::from_cols(cols[0], cols[1], cols[2]);
    let det = dof_to_world.determinant();
    if !det.is_finite() || det.abs() < 1e-12 {
        return Err(MotionError::Root(
            "the translation dofs do not span x, y and z".into(),
        ));
    }
    Ok(HeadingMap {
        dof_to_world,
        world_to_dof: dof_to_world.inverse(),
        axis: skeleton.joints[j].axis.normalize_or_zero(),
        weight,
    })
}

#[cfg(test)]
mod tests {
    use super::wrap_pi;
    use std::f32::consts::PI;

    #[test]
    fn wrap_into_half_open_interval() {
        for (x, want) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (2.0 * PI + 0.5, 0.5),
        ] {
            let got = wrap_pi(x);
            assert!((got - want).abs() < 1e-5, "wrap({x}) = {got}, want {want}");
        }
    }
}
