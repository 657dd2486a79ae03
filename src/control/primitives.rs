//! Geometric primitives of the vector-field inequalities and their distance Jacobians (Marinho et al. 2019).
//!
//! * Point–static-plane: `d = ⟨t, n⟩ − d_π` (signed, positive on the normal's side), `J_d = nᵀ J_t`. The distance
//!   itself comes from parry's `HalfSpace` query.
//! * Point–static-line (line through `p` with unit direction `l`, moment `m = p × l`): the squared distance
//!   `D = ‖t × l − m‖²` and `J_D = 2 (t × l − m)ᵀ [l]×ᵀ J_t`; squared to stay smooth on the line itself. Parry has no
//!   infinite line, so this one is written out.
//!
//! `J_t` is the 3 × n translation Jacobian of the point `t`.

use nalgebra::{Matrix3xX, Point3, RowDVector, Unit, Vector3};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::HalfSpace;

use crate::convert;

/// A static plane `{x : ⟨x, n⟩ = offset}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Unit<Vector3<f64>>,
    pub offset: f64,
}

impl Plane {
    /// The plane through `point` with unit normal `normal`.
    pub fn through(point: &Point3<f64>, normal: Unit<Vector3<f64>>) -> Plane {
        Plane { normal, offset: normal.dot(&point.coords) }
    }

    /// Signed distance of `t`: positive on the side the normal points to.
    pub fn signed_distance(&self, t: &Point3<f64>) -> f64 {
        // parry's half-space is the solid side `⟨x, n⟩ ≤ 0` of a plane through its pose's origin; with the
        // pose at `offset · n` and `solid = false`, the distance is positive outside, i.e. on the normal's side.
        let origin = self.normal.into_inner() * self.offset;
        let pose = parry3d_f64::math::Pose::from_translation(convert::to_parry_vector(&origin));
        HalfSpace::new(convert::to_parry_vector(&self.normal)).distance_to_point(
            &pose,
            convert::to_parry_point(t),
            false,
        )
    }

    /// `J_d = nᵀ J_t`.
    pub fn distance_jacobian(&self, translation_jacobian: &Matrix3xX<f64>) -> RowDVector<f64> {
        self.normal.transpose() * translation_jacobian
    }
}

/// A static line through `point` with unit `direction`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub point: Point3<f64>,
    pub direction: Unit<Vector3<f64>>,
}

impl Line {
    fn moment(&self) -> Vector3<f64> {
        self.point.coords.cross(&self.direction)
    }

    /// `t × l − m`: a vector whose length is the distance of `t` to the line.
    fn residual(&self, t: &Point3<f64>) -> Vector3<f64> {
        t.coords.cross(&self.direction) - self.moment()
    }

    /// `D = ‖t × l − m‖²`.
    pub fn squared_distance(&self, t: &Point3<f64>) -> f64 {
        self.residual(t).norm_squared()
    }

    /// `J_D = 2 (t × l − m)ᵀ [l]×ᵀ J_t`.
    pub fn squared_distance_jacobian(&self, t: &Point3<f64>, translation_jacobian: &Matrix3xX<f64>) -> RowDVector<f64> {
        let skew_transpose = self.direction.cross_matrix().transpose();
        (2.0 * self.residual(t).transpose() * skew_transpose) * translation_jacobian
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of a scalar field along each coordinate of `t`, as the Jacobian for `J_t = I`.
    fn numeric_gradient(f: impl Fn(&Point3<f64>) -> f64, t: &Point3<f64>) -> RowDVector<f64> {
        let h = 1e-6;
        RowDVector::from_iterator(
            3,
            (0..3).map(|i| {
                let mut plus = *t;
                let mut minus = *t;
                plus[i] += h;
                minus[i] -= h;
                (f(&plus) - f(&minus)) / (2.0 * h)
            }),
        )
    }

    #[test]
    fn plane_distance_is_signed_and_its_jacobian_is_the_normal() {
        let plane = Plane::through(&Point3::new(0.0, 0.0, 0.75), Vector3::z_axis());
        assert!((plane.signed_distance(&Point3::new(0.3, -0.2, 0.80)) - 0.05).abs() < 1e-12);
        assert!((plane.signed_distance(&Point3::new(0.3, -0.2, 0.70)) + 0.05).abs() < 1e-12);
        let tilted = Plane::through(&Point3::new(0.1, 0.2, 0.3), Unit::new_normalize(Vector3::new(1.0, -2.0, 0.5)));
        let t = Point3::new(0.4, -0.1, 0.9);
        let numeric = numeric_gradient(|p| tilted.signed_distance(p), &t);
        let analytic = tilted.distance_jacobian(&Matrix3xX::identity(3));
        assert!((numeric - analytic).norm() < 1e-8);
    }

    #[test]
    fn squared_line_distance_and_its_jacobian_match_finite_differences() {
        let line =
            Line { point: Point3::new(0.3, 0.1, 0.0), direction: Unit::new_normalize(Vector3::new(0.2, 0.1, 1.0)) };
        let t = Point3::new(0.5, -0.2, 0.4);
        // Distance to the line, computed another way: the component of (t − p) orthogonal to l.
        let v = t - line.point;
        let orthogonal = v - line.direction.into_inner() * line.direction.dot(&v);
        assert!((line.squared_distance(&t) - orthogonal.norm_squared()).abs() < 1e-12);
        let numeric = numeric_gradient(|p| line.squared_distance(p), &t);
        let analytic = line.squared_distance_jacobian(&t, &Matrix3xX::identity(3));
        assert!((&numeric - &analytic).norm() < 1e-7, "{numeric} vs {analytic}");
    }
}
