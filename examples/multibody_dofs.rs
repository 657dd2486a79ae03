//! What the fingers cost the physics step (issue 30): the JACO alone (no table, no cuboids) stepped as the twin
//! steps it (8 ms, 2 substeps of 8 PGS iterations, every joint's motor on, the targets at 0.2 rad/s turning back
//! every 0.8 s), built three ways from `assets/jaco/jaco.urdf`:
//!
//! * as the twin builds it today: one multibody of 12 degrees of freedom (6 arm joints, 6 finger joints);
//! * with the six finger joints made fixed: a multibody of 6 (the lower bound of any change to the fingers);
//! * with the arm a multibody of 6 and each finger joint an impulse joint (full coordinates) to the hand.
//!
//! `cargo run --release --example multibody_dofs`. Prints three rounds; compare within a round (this machine's
//! speed varies between rounds more than the ratios do).

use std::path::Path;
use std::time::Instant;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

const STEPS: usize = 3000;

enum Build {
    Multibody,
    ImpulseFingers,
}

/// The arm in an empty world, and its multibody.
fn world_with(urdf: &urdf_rs::Robot, build: Build) -> (PhysicsWorld, MultibodyJointHandle) {
    let mut world = PhysicsWorld::new();
    world.integration_parameters.dt = 0.008;
    world.integration_parameters.num_solver_iterations = 2;
    world.integration_parameters.num_internal_pgs_iterations = 8;
    let loader = UrdfLoaderOptions {
        make_roots_fixed: true,
        rigid_body_blueprint: RigidBodyBuilder::dynamic().gravity_scale(0.0).can_sleep(false),
        ..Default::default()
    };
    let robot = UrdfRobot::from_robot(urdf, loader, Path::new("."));
    if let Build::Multibody = build {
        let handles = robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let multibody = handles.joints.iter().find_map(|j| j.joint).expect("a moving joint");
        return (world, multibody);
    }
    let names: Vec<&str> = robot.joints.iter().map(|j| urdf.joints[j.urdf_joint_index].name.as_str()).collect();
    let bodies: Vec<RigidBodyHandle> = robot
        .links
        .into_iter()
        .map(|link| {
            let body = world.bodies.insert(link.body);
            for collider in link.colliders {
                world.colliders.insert_with_parent(collider.collider, body, &mut world.bodies);
            }
            body
        })
        .collect();
    let mut multibody = None;
    for (joint, name) in robot.joints.into_iter().zip(names) {
        let (parent, child) = (bodies[joint.link1], bodies[joint.link2]);
        if name.contains("finger") {
            world.impulse_joints.insert(parent, child, joint.joint, true);
        } else if let Some(handle) = world.multibody_joints.insert(parent, child, joint.joint, true) {
            world.multibody_joints.get_mut(handle).expect("inserted").0.set_self_contacts_enabled(false);
            multibody = Some(handle);
        }
    }
    (world, multibody.expect("a moving joint"))
}

/// Mean time of a step (µs) and the multibody's degrees of freedom.
fn time_steps(urdf: &urdf_rs::Robot, build: Build) -> (f64, usize) {
    let (mut world, multibody) = world_with(urdf, build);
    let start = Instant::now();
    for step in 0..STEPS {
        let speed = if (step / 100).is_multiple_of(2) { 0.2 } else { -0.2 };
        let (mb, _) = world.multibody_joints.get_mut(multibody).expect("the arm");
        for link in 1..mb.num_links() {
            let joint = &mut mb.link_mut(link).expect("a link").joint;
            if joint.ndofs() == 1 {
                joint.data.set_motor(JointAxis::AngX, 0.0, speed, 1e5, 1e3);
            }
        }
        for (_, joint) in world.impulse_joints.iter_mut() {
            joint.data.set_motor(JointAxis::AngX, 0.0, speed, 1e5, 1e3);
        }
        world.step();
    }
    let micros = start.elapsed().as_secs_f64() * 1e6 / STEPS as f64;
    (micros, world.multibody_joints.get(multibody).expect("the arm").0.ndofs())
}

fn main() -> anyhow::Result<()> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/jaco/jaco.urdf");
    let urdf = urdf_rs::read_file(&path)?;
    let mut fixed_fingers = urdf.clone();
    for joint in &mut fixed_fingers.joints {
        if joint.name.contains("finger") {
            joint.joint_type = urdf_rs::JointType::Fixed;
        }
    }
    for round in 1..=3 {
        let (today, dofs) = time_steps(&urdf, Build::Multibody);
        let (fixed, fixed_dofs) = time_steps(&fixed_fingers, Build::Multibody);
        let (impulse, impulse_dofs) = time_steps(&urdf, Build::ImpulseFingers);
        println!(
            "round {round}: one multibody ({dofs} dof) {today:.1} µs a step; fingers fixed ({fixed_dofs} dof) \
             {fixed:.1} µs ({:.2}x); fingers on impulse joints ({impulse_dofs} dof) {impulse:.1} µs ({:.2}x)",
            today / fixed,
            today / impulse
        );
    }
    Ok(())
}
