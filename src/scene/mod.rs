//! Scene and task files: serde mirrors of the TOML, validated into immutable values with typed ids.
//!
//! A scene ([`Scene`], file format in [`file`]) is the paper's workspace (Pereira & Adorno, Fig. 5): a table, walls,
//! the robot mount, regions of interest (locations with labels; several regions may share a label) and cuboid
//! objects, each starting in a region. A task file ([`task`]) binds each proposition of a co-safe formula to
//! "object `o` is at a location labelled `l`"; [`Scene::bind`] resolves those names against a scene.
//!
//! Every problem is an [`Error`] that names the file and the place in it. Geometry: world frame, Z up, metres;
//! region footprints and object footprints are axis-aligned rectangles on the table top.

pub mod file;
pub mod synthetic;
pub mod task;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use file::{ControllerParams, FingerFile, GripperFile, PlannerParams, RandomizeParams, SimulationParams};
pub use task::{Binding, TaskSpec};

use crate::files::{MAX_MAGNITUDE, MIN_POSITIVE};
use crate::ltl;

/// At most this many objects (ids are small and the planner packs object locations into one key).
pub const MAX_OBJECTS: usize = 15;
/// At most this many regions.
pub const MAX_REGIONS: usize = 30;

/// Errors of scene and task files. Each names the file; TOML problems carry a line and column, scene problems the
/// key (`region.prep.size`).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot read the file", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}:{column}: {message}", path.display())]
    Toml { path: PathBuf, line: usize, column: usize, message: String },
    #[error("{}:{line}:{column}: in `formula`", path.display())]
    Formula { path: PathBuf, line: usize, column: usize, formula: String, source: Box<ltl::Error> },
    #[error(
        "{}: proposition `{name}` of the formula has no binding under [propositions] (bound: {})",
        path.display(),
        list(known)
    )]
    UnboundProposition { path: PathBuf, name: String, known: Vec<String> },
    #[error("{}: `{key}`: {message}", path.display())]
    BadValue { path: PathBuf, key: String, message: String },
    #[error("{}: `{key}`: {what} `{name}` appears twice", path.display())]
    DuplicateName { path: PathBuf, key: String, what: &'static str, name: String },
    #[error("{}: `{key}`: no region named `{name}` (regions: {})", path.display(), list(known))]
    UnknownRegion { path: PathBuf, key: String, name: String, known: Vec<String> },
    #[error("{}: `{key}`: the scene has no object `{name}` (objects: {})", path.display(), list(known))]
    UnknownObject { path: PathBuf, key: String, name: String, known: Vec<String> },
    #[error("{}: `{key}`: the scene has no region labelled `{name}` (labels: {})", path.display(), list(known))]
    UnknownLabel { path: PathBuf, key: String, name: String, known: Vec<String> },
    #[error("{}: objects `{}` and `{}` both start in region `{region}`", path.display(), objects[0], objects[1])]
    SharedStart { path: PathBuf, region: String, objects: [String; 2] },
    #[error(
        "{}: `object.{object}.size`: its footprint {:.3} x {:.3} m does not fit region `{region}` ({:.3} x {:.3} m)",
        path.display(), size[0], size[1], footprint[0], footprint[1]
    )]
    ObjectTooLarge { path: PathBuf, object: String, region: String, size: [f64; 2], footprint: [f64; 2] },
    #[error("{}: regions `{}` and `{}` overlap", path.display(), regions[0], regions[1])]
    OverlappingRegions { path: PathBuf, regions: [String; 2] },
    #[error(
        "{}: `region.{region}`: it spans {:.3}..{:.3} m from the robot base, outside the arm's working band {:.3}..{:.3} m",
        path.display(), span[0], span[1], band[0], band[1]
    )]
    OutOfReach { path: PathBuf, region: String, span: [f64; 2], band: [f64; 2] },
    #[error("{}: {count} {what}, at most {max} are supported", path.display())]
    TooMany { path: PathBuf, what: &'static str, count: usize, max: usize },
}

fn list(names: &[String]) -> String {
    if names.is_empty() { "none".to_string() } else { names.join(", ") }
}

/// A TOML syntax or schema error, located in the file.
pub(crate) fn toml_error(path: &Path, text: &str, error: &toml::de::Error) -> Error {
    let (line, column) = error.span().map_or((1, 1), |span| task::line_column(text, span.start));
    Error::Toml { path: path.to_owned(), line, column, message: error.message().trim().to_string() }
}

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
        pub struct $name(pub u8);

        impl $name {
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }
    };
}

id_type!(
    /// An object of a [`Scene`].
    ObjectId
);
id_type!(
    /// A region (location) of a [`Scene`].
    RegionId
);
id_type!(
    /// A label of a [`Scene`]'s regions.
    LabelId
);

/// Where an object is: what the simulator observes and the controller's skills aim at.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ObjectPose {
    /// Centre of the cuboid (world).
    pub position: [f64; 3],
    /// Rotation about the world z axis (rad).
    pub yaw: f64,
}

/// A face of a cuboid, named by the object axis its outward normal points along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Face {
    /// −z: the face it stands on at the start.
    #[default]
    Bottom,
    /// +z.
    Top,
    /// −x, +x, −y, +y.
    MinusX,
    PlusX,
    MinusY,
    PlusY,
}

impl Face {
    pub const ALL: [Face; 6] = [Face::Bottom, Face::Top, Face::MinusX, Face::PlusX, Face::MinusY, Face::PlusY];

    /// The object axis (0 x, 1 y, 2 z) of the face's normal, and its sign.
    pub fn axis(self) -> (usize, f64) {
        match self {
            Face::Bottom => (2, -1.0),
            Face::Top => (2, 1.0),
            Face::MinusX => (0, -1.0),
            Face::PlusX => (0, 1.0),
            Face::MinusY => (1, -1.0),
            Face::PlusY => (1, 1.0),
        }
    }

    /// "bottom", "top", "-x side", "+x side", "-y side", "+y side".
    pub fn name(self) -> &'static str {
        match self {
            Face::Bottom => "bottom",
            Face::Top => "top",
            Face::MinusX => "-x side",
            Face::PlusX => "+x side",
            Face::MinusY => "-y side",
            Face::PlusY => "+y side",
        }
    }

    /// The cuboid's two horizontal axes (in increasing order) and its vertical one when it lies on this face.
    pub fn axes(self) -> ([usize; 2], usize) {
        match self.axis().0 {
            0 => ([1, 2], 0),
            1 => ([0, 2], 1),
            _ => ([0, 1], 2),
        }
    }
}

/// A cuboid as it lies ([`LyingBox::of`]): the face nearest to facing down, the horizontal extents and the height it
/// has lying on that face, and the yaw of its first horizontal extent.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LyingBox {
    pub face_down: Face,
    /// Extents along the cuboid's two horizontal axes (m), the lower-numbered object axis first.
    pub extents: [f64; 2],
    /// Extent along the vertical axis (m).
    pub height: f64,
    /// Rotation about the world z axis of the axis of `extents[0]` (rad).
    pub yaw: f64,
    /// Angle between the down face's normal and straight down (rad): 0 when it lies flat on that face.
    pub tilt: f64,
}

impl LyingBox {
    /// The box of a cuboid of `size` whose orientation is `world_from_object`.
    pub fn of(size: [f64; 3], world_from_object: &nalgebra::UnitQuaternion<f64>) -> LyingBox {
        let down = world_from_object.inverse() * nalgebra::Vector3::new(0.0, 0.0, -1.0);
        let face_down = Face::ALL
            .into_iter()
            .max_by(|a, b| {
                let along = |f: Face| f.axis().1 * down[f.axis().0];
                along(*a).total_cmp(&along(*b))
            })
            .expect("six faces");
        let ([first, second], vertical) = face_down.axes();
        let mut axis = nalgebra::Vector3::zeros();
        axis[first] = 1.0;
        let horizontal = world_from_object * axis;
        LyingBox {
            face_down,
            extents: [size[first], size[second]],
            height: size[vertical],
            yaw: horizontal.y.atan2(horizontal.x),
            tilt: down[vertical].abs().clamp(0.0, 1.0).acos(),
        }
    }

    /// Upright (on its bottom face) at yaw `yaw`.
    pub fn upright(size: [f64; 3], yaw: f64) -> LyingBox {
        LyingBox { face_down: Face::Bottom, extents: [size[0], size[1]], height: size[2], yaw, tilt: 0.0 }
    }

    /// The narrower horizontal extent (m) and the horizontal unit direction (world x, y) it lies along.
    pub fn narrow_side(&self) -> (f64, [f64; 2]) {
        let (c, s) = (self.yaw.cos(), self.yaw.sin());
        if self.extents[0] <= self.extents[1] { (self.extents[0], [c, s]) } else { (self.extents[1], [-s, c]) }
    }

    /// The wider horizontal extent (m).
    pub fn wide_side(&self) -> f64 {
        self.extents[0].max(self.extents[1])
    }

    /// Half the diagonal of the footprint (m).
    pub fn half_diagonal(&self) -> f64 {
        self.extents[0].hypot(self.extents[1]) / 2.0
    }

    /// The orientation that lays a cuboid on `face` at yaw `yaw` (of its first horizontal axis, [`Face::axes`]).
    pub fn rotation(face: Face, yaw: f64) -> nalgebra::UnitQuaternion<f64> {
        use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
        // The rotation taking the first horizontal axis u to world x and the face's normal n straight down, so
        // n × u goes to (−z) × x = −y: from the object basis [u, n × u, n] to the world's [x, −y, −z].
        let ([first, _], _) = face.axes();
        let (axis, sign) = face.axis();
        let (mut u, mut n) = (Vector3::zeros(), Vector3::zeros());
        u[first] = 1.0;
        n[axis] = sign;
        let object = Matrix3::from_columns(&[u, n.cross(&u), n]);
        let world = Matrix3::from_columns(&[Vector3::<f64>::x(), -Vector3::y(), -Vector3::z()]);
        let tip = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(world * object.transpose()));
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * tip
    }
}

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Colour(pub [u8; 3]);

impl Colour {
    fn parse(text: &str) -> Option<Colour> {
        let hex = text.strip_prefix('#').filter(|h| h.len() == 6 && h.bytes().all(|b| b.is_ascii_hexdigit()))?;
        let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok();
        Some(Colour([byte(0)?, byte(2)?, byte(4)?]))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub top_height: f64,
    pub centre: [f64; 2],
    pub size: [f64; 2],
    pub thickness: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    pub name: String,
    pub centre: [f64; 3],
    pub size: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub struct RobotMount {
    /// The URDF's file, resolved against the scene file's folder; for a built-in URDF, `builtin:NAME` (no file:
    /// shown in messages only).
    pub urdf: PathBuf,
    /// Where the URDF comes from, as the scene file writes it.
    pub urdf_source: UrdfSource,
    /// Base position on the table top, `[x, y, z]` with z the table-top height.
    pub base: [f64; 3],
    pub yaw: f64,
    pub home: Vec<f64>,
    /// The controller's preferred posture (`robot.preferred`, else `home`).
    pub preferred: Vec<f64>,
    pub reach: f64,
    pub min_reach: f64,
    pub tool_frame: String,
    /// Radius of the controller's spheres around the wrist and forearm link origins (m).
    pub link_radius: f64,
    /// Radius of the controller's sphere around each fingertip (m).
    pub fingertip_radius: f64,
    /// The gripper as the scene describes it (checked against the URDF by `episode::robot_for`).
    pub gripper: file::GripperFile,
}

/// How a scene names its robot's URDF (`robot.urdf`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UrdfSource {
    /// A file, as written: relative to the scene file's folder, or absolute.
    File { written: PathBuf },
    /// `builtin:NAME`: one of the URDFs built into the binary (the front door has the list, `api::BUILTIN_URDFS`).
    BuiltIn { name: String },
}

/// What a scene writes before the name of a built-in URDF: `urdf = "builtin:jaco"`.
pub const BUILTIN_URDF_PREFIX: &str = "builtin:";

#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub name: String,
    pub label: LabelId,
    pub centre: [f64; 2],
    pub size: [f64; 2],
    pub colour: Colour,
}

impl Region {
    /// Is the point `[x, y]` inside the footprint (boundary included)?
    pub fn contains_xy(&self, p: [f64; 2]) -> bool {
        in_footprint(self.centre, self.size, p)
    }

    /// `[min_x, min_y, max_x, max_y]`
    fn bounds(&self) -> [f64; 4] {
        let h = [self.size[0] / 2.0, self.size[1] / 2.0];
        [self.centre[0] - h[0], self.centre[1] - h[1], self.centre[0] + h[0], self.centre[1] + h[1]]
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub size: [f64; 3],
    pub mass: f64,
    pub colour: Colour,
    pub friction: f64,
    pub start: RegionId,
}

impl Object {
    /// Does the cuboid, axis aligned, fit inside the region's footprint?
    pub fn fits(&self, region: &Region) -> bool {
        self.size[0] <= region.size[0] && self.size[1] <= region.size[1]
    }
}

/// A validated scene. Immutable; shared by reference.
#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    pub name: String,
    /// The file's fingerprint (a batch keeps it, so that shards of edited scenes do not merge); empty for a scene
    /// built in code ([`Scene::from_file`]).
    pub digest: String,
    pub table: Table,
    pub walls: Vec<Wall>,
    pub robot: RobotMount,
    pub planner: PlannerParams,
    pub controller: ControllerParams,
    pub simulation: SimulationParams,
    /// The file's `[randomize]`, or the defaults when it has none.
    pub randomize: RandomizeParams,
    /// The file has a `[randomize]` table (`run --seed` replays a batch's draw only from one).
    pub randomize_given: bool,
    regions: Vec<Region>,
    labels: Vec<String>,
    objects: Vec<Object>,
}

/// "Object `object` is at a location labelled `label`", resolved against a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Proposition {
    pub object: ObjectId,
    pub label: LabelId,
}

/// A task's bindings resolved against a scene: proposition name → [`Proposition`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskBindings {
    pub propositions: BTreeMap<String, Proposition>,
}

impl TaskBindings {
    /// The binding of `name`, if the task has one.
    pub fn get(&self, name: &str) -> Option<Proposition> {
        self.propositions.get(name).copied()
    }
}

impl Scene {
    pub fn load(path: &Path) -> Result<Scene, Error> {
        let text = crate::files::read_input(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
        Scene::parse(&text, path)
    }

    /// Parses and validates the text of a scene file; `path` names it in errors and anchors its relative paths.
    pub fn parse(text: &str, path: &Path) -> Result<Scene, Error> {
        let file: file::SceneFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        Ok(Scene { digest: crate::files::digest(text), ..Scene::from_file(file, path)? })
    }

    /// Validates a scene description (see [`Error`] for what is checked).
    pub fn from_file(file: file::SceneFile, path: &Path) -> Result<Scene, Error> {
        let v = Validator { path };
        // Names first: the keys of the checks below hold them (`wall.NAME.centre`), and a name with control
        // characters must not reach the terminal.
        v.unique("wall", file.walls.iter().map(|w| &w.name))?;
        v.unique("region", file.regions.iter().map(|r| &r.name))?;
        v.unique("object", file.objects.iter().map(|o| &o.name))?;
        // Every number is finite before anything computes with it (a NaN silently turns comparisons off).
        v.mount_numbers(&file)?;
        v.gripper(&file.robot.gripper)?;
        v.layout_numbers(&file)?;
        v.counts(&file)?;
        v.reach(&file)?;
        let base = [file.robot.base[0], file.robot.base[1], file.table.top_height];
        let (regions, labels) = v.regions(&file, base)?;
        v.no_overlaps(&regions)?;
        let objects = v.objects(&file.objects, &regions)?;
        v.params(&file)?;
        if let Some(randomize) = &file.randomize {
            randomize.check().map_err(|(key, message)| v.bad(&format!("randomize.{key}"), &message))?;
        }
        Scene::assemble(file, path, base, regions, labels, objects)
    }

    /// The validated scene: the file's values with the robot's URDF resolved against the file's folder and the
    /// base at table-top height, named by [`file_or_given_name`] (checked there).
    fn assemble(
        file: file::SceneFile,
        path: &Path,
        base: [f64; 3],
        regions: Vec<Region>,
        labels: Vec<String>,
        objects: Vec<Object>,
    ) -> Result<Scene, Error> {
        let folder = path.parent().unwrap_or(Path::new(""));
        let name = file_or_given_name(file.name, path, "scene")?;
        let builtin = file.robot.urdf.to_str().and_then(|text| text.strip_prefix(BUILTIN_URDF_PREFIX));
        let (urdf, urdf_source) = match builtin {
            Some(name) => {
                (PathBuf::from(format!("{BUILTIN_URDF_PREFIX}{name}")), UrdfSource::BuiltIn { name: name.into() })
            }
            None => (folder.join(&file.robot.urdf), UrdfSource::File { written: file.robot.urdf.clone() }),
        };
        Ok(Scene {
            path: path.to_owned(),
            name,
            digest: String::new(),
            table: Table {
                top_height: file.table.top_height,
                centre: file.table.centre,
                size: file.table.size,
                thickness: file.table.thickness,
            },
            walls: file.walls.into_iter().map(|w| Wall { name: w.name, centre: w.centre, size: w.size }).collect(),
            robot: RobotMount {
                urdf,
                urdf_source,
                base,
                yaw: file.robot.yaw,
                preferred: file.robot.preferred.unwrap_or_else(|| file.robot.home.clone()),
                home: file.robot.home,
                reach: file.robot.reach,
                min_reach: file.robot.min_reach,
                tool_frame: file.robot.tool_frame,
                link_radius: file.robot.link_radius,
                fingertip_radius: file.robot.fingertip_radius,
                gripper: file.robot.gripper,
            },
            planner: file.planner,
            controller: file.controller,
            simulation: file.simulation,
            randomize_given: file.randomize.is_some(),
            randomize: file.randomize.unwrap_or_default(),
            regions,
            labels,
            objects,
        })
    }

    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    pub fn region(&self, id: RegionId) -> &Region {
        &self.regions[id.index()]
    }

    pub fn region_ids(&self) -> impl Iterator<Item = RegionId> + use<> {
        (0..self.regions.len() as u8).map(RegionId)
    }

    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    pub fn object(&self, id: ObjectId) -> &Object {
        &self.objects[id.index()]
    }

    pub fn object_ids(&self) -> impl Iterator<Item = ObjectId> + use<> {
        (0..self.objects.len() as u8).map(ObjectId)
    }

    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    pub fn label_name(&self, id: LabelId) -> &str {
        &self.labels[id.index()]
    }

    pub fn find_object(&self, name: &str) -> Option<ObjectId> {
        self.objects.iter().position(|o| o.name == name).map(|i| ObjectId(i as u8))
    }

    pub fn find_region(&self, name: &str) -> Option<RegionId> {
        self.regions.iter().position(|r| r.name == name).map(|i| RegionId(i as u8))
    }

    pub fn find_label(&self, name: &str) -> Option<LabelId> {
        self.labels.iter().position(|l| l == name).map(|i| LabelId(i as u8))
    }

    /// Height of object `o`'s centre when it rests upright on the table top.
    pub fn resting_height(&self, o: ObjectId) -> f64 {
        self.table.top_height + self.object(o).size[2] / 2.0
    }

    /// Horizontal distance of `p` from the robot's base is within the arm's working band.
    pub fn within_reach(&self, p: [f64; 2]) -> bool {
        let b = self.robot.base;
        let d = horizontal_distance(p, [b[0], b[1]]);
        self.robot.min_reach <= d && d <= self.robot.reach
    }

    /// `p` lies on the table top's footprint.
    pub fn on_table(&self, p: [f64; 2]) -> bool {
        in_footprint(self.table.centre, self.table.size, p)
    }

    /// The region whose footprint contains the point `[x, y]`, if any.
    pub fn region_at(&self, p: [f64; 2]) -> Option<RegionId> {
        self.regions.iter().position(|r| r.contains_xy(p)).map(|i| RegionId(i as u8))
    }

    /// Resolves a task's bindings against this scene: every bound object and label must exist here.
    pub fn bind(&self, task: &TaskSpec) -> Result<TaskBindings, Error> {
        let mut propositions = BTreeMap::new();
        for (name, binding) in &task.bindings {
            let key = format!("propositions.{name}");
            let object = self.find_object(&binding.object).ok_or_else(|| Error::UnknownObject {
                path: task.path.clone(),
                key: format!("{key}.object"),
                name: binding.object.clone(),
                known: self.objects.iter().map(|o| o.name.clone()).collect(),
            })?;
            let label = self.find_label(&binding.label).ok_or_else(|| Error::UnknownLabel {
                path: task.path.clone(),
                key: format!("{key}.label"),
                name: binding.label.clone(),
                known: self.labels.clone(),
            })?;
            propositions.insert(name.clone(), Proposition { object, label });
        }
        Ok(TaskBindings { propositions })
    }
}

/// `p` lies in the axis-aligned rectangle of `size` about `centre` (edges included).
fn in_footprint(centre: [f64; 2], size: [f64; 2], p: [f64; 2]) -> bool {
    (0..2).all(|i| (p[i] - centre[i]).abs() <= size[i] / 2.0)
}

/// Distance between two points of the plane.
fn horizontal_distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// The `name` a scene or task file gives (`what`: "scene" or "task"), or else its file's name (or `what` itself),
/// checked by [`name_problem`].
pub(crate) fn file_or_given_name(name: Option<String>, path: &Path, what: &str) -> Result<String, Error> {
    let name =
        name.unwrap_or_else(|| path.file_stem().map_or_else(|| what.into(), |s| s.to_string_lossy().into_owned()));
    match name_problem(&name) {
        None => Ok(name),
        Some(problem) => Err(Error::BadValue {
            path: path.to_owned(),
            key: "name".into(),
            message: format!("{name:?} (or the file's name, when there is no `name`): a {what}'s name {problem}"),
        }),
    }
}

/// What is wrong with a name (of a task, scene, wall, region, object or label), if anything: names are printed in
/// reports and file names, so they are nonempty and hold no control character (a terminal escape) or invisible
/// one (a zero-width space, a direction override).
pub(crate) fn name_problem(name: &str) -> Option<&'static str> {
    let invisible = |c: char| matches!(c, '\u{ad}' | '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2060}'..='\u{2069}' | '\u{feff}');
    if name.trim().is_empty() {
        Some("must not be empty")
    } else if name.chars().any(|c| c.is_control() || invisible(c)) {
        Some("must not hold control or invisible characters")
    } else {
        None
    }
}

struct Validator<'a> {
    path: &'a Path,
}

impl Validator<'_> {
    fn bad(&self, key: &str, message: &str) -> Error {
        Error::BadValue { path: self.path.into(), key: key.into(), message: message.into() }
    }

    /// Every value finite and at most [`MAX_MAGNITUDE`] either way (a NaN silently turns comparisons off; 1e308
    /// overflows the first computation with it).
    fn bounded(&self, key: &str, values: &[f64]) -> Result<(), Error> {
        if values.iter().all(|v| v.abs() <= MAX_MAGNITUDE) {
            Ok(())
        } else {
            Err(self.bad(key, "every value must be a finite number from -1e6 to 1e6 (no NaN or infinity)"))
        }
    }

    /// Every value from [`MIN_POSITIVE`] to [`MAX_MAGNITUDE`].
    fn positive(&self, key: &str, values: &[f64]) -> Result<(), Error> {
        if values.iter().all(|v| (MIN_POSITIVE..=MAX_MAGNITUDE).contains(v)) {
            Ok(())
        } else {
            Err(self.bad(key, "every value must be a positive number from 1e-6 to 1e6"))
        }
    }

    fn unique<'n>(&self, what: &'static str, names: impl Iterator<Item = &'n String>) -> Result<(), Error> {
        let mut seen = std::collections::HashSet::new();
        for name in names {
            if let Some(problem) = name_problem(name) {
                return Err(self.bad(what, &format!("{name:?}: {what} names {problem}")));
            }
            if !seen.insert(name) {
                return Err(Error::DuplicateName {
                    path: self.path.into(),
                    key: what.into(),
                    what,
                    name: name.clone(),
                });
            }
        }
        Ok(())
    }

    fn colour(&self, key: &str, text: &str) -> Result<Colour, Error> {
        Colour::parse(text).ok_or_else(|| self.bad(key, &format!("`{text}` is not a colour; expected \"#rrggbb\"")))
    }
}

/// The steps of [`Scene::from_file`], in the order it takes them (each returns the first problem it finds).
impl Validator<'_> {
    /// The table's, the walls' and the robot mount's numbers are finite, the controller's radii positive.
    fn mount_numbers(&self, file: &file::SceneFile) -> Result<(), Error> {
        let t = &file.table;
        self.bounded("table.top_height", &[t.top_height])?;
        self.bounded("table.centre", &t.centre)?;
        for w in &file.walls {
            self.bounded(&format!("wall.{}.centre", w.name), &w.centre)?;
        }
        let r = &file.robot;
        self.bounded("robot.base", &r.base)?;
        self.bounded("robot.yaw", &[r.yaw])?;
        self.bounded("robot.home", &r.home)?;
        if let Some(preferred) = &r.preferred {
            self.bounded("robot.preferred", preferred)?;
            if preferred.len() != r.home.len() {
                let message = format!("has {} values; robot.home has {}", preferred.len(), r.home.len());
                return Err(self.bad("robot.preferred", &message));
            }
        }
        self.bounded("robot.reach", &[r.reach])?;
        self.bounded("robot.min_reach", &[r.min_reach])?;
        self.positive("robot.link_radius", &[r.link_radius])?;
        self.positive("robot.fingertip_radius", &[r.fingertip_radius])
    }

    /// The gripper's positions are finite, its speed and axes nonzero, the axes perpendicular, and every finger
    /// has one open and one closed position per joint.
    fn gripper(&self, g: &file::GripperFile) -> Result<(), Error> {
        self.bounded("robot.gripper.open", &g.open)?;
        self.bounded("robot.gripper.closed", &g.closed)?;
        self.positive("robot.gripper.speed", &[g.speed])?;
        self.positive("robot.gripper.approach_axis", &[norm(&g.approach_axis)])?;
        self.positive("robot.gripper.closing_axis", &[norm(&g.closing_axis)])?;
        let cosine = dot(&g.approach_axis, &g.closing_axis) / (norm(&g.approach_axis) * norm(&g.closing_axis));
        if cosine.abs() > 1e-6 {
            return Err(self.bad("robot.gripper.closing_axis", "must be perpendicular to robot.gripper.approach_axis"));
        }
        if g.fingers.is_empty() {
            return Err(self.bad("robot.gripper.finger", "needs at least one finger on each side of the closing axis"));
        }
        for (i, f) in g.fingers.iter().enumerate() {
            if f.joints.len() != g.open.len() || f.joints.len() != g.closed.len() {
                let message = format!(
                    "finger {} has {} joints, but robot.gripper.open has {} values and closed {}; each finger needs \
                     one open and one closed position per joint",
                    i + 1,
                    f.joints.len(),
                    g.open.len(),
                    g.closed.len()
                );
                return Err(self.bad("robot.gripper.finger", &message));
            }
        }
        Ok(())
    }

    /// The regions' centres, the transit point and the damping are finite, the robot has a home pose, and the
    /// table and the walls have positive sizes.
    fn layout_numbers(&self, file: &file::SceneFile) -> Result<(), Error> {
        for region in &file.regions {
            self.bounded(&format!("region.{}.centre", region.name), &region.centre)?;
        }
        self.bounded("planner.transit", &file.planner.transit)?;
        self.bounded("controller.damping", &[file.controller.damping])?;
        if file.robot.home.is_empty() {
            return Err(self.bad("robot.home", "needs one joint position per arm joint (rad)"));
        }
        self.positive("table.size", &file.table.size)?;
        self.positive("table.thickness", &[file.table.thickness])?;
        for w in &file.walls {
            self.positive(&format!("wall.{}.size", w.name), &w.size)?;
        }
        Ok(())
    }

    /// At most [`MAX_REGIONS`] regions and [`MAX_OBJECTS`] objects.
    fn counts(&self, file: &file::SceneFile) -> Result<(), Error> {
        if file.regions.len() > MAX_REGIONS {
            return Err(Error::TooMany {
                path: self.path.into(),
                what: "regions",
                count: file.regions.len(),
                max: MAX_REGIONS,
            });
        }
        if file.objects.len() > MAX_OBJECTS {
            return Err(Error::TooMany {
                path: self.path.into(),
                what: "objects",
                count: file.objects.len(),
                max: MAX_OBJECTS,
            });
        }
        Ok(())
    }

    /// The working band `min_reach..reach` is nonempty and not negative, the base stands on the table top, and the
    /// transit point lies within the band.
    fn reach(&self, file: &file::SceneFile) -> Result<(), Error> {
        if file.robot.reach <= file.robot.min_reach || file.robot.min_reach < 0.0 {
            return Err(self.bad("robot.reach", "must exceed robot.min_reach, which must not be negative"));
        }
        if !in_footprint(file.table.centre, file.table.size, file.robot.base) {
            return Err(self.bad(
                "robot.base",
                "the base must stand on the table top (its footprint `table.size` about `table.centre`)",
            ));
        }
        let transit = file.planner.transit;
        let from_base = horizontal_distance([transit[0], transit[1]], file.robot.base);
        if !(file.robot.min_reach..=file.robot.reach).contains(&from_base) {
            let message = format!(
                "[x, y] lies {from_base:.3} m from the robot base, outside the arm's working band {:.3}..{:.3} m (the \
                 hand passes through it between two locations)",
                file.robot.min_reach, file.robot.reach
            );
            return Err(self.bad("planner.transit", &message));
        }
        Ok(())
    }

    /// The regions, in file order, with their labels numbered in order of first use: each with a valid label, a
    /// positive size, a colour, a footprint on the table top and within the working band about `base`.
    fn regions(&self, file: &file::SceneFile, base: [f64; 3]) -> Result<(Vec<Region>, Vec<String>), Error> {
        let mut labels: Vec<String> = Vec::new();
        let mut regions = Vec::with_capacity(file.regions.len());
        for r in &file.regions {
            let key = format!("region.{}", r.name);
            if let Some(problem) = name_problem(&r.label) {
                return Err(self.bad(&format!("{key}.label"), &format!("{:?}: labels {problem}", r.label)));
            }
            self.positive(&format!("{key}.size"), &r.size)?;
            let label = match labels.iter().position(|l| *l == r.label) {
                Some(i) => i,
                None => {
                    labels.push(r.label.clone());
                    labels.len() - 1
                }
            };
            let colour = self.colour(&format!("{key}.colour"), &r.colour)?;
            let region =
                Region { name: r.name.clone(), label: LabelId(label as u8), centre: r.centre, size: r.size, colour };
            let [x0, y0, x1, y1] = region.bounds();
            let on_table = |p| in_footprint(file.table.centre, file.table.size, p);
            if !(on_table([x0, y0]) && on_table([x1, y1])) {
                return Err(self.bad(&key, "the footprint does not lie on the table top"));
            }
            let distance = |x: f64, y: f64| horizontal_distance([x, y], file.robot.base);
            let far = [(x0, y0), (x0, y1), (x1, y0), (x1, y1)].iter().map(|&(x, y)| distance(x, y)).fold(0.0, f64::max);
            let near = distance(base[0].clamp(x0, x1), base[1].clamp(y0, y1));
            if far > file.robot.reach || near < file.robot.min_reach {
                return Err(Error::OutOfReach {
                    path: self.path.into(),
                    region: r.name.clone(),
                    span: [near, far],
                    band: [file.robot.min_reach, file.robot.reach],
                });
            }
            regions.push(region);
        }
        Ok((regions, labels))
    }

    /// No two regions' footprints overlap (touching edges allowed).
    fn no_overlaps(&self, regions: &[Region]) -> Result<(), Error> {
        for (i, a) in regions.iter().enumerate() {
            for b in &regions[i + 1..] {
                let (p, q) = (a.bounds(), b.bounds());
                if p[0] < q[2] && q[0] < p[2] && p[1] < q[3] && q[1] < p[3] {
                    return Err(Error::OverlappingRegions {
                        path: self.path.into(),
                        regions: [a.name.clone(), b.name.clone()],
                    });
                }
            }
        }
        Ok(())
    }

    /// The objects, in file order: each with a positive size and mass, a friction in range, a start region of its
    /// own among `regions` whose footprint it fits, and a colour.
    fn objects(&self, specs: &[file::ObjectFile], regions: &[Region]) -> Result<Vec<Object>, Error> {
        let region_names: Vec<String> = regions.iter().map(|r| r.name.clone()).collect();
        let mut objects: Vec<Object> = Vec::with_capacity(specs.len());
        for o in specs {
            let key = format!("object.{}", o.name);
            self.positive(&format!("{key}.size"), &o.size)?;
            self.positive(&format!("{key}.mass"), &[o.mass])?;
            if !(0.0..=MAX_MAGNITUDE).contains(&o.friction) {
                return Err(self.bad(&format!("{key}.friction"), "must be a number from 0 to 1e6"));
            }
            let start = region_names.iter().position(|n| *n == o.start).ok_or_else(|| Error::UnknownRegion {
                path: self.path.into(),
                key: format!("{key}.start"),
                name: o.start.clone(),
                known: region_names.clone(),
            })?;
            if let Some(other) = objects.iter().find(|p| p.start.index() == start) {
                return Err(Error::SharedStart {
                    path: self.path.into(),
                    region: o.start.clone(),
                    objects: [other.name.clone(), o.name.clone()],
                });
            }
            let colour = self.colour(&format!("{key}.colour"), &o.colour)?;
            let object = Object {
                name: o.name.clone(),
                size: o.size,
                mass: o.mass,
                colour,
                friction: o.friction,
                start: RegionId(start as u8),
            };
            if !object.fits(&regions[start]) {
                return Err(Error::ObjectTooLarge {
                    path: self.path.into(),
                    object: o.name.clone(),
                    region: o.start.clone(),
                    size: [o.size[0], o.size[1]],
                    footprint: regions[start].size,
                });
            }
            objects.push(object);
        }
        Ok(objects)
    }

    /// The planner's costs and transit height, the simulation's steps (the control period a whole multiple of the
    /// physics step) and the controller's gains (stable at that period) are in range.
    fn params(&self, file: &file::SceneFile) -> Result<(), Error> {
        let p = &file.planner;
        self.positive("planner", &[p.grasp_cost, p.place_cost])?;
        self.positive("planner.transit", &[p.transit[2]])?;
        let s = &file.simulation;
        self.positive("simulation", &[s.physics_step, s.control_period])?;
        if !(1e-4..=0.05).contains(&s.physics_step) {
            return Err(self.bad("simulation.physics_step", "must lie between 0.0001 and 0.05 s"));
        }
        let ratio = s.control_period / s.physics_step;
        if (ratio - ratio.round()).abs() > 1e-6 || ratio.round() < 1.0 || ratio.round() > 1000.0 {
            let message = "must be a whole multiple (1 to 1000) of simulation.physics_step";
            return Err(self.bad("simulation.control_period", message));
        }
        if p.transit[2] > 10.0 {
            return Err(self.bad("planner.transit", "the transit height must stay below 10 m"));
        }
        let c = &file.controller;
        self.positive(
            "controller",
            &[
                c.task_gain,
                c.constraint_gain,
                c.safe_distance,
                c.table_clearance,
                c.joint_limit_gain,
                c.orientation_weight,
                c.yaw_weight,
                c.slack_weight,
                c.position_tolerance,
                c.orientation_tolerance,
                c.rest_speed,
            ],
        )?;
        if c.constraint_gain * s.control_period >= 1.0 || c.task_gain * s.control_period >= 1.0 {
            return Err(self.bad("controller", "gains times simulation.control_period must stay below 1"));
        }
        if c.damping < 0.0 {
            return Err(self.bad("controller.damping", "must not be negative"));
        }
        self.bounded("controller.posture_gain", &[c.posture_gain])?;
        if c.posture_gain < 0.0 {
            return Err(self.bad("controller.posture_gain", "must not be negative (0 turns the posture term off)"));
        }
        self.positive("controller.posture_rate", &[c.posture_rate])?;
        if c.posture_rate * s.control_period >= 1.0 {
            return Err(self.bad("controller.posture_rate", "times simulation.control_period must stay below 1"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod lying_box_tests {
    use super::{Face, LyingBox};
    use nalgebra::{UnitQuaternion, Vector3};

    const SIZE: [f64; 3] = [0.09, 0.06, 0.025];

    #[test]
    fn a_cuboid_laid_on_each_face_is_seen_lying_on_it_with_the_other_two_extents_horizontal() {
        for face in Face::ALL {
            for yaw in [0.0, 0.4, -2.0] {
                let lying = LyingBox::of(SIZE, &LyingBox::rotation(face, yaw));
                let ([a, b], up) = face.axes();
                assert_eq!(lying.face_down, face, "{face:?} at {yaw}");
                assert_eq!((lying.extents, lying.height), ([SIZE[a], SIZE[b]], SIZE[up]), "{face:?}");
                assert!(lying.tilt < 1e-6, "{face:?}: {}", lying.tilt);
                let dyaw = (lying.yaw - yaw).rem_euclid(std::f64::consts::TAU);
                assert!(dyaw < 1e-9 || (std::f64::consts::TAU - dyaw) < 1e-9, "{face:?}: yaw {}", lying.yaw);
            }
        }
    }

    #[test]
    fn a_leaning_cuboid_is_seen_on_its_nearest_face_with_the_angle_off_it() {
        let leaning = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.5);
        let lying = LyingBox::of(SIZE, &leaning);
        assert_eq!(lying.face_down, Face::Bottom);
        assert!((lying.tilt - 0.5).abs() < 1e-9);
        // Past 45° it is nearer its side: turned about x, its −y side goes down.
        let over = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 1.2);
        let lying = LyingBox::of(SIZE, &over);
        assert_eq!((lying.face_down, lying.height), (Face::MinusY, 0.06));
        assert!((lying.tilt - (std::f64::consts::FRAC_PI_2 - 1.2)).abs() < 1e-9);
    }

    #[test]
    fn the_narrow_side_is_the_smaller_horizontal_extent_along_its_own_direction() {
        let upright = LyingBox::upright(SIZE, 0.0);
        assert_eq!(upright.narrow_side(), (0.06, [-0.0, 1.0]));
        assert_eq!(upright.wide_side(), 0.09);
        let side = LyingBox::of(SIZE, &LyingBox::rotation(Face::MinusY, 0.0));
        assert_eq!((side.narrow_side().0, side.wide_side()), (0.025, 0.09));
    }
}
