//! Forward kinematics and geometric Jacobians over a [`RobotModel`], with all buffers in [`KinematicsData`].
//!
//! For a joint `j` with parent link `p`, child link `c`, fixed offset `p_T_j` and unit axis `a`:
//! `world_T_c = world_T_p · p_T_j · Rot(a, q_j)`, or `· Trans(a q_j)` for a prismatic joint (URDF: the child frame
//! is the joint frame). The geometric Jacobian of a point `t` attached to a link, for the joints `columns`, has for
//! each revolute joint `j` on the link's chain the column `[z_j × (t − o_j); z_j]` (translation rows first), with
//! `z_j` the joint axis and `o_j` its origin in the world, and for each prismatic joint `[z_j; 0]`; joints off the
//! chain give zero columns.

use nalgebra::{Isometry3, Matrix6xX, Point3, Translation3, UnitQuaternion, Vector3};

use super::model::{JointId, JointKind, LinkId, RobotModel};

/// Mutable kinematic state: the configuration and every link's pose. Owned by one place (the episode loop).
#[derive(Clone, Debug)]
pub struct KinematicsData {
    /// Where the root link is (the robot mount).
    pub world_from_root: Isometry3<f64>,
    q: Vec<f64>,
    world_from_link: Vec<Isometry3<f64>>,
}

impl KinematicsData {
    /// Buffers for `model`, at the zero configuration with the root at the world origin. Call
    /// [`forward_kinematics`] before reading poses.
    pub fn new(model: &RobotModel) -> KinematicsData {
        KinematicsData {
            world_from_root: Isometry3::identity(),
            q: vec![0.0; model.coordinate_count()],
            world_from_link: vec![Isometry3::identity(); model.links().len()],
        }
    }

    /// The configuration of the last [`forward_kinematics`] call.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    pub fn world_from_link(&self, link: LinkId) -> &Isometry3<f64> {
        &self.world_from_link[link.index()]
    }
}

/// Poses of every link at configuration `q` (one coordinate per movable joint, in model order).
pub fn forward_kinematics(model: &RobotModel, data: &mut KinematicsData, q: &[f64]) {
    assert_eq!(q.len(), model.coordinate_count(), "one coordinate per movable joint");
    data.q.copy_from_slice(q);
    data.world_from_link[model.root().index()] = data.world_from_root;
    for &j in model.topological_joints() {
        let joint = model.joint(j);
        let motion = match (joint.kind, joint.coordinate) {
            (JointKind::Fixed, _) | (_, None) => Isometry3::identity(),
            (JointKind::Prismatic { .. }, Some(i)) => {
                Isometry3::from_parts(Translation3::from(joint.axis.into_inner() * q[i]), UnitQuaternion::identity())
            }
            (_, Some(i)) => {
                Isometry3::from_parts(Default::default(), UnitQuaternion::from_axis_angle(&joint.axis, q[i]))
            }
        };
        let world_from_parent = data.world_from_link[joint.parent.index()];
        data.world_from_link[joint.child.index()] = world_from_parent * joint.parent_from_joint * motion;
    }
}

/// World position of a point given in a link's frame.
pub fn point_in_world(data: &KinematicsData, link: LinkId, point_in_link: &Point3<f64>) -> Point3<f64> {
    data.world_from_link(link) * point_in_link
}

/// The geometric Jacobian (6 × `columns.len()`, translation rows then rotation rows) of the point
/// `point_in_world`, attached to `link`, with respect to the joints `columns`. Writes into `out`.
pub fn jacobian_into(
    model: &RobotModel,
    data: &KinematicsData,
    link: LinkId,
    point_in_world: &Point3<f64>,
    columns: &[JointId],
    out: &mut Matrix6xX<f64>,
) {
    assert_eq!(out.ncols(), columns.len());
    out.fill(0.0);
    let mut current = link;
    while let Some(j) = model.link(current).parent_joint {
        let joint = model.joint(j);
        if let Some(column) = columns.iter().position(|&c| c == j) {
            // The child frame is the joint frame after its motion; the axis is fixed in it.
            let world_from_joint = data.world_from_link(joint.child);
            let z: Vector3<f64> = world_from_joint.rotation * joint.axis.into_inner();
            if joint.kind.is_prismatic() {
                // A translation moves every point of the child along the axis and turns nothing.
                out.fixed_view_mut::<3, 1>(0, column).copy_from(&z);
            } else {
                let origin = world_from_joint.translation.vector;
                let linear = z.cross(&(point_in_world.coords - origin));
                out.fixed_view_mut::<3, 1>(0, column).copy_from(&linear);
                out.fixed_view_mut::<3, 1>(3, column).copy_from(&z);
            }
        }
        current = joint.parent;
    }
}

/// [`jacobian_into`], allocating the result.
pub fn jacobian(
    model: &RobotModel,
    data: &KinematicsData,
    link: LinkId,
    point_in_world: &Point3<f64>,
    columns: &[JointId],
) -> Matrix6xX<f64> {
    let mut out = Matrix6xX::zeros(columns.len());
    jacobian_into(model, data, link, point_in_world, columns, &mut out);
    out
}
