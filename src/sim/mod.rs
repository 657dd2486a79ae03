//! The physics twin: a Rapier world built from the [`Scene`] and the URDF, driven by joint-velocity commands.
//!
//! * The JACO is a multibody with a fixed root (rapier3d-urdf), gravity-compensated (zero gravity scale on its
//!   links, as the real arm's controller does) and never sleeping. Each joint has an acceleration-based motor with
//!   a velocity target (the command) and a position target integrated from the commands (stiffness
//!   [`SimOptions::motor_stiffness`], damping [`SimOptions::motor_damping`]), which holds the arm on its commanded
//!   path instead of letting it drift.
//! * The table and walls are fixed cuboids; each object is a dynamic cuboid with the scene's size, mass and
//!   friction. World Z up, gravity (0, 0, −9.81).
//! * The gripper's finger joints are driven to open or closed positions. Contacts between the hand (link 6 and the
//!   fingers) and the cuboids are not simulated: a grasp attaches the cuboid with a fixed impulse joint, and only if
//!   it lies between the closed fingers ([`SimWorld::try_grasp`]); a release removes the joint and the cuboid
//!   settles under physics.
//! * [`Observation`]s (joint positions and velocities, object poses) are read from the world every control tick.
//!
//! Rapier's math is glam (f32); every conversion goes through [`crate::convert`].

use std::path::PathBuf;

use ::nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::convert;
use crate::robot::{self, Arm, KinematicsData, RobotModel};
use crate::scene::{ObjectId, ObjectPose, Scene};

/// Errors of building the world.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: joint `{name}` of the robot model is missing from the physics model", path.display())]
    MissingJoint { path: PathBuf, name: String },
}

/// Options of the simulation. Defaults are stated per field.
#[derive(Clone, Copy, Debug)]
pub struct SimOptions {
    /// Physics step (s). Default: the scene's `simulation.physics_step`.
    pub physics_step: f64,
    /// Motor stiffness toward the integrated position target. Default 1e5 (acceleration-based).
    pub motor_stiffness: f64,
    /// Motor damping toward the commanded velocity. Default 1e3.
    pub motor_damping: f64,
    /// Closed positions of the proximal and distal finger joints (rad). Default 1.0 and 0.6.
    pub finger_closed: [f64; 2],
    /// Speed of the finger joints (rad/s). Default 2.
    pub finger_speed: f64,
    /// A cuboid is between the fingers when its centre is within this distance of the tool's approach axis and its
    /// height overlaps the span from the tool point to the fingertips, both up to this tolerance (m). Default 0.015.
    pub grasp_tolerance: f64,
}

impl SimOptions {
    pub fn for_scene(scene: &Scene) -> SimOptions {
        SimOptions {
            physics_step: scene.simulation.physics_step,
            motor_stiffness: 1e5,
            motor_damping: 1e3,
            finger_closed: [1.0, 0.6],
            finger_speed: 2.0,
            grasp_tolerance: 0.015,
        }
    }
}

/// What the gripper is asked to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperCommand {
    Open,
    Close,
}

/// The state of the world as the controller may see it.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// Simulated time (s).
    pub time: f64,
    /// Joint positions, one per model coordinate (arm and fingers).
    pub q: Vec<f64>,
    /// Joint velocities, one per model coordinate.
    pub q_dot: Vec<f64>,
    /// Pose of every object.
    pub objects: Vec<ObjectPose>,
    /// Linear speed of every object (m/s).
    pub object_speeds: Vec<f64>,
    /// Angle between every object's own z axis and the world's (rad): 0 upright, π/2 on its side.
    pub object_tilts: Vec<f64>,
    /// The object attached to the hand, if any.
    pub attached: Option<ObjectId>,
    /// The fingers have reached their open or closed positions.
    pub gripper_settled: bool,
}

/// The result of [`SimWorld::try_grasp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GraspOutcome {
    /// Attached; the tool point is this high above the cuboid's bottom face.
    Attached { tool_above_bottom: f64 },
    /// The cuboid is not between the fingers: its centre is this far from the tool point, in the tool's frame.
    NotBetweenFingers { offset: [f64; 3] },
}

const STATIC_GROUP: Group = Group::GROUP_1;
const ARM_GROUP: Group = Group::GROUP_2;
const HAND_GROUP: Group = Group::GROUP_3;
const OBJECT_GROUP: Group = Group::GROUP_4;

/// The simulated world. Owned by the episode loop.
pub struct SimWorld {
    world: PhysicsWorld,
    model: RobotModel,
    arm: Arm,
    options: SimOptions,
    multibody: MultibodyJointHandle,
    /// The multibody link of each model coordinate.
    coordinate_links: Vec<usize>,
    /// The gripper joints' coordinates, in [`Arm::gripper_joints`] order.
    finger_coordinates: Vec<usize>,
    /// The hand's rigid body (the parent of grasp joints).
    hand: RigidBodyHandle,
    objects: Vec<RigidBodyHandle>,
    object_colliders: Vec<ColliderHandle>,
    object_sizes: Vec<[f64; 3]>,
    /// Integrated position targets and commanded velocities, per model coordinate.
    q_target: Vec<f64>,
    v_command: Vec<f64>,
    gripper: GripperCommand,
    attachment: Option<(ObjectId, ImpulseJointHandle)>,
    kinematics: KinematicsData,
    time: f64,
}

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

impl SimWorld {
    /// Builds the world with the arm at the scene's home configuration and the gripper open.
    pub fn new(scene: &Scene, model: &RobotModel, arm: &Arm, options: SimOptions) -> Result<SimWorld, Error> {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = options.physics_step as Real;
        let static_groups = groups(STATIC_GROUP, ARM_GROUP | HAND_GROUP | OBJECT_GROUP);

        let t = &scene.table;
        world.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(
                t.centre[0] as Real,
                t.centre[1] as Real,
                (t.top_height - t.thickness / 2.0) as Real,
            )),
            ColliderBuilder::cuboid((t.size[0] / 2.0) as Real, (t.size[1] / 2.0) as Real, (t.thickness / 2.0) as Real)
                .friction(0.8)
                .collision_groups(static_groups),
        );
        for w in &scene.walls {
            world.insert(
                RigidBodyBuilder::fixed().translation(Vector::new(
                    w.centre[0] as Real,
                    w.centre[1] as Real,
                    w.centre[2] as Real,
                )),
                ColliderBuilder::cuboid(
                    (w.size[0] / 2.0) as Real,
                    (w.size[1] / 2.0) as Real,
                    (w.size[2] / 2.0) as Real,
                )
                .collision_groups(static_groups),
            );
        }
        let mut objects = Vec::new();
        let mut object_colliders = Vec::new();
        for (id, o) in scene.object_ids().zip(scene.objects()) {
            let r = scene.region(o.start);
            let (body, collider) = world.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(
                        r.centre[0] as Real,
                        r.centre[1] as Real,
                        scene.resting_height(id) as Real,
                    ))
                    .can_sleep(false),
                ColliderBuilder::cuboid(
                    (o.size[0] / 2.0) as Real,
                    (o.size[1] / 2.0) as Real,
                    (o.size[2] / 2.0) as Real,
                )
                .mass(o.mass as Real)
                .friction(o.friction as Real)
                .collision_groups(groups(OBJECT_GROUP, STATIC_GROUP | ARM_GROUP | OBJECT_GROUP)),
            );
            objects.push(body);
            object_colliders.push(collider);
        }

        // The arm.
        let path = scene.robot.urdf.clone();
        let loader = UrdfLoaderOptions {
            make_roots_fixed: true,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().gravity_scale(0.0).can_sleep(false),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .collision_groups(groups(ARM_GROUP, STATIC_GROUP | OBJECT_GROUP)),
            ..Default::default()
        };
        // The model's parsed URDF: the file is read once per process, not once per episode.
        let urdf = model.urdf();
        let mesh_dir = path.parent().unwrap_or(std::path::Path::new("."));
        let mut urdf_robot = UrdfRobot::from_robot(urdf, loader, mesh_dir);
        let world_from_root = robot::mount_pose(scene.robot.base, scene.robot.yaw);
        urdf_robot.append_transform(&convert::rapier_from_isometry(&world_from_root));
        let joint_names: Vec<String> =
            urdf_robot.joints.iter().map(|j| urdf.joints[j.urdf_joint_index].name.clone()).collect();
        let link_names: Vec<String> =
            urdf_robot.links.iter().map(|l| urdf.links[l.urdf_link_index].name.clone()).collect();
        let handles = urdf_robot.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        // The hand and the fingers never touch the cuboids (see the module docs).
        let hand_link = model.joint(*arm.joints.last().expect("an arm has joints")).child;
        let mut hand = None;
        for (link, name) in handles.links.iter().zip(&link_names) {
            let on_hand = model.link_id(name).is_some_and(|l| l == hand_link || is_descendant(model, l, hand_link));
            if model.link_id(name) == Some(hand_link) {
                hand = Some(link.body);
            }
            if on_hand {
                for c in &link.colliders {
                    world.colliders[c.handle].set_collision_groups(groups(HAND_GROUP, STATIC_GROUP));
                }
            }
            let body = &mut world.bodies[link.body];
            body.recompute_mass_properties_from_colliders(&world.colliders);
        }
        let hand =
            hand.ok_or_else(|| Error::MissingJoint { path: path.clone(), name: model.link(hand_link).name.clone() })?;
        let multibody = handles
            .joints
            .iter()
            .find_map(|j| j.joint)
            .ok_or_else(|| Error::MissingJoint { path: path.clone(), name: "any".into() })?;
        {
            let (mb, _) = world.multibody_joints.get_mut(multibody).expect("just inserted");
            mb.forward_kinematics(&world.bodies, true);
        }
        let mut coordinate_links = vec![usize::MAX; model.coordinate_count()];
        for (j, joint) in model.joints().iter().enumerate() {
            let Some(c) = joint.coordinate else { continue };
            let index = joint_names.iter().position(|n| *n == joint.name);
            let body = index.map(|i| handles.joints[i].link2);
            let link = body.and_then(|b| world.multibody_joints.rigid_body_link(b)).map(|l| l.id);
            coordinate_links[c] =
                link.ok_or_else(|| Error::MissingJoint { path: path.clone(), name: model.joints()[j].name.clone() })?;
        }

        let q = arm.configuration(model, &scene.robot.home);
        let mut kinematics = KinematicsData::new(model);
        kinematics.world_from_root = world_from_root;
        let mut sim = SimWorld {
            world,
            model: model.clone(),
            arm: arm.clone(),
            options,
            multibody,
            coordinate_links,
            finger_coordinates: arm
                .gripper_joints
                .iter()
                .map(|j| model.joint(*j).coordinate.expect("gripper joints move"))
                .collect(),
            hand,
            objects,
            object_colliders,
            object_sizes: scene.objects().iter().map(|o| o.size).collect(),
            q_target: q.clone(),
            v_command: vec![0.0; model.coordinate_count()],
            gripper: GripperCommand::Open,
            attachment: None,
            kinematics,
            time: 0.0,
        };
        sim.place_arm(&q);
        Ok(sim)
    }

    /// Puts the arm at `q` at rest (before the first step).
    fn place_arm(&mut self, q: &[f64]) {
        let (mb, _) = self.world.multibody_joints.get_mut(self.multibody).expect("the arm");
        for (c, &link) in self.coordinate_links.iter().enumerate() {
            let joint = &mut mb.link_mut(link).expect("mapped link").joint;
            let current = joint.coords()[3] as f64;
            joint.apply_displacement(&[(q[c] - current) as Real]);
        }
        mb.forward_kinematics(&self.world.bodies, true);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        self.apply_motors();
    }

    fn apply_motors(&mut self) {
        let (k, d) = (self.options.motor_stiffness as Real, self.options.motor_damping as Real);
        let (mb, _) = self.world.multibody_joints.get_mut(self.multibody).expect("the arm");
        for (c, &link) in self.coordinate_links.iter().enumerate() {
            let joint = &mut mb.link_mut(link).expect("mapped link").joint;
            joint.data.set_motor(JointAxis::AngX, self.q_target[c] as Real, self.v_command[c] as Real, k, d);
        }
    }

    /// Sets the arm's joint velocities (in [`Arm::joints`] order) until the next command.
    pub fn command(&mut self, arm_velocities: &[f64]) {
        for (c, v) in self.arm.coordinates(&self.model).zip(arm_velocities) {
            self.v_command[c] = if v.is_finite() { *v } else { 0.0 };
        }
    }

    pub fn set_gripper(&mut self, command: GripperCommand) {
        self.gripper = command;
    }

    /// Finger joint positions for the gripper command, per gripper joint (proximal then distal per finger).
    fn finger_goal(&self, joint: usize) -> f64 {
        match self.gripper {
            GripperCommand::Open => 0.0,
            GripperCommand::Close => self.options.finger_closed[joint % 2],
        }
    }

    /// Advances the world by one physics step.
    pub fn step(&mut self) {
        let dt = self.options.physics_step;
        // Fingers move toward the gripper's goal at their speed; then every position target follows its velocity.
        let max_step = self.options.finger_speed * dt;
        for (i, &c) in self.finger_coordinates.iter().enumerate() {
            let goal = self.finger_goal(i);
            self.v_command[c] = (goal - self.q_target[c]).clamp(-max_step, max_step) / dt;
        }
        for (target, v) in self.q_target.iter_mut().zip(&self.v_command) {
            *target += v * dt;
        }
        self.apply_motors();
        self.world.step();
        self.time += dt;
    }

    /// The world as sensors would report it.
    pub fn observe(&self) -> Observation {
        let (mb, _) = self.world.multibody_joints.get(self.multibody).expect("the arm");
        let velocities = mb.generalized_velocity();
        let mut q = vec![0.0; self.coordinate_links.len()];
        let mut q_dot = vec![0.0; self.coordinate_links.len()];
        for (c, &link) in self.coordinate_links.iter().enumerate() {
            let l = mb.link(link).expect("mapped link");
            q[c] = l.joint.coords()[3] as f64;
            q_dot[c] = velocities[l.assembly_id()] as f64;
        }
        let poses: Vec<Isometry3<f64>> =
            self.objects.iter().map(|&h| convert::isometry_from_rapier(self.world.bodies[h].position())).collect();
        let objects = poses
            .iter()
            .map(|pose| {
                let x_axis = pose.rotation * Vector3::x();
                ObjectPose { position: pose.translation.vector.into(), yaw: x_axis.y.atan2(x_axis.x) }
            })
            .collect();
        let object_tilts = poses.iter().map(|pose| (pose.rotation * Vector3::z()).z.clamp(-1.0, 1.0).acos()).collect();
        let object_speeds = self.objects.iter().map(|&h| self.world.bodies[h].linvel().length() as f64).collect();
        let settled =
            self.finger_coordinates.iter().enumerate().all(|(i, &c)| (q[c] - self.finger_goal(i)).abs() < 0.05);
        Observation {
            time: self.time,
            q,
            q_dot,
            objects,
            object_speeds,
            object_tilts,
            attached: self.attachment.map(|(o, _)| o),
            gripper_settled: settled,
        }
    }

    /// Where the tool point is, from the observed joint positions.
    fn tool_pose(&mut self, q: &[f64]) -> Isometry3<f64> {
        robot::forward_kinematics(&self.model, &mut self.kinematics, q);
        *self.kinematics.world_from_link(self.arm.tool)
    }

    /// Attaches `object` to the hand if it lies between the fingers (module docs); otherwise leaves it.
    pub fn try_grasp(&mut self, object: ObjectId) -> GraspOutcome {
        let q = self.observe().q;
        let tool = self.tool_pose(&q);
        let body = self.objects[object.index()];
        let object_pose = convert::isometry_from_rapier(self.world.bodies[body].position());
        let offset = tool.inverse_transform_point(&Point3::from(object_pose.translation.vector));
        let size = self.object_sizes[object.index()];
        let tolerance = self.options.grasp_tolerance;
        // The tool's z is its approach axis (pointing from the palm past the fingertips). Between the fingers: the
        // cuboid's centre near that axis, and its height overlapping the span from the tool point to the
        // fingertips.
        let approach = tool.rotation * Vector3::z();
        let reach = self
            .arm
            .fingertips
            .iter()
            .map(|&f| (self.kinematics.world_from_link(f).translation.vector - tool.translation.vector).dot(&approach))
            .fold(0.0, f64::max);
        let half = size[2] / 2.0;
        let between = offset.x.hypot(offset.y) <= tolerance
            && offset.z + half >= -tolerance
            && offset.z - half <= reach + tolerance;
        if !between {
            return GraspOutcome::NotBetweenFingers { offset: [offset.x, offset.y, offset.z] };
        }
        let hand_pose = convert::isometry_from_rapier(self.world.bodies[self.hand].position());
        let hand_from_object = hand_pose.inverse() * object_pose;
        let joint = FixedJointBuilder::new()
            .local_frame1(convert::rapier_from_isometry(&hand_from_object))
            .local_frame2(rapier3d::math::Pose::IDENTITY)
            .contacts_enabled(false);
        let handle = self.world.impulse_joints.insert(self.hand, body, joint, true);
        self.attachment = Some((object, handle));
        let bottom = object_pose.translation.vector.z - size[2] / 2.0;
        GraspOutcome::Attached { tool_above_bottom: tool.translation.vector.z - bottom }
    }

    /// Removes the grasp joint, if any; the cuboid then falls and settles.
    pub fn release(&mut self) {
        if let Some((_, handle)) = self.attachment.take() {
            self.world.impulse_joints.remove(handle, true);
        }
    }

    /// Moves an object (a disturbance, for tests and demonstrations) by `delta` (m), at rest.
    pub fn nudge(&mut self, object: ObjectId, delta: [f64; 3]) {
        let body = &mut self.world.bodies[self.objects[object.index()]];
        let t = body.translation() + convert::rapier_vector(&Vector3::from(delta));
        body.set_translation(t, true);
        body.set_linvel(Vector::ZERO, true);
    }

    /// Sets an object down at `pose`, upright and at rest (a person moving it, for tests and demonstrations).
    pub fn set_object_pose(&mut self, object: ObjectId, pose: ObjectPose) {
        let isometry = Isometry3::new(Vector3::from(pose.position), Vector3::z() * pose.yaw);
        let body = &mut self.world.bodies[self.objects[object.index()]];
        body.set_position(convert::rapier_from_isometry(&isometry), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
    }

    /// Gives an object another mass (kg) and friction coefficient (a batch's randomisation), before it moves.
    pub fn set_object_material(&mut self, object: ObjectId, mass: f64, friction: f64) {
        let collider = &mut self.world.colliders[self.object_colliders[object.index()]];
        collider.set_mass(mass as Real);
        collider.set_friction(friction as Real);
        let body = &mut self.world.bodies[self.objects[object.index()]];
        body.recompute_mass_properties_from_colliders(&self.world.colliders);
    }

    pub fn time(&self) -> f64 {
        self.time
    }
}

/// Is `link` below `ancestor` in the model's tree?
fn is_descendant(model: &RobotModel, link: crate::robot::LinkId, ancestor: crate::robot::LinkId) -> bool {
    let mut current = link;
    while let Some(j) = model.link(current).parent_joint {
        current = model.joint(j).parent;
        if current == ancestor {
            return true;
        }
    }
    false
}
