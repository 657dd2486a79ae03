//! `RobotModel`: the immutable kinematic tree read from a URDF.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::Error;
use crate::files::{MAX_MAGNITUDE, MIN_POSITIVE};

/// The most links, and the most joints, a URDF may have (an arm has tens; ids are 16-bit).
pub const MAX_LINKS: usize = 1024;

/// A link of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LinkId(pub u16);

/// A joint of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub u16);

impl LinkId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl JointId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation about `axis` within `[lower, upper]` (which may extend past ±π: no wrapping).
    Revolute {
        lower: f64,
        upper: f64,
    },
    /// Rotation about `axis` without limits.
    Continuous,
    /// Translation along `axis` within `[lower, upper]` (m), e.g. a parallel gripper's finger.
    Prismatic {
        lower: f64,
        upper: f64,
    },
    Fixed,
}

impl JointKind {
    /// Does the joint translate (its coordinate in metres) rather than rotate (radians)?
    pub fn is_prismatic(self) -> bool {
        matches!(self, JointKind::Prismatic { .. })
    }
}

#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: LinkId,
    pub child: LinkId,
    /// The joint frame at zero position, in the parent link's frame.
    pub parent_from_joint: Isometry3<f64>,
    /// Rotation or translation axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Maximum speed (rad/s, or m/s for a prismatic joint): the URDF's, from 1e-6 to 1e6 for a moving joint
    /// (loading refuses others).
    pub max_velocity: f64,
    /// Maximum effort (N·m, or N for a prismatic joint).
    pub max_effort: f64,
    /// Index of this joint's coordinate in a configuration vector; `None` for fixed joints.
    pub coordinate: Option<usize>,
}

impl Joint {
    pub fn limits(&self) -> Option<(f64, f64)> {
        match self.kind {
            JointKind::Revolute { lower, upper } | JointKind::Prismatic { lower, upper } => Some((lower, upper)),
            JointKind::Continuous | JointKind::Fixed => None,
        }
    }
}

/// A primitive shape of a link, for drawing and collision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Along the local z axis.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
}

#[derive(Clone, Debug)]
pub struct LinkShape {
    pub shape: Shape,
    pub link_from_shape: Isometry3<f64>,
    /// Linear sRGB in 0..1 and alpha.
    pub rgba: [f32; 4],
}

#[derive(Clone, Debug)]
pub struct Link {
    pub name: String,
    /// The joint whose child this link is; `None` for the root.
    pub parent_joint: Option<JointId>,
    pub mass: f64,
    pub visuals: Vec<LinkShape>,
}

/// The kinematic tree of a robot: links, joints, axes, limits and named frames. Built once, shared by reference;
/// all mutable buffers live in [`super::KinematicsData`].
#[derive(Clone, Debug)]
pub struct RobotModel {
    pub name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    /// Joints in an order where every joint comes after the joint of its parent link.
    topological: Vec<JointId>,
    coordinates: usize,
    /// The parsed URDF, for the physics twin to build its multibody from without reading the file again.
    urdf: urdf_rs::Robot,
    digest: String,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [roll, pitch, yaw] = p.rpy.0;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(roll, pitch, yaw))
}

impl RobotModel {
    /// The URDF this model was parsed from.
    pub fn urdf(&self) -> &urdf_rs::Robot {
        &self.urdf
    }

    /// The URDF text's fingerprint (a batch keeps it, so that shards run on edited robots do not merge).
    pub fn digest(&self) -> &str {
        &self.digest
    }

    pub fn from_urdf(path: &Path) -> Result<RobotModel, Error> {
        let text = crate::files::read_input(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
        RobotModel::from_urdf_str(&text, path)
    }

    /// Parses and checks URDF text (at most [`MAX_LINKS`] links and as many joints, names unique, every number in
    /// range); `path` names it in errors.
    pub fn from_urdf_str(text: &str, path: &Path) -> Result<RobotModel, Error> {
        let urdf = urdf_rs::read_from_string(text)
            .map_err(|e| Error::Urdf { path: path.to_owned(), message: e.to_string() })?;
        let invalid = |message: String| Error::Invalid { path: path.to_owned(), message };
        check_counts(&urdf).map_err(invalid)?;
        // Every number reaches the physics engine: refuse what it cannot simulate, naming where it is.
        check_link_numbers(&urdf.links).map_err(invalid)?;
        check_joint_numbers(&urdf.joints).map_err(invalid)?;
        let mut links = build_links(&urdf).map_err(invalid)?;
        let (joints, coordinates) = build_joints(&urdf.joints, &links).map_err(invalid)?;
        attach_parents(&mut links, &joints).map_err(invalid)?;
        let topological = topological_order(&links, &joints).map_err(invalid)?;
        let digest = crate::files::digest(text);
        Ok(RobotModel { name: urdf.name.clone(), links, joints, topological, coordinates, urdf, digest })
    }

    pub fn links(&self) -> &[Link] {
        &self.links
    }

    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.index()]
    }

    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.index()]
    }

    /// Length of a configuration vector: one coordinate per revolute, continuous or prismatic joint.
    pub fn coordinate_count(&self) -> usize {
        self.coordinates
    }

    pub(crate) fn topological_joints(&self) -> &[JointId] {
        &self.topological
    }

    pub fn root(&self) -> LinkId {
        LinkId(self.links.iter().position(|l| l.parent_joint.is_none()).expect("validated: one root") as u16)
    }

    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.links.iter().position(|l| l.name == name).map(|i| LinkId(i as u16))
    }

    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(|i| JointId(i as u16))
    }

    /// The movable joints from the root to `link`, root first.
    pub fn chain(&self, link: LinkId) -> Vec<JointId> {
        let mut chain = Vec::new();
        let mut current = link;
        while let Some(j) = self.links[current.index()].parent_joint {
            if self.joints[j.index()].coordinate.is_some() {
                chain.push(j);
            }
            current = self.joints[j.index()].parent;
        }
        chain.reverse();
        chain
    }
}

// The steps of `RobotModel::from_urdf_str`, in its order; each returns the message of the first problem it finds.
// The numeric bounds are the scene's: a NaN turns comparisons off, and 1e300 overflows the first product with it.

/// A finite number from -1e6 to 1e6.
fn bounded(v: &f64) -> bool {
    v.abs() <= MAX_MAGNITUDE
}

/// A size or mass: a number from 0 to 1e6.
fn size(v: &f64) -> bool {
    (0.0..=MAX_MAGNITUDE).contains(v)
}

/// Every number of the pose bounded.
fn bounded_pose(p: &urdf_rs::Pose) -> bool {
    p.xyz.0.iter().chain(&p.rpy.0).all(bounded)
}

/// At most [`MAX_LINKS`] links and as many joints, no joint name twice.
fn check_counts(urdf: &urdf_rs::Robot) -> Result<(), String> {
    if urdf.links.len() > MAX_LINKS || urdf.joints.len() > MAX_LINKS {
        return Err(format!(
            "the URDF has {} links and {} joints; at most {MAX_LINKS} of each are supported",
            urdf.links.len(),
            urdf.joints.len()
        ));
    }
    let mut names = std::collections::HashSet::new();
    if let Some(j) = urdf.joints.iter().find(|j| !names.insert(&j.name)) {
        return Err(format!("joint `{}` is defined twice", j.name));
    }
    Ok(())
}

/// Every link's mass is a size, its inertia and its origin bounded, and every shape's origin bounded and its
/// dimensions sizes.
fn check_link_numbers(links: &[urdf_rs::Link]) -> Result<(), String> {
    for l in links {
        let i = &l.inertial;
        let inertia = [i.inertia.ixx, i.inertia.ixy, i.inertia.ixz, i.inertia.iyy, i.inertia.iyz, i.inertia.izz];
        if !size(&i.mass.value) {
            return Err(format!("link `{}`: the mass must be a number from 0 to 1e6 (kg)", l.name));
        }
        if !inertia.iter().all(bounded) || !bounded_pose(&i.origin) {
            return Err(format!(
                "link `{}`: the inertia and its origin must be finite numbers from -1e6 to 1e6",
                l.name
            ));
        }
        let sizes = |g: &urdf_rs::Geometry| match g {
            urdf_rs::Geometry::Box { size } => size.0.to_vec(),
            urdf_rs::Geometry::Cylinder { radius, length } | urdf_rs::Geometry::Capsule { radius, length } => {
                vec![*radius, *length]
            }
            urdf_rs::Geometry::Sphere { radius } => vec![*radius],
            urdf_rs::Geometry::Mesh { .. } => vec![],
        };
        let shapes = l
            .visual
            .iter()
            .map(|v| (&v.origin, &v.geometry))
            .chain(l.collision.iter().map(|c| (&c.origin, &c.geometry)));
        for (origin, geometry) in shapes {
            if !bounded_pose(origin) || !sizes(geometry).iter().all(size) {
                return Err(format!(
                    "link `{}`: every shape's origin must be a finite number from -1e6 to 1e6, and its sizes from 0 \
                     to 1e6",
                    l.name
                ));
            }
        }
    }
    Ok(())
}

/// Every joint's origin and axis bounded.
fn check_joint_numbers(joints: &[urdf_rs::Joint]) -> Result<(), String> {
    for j in joints {
        if !bounded_pose(&j.origin) || !j.axis.xyz.0.iter().all(bounded) {
            return Err(format!("joint `{}`: the origin and axis must be finite numbers from -1e6 to 1e6", j.name));
        }
    }
    Ok(())
}

/// The links, in URDF order, no name twice, with their masses and drawable visuals (cylinders, boxes, spheres; a
/// visual's colour its own, else its named material's, else grey); parent joints not yet attached.
fn build_links(urdf: &urdf_rs::Robot) -> Result<Vec<Link>, String> {
    let materials: Vec<(String, [f32; 4])> = urdf
        .materials
        .iter()
        .filter_map(|m| m.color.as_ref().map(|c| (m.name.clone(), c.rgba.0.map(|v| v as f32))))
        .collect();
    let mut links: Vec<Link> = Vec::with_capacity(urdf.links.len());
    for l in &urdf.links {
        if links.iter().any(|k| k.name == l.name) {
            return Err(format!("link `{}` is defined twice", l.name));
        }
        let visuals = l
            .visual
            .iter()
            .filter_map(|v| {
                let shape = match &v.geometry {
                    urdf_rs::Geometry::Cylinder { radius, length } => {
                        Shape::Cylinder { radius: *radius, length: *length }
                    }
                    urdf_rs::Geometry::Box { size } => Shape::Box { size: size.0 },
                    urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                    _ => return None,
                };
                let rgba = v
                    .material
                    .as_ref()
                    .and_then(|m| {
                        m.color
                            .as_ref()
                            .map(|c| c.rgba.0.map(|x| x as f32))
                            .or_else(|| materials.iter().find(|(n, _)| *n == m.name).map(|(_, c)| *c))
                    })
                    .unwrap_or([0.5, 0.5, 0.5, 1.0]);
                Some(LinkShape { shape, link_from_shape: pose(&v.origin), rgba })
            })
            .collect();
        links.push(Link { name: l.name.clone(), parent_joint: None, mass: l.inertial.mass.value, visuals });
    }
    Ok(links)
}

/// The joints, in URDF order, between known links: revolute or prismatic (limits bounded and ordered), continuous
/// or fixed,
/// with a nonzero axis and, when moving, velocity and effort limits in range and the next coordinate; also the
/// number of coordinates.
fn build_joints(urdf_joints: &[urdf_rs::Joint], links: &[Link]) -> Result<(Vec<Joint>, usize), String> {
    let link_id = |name: &str| {
        links
            .iter()
            .position(|l| l.name == name)
            .map(|i| LinkId(i as u16))
            .ok_or_else(|| format!("joint refers to an unknown link `{name}`"))
    };
    let mut joints = Vec::with_capacity(urdf_joints.len());
    let mut coordinates = 0;
    for j in urdf_joints {
        let ordered = || {
            if bounded(&j.limit.lower) && bounded(&j.limit.upper) && j.limit.lower <= j.limit.upper {
                Ok((j.limit.lower, j.limit.upper))
            } else {
                Err(format!("joint `{}`: limits must be finite numbers from -1e6 to 1e6 with lower ≤ upper", j.name))
            }
        };
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => {
                let (lower, upper) = ordered()?;
                JointKind::Revolute { lower, upper }
            }
            urdf_rs::JointType::Prismatic => {
                let (lower, upper) = ordered()?;
                JointKind::Prismatic { lower, upper }
            }
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => return Err(format!("joint `{}`: {other:?} joints are not supported", j.name)),
        };
        let axis = Vector3::from(j.axis.xyz.0);
        let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| format!("joint `{}`: the axis has zero length", j.name))?;
        let coordinate = (kind != JointKind::Fixed).then(|| {
            coordinates += 1;
            coordinates - 1
        });
        let positive = |v: f64| (MIN_POSITIVE..=MAX_MAGNITUDE).contains(&v);
        if kind != JointKind::Fixed && !(positive(j.limit.velocity) && positive(j.limit.effort)) {
            return Err(format!(
                "joint `{}`: a moving joint needs velocity and effort limits from 1e-6 to 1e6 (found velocity {}, \
                 effort {})",
                j.name, j.limit.velocity, j.limit.effort
            ));
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: link_id(&j.parent.link)?,
            child: link_id(&j.child.link)?,
            parent_from_joint: pose(&j.origin),
            axis,
            max_velocity: j.limit.velocity,
            max_effort: j.limit.effort,
            coordinate,
        });
    }
    Ok((joints, coordinates))
}

/// Each link's parent joint (at most one per link), and exactly one root link (with none).
fn attach_parents(links: &mut [Link], joints: &[Joint]) -> Result<(), String> {
    for (i, j) in joints.iter().enumerate() {
        let child = &mut links[j.child.index()];
        if child.parent_joint.is_some() {
            return Err(format!("link `{}` has two parent joints", child.name));
        }
        child.parent_joint = Some(JointId(i as u16));
    }
    let roots: Vec<&Link> = links.iter().filter(|l| l.parent_joint.is_none()).collect();
    if roots.len() != 1 {
        return Err(format!("the URDF must have exactly one root link, it has {}", roots.len()));
    }
    Ok(())
}

/// The joints, parents before children (repeatedly take the joints whose parent link is placed); a cycle is
/// refused.
fn topological_order(links: &[Link], joints: &[Joint]) -> Result<Vec<JointId>, String> {
    let mut placed = vec![false; links.len()];
    placed[links.iter().position(|l| l.parent_joint.is_none()).expect("one root")] = true;
    let mut topological = Vec::with_capacity(joints.len());
    while topological.len() < joints.len() {
        let before = topological.len();
        for (i, j) in joints.iter().enumerate() {
            if placed[j.parent.index()] && !placed[j.child.index()] {
                placed[j.child.index()] = true;
                topological.push(JointId(i as u16));
            }
        }
        if topological.len() == before {
            return Err("the joints form a cycle".into());
        }
    }
    Ok(topological)
}
