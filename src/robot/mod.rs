//! The robot: an immutable [`RobotModel`] read from a URDF (links, joints, axes, limits, named frames, primitive
//! shapes), [`KinematicsData`] buffers, forward kinematics and geometric Jacobians ([`kinematics`]), and the
//! [`Arm`]: which joints the controller drives, its tool frame and fingertips (Pinocchio-style model/data split).

pub mod kinematics;
pub mod model;

use std::path::PathBuf;

pub use kinematics::{KinematicsData, forward_kinematics, jacobian, jacobian_into, point_in_world};
pub use model::{Joint, JointId, JointKind, Link, LinkId, LinkShape, MAX_LINKS, RobotModel, Shape};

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
    #[error(transparent)]
    Arm(ArmError),
}

/// The part of the model the controller uses: the joints from the root to the tool (the arm), the tool frame, and
/// the gripper (its fingers, their positions, the tool frame's axes).
#[derive(Clone, Debug)]
pub struct Arm {
    /// The arm's joints, root first; the controller's variables.
    pub joints: Vec<JointId>,
    pub tool: LinkId,
    pub gripper: Gripper,
}

/// The side of the closing axis a finger's base lies on (in the tool frame, gripper open).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Positive,
    Negative,
}

impl Side {
    pub fn name(self) -> &'static str {
        match self {
            Side::Positive => "+closing-axis",
            Side::Negative => "-closing-axis",
        }
    }
}

/// A set of sides of the closing axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sides {
    pub positive: bool,
    pub negative: bool,
}

impl Sides {
    pub fn contains(self, side: Side) -> bool {
        match side {
            Side::Positive => self.positive,
            Side::Negative => self.negative,
        }
    }

    pub fn insert(&mut self, side: Side) {
        match side {
            Side::Positive => self.positive = true,
            Side::Negative => self.negative = true,
        }
    }

    pub fn is_empty(self) -> bool {
        !self.positive && !self.negative
    }

    /// The sides in the set, positive first.
    pub fn iter(self) -> impl Iterator<Item = Side> {
        [Side::Positive, Side::Negative].into_iter().filter(move |&s| self.contains(s))
    }

    /// "the +closing-axis side", "the -closing-axis side" or "either side".
    pub fn describe(self) -> String {
        match (self.positive, self.negative) {
            (true, true) => "either side".into(),
            (false, false) => "no side".into(),
            _ => format!("the {} side", self.iter().next().expect("one side").name()),
        }
    }
}

impl serde::Serialize for Sides {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.iter())
    }
}

#[derive(Clone, Debug)]
pub struct Finger {
    /// From the palm outward.
    pub joints: Vec<JointId>,
    /// The links those joints move (each joint's child).
    pub links: Vec<LinkId>,
    pub tip: LinkId,
    pub side: Side,
}

/// The hand as data (the scene's `[robot.gripper]`), checked against the model by [`Arm::new`].
#[derive(Clone, Debug)]
pub struct Gripper {
    pub fingers: Vec<Finger>,
    /// Open and closed position of each finger joint, from the palm outward (rad).
    pub open: Vec<f64>,
    pub closed: Vec<f64>,
    /// Closing speed of the finger joints (rad/s).
    pub speed: f64,
    /// The tool frame's approach and closing axes (unit).
    pub approach: nalgebra::Unit<nalgebra::Vector3<f64>>,
    pub closing: nalgebra::Unit<nalgebra::Vector3<f64>>,
    /// The widest cuboid the open gripper closes on (m): the smallest gap, along the closing axis, between the
    /// fingertip spheres (radius `tip_radius`) of two fingers on opposite sides, the gripper open. The Panda's
    /// pads 0.08 m apart; for the JACO's curled fingers a lower bound of what they reach around.
    pub opening: f64,
}

impl Gripper {
    /// Why the gripper cannot close on a cuboid of horizontal size `[x, y]` (m), if it cannot: its narrower side
    /// is wider than [`Gripper::opening`].
    pub fn refuses(&self, size: [f64; 2]) -> Option<String> {
        let narrow = size[0].min(size[1]);
        (narrow > self.opening).then(|| {
            format!("its narrower side ({narrow:.3} m) is wider than the gripper's opening ({:.3} m)", self.opening)
        })
    }
}

/// A finger by URDF names (as a scene gives it).
#[derive(Clone, Copy, Debug)]
pub struct FingerNames<'a> {
    pub joints: &'a [String],
    pub tip: &'a str,
}

/// A gripper by URDF names and numbers (as a scene gives it); [`Arm::new`] resolves and checks it.
#[derive(Clone, Debug)]
pub struct GripperNames<'a> {
    pub fingers: Vec<FingerNames<'a>>,
    pub open: &'a [f64],
    pub closed: &'a [f64],
    pub speed: f64,
    pub approach_axis: [f64; 3],
    pub closing_axis: [f64; 3],
    /// The radius of the sphere around each fingertip frame (`robot.fingertip_radius`), for the opening (m).
    pub tip_radius: f64,
}

/// Why a tool frame or gripper description does not fit the model: the scene key at fault and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct ArmError {
    pub key: &'static str,
    pub message: String,
}

impl Arm {
    /// Resolves the tool frame and the gripper. Refuses (naming the scene key) a tool frame with no moving joint
    /// above it, an unknown joint or link, a finger
    /// joint that does not move or lies on the arm, a finger whose joints are not a chain ending above its tip, a
    /// movable joint that belongs to no finger (a finger count that does not match the model), open or closed
    /// positions outside a joint's limits, a closing speed above a finger joint's velocity limit, and a gripper
    /// without a finger on each side of the closing axis.
    pub fn new(model: &RobotModel, tool: &str, gripper: &GripperNames) -> Result<Arm, Error> {
        let tool_link = find_link(model, tool, "robot.tool_frame", String::new())?;
        let joints = model.chain(tool_link);
        if joints.is_empty() {
            return Err(bad("robot.tool_frame", format!("`{tool}` has no moving joint above it")));
        }
        let mut fingers = Vec::new();
        let mut claimed: Vec<JointId> = Vec::new();
        for (i, names) in gripper.fingers.iter().enumerate() {
            fingers.push(resolve_finger(model, tool, &joints, i, names, &mut claimed)?);
        }
        check_all_claimed(model, &joints, &claimed, gripper.fingers.len())?;
        check_finger_limits(model, &fingers, gripper)?;
        let unit = |v: [f64; 3]| nalgebra::Unit::new_normalize(nalgebra::Vector3::from(v));
        let (approach, closing) = (unit(gripper.approach_axis), unit(gripper.closing_axis));
        assign_sides(model, tool_link, &mut fingers, gripper.open, &closing)?;
        let opening = opening(model, tool_link, &fingers, gripper.open, &closing, gripper.tip_radius);
        Ok(Arm {
            joints,
            tool: tool_link,
            gripper: Gripper {
                fingers,
                open: gripper.open.to_vec(),
                closed: gripper.closed.to_vec(),
                speed: gripper.speed,
                approach,
                closing,
                opening,
            },
        })
    }

    /// The fingertip frames, one per finger.
    pub fn fingertips(&self) -> impl Iterator<Item = LinkId> + '_ {
        self.gripper.fingers.iter().map(|f| f.tip)
    }

    /// A full configuration: `arm` for the arm joints (in [`Arm::joints`] order), the fingers at `fingers`
    /// (one position per finger joint, palm outward: [`Gripper::open`] or [`Gripper::closed`]).
    pub fn configuration_with(&self, model: &RobotModel, arm: &[f64], fingers: &[f64]) -> Vec<f64> {
        let mut q = self.configuration(model, arm);
        self.set_fingers(model, &mut q, fingers);
        q
    }

    /// Sets every finger's joints in the full configuration `q` to `positions` (palm outward).
    pub fn set_fingers(&self, model: &RobotModel, q: &mut [f64], positions: &[f64]) {
        for finger in &self.gripper.fingers {
            for (&j, &p) in finger.joints.iter().zip(positions) {
                q[model.joint(j).coordinate.expect("finger joints move")] = p;
            }
        }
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

// The steps of `Arm::new`, in its order.

/// The scene key of the gripper's fingers.
const FINGER_KEY: &str = "robot.gripper.finger";

/// A refusal of `key`.
fn bad(key: &'static str, message: String) -> Error {
    Error::Arm(ArmError { key, message })
}

/// The link `name` of the model; a refusal of `key` (its message led by `lead`) when there is none.
fn find_link(model: &RobotModel, name: &str, key: &'static str, lead: String) -> Result<LinkId, Error> {
    model.link_id(name).ok_or_else(|| bad(key, format!("{lead}the model has no link `{name}`")))
}

/// Finger `i` (from 0) resolved, its side not yet known: a known tip, and known joints that move, lie off the arm
/// `arm_joints` up to `tool`, belong to no finger before it (`claimed`, which gets them) and form a chain ending
/// above the tip.
fn resolve_finger(
    model: &RobotModel,
    tool: &str,
    arm_joints: &[JointId],
    i: usize,
    names: &FingerNames,
    claimed: &mut Vec<JointId>,
) -> Result<Finger, Error> {
    let key = FINGER_KEY;
    let tip = find_link(model, names.tip, key, format!("finger {}: its tip: ", i + 1))?;
    let mut finger_joints = Vec::new();
    for name in names.joints {
        let j = model
            .joint_id(name)
            .ok_or_else(|| bad(key, format!("finger {}: the model has no joint `{name}`", i + 1)))?;
        if model.joint(j).coordinate.is_none() {
            return Err(bad(key, format!("finger {}: joint `{name}` does not move", i + 1)));
        }
        if arm_joints.contains(&j) {
            return Err(bad(key, format!("finger {}: joint `{name}` is on the arm up to `{tool}`", i + 1)));
        }
        if claimed.contains(&j) {
            return Err(bad(key, format!("finger {}: joint `{name}` belongs to two fingers", i + 1)));
        }
        if let Some(&previous) = finger_joints.last()
            && model.joint(j).parent != model.joint(previous).child
        {
            return Err(bad(key, format!("finger {}: joint `{name}` does not follow the one before it", i + 1)));
        }
        claimed.push(j);
        finger_joints.push(j);
    }
    let Some(&last) = finger_joints.last() else {
        return Err(bad(key, format!("finger {} lists no joints", i + 1)));
    };
    if !model.chain(tip).contains(&last) {
        return Err(bad(key, format!("finger {}: `{}` is not moved by its joints", i + 1, names.tip)));
    }
    let links = finger_joints.iter().map(|&j| model.joint(j).child).collect();
    Ok(Finger { joints: finger_joints, links, tip, side: Side::Positive })
}

/// Every moving joint of the model is on the arm or claimed by a finger (`listed` fingers were given).
fn check_all_claimed(
    model: &RobotModel,
    arm_joints: &[JointId],
    claimed: &[JointId],
    listed: usize,
) -> Result<(), Error> {
    let unclaimed: Vec<&str> = model
        .joints()
        .iter()
        .enumerate()
        .filter(|(j, joint)| {
            let j = JointId(*j as u16);
            joint.coordinate.is_some() && !arm_joints.contains(&j) && !claimed.contains(&j)
        })
        .map(|(_, joint)| joint.name.as_str())
        .collect();
    if !unclaimed.is_empty() {
        let message = format!(
            "{} fingers are listed, but the model's joint(s) {} move and belong to no finger",
            listed,
            unclaimed.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
        );
        return Err(bad(FINGER_KEY, message));
    }
    Ok(())
}

/// The open and closed positions lie within every finger joint's limits, and the closing speed within its
/// velocity limit.
fn check_finger_limits(model: &RobotModel, fingers: &[Finger], gripper: &GripperNames) -> Result<(), Error> {
    for (positions, key) in [(gripper.open, "robot.gripper.open"), (gripper.closed, "robot.gripper.closed")] {
        for finger in fingers {
            for (&j, &q) in finger.joints.iter().zip(positions) {
                let joint = model.joint(j);
                if let Some((lower, upper)) = joint.limits()
                    && !(lower..=upper).contains(&q)
                {
                    let message = format!("{q} lies outside joint `{}`'s limits {lower}..{upper}", joint.name);
                    return Err(bad(key, message));
                }
            }
        }
    }
    for finger in fingers {
        for &j in &finger.joints {
            let joint = model.joint(j);
            if gripper.speed > joint.max_velocity {
                let message = format!(
                    "{} rad/s exceeds joint `{}`'s velocity limit {}",
                    gripper.speed, joint.name, joint.max_velocity
                );
                return Err(bad("robot.gripper.speed", message));
            }
        }
    }
    Ok(())
}

/// Each finger's side: where its base lies along the closing axis in the tool frame, the gripper `open`; no base
/// on the axis's normal plane, and a finger on each side.
fn assign_sides(
    model: &RobotModel,
    tool_link: LinkId,
    fingers: &mut [Finger],
    open: &[f64],
    closing: &nalgebra::Unit<nalgebra::Vector3<f64>>,
) -> Result<(), Error> {
    let mut data = KinematicsData::new(model);
    let mut q = vec![0.0; model.coordinate_count()];
    for finger in fingers.iter() {
        for (&j, &p) in finger.joints.iter().zip(open) {
            q[model.joint(j).coordinate.expect("checked to move")] = p;
        }
    }
    forward_kinematics(model, &mut data, &q);
    let tool_from_world = data.world_from_link(tool_link).inverse();
    for (i, finger) in fingers.iter_mut().enumerate() {
        let base = nalgebra::Point3::from(data.world_from_link(finger.links[0]).translation.vector);
        let along = tool_from_world.transform_point(&base).coords.dot(closing);
        if along.abs() < 1e-3 {
            let message = format!("finger {}'s base lies on the closing axis's normal plane: no side", i + 1);
            return Err(bad("robot.gripper.closing_axis", message));
        }
        finger.side = if along > 0.0 { Side::Positive } else { Side::Negative };
    }
    for side in [Side::Positive, Side::Negative] {
        if !fingers.iter().any(|f| f.side == side) {
            let message = format!("no finger on the {} side: a grasp needs fingers facing each other", side.name());
            return Err(bad(FINGER_KEY, message));
        }
    }
    Ok(())
}

/// [`Gripper::opening`]: the smallest gap along `closing` between the tips (less `tip_radius` each) of two fingers
/// on opposite sides, every finger at `open`; 0 if they overlap.
fn opening(
    model: &RobotModel,
    tool_link: LinkId,
    fingers: &[Finger],
    open: &[f64],
    closing: &nalgebra::Unit<nalgebra::Vector3<f64>>,
    tip_radius: f64,
) -> f64 {
    let mut data = KinematicsData::new(model);
    let mut q = vec![0.0; model.coordinate_count()];
    for finger in fingers {
        for (&j, &p) in finger.joints.iter().zip(open) {
            q[model.joint(j).coordinate.expect("checked to move")] = p;
        }
    }
    forward_kinematics(model, &mut data, &q);
    let tool_from_world = data.world_from_link(tool_link).inverse();
    let along = |f: &Finger| {
        let tip = nalgebra::Point3::from(data.world_from_link(f.tip).translation.vector);
        tool_from_world.transform_point(&tip).coords.dot(closing)
    };
    let mut gap = f64::INFINITY;
    for a in fingers.iter().filter(|f| f.side == Side::Positive) {
        for b in fingers.iter().filter(|f| f.side == Side::Negative) {
            gap = gap.min(along(a) - along(b) - 2.0 * tip_radius);
        }
    }
    gap.max(0.0)
}
