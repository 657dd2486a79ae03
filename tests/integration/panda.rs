//! The Panda model (assets/panda/panda.urdf): its forward kinematics against Franka's published poses, its limits,
//! its prismatic fingers, and the physics loader's view of it.

use std::f64::consts::PI;
use std::path::PathBuf;

use ltl_twin::robot::{self, JointKind, KinematicsData, RobotModel};
use nalgebra::{Matrix3, Point3, Vector3};

fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/panda/panda.urdf")
}

fn panda_model() -> RobotModel {
    RobotModel::from_urdf(&urdf_path()).unwrap()
}

/// Franka's "ready" pose (REFERENCE §7).
const READY: [f64; 7] = [0.0, -PI / 4.0, 0.0, -3.0 * PI / 4.0, 0.0, PI / 2.0, PI / 4.0];

/// A full configuration: the seven arm joints, then both fingers at `finger` (m).
fn configuration(model: &RobotModel, arm: &[f64; 7], finger: f64) -> Vec<f64> {
    let mut q = vec![0.0; model.coordinate_count()];
    for (i, v) in arm.iter().enumerate() {
        q[model.joint(model.joint_id(&format!("panda_joint{}", i + 1)).unwrap()).coordinate.unwrap()] = *v;
    }
    for name in ["panda_finger_joint1", "panda_finger_joint2"] {
        q[model.joint(model.joint_id(name).unwrap()).coordinate.unwrap()] = finger;
    }
    q
}

fn frame(model: &RobotModel, data: &KinematicsData, name: &str) -> nalgebra::Isometry3<f64> {
    *data.world_from_link(model.link_id(name).unwrap())
}

#[test]
fn the_panda_urdf_puts_the_flange_and_the_tcp_where_franka_publishes_them() {
    let model = panda_model();
    let mut data = KinematicsData::new(&model);
    robot::forward_kinematics(&model, &mut data, &configuration(&model, &READY, 0.04));
    let flange = frame(&model, &data, "panda_link8");
    let tcp = frame(&model, &data, "panda_hand_tcp");
    let within = |a: Vector3<f64>, b: [f64; 3], what: &str| {
        let d = (a - Vector3::from(b)).norm();
        assert!(d < 1e-4, "{what}: {:.4} mm from Franka's figure ({a:?})", d * 1e3);
    };
    within(flange.translation.vector, [0.30689, 0.0, 0.59028], "flange at ready");
    within(tcp.translation.vector, [0.30689, 0.0, 0.48688], "TCP at ready");
    let down = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let rotation = tcp.rotation.to_rotation_matrix().into_inner();
    assert!((rotation - down).norm() < 1e-6, "gripper straight down at ready: {rotation}");
    robot::forward_kinematics(&model, &mut data, &configuration(&model, &[0.0; 7], 0.0));
    within(frame(&model, &data, "panda_link8").translation.vector, [0.088, 0.0, 0.926], "flange at q = 0");
}

#[test]
fn the_panda_urdf_has_frankas_limits_speeds_and_two_mirrored_prismatic_fingers() {
    let model = panda_model();
    let limits = [
        (-2.8973, 2.8973),
        (-1.7628, 1.7628),
        (-2.8973, 2.8973),
        (-3.0718, -0.0698),
        (-2.8973, 2.8973),
        (-0.0175, 3.7525),
        (-2.8973, 2.8973),
    ];
    for (i, &(lower, upper)) in limits.iter().enumerate() {
        let joint = model.joint(model.joint_id(&format!("panda_joint{}", i + 1)).unwrap());
        assert_eq!(joint.kind, JointKind::Revolute { lower, upper }, "{}", joint.name);
        assert_eq!(joint.max_velocity, if i < 4 { 2.175 } else { 2.61 }, "{}", joint.name);
        assert_eq!(joint.max_effort, if i < 4 { 87.0 } else { 12.0 }, "{}", joint.name);
    }
    assert_eq!(model.coordinate_count(), 9, "seven arm joints and two fingers");
    let mut data = KinematicsData::new(&model);
    for name in ["panda_finger_joint1", "panda_finger_joint2"] {
        let joint = model.joint(model.joint_id(name).unwrap());
        assert_eq!(joint.kind, JointKind::Prismatic { lower: 0.0, upper: 0.04 }, "{name}");
        assert_eq!((joint.max_velocity, joint.max_effort), (0.2, 100.0), "{name}");
    }
    // The fingers move apart along the hand's y: opening = 2q, the pads' inner faces touching at 0.
    for q in [0.0, 0.013, 0.04] {
        robot::forward_kinematics(&model, &mut data, &configuration(&model, &READY, q));
        let hand_from_world = frame(&model, &data, "panda_hand").inverse();
        let left =
            hand_from_world.transform_point(&Point3::from(frame(&model, &data, "panda_leftfinger").translation.vector));
        let right = hand_from_world
            .transform_point(&Point3::from(frame(&model, &data, "panda_rightfinger").translation.vector));
        assert!((left.coords - Vector3::new(0.0, q, 0.0584)).norm() < 1e-12, "{left:?}");
        assert!((right.coords - Vector3::new(0.0, -q, 0.0584)).norm() < 1e-12, "{right:?}");
    }
    let mass: f64 = model.links().iter().map(|l| l.mass).sum();
    assert!((mass - 17.45).abs() < 0.05, "about 17.45 kg in all: {mass}");
}

#[test]
fn prismatic_finger_jacobians_match_central_finite_differences() {
    let model = panda_model();
    let mut data = KinematicsData::new(&model);
    let tip = model.link_id("panda_leftfinger_tip").unwrap();
    let mut columns: Vec<_> = (1..=7).map(|i| model.joint_id(&format!("panda_joint{i}")).unwrap()).collect();
    columns.push(model.joint_id("panda_finger_joint1").unwrap());
    let q = configuration(&model, &[0.3, -0.5, 0.2, -2.0, 0.4, 1.6, 0.1], 0.02);
    robot::forward_kinematics(&model, &mut data, &q);
    let point = Point3::from(data.world_from_link(tip).translation.vector);
    let analytic = robot::jacobian(&model, &data, tip, &point, &columns);
    let h = 1e-6;
    for (k, &j) in columns.iter().enumerate() {
        let c = model.joint(j).coordinate.unwrap();
        let mut at = |delta: f64| {
            let mut q2 = q.clone();
            q2[c] += delta;
            robot::forward_kinematics(&model, &mut data, &q2);
            *data.world_from_link(tip)
        };
        let (plus, minus) = (at(h), at(-h));
        let linear = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
        let angular = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
        assert!((analytic.column(k).fixed_rows::<3>(0) - linear).norm() < 1e-6, "column {k} translation");
        assert!((analytic.column(k).fixed_rows::<3>(3) - angular).norm() < 1e-6, "column {k} rotation");
    }
}

#[test]
fn the_panda_urdf_loads_in_rapier_with_nine_dofs_and_the_same_hand_pose() {
    use rapier3d::prelude::*;
    use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
    let options = UrdfLoaderOptions { make_roots_fixed: true, ..Default::default() };
    let (robot, urdf) = UrdfRobot::from_file(urdf_path(), options, None).unwrap();
    // The empty frames (flange, TCP, pad centres) are squeezed out; link0-7, the hand and two fingers remain.
    assert_eq!(urdf.links.len(), 15);
    assert_eq!(robot.links.len(), 11);
    let hand_index = robot.links.iter().position(|l| urdf.links[l.urdf_link_index].name == "panda_hand").unwrap();
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut multibodies = MultibodyJointSet::new();
    let handles = robot.insert_using_multibody_joints(
        &mut bodies,
        &mut colliders,
        &mut multibodies,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let joint = handles.joints.iter().find_map(|j| j.joint).expect("a multibody joint");
    let (multibody, _) = multibodies.get_mut(joint).unwrap();
    multibody.forward_kinematics(&bodies, true);
    assert_eq!(multibody.ndofs(), 9, "seven arm joints and two finger joints");
    // Each arm joint to the ready pose (the joint order of the URDF), then the hand's pose against our FK.
    for (i, q) in READY.iter().enumerate() {
        let body = handles.joints[i].link2;
        let link = multibodies.rigid_body_link(body).unwrap().id;
        let (multibody, _) = multibodies.get_mut(joint).unwrap();
        multibody.link_mut(link).unwrap().joint.apply_displacement(&[*q as Real]);
    }
    let (multibody, _) = multibodies.get_mut(joint).unwrap();
    multibody.forward_kinematics(&bodies, true);
    multibody.update_rigid_bodies(&mut bodies, true);
    let hand = bodies[handles.links[hand_index].body].position().translation;
    let model = panda_model();
    let mut data = KinematicsData::new(&model);
    robot::forward_kinematics(&model, &mut data, &configuration(&model, &READY, 0.0));
    let ours = frame(&model, &data, "panda_hand").translation.vector;
    let theirs = [hand.x as f64, hand.y as f64, hand.z as f64];
    let apart = (0..3).map(|i| (ours[i] - theirs[i]).powi(2)).sum::<f64>().sqrt();
    assert!(apart < 1e-4, "rapier's hand {theirs:?}, ours {ours:?}");
}
