//! Craig's modified Denavit–Hartenberg link transform and the rigid frames built from it.
//!
//! **The convention, stated once for the whole crate.** Every link transform is
//!
//! ```text
//! (i-1)T(i) = Rx(α_{i-1}) · Tx(a_{i-1}) · Rz(θ_i) · Tz(d_i)
//! ```
//!
//! with angles in radians and lengths in millimetres (paper, equation 1). The measuring
//! frame {m} uses the same form with `(α_m, a_m, θ_0, d_0)`, and the Hayati term for the
//! parallel axes 2–3 is a separate `Ry(β)` between `1T2` and `2T3` (spec/kinematics.md).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform: a rotation matrix and a translation in mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Orientation of the child frame's axes, as columns, in the parent frame.
    pub rot: Matrix3<f64>,
    /// Origin of the child frame in the parent frame, mm.
    pub pos: Vector3<f64>,
}

impl Frame {
    /// The identity transform.
    pub fn identity() -> Frame {
        Frame {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }

    /// Composition `self · other`.
    #[inline]
    pub fn compose(&self, other: &Frame) -> Frame {
        Frame {
            rot: self.rot * other.rot,
            pos: self.rot * other.pos + self.pos,
        }
    }

    /// Maps a point given in the child frame (mm) into the parent frame (mm).
    #[inline]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.pos
    }

    /// A pure rotation about y by `beta` rad: the Hayati term.
    pub fn rot_y(beta: f64) -> Frame {
        let (s, c) = beta.sin_cos();
        Frame {
            rot: Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
            pos: Vector3::zeros(),
        }
    }

    /// The same transform as an nalgebra `Isometry3` (translation in mm).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix_unchecked(self.rot);
        Isometry3::from_parts(
            Translation3::from(self.pos),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }
}

/// One MDH link with its twist pre-split into sine and cosine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mdh {
    /// Link twist α_{i-1}, rad.
    pub alpha_rad: f64,
    /// Link length a_{i-1}, mm.
    pub a_mm: f64,
    /// Link offset d_i, mm.
    pub d_mm: f64,
    /// Constant added to the joint angle: θ_i = q_i + theta_offset_rad.
    pub theta_offset_rad: f64,
    sin_alpha: f64,
    cos_alpha: f64,
}

impl Mdh {
    /// A link from its four parameters (rad, mm, mm, rad).
    pub fn new(alpha_rad: f64, a_mm: f64, d_mm: f64, theta_offset_rad: f64) -> Mdh {
        let (sin_alpha, cos_alpha) = alpha_rad.sin_cos();
        Mdh {
            alpha_rad,
            a_mm,
            d_mm,
            theta_offset_rad,
            sin_alpha,
            cos_alpha,
        }
    }

    /// The link transform at joint angle `q_rad` (rad), with θ = q + offset.
    #[inline]
    pub fn transform(&self, q_rad: f64) -> Frame {
        let (st, ct) = (q_rad + self.theta_offset_rad).sin_cos();
        let (sa, ca) = (self.sin_alpha, self.cos_alpha);
        Frame {
            rot: Matrix3::new(ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca),
            pos: Vector3::new(self.a_mm, -sa * self.d_mm, ca * self.d_mm),
        }
    }
}

impl Mdh {
    /// `parent · self.transform(q_rad)`, exploiting the link transform's zeros: about 30
    /// multiplications instead of 36.
    #[inline]
    pub fn compose_onto(&self, parent: &Frame, q_rad: f64) -> Frame {
        let (st, ct) = (q_rad + self.theta_offset_rad).sin_cos();
        self.compose_onto_trig(parent, st, ct)
    }

    /// `parent · self.transform(q)` given `sin θ` and `cos θ` of θ = q + offset.
    #[inline]
    pub fn compose_onto_trig(&self, parent: &Frame, st: f64, ct: f64) -> Frame {
        let (sa, ca) = (self.sin_alpha, self.cos_alpha);
        let f0 = parent.rot.column(0);
        let f1 = parent.rot.column(1);
        let f2 = parent.rot.column(2);
        let u = f1 * ca + f2 * sa;
        let z = f2 * ca - f1 * sa;
        let x = f0 * ct + u * st;
        let y = u * ct - f0 * st;
        Frame {
            rot: Matrix3::from_columns(&[x, y, z]),
            pos: parent.pos + f0 * self.a_mm + z * self.d_mm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rx(a: f64) -> Matrix3<f64> {
        *Rotation3::from_axis_angle(&Vector3::x_axis(), a).matrix()
    }
    fn rz(a: f64) -> Matrix3<f64> {
        *Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix()
    }

    #[test]
    fn closed_form_equals_product_of_elementary_motions() {
        let link = Mdh::new(0.3, 70.0, 302.0, 0.1);
        let q = -0.7;
        let f = link.transform(q);
        // Rx(α)·Tx(a)·Rz(θ)·Tz(d)
        let rot = rx(0.3) * rz(q + 0.1);
        let pos =
            rx(0.3) * (Vector3::new(70.0, 0.0, 0.0) + rz(q + 0.1) * Vector3::new(0.0, 0.0, 302.0));
        assert!((f.rot - rot).norm() < 1e-14);
        assert!((f.pos - pos).norm() < 1e-12);
    }

    #[test]
    fn compose_onto_equals_the_plain_product() {
        let parent = Mdh::new(0.7, 3.0, -4.0, 0.2).transform(1.1);
        let link = Mdh::new(-1.3, 70.0, 302.0, 0.4);
        let a = link.compose_onto(&parent, -0.6);
        let b = parent.compose(&link.transform(-0.6));
        assert!((a.rot - b.rot).norm() < 1e-14);
        assert!((a.pos - b.pos).norm() < 1e-12);
    }

    #[test]
    fn isometry_round_trip_preserves_the_transform() {
        let f = Mdh::new(-1.2, 10.0, 20.0, 0.4).transform(0.9);
        let iso = f.to_isometry();
        let p = Vector3::new(1.0, -2.0, 3.0);
        let a = f.transform_point(&p);
        let b = iso.transform_point(&p.into()).coords;
        assert!((a - b).norm() < 1e-12);
    }
}
