//! The physics twin: a Rapier world built from the [`Scene`] and the URDF, driven by joint-velocity commands.
//!
//! * The arm is a multibody with a fixed root (rapier3d-urdf), gravity-compensated (zero gravity scale on its
//!   links, as the real arm's controller does) and never sleeping. Each joint has an acceleration-based motor with
//!   a velocity target (the command) and a position target integrated from the commands (stiffness
//!   [`SimOptions::motor_stiffness`], damping [`SimOptions::motor_damping`]), which holds the arm on its commanded
//!   path instead of letting it drift. Every motor's torque is bounded by its joint's URDF effort limit, so the arm
//!   and the fingers yield to contacts instead of driving through them.
//! * The table and walls are fixed cuboids; each object is a dynamic cuboid with the scene's size, mass and
//!   friction. World Z up, gravity (0, 0, −9.81).
//! * **The hand is solid.** The hand link and the fingers collide with the table, the walls and every cuboid (the
//!   arm's other links with the table and the cuboids). While a cuboid is held, the contact pairs between it and the
//!   fingers that hold it are left out (a contact-pair filter, [`PhysicsHooks`]), so that the grasp joint and the
//!   finger contacts do not fight; every other pair stays. After a release (a place, or a cuboid slipping from
//!   the closed hand) those pairs stay left out until the two part (their bounding boxes no longer overlap): the
//!   cuboid slides out from between the fingers instead of being kicked by the interpenetration of the grasp.
//! * **Closing stops on contact.** The fingers' position targets move toward the gripper's closed positions at its
//!   speed; a finger any of whose links touches a body stops there and presses with at most its effort limit.
//!   Pressed from outside (the hand driven down onto a cuboid), the closed fingers hold because Rapier damps every
//!   angular degree of freedom of a multibody (0.1 N·m·s/rad by default, implicit): at the 4 ms substep that adds
//!   4e-4 kg·m² to each finger coordinate's inertia, 8-70× the fingers' own, and makes their acceleration-based
//!   motors as much stronger. Without it they fold, and so do fingers on impulse joints to the hand, which is why
//!   the fingers stay in the arm's multibody (`examples/multibody_dofs.rs`).
//! * **The grasp rule** ([`SimWorld::try_grasp`]): once the fingers have stopped or closed, the cuboid is attached
//!   to the hand (a fixed impulse joint at the relative pose of that moment) if and only if at least one finger on
//!   each side of the closing axis touches it. "Touches" is Rapier's contact manifold between a finger link's
//!   collider and the cuboid's holding a point closer than [`SimOptions::touch_distance`]; nothing else (no
//!   distance of the cuboid's centre from the fingers) decides. Otherwise the grasp misses and says which sides
//!   had no contact. A release removes the joint; the cuboid settles under physics.
//! * [`Observation`]s (joint positions and velocities, object poses, what the hand touches, how far the held cuboid
//!   has slipped) are read from the world every control tick.
//!
//! Rapier's math is glam (f32); every conversion goes through [`crate::convert`].

use std::path::PathBuf;

use ::nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::parry::bounding_volume::BoundingVolume;
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot, UrdfRobotHandles};

use crate::convert;
use crate::robot::{self, Arm, KinematicsData, RobotModel, Side, Sides};
use crate::scene::{Face, LyingBox, ObjectId, ObjectPose, Scene};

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
    /// Two bodies touch when a contact point between them is closer than this (m). Default 0.001.
    pub touch_distance: f64,
    /// Rapier's solver iterations per step (`num_solver_iterations`): each is a substep, and each substep
    /// recomputes the arm's mass matrix, the most expensive part of a step. Default 2 (Rapier's own default is 4).
    /// With 4 and Rapier's default contact frequency, the hand pressed onto the salad with the arm's full effort
    /// sank 20 mm into it and pushed it 18 cm aside; 8 substeps and 100 Hz stopped it (6 mm deepest). Two substeps
    /// with 8 inner iterations each ([`SimOptions::pgs_iterations`]) stop it at 1.4 mm for about half the cost of
    /// a run. Fewer inner iterations (2 × 4) let the salad be pushed 10 mm aside; one substep (1 × 8) failed an
    /// episode of Task 2's batch with interference (the arm timed out descending, 42 mm past a constraint).
    pub solver_iterations: usize,
    /// Rapier's inner PGS iterations per substep (`num_internal_pgs_iterations`), which do not recompute the mass
    /// matrix. Default 8 (Rapier's own default is 1).
    pub pgs_iterations: usize,
    /// Natural frequency of contact position correction (Hz; twice this against fixed bodies). Default 100
    /// (Rapier's default 30).
    pub contact_frequency: f64,
}

impl SimOptions {
    pub fn for_scene(scene: &Scene) -> SimOptions {
        SimOptions {
            physics_step: scene.simulation.physics_step,
            motor_stiffness: 1e5,
            motor_damping: 1e3,
            touch_distance: 0.001,
            solver_iterations: 2,
            pgs_iterations: 8,
            contact_frequency: 100.0,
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

/// A part of the hand, as contacts report it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HandPart {
    /// The hand link.
    Palm,
    /// A finger, by its index in the gripper description.
    Finger(usize),
    /// The held cuboid.
    Held(ObjectId),
}

/// What a hand part touches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Body {
    Object(ObjectId),
    Table,
    Wall,
    /// One of the arm's links above the hand.
    Arm,
}

/// A body an object touches, for saying what it rests or leans on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Support {
    Table,
    Wall,
    Object(ObjectId),
    /// The palm or a finger.
    Hand,
    /// One of the arm's links above the hand.
    Arm,
}

/// A contact between the hand (or the cuboid it holds) and another body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touch {
    pub part: HandPart,
    pub other: Body,
    /// How deep the two interpenetrate at the deepest contact point (m); 0 when they only touch.
    pub depth: f64,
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
    /// Every object as it lies: the face down, its extents then, and how far it leans off that face.
    pub object_boxes: Vec<LyingBox>,
    /// What every object touches (closer than [`SimOptions::touch_distance`]), each body once, in a fixed order.
    pub object_contacts: Vec<Vec<Support>>,
    /// The object attached to the hand, if any.
    pub attached: Option<ObjectId>,
    /// How far the held cuboid's centre has moved relative to the hand since it was attached (m); 0 when nothing is
    /// held.
    pub held_slip: f64,
    /// Every contact of the hand and the held cuboid with another body (the pairs the grasp exempts excluded).
    pub touches: Vec<Touch>,
    /// Every finger has reached its open or closed position, or (closing) stopped on contact.
    pub gripper_settled: bool,
}

/// The result of [`SimWorld::try_grasp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GraspOutcome {
    /// Attached; the cuboid reaches this far below the tool point with the hand upright: the height above its
    /// bottom face as it lies ([`hanging_depth`], also after a grasp made with the hand tilted).
    Attached { tool_above_bottom: f64 },
    /// No finger on these sides of the closing axis touches the cuboid; its centre is at `offset` in the tool
    /// frame (for diagnosis only: contact alone decides).
    NoContact { sides: Sides, offset: [f64; 3] },
}

const STATIC_GROUP: Group = Group::GROUP_1;
const ARM_GROUP: Group = Group::GROUP_2;
const HAND_GROUP: Group = Group::GROUP_3;
const OBJECT_GROUP: Group = Group::GROUP_4;

/// A finger as the simulator drives it.
struct FingerState {
    /// Its joints' coordinates, palm outward.
    coordinates: Vec<usize>,
    colliders: Vec<ColliderHandle>,
    side: Side,
    /// Closing stopped on contact (until the next open).
    stopped: bool,
}

/// The contact pairs the grasp exempts: the held cuboid's collider with each collider of the fingers that hold it
/// (and, after a release, those of them that have not parted yet).
#[derive(Default)]
struct GraspFilter {
    exempt: Vec<(ColliderHandle, ColliderHandle)>,
}

impl PhysicsHooks for GraspFilter {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        let (a, b) = (context.collider1, context.collider2);
        let exempt = self.exempt.iter().any(|&(c, f)| (a == c && b == f) || (a == f && b == c));
        (!exempt).then_some(SolverFlags::COMPUTE_RIGID_IMPULSES)
    }
}

/// What a collider is, for contact reports.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Hand(HandPart),
    Object(ObjectId),
    Other(Body),
}

/// The simulated world. Owned by the episode loop.
pub struct SimWorld {
    world: PhysicsWorld,
    model: RobotModel,
    arm: Arm,
    options: SimOptions,
    multibody: MultibodyJointHandle,
    /// The multibody link of each model coordinate, and the joint axis that coordinate moves.
    coordinate_links: Vec<usize>,
    coordinate_axes: Vec<JointAxis>,
    fingers: Vec<FingerState>,
    /// The hand link's colliders.
    palm: Vec<ColliderHandle>,
    /// Every collider's role, for contact reports.
    roles: std::collections::HashMap<ColliderHandle, Role>,
    /// The hand's rigid body (the parent of grasp joints).
    hand: RigidBodyHandle,
    objects: Vec<RigidBodyHandle>,
    object_colliders: Vec<ColliderHandle>,
    object_sizes: Vec<[f64; 3]>,
    /// Integrated position targets and commanded velocities, per model coordinate.
    q_target: Vec<f64>,
    v_command: Vec<f64>,
    gripper: GripperCommand,
    /// The held object, its grasp joint and the hand-from-object pose when attached.
    attachment: Option<(ObjectId, ImpulseJointHandle, Isometry3<f64>)>,
    filter: GraspFilter,
    kinematics: KinematicsData,
    time: f64,
}

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

/// An empty world with gravity, the physics step, and contacts stiff enough that the arm (whose joints may push
/// with their full effort) cannot drive the hand into a light cuboid: see [`SimOptions::solver_iterations`].
fn physics_world(options: &SimOptions) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = options.physics_step as Real;
    let p = &mut world.integration_parameters;
    p.num_solver_iterations = options.solver_iterations;
    p.num_internal_pgs_iterations = options.pgs_iterations;
    p.contact_softness.natural_frequency = options.contact_frequency as Real;
    p.static_contact_softness.natural_frequency = 2.0 * options.contact_frequency as Real;
    world
}

/// Inserts the table and the walls as fixed cuboids (the table's top at its top height), with their roles.
fn insert_table_and_walls(
    world: &mut PhysicsWorld,
    scene: &Scene,
    roles: &mut std::collections::HashMap<ColliderHandle, Role>,
) {
    let static_groups = groups(STATIC_GROUP, ARM_GROUP | HAND_GROUP | OBJECT_GROUP);
    let t = &scene.table;
    let (_, table) = world.insert(
        RigidBodyBuilder::fixed().translation(Vector::new(
            t.centre[0] as Real,
            t.centre[1] as Real,
            (t.top_height - t.thickness / 2.0) as Real,
        )),
        ColliderBuilder::cuboid((t.size[0] / 2.0) as Real, (t.size[1] / 2.0) as Real, (t.thickness / 2.0) as Real)
            .friction(0.8)
            .collision_groups(static_groups),
    );
    roles.insert(table, Role::Other(Body::Table));
    for w in &scene.walls {
        let (_, wall) = world.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(
                w.centre[0] as Real,
                w.centre[1] as Real,
                w.centre[2] as Real,
            )),
            ColliderBuilder::cuboid((w.size[0] / 2.0) as Real, (w.size[1] / 2.0) as Real, (w.size[2] / 2.0) as Real)
                .collision_groups(static_groups),
        );
        roles.insert(wall, Role::Other(Body::Wall));
    }
}

/// Inserts every object as a dynamic cuboid resting upright at its start region's centre, with its role; returns
/// the bodies and colliders in object order.
fn insert_objects(
    world: &mut PhysicsWorld,
    scene: &Scene,
    roles: &mut std::collections::HashMap<ColliderHandle, Role>,
) -> (Vec<RigidBodyHandle>, Vec<ColliderHandle>) {
    let mut objects = Vec::new();
    let mut object_colliders = Vec::new();
    for (id, o) in scene.object_ids().zip(scene.objects()) {
        let r = scene.region(o.start);
        let (body, collider) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(r.centre[0] as Real, r.centre[1] as Real, scene.resting_height(id) as Real))
                .can_sleep(false),
            ColliderBuilder::cuboid((o.size[0] / 2.0) as Real, (o.size[1] / 2.0) as Real, (o.size[2] / 2.0) as Real)
                .mass(o.mass as Real)
                .friction(o.friction as Real)
                .collision_groups(groups(OBJECT_GROUP, STATIC_GROUP | ARM_GROUP | HAND_GROUP | OBJECT_GROUP))
                .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS),
        );
        roles.insert(collider, Role::Object(id));
        objects.push(body);
        object_colliders.push(collider);
    }
    (objects, object_colliders)
}

/// Inserts the arm from the model's parsed URDF (the file is read once per process, not once per episode) as a
/// multibody with a fixed root at `world_from_root`, gravity-free, never sleeping, its links colliding with the
/// table and the cuboids only; returns its handles and the URDF names of its joints and links, in handle order.
fn insert_arm(
    world: &mut PhysicsWorld,
    scene: &Scene,
    model: &RobotModel,
    world_from_root: &Isometry3<f64>,
) -> (UrdfRobotHandles<Option<MultibodyJointHandle>>, Vec<String>, Vec<String>) {
    let loader = UrdfLoaderOptions {
        make_roots_fixed: true,
        rigid_body_blueprint: RigidBodyBuilder::dynamic().gravity_scale(0.0).can_sleep(false),
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .collision_groups(groups(ARM_GROUP, STATIC_GROUP | OBJECT_GROUP)),
        ..Default::default()
    };
    let urdf = model.urdf();
    let mesh_dir = scene.robot.urdf.parent().unwrap_or(std::path::Path::new("."));
    let mut urdf_robot = UrdfRobot::from_robot(urdf, loader, mesh_dir);
    urdf_robot.append_transform(&convert::rapier_from_isometry(world_from_root));
    let joint_names: Vec<String> =
        urdf_robot.joints.iter().map(|j| urdf.joints[j.urdf_joint_index].name.clone()).collect();
    let link_names: Vec<String> = urdf_robot.links.iter().map(|l| urdf.links[l.urdf_link_index].name.clone()).collect();
    let handles = urdf_robot.insert_using_multibody_joints(
        &mut world.bodies,
        &mut world.colliders,
        &mut world.multibody_joints,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    (handles, joint_names, link_names)
}

/// The hand's body and colliders, as [`hand_colliders`] finds them.
struct HandColliders {
    hand: RigidBodyHandle,
    palm: Vec<ColliderHandle>,
    /// Each finger's, in gripper order.
    fingers: Vec<Vec<ColliderHandle>>,
}

/// Gives every arm collider its role and makes the hand and the fingers touch everything but the arm (see the
/// module docs), recomputing each link's mass from its colliders. The palm is every collider of the last arm
/// joint's link and of the links fixed to it (a hand on a flange).
fn hand_colliders(
    world: &mut PhysicsWorld,
    model: &RobotModel,
    arm: &Arm,
    handles: &UrdfRobotHandles<Option<MultibodyJointHandle>>,
    link_names: &[String],
    roles: &mut std::collections::HashMap<ColliderHandle, Role>,
    path: &std::path::Path,
) -> Result<HandColliders, Error> {
    let hand_link = model.joint(*arm.joints.last().expect("an arm has joints")).child;
    let finger_of = |link| arm.gripper.fingers.iter().position(|f| f.links.contains(&link));
    let mut hand = None;
    let mut palm = Vec::new();
    let mut finger_colliders = vec![Vec::new(); arm.gripper.fingers.len()];
    for (link, name) in handles.links.iter().zip(link_names) {
        let id = model.link_id(name);
        let on_hand = id.is_some_and(|l| l == hand_link || is_descendant(model, l, hand_link));
        if id == Some(hand_link) {
            hand = Some(link.body);
        }
        for c in &link.colliders {
            let role = match id {
                Some(l) if rigidly_attached(model, l, hand_link) => {
                    palm.push(c.handle);
                    Role::Hand(HandPart::Palm)
                }
                Some(l) => match finger_of(l) {
                    Some(f) => {
                        finger_colliders[f].push(c.handle);
                        Role::Hand(HandPart::Finger(f))
                    }
                    None => Role::Other(Body::Arm),
                },
                None => Role::Other(Body::Arm),
            };
            roles.insert(c.handle, role);
            if on_hand {
                world.colliders[c.handle].set_collision_groups(groups(HAND_GROUP, STATIC_GROUP | OBJECT_GROUP));
            }
        }
        let body = &mut world.bodies[link.body];
        body.recompute_mass_properties_from_colliders(&world.colliders);
    }
    let hand =
        hand.ok_or_else(|| Error::MissingJoint { path: path.to_owned(), name: model.link(hand_link).name.clone() })?;
    Ok(HandColliders { hand, palm, fingers: finger_colliders })
}

/// The arm's multibody, its kinematics brought up to date, and the multibody link of each model coordinate (every
/// moving joint of the model must be in the physics model).
fn coordinate_links(
    world: &mut PhysicsWorld,
    model: &RobotModel,
    handles: &UrdfRobotHandles<Option<MultibodyJointHandle>>,
    joint_names: &[String],
    path: &std::path::Path,
) -> Result<(MultibodyJointHandle, Vec<usize>), Error> {
    let multibody = handles
        .joints
        .iter()
        .find_map(|j| j.joint)
        .ok_or_else(|| Error::MissingJoint { path: path.to_owned(), name: "any".into() })?;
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
            link.ok_or_else(|| Error::MissingJoint { path: path.to_owned(), name: model.joints()[j].name.clone() })?;
    }
    Ok((multibody, coordinate_links))
}

/// The multibody joint axis a model joint moves along (rapier3d-urdf: `LinX` for a prismatic joint, `AngX` for a
/// revolute or continuous one).
fn motor_axis(joint: &robot::Joint) -> JointAxis {
    if joint.kind.is_prismatic() { JointAxis::LinX } else { JointAxis::AngX }
}

/// How close to its goal a finger joint counts as there: 0.05 rad for a revolute one, 1 mm for a prismatic one
/// (a parallel gripper's whole stroke is a few centimetres).
fn settle_tolerance(axis: JointAxis) -> f64 {
    if axis == JointAxis::LinX { 0.001 } else { 0.05 }
}

/// [`motor_axis`] of each model coordinate.
fn coordinate_axes(model: &RobotModel) -> Vec<JointAxis> {
    let mut axes = vec![JointAxis::AngX; model.coordinate_count()];
    for joint in model.joints() {
        if let Some(c) = joint.coordinate {
            axes[c] = motor_axis(joint);
        }
    }
    axes
}

/// Each finger as the simulator drives it: its joints' coordinates and its colliders, open, not stopped.
fn finger_states(model: &RobotModel, arm: &Arm, finger_colliders: Vec<Vec<ColliderHandle>>) -> Vec<FingerState> {
    arm.gripper
        .fingers
        .iter()
        .zip(finger_colliders)
        .map(|(f, colliders)| FingerState {
            coordinates: f.joints.iter().map(|j| model.joint(*j).coordinate.expect("finger joints move")).collect(),
            colliders,
            side: f.side,
            stopped: false,
        })
        .collect()
}

impl SimWorld {
    /// Builds the world with the arm at the scene's home configuration and the gripper open.
    pub fn new(scene: &Scene, model: &RobotModel, arm: &Arm, options: SimOptions) -> Result<SimWorld, Error> {
        let mut world = physics_world(&options);
        let mut roles = std::collections::HashMap::new();
        insert_table_and_walls(&mut world, scene, &mut roles);
        let (objects, object_colliders) = insert_objects(&mut world, scene, &mut roles);

        // The arm.
        let path = &scene.robot.urdf;
        let world_from_root = robot::mount_pose(scene.robot.base, scene.robot.yaw);
        let (handles, joint_names, link_names) = insert_arm(&mut world, scene, model, &world_from_root);
        let HandColliders { hand, palm, fingers: finger_colliders } =
            hand_colliders(&mut world, model, arm, &handles, &link_names, &mut roles, path)?;
        let (multibody, coordinate_links) = coordinate_links(&mut world, model, &handles, &joint_names, path)?;

        let q = arm.configuration_with(model, &scene.robot.home, &arm.gripper.open);
        let mut kinematics = KinematicsData::new(model);
        kinematics.world_from_root = world_from_root;
        let fingers = finger_states(model, arm, finger_colliders);
        let mut sim = SimWorld {
            world,
            model: model.clone(),
            arm: arm.clone(),
            options,
            multibody,
            coordinate_links,
            coordinate_axes: coordinate_axes(model),
            fingers,
            palm,
            roles,
            hand,
            objects,
            object_colliders,
            object_sizes: scene.objects().iter().map(|o| o.size).collect(),
            q_target: q.clone(),
            v_command: vec![0.0; model.coordinate_count()],
            gripper: GripperCommand::Open,
            attachment: None,
            filter: GraspFilter::default(),
            kinematics,
            time: 0.0,
        };
        sim.place_arm(&q);
        Ok(sim)
    }

    /// Puts the arm at `q` at rest (before the first step).
    fn place_arm(&mut self, q: &[f64]) {
        let model = &self.model;
        let (mb, _) = self.world.multibody_joints.get_mut(self.multibody).expect("the arm");
        for joint in model.joints() {
            let Some(c) = joint.coordinate else { continue };
            let link = &mut mb.link_mut(self.coordinate_links[c]).expect("mapped link").joint;
            let axis = motor_axis(joint);
            let current = link.coords()[axis as usize] as f64;
            link.apply_displacement(&[(q[c] - current) as Real]);
            // The URDF's effort limit bounds the motor's torque or force (set once: later motor updates keep it),
            // so the arm and the fingers yield to contacts.
            link.data.set_motor_max_force(axis, joint.max_effort as Real);
        }
        mb.forward_kinematics(&self.world.bodies, true);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        self.apply_motors();
    }

    fn apply_motors(&mut self) {
        let (k, d) = (self.options.motor_stiffness as Real, self.options.motor_damping as Real);
        let (mb, _) = self.world.multibody_joints.get_mut(self.multibody).expect("the arm");
        for (c, (&link, &axis)) in self.coordinate_links.iter().zip(&self.coordinate_axes).enumerate() {
            let joint = &mut mb.link_mut(link).expect("mapped link").joint;
            joint.data.set_motor(axis, self.q_target[c] as Real, self.v_command[c] as Real, k, d);
        }
    }

    /// Sets the arm's joint velocities (in [`Arm::joints`] order) until the next command.
    pub fn command(&mut self, arm_velocities: &[f64]) {
        for (c, v) in self.arm.coordinates(&self.model).zip(arm_velocities) {
            self.v_command[c] = if v.is_finite() { *v } else { 0.0 };
        }
    }

    pub fn set_gripper(&mut self, command: GripperCommand) {
        if command == GripperCommand::Open {
            for f in &mut self.fingers {
                f.stopped = false;
            }
        }
        self.gripper = command;
    }

    /// The gripper command's goal position for joint `k` of a finger (palm outward).
    fn finger_goal(&self, k: usize) -> f64 {
        let g = &self.arm.gripper;
        match self.gripper {
            GripperCommand::Open => g.open[k],
            GripperCommand::Close => g.closed[k],
        }
    }

    /// Does any of `colliders` touch any other body (module docs)?
    fn touching(&self, colliders: &[ColliderHandle], other: Option<ColliderHandle>) -> bool {
        colliders.iter().any(|&c| {
            self.world.narrow_phase.contact_pairs_with(c).any(|pair| {
                let partner = if pair.collider1 == c { pair.collider2 } else { pair.collider1 };
                other.is_none_or(|o| o == partner) && closest_point(pair) < self.options.touch_distance
            })
        })
    }

    /// Advances the world by one physics step.
    pub fn step(&mut self) {
        let dt = self.options.physics_step;
        // Fingers move toward the gripper's goal at its speed, closing ones stopping where they touch; then every
        // position target follows its velocity.
        let max_step = self.arm.gripper.speed * dt;
        for i in 0..self.fingers.len() {
            if self.gripper == GripperCommand::Close && !self.fingers[i].stopped {
                let touching = self.touching(&self.fingers[i].colliders, None);
                self.fingers[i].stopped = touching;
            }
            for k in 0..self.fingers[i].coordinates.len() {
                let c = self.fingers[i].coordinates[k];
                self.v_command[c] = if self.fingers[i].stopped {
                    0.0
                } else {
                    (self.finger_goal(k) - self.q_target[c]).clamp(-max_step, max_step) / dt
                };
            }
        }
        for (target, v) in self.q_target.iter_mut().zip(&self.v_command) {
            *target += v * dt;
        }
        self.apply_motors();
        if self.attachment.is_none() {
            // A released cuboid's pairs with the fingers stay exempt until the two part (module docs).
            let colliders = &self.world.colliders;
            self.filter.exempt.retain(|&(c, f)| colliders[c].compute_aabb().intersects(&colliders[f].compute_aabb()));
        }
        self.world.step_with_events(&self.filter, &());
        self.time += dt;
    }

    /// The world as sensors would report it.
    pub fn observe(&self) -> Observation {
        let (mb, _) = self.world.multibody_joints.get(self.multibody).expect("the arm");
        let velocities = mb.generalized_velocity();
        let mut q = vec![0.0; self.coordinate_links.len()];
        let mut q_dot = vec![0.0; self.coordinate_links.len()];
        for (c, (&link, &axis)) in self.coordinate_links.iter().zip(&self.coordinate_axes).enumerate() {
            let l = mb.link(link).expect("mapped link");
            q[c] = l.joint.coords()[axis as usize] as f64;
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
        let object_boxes =
            poses.iter().zip(&self.object_sizes).map(|(pose, &size)| LyingBox::of(size, &pose.rotation)).collect();
        let object_contacts = self.object_colliders.iter().map(|&c| self.contacts_of(c)).collect();
        let object_speeds = self.objects.iter().map(|&h| self.world.bodies[h].linvel().length() as f64).collect();
        let settled = self.fingers.iter().all(|f| {
            (self.gripper == GripperCommand::Close && f.stopped)
                || f.coordinates
                    .iter()
                    .enumerate()
                    .all(|(k, &c)| (q[c] - self.finger_goal(k)).abs() < settle_tolerance(self.coordinate_axes[c]))
        });
        let held_slip = self.attachment.map_or(0.0, |(o, _, at_grasp)| {
            let now = self.hand_from_object(o);
            (now.translation.vector - at_grasp.translation.vector).norm()
        });
        Observation {
            time: self.time,
            q,
            q_dot,
            objects,
            object_speeds,
            object_boxes,
            object_contacts,
            attached: self.attachment.map(|(o, _, _)| o),
            held_slip,
            touches: self.touches(),
            gripper_settled: settled,
        }
    }

    /// Every contact of a hand part or the held cuboid with another body, deepest point per pair.
    fn touches(&self) -> Vec<Touch> {
        let held = self.attachment.map(|(o, _, _)| o);
        let mut parts: Vec<ColliderHandle> = self.palm.clone();
        parts.extend(self.fingers.iter().flat_map(|f| f.colliders.iter().copied()));
        if let Some(o) = held {
            parts.push(self.object_colliders[o.index()]);
        }
        let mut touches = Vec::new();
        for &c in &parts {
            let part = match self.roles[&c] {
                Role::Hand(part) => part,
                Role::Object(o) => HandPart::Held(o),
                Role::Other(_) => unreachable!("parts are hand colliders or the held cuboid"),
            };
            for pair in self.world.narrow_phase.contact_pairs_with(c) {
                let partner = if pair.collider1 == c { pair.collider2 } else { pair.collider1 };
                let other = match self.roles.get(&partner) {
                    Some(Role::Object(o)) if Some(*o) == held => continue,
                    Some(Role::Object(o)) => Body::Object(*o),
                    Some(Role::Other(body)) => *body,
                    // The held cuboid against the hand is the grasp itself; hand parts never touch each other.
                    Some(Role::Hand(_)) | None => continue,
                };
                let closest = closest_point(pair);
                if closest < self.options.touch_distance {
                    touches.push(Touch { part, other, depth: (-closest).max(0.0) });
                }
            }
        }
        touches
    }

    /// What the collider `c` of an object touches, each body once, sorted.
    fn contacts_of(&self, c: ColliderHandle) -> Vec<Support> {
        let mut out: Vec<Support> = self
            .world
            .narrow_phase
            .contact_pairs_with(c)
            .filter(|pair| closest_point(pair) < self.options.touch_distance)
            .filter_map(|pair| {
                let partner = if pair.collider1 == c { pair.collider2 } else { pair.collider1 };
                Some(match self.roles.get(&partner)? {
                    Role::Object(o) => Support::Object(*o),
                    Role::Hand(_) => Support::Hand,
                    Role::Other(Body::Table) => Support::Table,
                    Role::Other(Body::Wall) => Support::Wall,
                    Role::Other(Body::Arm | Body::Object(_)) => Support::Arm,
                })
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    fn hand_from_object(&self, object: ObjectId) -> Isometry3<f64> {
        let hand = convert::isometry_from_rapier(self.world.bodies[self.hand].position());
        let body = convert::isometry_from_rapier(self.world.bodies[self.objects[object.index()]].position());
        hand.inverse() * body
    }

    /// Where the tool point is, from the observed joint positions.
    fn tool_pose(&mut self, q: &[f64]) -> Isometry3<f64> {
        robot::forward_kinematics(&self.model, &mut self.kinematics, q);
        *self.kinematics.world_from_link(self.arm.tool)
    }

    /// Attaches `object` to the hand if fingers on both sides of the closing axis touch it (module docs);
    /// otherwise leaves it and says which sides had no contact.
    pub fn try_grasp(&mut self, object: ObjectId) -> GraspOutcome {
        let collider = self.object_colliders[object.index()];
        let holding: Vec<usize> =
            (0..self.fingers.len()).filter(|&f| self.touching(&self.fingers[f].colliders, Some(collider))).collect();
        let q = self.observe().q;
        let tool = self.tool_pose(&q);
        let body = self.objects[object.index()];
        let object_pose = convert::isometry_from_rapier(self.world.bodies[body].position());
        let mut touched = Sides::default();
        for &f in &holding {
            touched.insert(self.fingers[f].side);
        }
        let missing = Sides { positive: !touched.positive, negative: !touched.negative };
        if !missing.is_empty() {
            let offset = tool.inverse_transform_point(&Point3::from(object_pose.translation.vector));
            return GraspOutcome::NoContact { sides: missing, offset: [offset.x, offset.y, offset.z] };
        }
        let hand_from_object = self.hand_from_object(object);
        let joint = FixedJointBuilder::new()
            .local_frame1(convert::rapier_from_isometry(&hand_from_object))
            .local_frame2(rapier3d::math::Pose::IDENTITY);
        let handle = self.world.impulse_joints.insert(self.hand, body, joint, true);
        self.attachment = Some((object, handle, hand_from_object));
        self.filter.exempt =
            holding.iter().flat_map(|&f| self.fingers[f].colliders.iter().map(move |&c| (collider, c))).collect();
        let size = self.object_sizes[object.index()];
        GraspOutcome::Attached {
            tool_above_bottom: hanging_depth(size, &self.arm.gripper.approach, &(tool.inverse() * object_pose)),
        }
    }

    /// Removes the grasp joint, if any; the cuboid then falls and settles.
    pub fn release(&mut self) {
        if let Some((_, handle, _)) = self.attachment.take() {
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

    /// How deep `object`, were it at `pose`, would reach into the hand (palm and fingers) as the hand is now (m);
    /// 0 when clear. For interference, which must not set a cuboid into the fingers.
    pub fn hand_overlap(&self, object: ObjectId, pose: ObjectPose) -> f64 {
        let shape = self.world.colliders[self.object_colliders[object.index()]].shape();
        let at = upright(pose);
        let hand = self.palm.iter().chain(self.fingers.iter().flat_map(|f| f.colliders.iter()));
        hand.filter_map(|&c| {
            let part = &self.world.colliders[c];
            rapier3d::parry::query::contact(&at, shape, part.position(), part.shape(), 0.0).ok().flatten()
        })
        .map(|contact| -f64::from(contact.dist))
        .fold(0.0, f64::max)
    }

    /// Sets an object down at `pose`, upright and at rest (a person moving it, for tests and demonstrations).
    pub fn set_object_pose(&mut self, object: ObjectId, pose: ObjectPose) {
        let body = &mut self.world.bodies[self.objects[object.index()]];
        body.set_position(upright(pose), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
    }

    /// Lays an object at rest on its `face` at `pose` (the yaw is its first horizontal axis's, [`Face::axes`]): a
    /// person laying it down the other way.
    pub fn set_object_lying(&mut self, object: ObjectId, pose: ObjectPose, face: Face) {
        let rotation = LyingBox::rotation(face, pose.yaw);
        let at = Isometry3::from_parts(Vector3::from(pose.position).into(), rotation);
        let body = &mut self.world.bodies[self.objects[object.index()]];
        body.set_position(convert::rapier_from_isometry(&at), true);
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

/// How far below the tool point a cuboid of `size` at `tool_from_object` reaches along the gripper's `approach` axis
/// (tool frame): its deepest corner. With the hand upright this is the tool's height above the cuboid's bottom face
/// as it lies; for a cuboid grasped with the hand tilted (a stall near the arm's base, [`crate::control::skills`])
/// it is that height once the hand is upright again, as the carry and the place hold it.
fn hanging_depth(size: [f64; 3], approach: &::nalgebra::Unit<Vector3<f64>>, tool_from_object: &Isometry3<f64>) -> f64 {
    let half = Vector3::from(size) / 2.0;
    let corner = |i: u8| {
        let sign = |bit: u8| if i & bit == 0 { -1.0 } else { 1.0 };
        Point3::new(sign(1) * half.x, sign(2) * half.y, sign(4) * half.z)
    };
    (0..8).map(|i| approach.dot(&(tool_from_object * corner(i)).coords)).fold(f64::NEG_INFINITY, f64::max)
}

/// An upright object pose (a position and a yaw about the world's z) as rapier's.
fn upright(pose: ObjectPose) -> rapier3d::math::Pose {
    convert::rapier_from_isometry(&Isometry3::new(Vector3::from(pose.position), Vector3::z() * pose.yaw))
}

/// The smallest distance between the two colliders of `pair` over its contact points (negative: penetration);
/// infinite without contact points.
fn closest_point(pair: &ContactPair) -> f64 {
    pair.manifolds().iter().flat_map(|m| m.points.iter()).map(|p| p.dist as f64).fold(f64::INFINITY, f64::min)
}

/// Is `link` the hand link `hand`, or fixed to it (a flange, a hand mounted on it) with no moving joint between?
fn rigidly_attached(model: &RobotModel, link: crate::robot::LinkId, hand: crate::robot::LinkId) -> bool {
    let mut current = link;
    loop {
        if current == hand {
            return true;
        }
        match model.link(current).parent_joint {
            Some(j) if model.joint(j).coordinate.is_none() => current = model.joint(j).parent,
            _ => return false,
        }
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

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Unit, Vector3};

    use super::hanging_depth;

    #[test]
    fn a_cuboid_hangs_as_deep_as_its_deepest_corner_along_the_approach_axis() {
        // The JACO's tool frame: approach along +z. The book (9 × 6 × 2.5 cm) lying on a long side, its centre 19 mm
        // beyond the tool point: 6 cm tall along the approach, so 19 + 30 mm deep with the hand upright.
        let approach = Unit::new_normalize(Vector3::z());
        let size = [0.09, 0.025, 0.06];
        let upright = Isometry3::translation(0.0, 0.0, 0.019);
        assert!((hanging_depth(size, &approach, &upright) - 0.049).abs() < 1e-12);
        // Grasped with the hand tilted 8° about the closing axis (x, across the 2.5 cm): in the tool frame the book
        // is turned 8° about x, and its lower corner reaches 0.019 + 0.03 cos 8° + 0.0125 sin 8° below.
        let tilt = 8f64.to_radians();
        let tilted = Isometry3::new(Vector3::new(0.0, 0.0, 0.019), Vector3::x() * tilt);
        let want = 0.019 + 0.03 * tilt.cos() + 0.0125 * tilt.sin();
        assert!((hanging_depth(size, &approach, &tilted) - want).abs() < 1e-12);
    }
}
