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

/// A rapier (f32 glam) pose as an nalgebra isometry.
pub fn isometry_from_rapier(pose: &rapier3d::math::Pose) -> nalgebra::Isometry3<f64> {
    let t = pose.translation;
    let r = pose.rotation;
    let rotation = nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
        r.w as f64, r.x as f64, r.y as f64, r.z as f64,
    ));
    nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(t.x as f64, t.y as f64, t.z as f64), rotation)
}

/// An nalgebra isometry as a rapier (f32 glam) pose.
pub fn rapier_from_isometry(iso: &nalgebra::Isometry3<f64>) -> rapier3d::math::Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    rapier3d::math::Pose::from_parts(
        rapier3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        rapier3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
    )
}

/// An nalgebra vector as a rapier (f32 glam) vector.
pub fn rapier_vector(v: &Vector3<f64>) -> rapier3d::math::Vector {
    rapier3d::math::Vector::new(v.x as f32, v.y as f32, v.z as f32)
}
