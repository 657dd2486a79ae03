//! The robot: an immutable [`RobotModel`] read from a URDF (links, joints, axes, limits, named frames, primitive
//! shapes), [`KinematicsData`] buffers, forward kinematics and geometric Jacobians ([`kinematics`]), and the
//! [`Arm`]: which joints the controller drives, its tool frame and fingertips (Pinocchio-style model/data split).

pub mod kinematics;
pub mod model;

use std::path::PathBuf;

pub use kinematics::{KinematicsData, forward_kinematics, jacobian, jacobian_into, point_in_world};
pub use model::{Joint, JointId, JointKind, Link, LinkId, LinkShape, RobotModel, Shape};

/// The pose of a robot mounted at `position` and turned by `yaw` about the world's z axis.
pub fn mount_pose(position: [f64; 3], yaw: f64) -> nalgebra::Isometry3<f64> {
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(position[0], position[1], position[2]),
        nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw),
    )
}

/// Errors of reading a robot description.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot read the file", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: not a readable URDF: {message}", path.display())]
    Urdf { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("the robot has no link `{name}` (needed as {role})")]
    UnknownFrame { name: String, role: &'static str },
}

/// The part of the model the controller uses: the joints from the root to the tool (the arm), the tool frame, the
/// fingertip frames, and the remaining movable joints (the gripper's).
#[derive(Clone, Debug)]
pub struct Arm {
    /// The arm's joints, root first; the controller's variables.
    pub joints: Vec<JointId>,
    pub tool: LinkId,
    pub fingertips: Vec<LinkId>,
    /// Every movable joint not on the arm.
    pub gripper_joints: Vec<JointId>,
}

impl Arm {
    pub fn new(model: &RobotModel, tool: &str, fingertips: &[&str]) -> Result<Arm, Error> {
        let find = |name: &str, role| model.link_id(name).ok_or(Error::UnknownFrame { name: name.into(), role });
        let tool = find(tool, "the tool frame")?;
        let fingertips = fingertips.iter().map(|f| find(f, "a fingertip frame")).collect::<Result<Vec<_>, _>>()?;
        let joints = model.chain(tool);
        let gripper_joints = (0..model.joints().len() as u16)
            .map(JointId)
            .filter(|j| model.joint(*j).coordinate.is_some() && !joints.contains(j))
            .collect();
        Ok(Arm { joints, tool, fingertips, gripper_joints })
    }

    /// A full configuration: `arm` for the arm joints (in [`Arm::joints`] order), zero for the others.
    pub fn configuration(&self, model: &RobotModel, arm: &[f64]) -> Vec<f64> {
        let mut q = vec![0.0; model.coordinate_count()];
        for (c, &v) in self.coordinates(model).zip(arm) {
            q[c] = v;
        }
        q
    }

    /// The arm joints' coordinates within a full configuration vector.
    pub fn coordinates<'a>(&'a self, model: &'a RobotModel) -> impl Iterator<Item = usize> + 'a {
        self.joints.iter().map(|j| model.joint(*j).coordinate.expect("arm joints move"))
    }
}
