//! The JACO model: the URDF against Kinova's published figures and DH table, Jacobians against finite differences.

use std::f64::consts::PI;
use std::path::PathBuf;

use ltl_twin::robot::{self, Arm, GripperNames, JointKind, KinematicsData, RobotModel, Side};
use ltl_twin::scene::Scene;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// The JACO as the paper scene describes its gripper.
fn jaco() -> (RobotModel, Arm) {
    let scene = Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/assistive_table.toml")).unwrap();
    ltl_twin::episode::load_robot(&scene).unwrap()
}

/// A full configuration from the arm's six values and the fingers' six.
fn configuration(model: &RobotModel, arm: &Arm, q_arm: &[f64], q_fingers: &[f64]) -> Vec<f64> {
    let mut q = vec![0.0; model.coordinate_count()];
    for (c, v) in arm.coordinates(model).zip(q_arm) {
        q[c] = *v;
    }
    for (j, v) in arm.gripper.fingers.iter().flat_map(|f| &f.joints).zip(q_fingers) {
        q[model.joint(*j).coordinate.unwrap()] = *v;
    }
    q
}

/// Kinova's classic DH table for the j2n6s300 (REFERENCE §3): frames 1…6 in the base frame.
fn dh_frames(q: &[f64]) -> Vec<Isometry3<f64>> {
    let table = [
        (0.0, 0.2755, PI / 2.0, -q[0]),
        (0.41, 0.0, PI, q[1] - PI / 2.0),
        (0.0, -0.0098, PI / 2.0, q[2] + PI / 2.0),
        (0.0, -0.25008, PI / 3.0, q[3]),
        (0.0, -0.08556, PI / 3.0, q[4] - PI),
        (0.0, -0.20278, PI, q[5] + PI / 2.0),
    ];
    let rotation =
        |axis, angle| Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&axis, angle));
    let mut frame = Isometry3::identity();
    table
        .iter()
        .map(|&(a, d, alpha, theta)| {
            frame = frame
                * rotation(Vector3::z_axis(), theta)
                * Isometry3::translation(a, 0.0, d)
                * rotation(Vector3::x_axis(), alpha);
            frame
        })
        .collect()
}

#[test]
fn the_urdf_has_six_arm_joints_with_kinovas_limits_speeds_and_masses() {
    let (model, arm) = jaco();
    let names: Vec<&str> = arm.joints.iter().map(|j| model.joint(*j).name.as_str()).collect();
    assert_eq!(names, (1..=6).map(|i| format!("j2n6s300_joint_{i}")).collect::<Vec<_>>());
    let fingers: Vec<Vec<&str>> =
        arm.gripper.fingers.iter().map(|f| f.joints.iter().map(|j| model.joint(*j).name.as_str()).collect()).collect();
    assert_eq!(fingers.len(), 3, "three fingers");
    for (i, joints) in fingers.iter().enumerate() {
        let n = i + 1;
        assert_eq!(joints, &[format!("j2n6s300_joint_finger_{n}"), format!("j2n6s300_joint_finger_tip_{n}")]);
    }
    // One finger faces the other two across the closing axis.
    let sides: Vec<Side> = arm.gripper.fingers.iter().map(|f| f.side).collect();
    assert_eq!(sides, [Side::Positive, Side::Negative, Side::Negative]);
    for (i, j) in arm.joints.iter().enumerate() {
        let joint = model.joint(*j);
        let published = match i {
            1 => Some((47f64.to_radians(), 313f64.to_radians())),
            2 => Some((19f64.to_radians(), 341f64.to_radians())),
            _ => None,
        };
        match (joint.kind, published) {
            (JointKind::Revolute { lower, upper }, Some((l, u))) => {
                assert!((lower - l).abs() < 1e-12 && (upper - u).abs() < 1e-12, "{}", joint.name)
            }
            (JointKind::Continuous, None) => {}
            (kind, _) => panic!("{}: {kind:?}", joint.name),
        }
        let speed = if i < 3 { 36f64 } else { 48f64 };
        assert!((joint.max_velocity - speed.to_radians()).abs() < 1e-5, "{}", joint.name);
        assert_eq!(joint.max_effort, [40.0, 80.0, 40.0, 20.0, 20.0, 20.0][i]);
    }
    let mass: f64 = model.links().iter().map(|l| l.mass).sum();
    assert!((mass - 4.78).abs() < 0.05, "about 4.8 kg in all: {mass}");
}

#[test]
fn limits_that_cross_pi_are_kept_as_published_and_never_wrapped() {
    let (model, arm) = jaco();
    let shoulder = model.joint(arm.joints[1]);
    let (lower, upper) = shoulder.limits().unwrap();
    assert!(lower < PI && upper > PI, "the range 47°…313° contains π");
    let inside = |q: f64| (lower..=upper).contains(&q);
    assert!(inside(5.0) && inside(PI) && !inside(5.0 - 2.0 * PI) && !inside(0.5));
    // The same physical pose at q and q − 2π: the kinematics do not care, only the limit check does.
    let mut data = KinematicsData::new(&model);
    let at = |data: &mut KinematicsData, q2: f64| {
        robot::forward_kinematics(
            &model,
            data,
            &configuration(&model, &arm, &[0.3, q2, 2.0, 0.1, 0.2, 0.3], &[0.0; 6]),
        );
        data.world_from_link(arm.tool).translation.vector
    };
    let a = at(&mut data, 5.0);
    let b = at(&mut data, 5.0 - 2.0 * PI);
    assert!((a - b).norm() < 1e-12);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// The URDF (from Kinova's xacro offsets) and Kinova's DH table agree: shoulder, elbow, wrist flange and
    /// end-effector positions within 1 mm, the end-effector frames within 1e-6 rad. The base frames coincide; the
    /// tool offset is the DH table's last row.
    #[test]
    fn forward_kinematics_matches_kinovas_dh_table(q in proptest::collection::vec(0.0..2.0 * PI, 6)) {
        let (model, arm) = jaco();
        let mut data = KinematicsData::new(&model);
        robot::forward_kinematics(&model, &mut data, &configuration(&model, &arm, &q, &[0.0; 6]));
        let dh = dh_frames(&q);
        let urdf = |name: &str| data.world_from_link(model.link_id(name).unwrap()).translation.vector;
        let ee = data.world_from_link(arm.tool);
        let dh_ee = dh[5];
        let pairs = [
            ("shoulder", urdf("j2n6s300_link_2"), dh[0].translation.vector),
            ("elbow", urdf("j2n6s300_link_3"), dh[1].translation.vector),
            ("wrist flange", urdf("j2n6s300_link_6"), dh_ee.translation.vector - 0.16 * (dh_ee.rotation * Vector3::z())),
            ("end effector", ee.translation.vector, dh_ee.translation.vector),
        ];
        for (what, a, b) in pairs {
            prop_assert!((a - b).norm() < 1e-3, "{}: {} mm apart", what, (a - b).norm() * 1e3);
        }
        prop_assert!(ee.rotation.angle_to(&dh_ee.rotation) < 1e-6);
    }

    /// Translation and rotation rows of the Jacobians of the tool and of a fingertip (fingers bent) against central
    /// differences of forward kinematics.
    #[test]
    fn jacobians_match_central_finite_differences(
        q in proptest::collection::vec(0.0..2.0 * PI, 6),
        fingers in proptest::collection::vec(0.0..1.2, 6),
    ) {
        let (model, arm) = jaco();
        let mut data = KinematicsData::new(&model);
        data.world_from_root = Isometry3::from_parts(Translation3::new(0.1, -0.2, 0.75), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4));
        for frame in [arm.tool, arm.gripper.fingers[1].tip] {
            robot::forward_kinematics(&model, &mut data, &configuration(&model, &arm, &q, &fingers));
            let pose = *data.world_from_link(frame);
            let point = Point3::from(pose.translation.vector);
            let analytic = robot::jacobian(&model, &data, frame, &point, &arm.joints);
            let h = 1e-6;
            for (i, _) in arm.joints.iter().enumerate() {
                let mut at = |delta: f64| {
                    let mut q2 = q.clone();
                    q2[i] += delta;
                    robot::forward_kinematics(&model, &mut data, &configuration(&model, &arm, &q2, &fingers));
                    *data.world_from_link(frame)
                };
                let (plus, minus) = (at(h), at(-h));
                let linear = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
                let angular = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
                let column = analytic.column(i);
                prop_assert!((column.fixed_rows::<3>(0) - linear).norm() < 1e-6, "joint {} translation", i + 1);
                prop_assert!((column.fixed_rows::<3>(3) - angular).norm() < 1e-6, "joint {} rotation", i + 1);
            }
        }
    }
}

#[test]
fn malformed_urdfs_are_refused_with_the_file_named() {
    let path = std::path::Path::new("broken.urdf");
    let not_xml = RobotModel::from_urdf_str("<robot name=", path).unwrap_err();
    assert!(not_xml.to_string().contains("broken.urdf"), "{not_xml}");
    let two_roots = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/></robot>";
    let err = RobotModel::from_urdf_str(two_roots, path).unwrap_err();
    assert!(err.to_string().contains("exactly one root"), "{err}");
    // Link ids are 16-bit, and a huge file of links made the checks quadratic: refused past MAX_LINKS.
    let links: String = (0..=ltl_twin::robot::MAX_LINKS).map(|i| format!("<link name=\"l{i}\"/>")).collect();
    let err = RobotModel::from_urdf_str(&format!("<robot name=\"r\">{links}</robot>"), path).unwrap_err();
    assert!(err.to_string().contains("has 1025 links and 0 joints; at most 1024"), "{err}");
    let joint = |name: &str, child: &str| {
        format!("<joint name=\"{name}\" type=\"fixed\"><parent link=\"a\"/><child link=\"{child}\"/></joint>")
    };
    let twice = format!(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>{}{}</robot>",
        joint("j", "b"),
        joint("j", "c")
    );
    let err = RobotModel::from_urdf_str(&twice, path).unwrap_err();
    assert!(err.to_string().contains("joint `j` is defined twice"), "{err}");
    let (model, _) = jaco();
    let gripper = GripperNames {
        fingers: Vec::new(),
        open: &[],
        closed: &[],
        speed: 1.0,
        approach_axis: [0.0, 0.0, 1.0],
        closing_axis: [1.0, 0.0, 0.0],
        tip_radius: 0.008,
    };
    let err = Arm::new(&model, "no_such_tool", &gripper).unwrap_err();
    assert!(err.to_string().contains("no_such_tool"), "{err}");
}

#[test]
fn the_urdf_loads_in_rapier_as_a_fixed_root_multibody_with_twelve_dofs() {
    use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/jaco/jaco.urdf");
    let options = UrdfLoaderOptions { make_roots_fixed: true, ..Default::default() };
    let (robot, urdf) = UrdfRobot::from_file(&path, options, None).unwrap();
    // The empty frames (tool, fingertips) are squeezed out; the 13 links with geometry remain.
    assert_eq!(urdf.links.len(), 17);
    assert_eq!(robot.links.len(), 13);
    let (bodies, multibodies, handles, joint) = insert_as_multibody(robot);
    assert_eq!(multibodies.get(joint).unwrap().0.ndofs(), 12, "six arm joints and six finger joints");
    assert!(bodies.get(handles.links[0].body).unwrap().is_fixed());
}

/// A URDF robot inserted into rapier as the simulator inserts it (one multibody, no self contacts), its links
/// placed by forward kinematics: the bodies, the multibodies, the handles and the multibody's joint.
pub fn insert_as_multibody(
    robot: rapier3d_urdf::UrdfRobot,
) -> (
    rapier3d::prelude::RigidBodySet,
    rapier3d::prelude::MultibodyJointSet,
    rapier3d_urdf::UrdfRobotHandles<Option<rapier3d::prelude::MultibodyJointHandle>>,
    rapier3d::prelude::MultibodyJointHandle,
) {
    use rapier3d::prelude::*;
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut multibodies = MultibodyJointSet::new();
    let handles = robot.insert_using_multibody_joints(
        &mut bodies,
        &mut colliders,
        &mut multibodies,
        rapier3d_urdf::UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let joint = handles.joints.iter().find_map(|j| j.joint).expect("a multibody joint");
    multibodies.get_mut(joint).unwrap().0.forward_kinematics(&bodies, true);
    (bodies, multibodies, handles, joint)
}
