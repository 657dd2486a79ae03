//! The one boundary between nalgebra (our math) and glam (the math of parry and rapier). Every conversion between
//! the two lives here, so that the rest of the crate speaks nalgebra.

use nalgebra::{Point3, Vector3};

/// nalgebra → parry3d-f64 (glam `DVec3`).
pub fn to_parry_vector(v: &Vector3<f64>) -> parry3d_f64::math::Vector {
    parry3d_f64::math::Vector::new(v.x, v.y, v.z)
}

/// nalgebra point → parry3d-f64 (glam `DVec3`).
pub fn to_parry_point(p: &Point3<f64>) -> parry3d_f64::math::Vector {
    to_parry_vector(&p.coords)
}
