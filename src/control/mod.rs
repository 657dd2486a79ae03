//! The constrained kinematic controller (Pereira & Adorno §IV; Marinho, Adorno, Harada & Mitsuishi 2019).
pub mod controller;
pub mod primitives;
pub mod qp;
pub mod skills;

pub use controller::{Clearance, Controller, Obstacle, Target, Tick};
pub use qp::QpStatus;
