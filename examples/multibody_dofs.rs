//! What the fingers cost the physics step (issue 30): the JACO alone (no table, no cuboids) stepped as the twin
//! steps it (8 ms, 2 substeps of 8 PGS iterations, every joint's motor on, the targets at 0.2 rad/s turning back
//! every 0.8 s), built four ways from `assets/jaco/jaco.urdf`:
//!
//! * as the twin builds it: one multibody of 12 degrees of freedom (6 arm joints, 6 finger joints);
//! * with the six finger joints made fixed: a multibody of 6 (the lower bound of any change to the fingers);
//! * with the arm a multibody of 6 and each finger joint an impulse joint (full coordinates) to the hand;
//! * with each finger in a multibody of its own (its distal joint in a multibody rooted at its proximal link, a
//!   free root of 6 degrees of freedom) and the proximal joint an impulse joint to the hand.
//!
//! `cargo run --release --example multibody_dofs`. Prints three rounds; compare within a round (this machine's
//! speed varies between rounds more than the ratios do). On 2026-12-18, two runs: 67-83 µs as built, 30-41 µs
//! fingers fixed (2.0-2.2x), 50-64 µs on impulse joints (1.3-1.45x), 58-79 µs in their own multibodies
//! (1.02-1.16x).
//!
//! Why the twin keeps one multibody (tried in the commit ea544be, reverted in cf7516f, whose messages give the
//! figures): the impulse-jointed fingers made a step of the paper's scene 1.3-1.5x faster and kept every outcome
//! but one: the closed fingers pressed onto the salad fold (`sim::the_hand_driven_down_onto_a_cuboid_...`). In
//! the multibody they hold because Rapier damps every angular degree of freedom of a multibody by default
//! (0.1 N·m·s/rad, implicit: dt·0.1 = 4e-4 kg·m² added to each finger coordinate's inertia at the 4 ms substep,
//! 8-70x the fingers' own), which makes their acceleration-based motors as much stronger; with that damping set
//! to zero they fold in the multibody too. Impulse joints cannot be given it: the solver (PGS) does not hold a
//! chain of two 10 g finger links against a load whatever the motor's stiffness or effort, and added inertia keeps
//! the angles but lets the distal joint come apart by ~10 mm.

use std::path::Path;
use std::time::Instant;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

const STEPS: usize = 3000;

#[derive(PartialEq)]
enum Build {
    Multibody,
    ImpulseFingers,
    FingerMultibodies,
}

/// The arm in an empty world, and its multibodies (the arm's first).
fn world_with(urdf: &urdf_rs::Robot, build: Build) -> (PhysicsWorld, Vec<MultibodyJointHandle>) {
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
        return (world, vec![multibody]);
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
    let mut fingers = Vec::new();
    for (joint, name) in robot.joints.into_iter().zip(names) {
        let (parent, child) = (bodies[joint.link1], bodies[joint.link2]);
        // The JACO's distal finger joints are `..._joint_finger_tip_N`, their proximal ones `..._joint_finger_N`.
        let distal = name.contains("finger_tip");
        if name.contains("finger") && (build == Build::ImpulseFingers || !distal) {
            world.impulse_joints.insert(parent, child, joint.joint, true);
        } else if name.contains("finger") {
            let handle = world.multibody_joints.insert(parent, child, joint.joint, true).expect("a finger multibody");
            world.multibody_joints.get_mut(handle).expect("inserted").0.set_self_contacts_enabled(false);
            fingers.push(handle);
        } else if let Some(handle) = world.multibody_joints.insert(parent, child, joint.joint, true) {
            world.multibody_joints.get_mut(handle).expect("inserted").0.set_self_contacts_enabled(false);
            multibody = Some(handle);
        }
    }
    let mut all = vec![multibody.expect("a moving joint")];
    all.extend(fingers);
    (world, all)
}

/// Mean time of a step (µs) and the arm's multibody's degrees of freedom.
fn time_steps(urdf: &urdf_rs::Robot, build: Build) -> (f64, usize) {
    let (mut world, multibodies) = world_with(urdf, build);
    let multibody = multibodies[0];
    let start = Instant::now();
    for step in 0..STEPS {
        let speed = if (step / 100).is_multiple_of(2) { 0.2 } else { -0.2 };
        for &h in &multibodies {
            let (mb, _) = world.multibody_joints.get_mut(h).expect("a multibody");
            for link in 1..mb.num_links() {
                let joint = &mut mb.link_mut(link).expect("a link").joint;
                if joint.ndofs() == 1 {
                    joint.data.set_motor(JointAxis::AngX, 0.0, speed, 1e5, 1e3);
                }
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
        let (own, own_dofs) = time_steps(&urdf, Build::FingerMultibodies);
        println!(
            "round {round}: one multibody ({dofs} dof) {today:.1} µs a step; fingers fixed ({fixed_dofs} dof) \
             {fixed:.1} µs ({:.2}x); fingers on impulse joints ({impulse_dofs} dof) {impulse:.1} µs ({:.2}x); \
             fingers in their own multibodies (arm {own_dofs} dof) {own:.1} µs ({:.2}x)",
            today / fixed,
            today / impulse,
            today / own
        );
    }
    Ok(())
}
