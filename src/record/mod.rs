//! The Rerun recorder: an episode [`Observer`] that writes an `.rrd` file for offline viewing (the only module that
//! imports rerun). Built on `re_sdk` without default features: nothing is sent anywhere, only the file is written.
//!
//! What is drawn, on the `sim_time` timeline (a duration), at [`RecorderOptions::display_rate`] of simulated time:
//!
//! | entity | what |
//! |---|---|
//! | `world/table`, `world/walls/*` | static boxes |
//! | `world/regions/<name>` | static flat boxes in the region's colour; `…/label` its name in white (`name (label)` when they differ) |
//! | `world/robot/<link>` | the link's pose per frame; its primitive shapes as static children, in the URDF's colour or, when that is too dark to read on the viewer's background, light blue and grey by turns |
//! | `world/objects/<name>` | the cuboid's pose per frame; its box as a static child |
//! | `world/tool` | the tool point per frame; `world/tool_path/<action>` the path of each finished action |
//! | `world/constraints/region`, `world/constraints/cylinders` | the active region planes and obstacle cylinders |
//! | `plots/height_error`, `plots/min_clearance`, `plots/qp_solver_us`, `plots/joint_velocity/<j>` | scalars |
//! | `plots/contacts/penetration_mm`, `plots/contacts/knock_mm`, `plots/contacts/grasp_slip_mm` | scalars (mm): deepest hand contact, largest knock of a cuboid no action moved, held cuboid's slip |
//! | `log` | plan steps and events (grasp, release, monitor state, interference, replans, failures), also on the `event` sequence timeline |
//!
//! The recording carries a blueprint: the viewer opens on the 3D view beside the plots and the log.
//!
//! The recording is written as it is logged, to a partial file that [`Recorder::finish`] renames into place, so a
//! file at `<out>` is always a whole recording, and a write error (a full disk) is an error of `finish`; a run that
//! fails still finishes its recording, and a recorder dropped unfinished leaves nothing.

use std::path::{Path, PathBuf};

use re_sdk::external::re_log_encoding::EncodeError;
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_sdk_types::AnyValues;
use re_sdk_types::archetypes::{
    Boxes3D, Cylinders3D, LineStrips3D, Points3D, Scalars, TextDocument, TextLog, Transform3D,
};
use re_sdk_types::components::{FillMode, Text};
use re_sdk_types::datatypes::Quaternion;

mod blueprint;
mod sink;

pub use blueprint::{Eye, eye};

use crate::episode::{ActionNumber, Event, Frame, Observer};
use crate::files::{PartialFile, check_creatable};
use crate::robot::{Arm, KinematicsData, RobotModel, Shape};
use crate::scene::{Colour, Scene};
use crate::sim::Observation;

/// Entity paths, in one place.
pub mod paths {
    pub const TABLE: &str = "world/table";
    pub const WALLS: &str = "world/walls";
    pub const REGIONS: &str = "world/regions";
    pub const ROBOT: &str = "world/robot";
    pub const OBJECTS: &str = "world/objects";
    pub const TOOL: &str = "world/tool";
    pub const TOOL_PATH: &str = "world/tool_path";
    pub const CONSTRAINT_REGION: &str = "world/constraints/region";
    pub const CONSTRAINT_CYLINDERS: &str = "world/constraints/cylinders";
    pub const HEIGHT_ERROR: &str = "plots/height_error";
    pub const MIN_CLEARANCE: &str = "plots/min_clearance";
    pub const QP_SOLVER_US: &str = "plots/qp_solver_us";
    /// The contact plots: penetration, knock and grasp slip, all in mm.
    pub const CONTACTS: &str = "plots/contacts";
    /// Deepest interpenetration of the hand or the held cuboid with another body, this frame (mm).
    pub const PENETRATION: &str = "plots/contacts/penetration_mm";
    /// Largest displacement of a cuboid no action moved, this frame (mm).
    pub const KNOCK: &str = "plots/contacts/knock_mm";
    /// How far the held cuboid has moved in the hand since its grasp (mm).
    pub const GRASP_SLIP: &str = "plots/contacts/grasp_slip_mm";
    pub const JOINT_VELOCITY: &str = "plots/joint_velocity";
    pub const LOG: &str = "log";
    /// The task, the DFA and the plan (markdown), re-logged as each action starts and after each replan.
    pub const PLAN: &str = "plan";
    /// The runtime monitor's DFA state (a number, its id in `ltl-twin dfa --format dot`).
    pub const DFA_STATE: &str = "plots/dfa/state";
    /// 1 once the monitor's DFA accepts, else 0.
    pub const DFA_ACCEPTING: &str = "plots/dfa/accepting";
    /// The timeline.
    pub const SIM_TIME: &str = "sim_time";
    /// A sequence timeline numbering the text-log entries, so that entries logged at one simulated instant
    /// stay apart for readers that index by time.
    pub const EVENT: &str = "event";
}

/// Errors of the recorder.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot write this file", path.display())]
    Unwritable { path: PathBuf, source: std::io::Error },
    #[error("{}: rerun could not write the recording: {message}", path.display())]
    Rerun { path: PathBuf, message: String },
}

impl Error {
    /// An error of the recording's encoder: a write error is the file's, any other rerun's.
    fn encoding(path: &Path, error: EncodeError) -> Error {
        match error {
            EncodeError::Write(source) => Error::Unwritable { path: path.to_owned(), source },
            e => Error::Rerun { path: path.to_owned(), message: e.to_string() },
        }
    }
}

/// Options of the recorder.
#[derive(Clone, Copy, Debug)]
pub struct RecorderOptions {
    /// Frames per second of simulated time. Default 30.
    pub display_rate: f64,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions { display_rate: 30.0 }
    }
}

/// Writes one episode to an `.rrd` file.
pub struct Recorder {
    stream: RecordingStream,
    /// The file the stream is written to, until [`Recorder::finish`] closes it.
    output: sink::Output,
    out: PathBuf,
    options: RecorderOptions,
    links: Vec<(crate::robot::LinkId, String)>,
    objects: Vec<String>,
    tool: crate::robot::LinkId,
    last_frame: f64,
    /// Text-log entries so far (the [`paths::EVENT`] sequence).
    events: i64,
    path: Vec<[f32; 3]>,
    joint_names: Vec<String>,
    table_top: f64,
    run: RunInfo,
    /// The plan shown: each action's text and cost, and the episode's number of its first action.
    plan: Vec<(String, f64)>,
    plan_first_action: usize,
    /// Replans so far (the plan shown is the latest).
    replans: usize,
    /// The failure kind, once the episode reports one.
    outcome: Option<String>,
    /// The first error writing the recording; the run goes on and [`Recorder::finish`] reports it.
    error: Option<String>,
}

/// What ran, for the recording's identity (application id, recording name, properties) and its plan panel.
#[derive(Clone, Debug, Default)]
pub struct RunInfo {
    pub task: String,
    pub task_file: PathBuf,
    pub scene: String,
    pub scene_file: PathBuf,
    pub sentence: Option<String>,
    pub formula: String,
    pub dfa_states: usize,
    pub dfa_edges: usize,
    /// The batch seed of the episode, if it came from one.
    pub seed: Option<u64>,
}

impl RunInfo {
    /// `ltl-twin-task2-assistive_table` (Rerun allows letters, digits, `-` and `_`; anything else becomes `_`).
    pub fn application_id(&self) -> String {
        let safe = |s: &str| {
            s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect::<String>()
        };
        format!("ltl-twin-{}-{}", safe(&self.task), safe(&self.scene))
    }

    /// `task2 on assistive_table`, with `, seed 7` for a batch episode.
    pub fn recording_name(&self) -> String {
        match self.seed {
            Some(seed) => format!("{} on {}, seed {seed}", self.task, self.scene),
            None => format!("{} on {}", self.task, self.scene),
        }
    }
}

/// Keeps the first error of a write in `first` (the run goes on; [`Recorder::finish`] reports it).
fn keep(first: &mut Option<String>, result: re_sdk::RecordingStreamResult<()>) {
    if let Err(e) = result {
        first.get_or_insert(e.to_string());
    }
}

fn rgba(c: Colour) -> [u8; 4] {
    [c.0[0], c.0[1], c.0[2], 255]
}

/// A region's label in the 3D view: its name, and its label in brackets when that differs (`pers_left (pers)`,
/// but `prep`, not `prep (prep)`).
fn region_text(name: &str, label: &str) -> String {
    if name == label { name.to_string() } else { format!("{name} ({label})") }
}

/// The colours the arm's dark links are drawn in, alternating along the chain so that neighbours stand apart.
const LINK_COLOURS: [[u8; 4]; 2] = [[110, 165, 230, 255], [215, 220, 232, 255]];

/// A link visual's colour in the viewer: the URDF's when it is light enough to read on the viewer's dark
/// background (relative luminance ≥ 0.35, as the JACO's grey rings), else one of [`LINK_COLOURS`] by the link's
/// index (the JACO's carbon-black links and fingers would vanish into the background).
fn visible_colour(rgba: [f32; 4], link: usize) -> [u8; 4] {
    let luminance = 0.2126 * rgba[0] + 0.7152 * rgba[1] + 0.0722 * rgba[2];
    if luminance >= 0.35 { rgba.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8) } else { LINK_COLOURS[link % 2] }
}

fn f32x3(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

fn transform(iso: &nalgebra::Isometry3<f64>) -> Transform3D {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

/// Checks that `out` can be written, before any work is done: it must name a regular file, or none yet, in a
/// writable folder (or one that can be made: its missing folders are made when the file is written, so a run
/// refused later leaves none); a directory, a special file (a FIFO, a device) or a symbolic link is refused, so
/// that nothing but a recording is ever replaced.
pub fn check_writable(out: &Path) -> Result<(), Error> {
    let unwritable = |source| Error::Unwritable { path: out.to_owned(), source };
    let refuse = |what: &str| {
        let message = format!("names {what}; give the path of a file");
        Error::Unwritable {
            path: out.to_owned(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, message),
        }
    };
    if out.as_os_str().to_string_lossy().ends_with('/') || out.file_name().is_none() {
        return Err(refuse("a directory"));
    }
    if let Ok(meta) = std::fs::symlink_metadata(out) {
        let kind = meta.file_type();
        if kind.is_symlink() {
            return Err(refuse("a symbolic link"));
        }
        if kind.is_dir() {
            return Err(refuse("a directory"));
        }
        if !kind.is_file() {
            return Err(refuse("a special file (not a regular file)"));
        }
    }
    check_creatable(out).map_err(unwritable)
}

impl Recorder {
    /// Checks that `out` can be written, names the recording after `run` and logs the static scene, the robot shapes,
    /// the run's properties and the layout.
    pub fn create(
        out: &Path,
        scene: &Scene,
        model: &RobotModel,
        arm: &Arm,
        run: &RunInfo,
        options: RecorderOptions,
    ) -> Result<Recorder, Error> {
        check_writable(out)?;
        let rerun_error = |e: &dyn std::fmt::Display| Error::Rerun { path: out.to_owned(), message: e.to_string() };
        let partial = PartialFile::create(out).map_err(|source| Error::Unwritable { path: out.to_owned(), source })?;
        let (output, sink) = sink::create(partial).map_err(|e| Error::encoding(out, e))?;
        let application_id = re_sdk::ApplicationId::new_or_unknown(run.application_id());
        let stream = RecordingStreamBuilder::new(application_id)
            .recording_name(run.recording_name())
            .buffered()
            .map_err(|e| rerun_error(&e))?;
        stream.set_sink(sink);
        let mut recorder = Recorder {
            stream,
            output,
            out: out.to_owned(),
            options,
            links: Vec::new(),
            objects: scene.objects().iter().map(|o| o.name.clone()).collect(),
            tool: arm.tool,
            last_frame: f64::NEG_INFINITY,
            events: 0,
            path: Vec::new(),
            joint_names: arm.joints.iter().map(|j| model.joint(*j).name.clone()).collect(),
            table_top: scene.table.top_height,
            run: run.clone(),
            plan: Vec::new(),
            plan_first_action: 0,
            replans: 0,
            outcome: None,
            error: None,
        };
        recorder.log_static_scene(scene, model).map_err(|e| rerun_error(&e))?;
        recorder.log_properties("running").map_err(|e| rerun_error(&e))?;
        blueprint::send(&recorder.stream, &run.application_id(), scene).map_err(|e| rerun_error(&e))?;
        Ok(recorder)
    }

    /// The run's properties (the viewer shows them with the recording): task and scene files, seed, outcome.
    fn log_properties(&self, outcome: &str) -> re_sdk::RecordingStreamResult<()> {
        let r = &self.run;
        let text = |v: String| [Text::from(v)];
        let values = AnyValues::default()
            .with_component::<Text>("task", text(r.task.clone()))
            .with_component::<Text>("task_file", text(r.task_file.display().to_string()))
            .with_component::<Text>("scene", text(r.scene.clone()))
            .with_component::<Text>("scene_file", text(r.scene_file.display().to_string()))
            .with_component::<Text>(
                "seed",
                text(r.seed.map_or("none (the scene as written)".into(), |s| s.to_string())),
            )
            .with_component::<Text>("outcome", text(outcome.to_string()));
        self.stream.send_property("run", &values)
    }

    /// Shows `plan` (made from the scene's start) in the plan panel, its first action the episode's action 0.
    pub fn set_plan(&mut self, scene: &Scene, plan: &crate::task::Plan) {
        self.plan =
            plan.actions.iter().map(|a| (a.action.describe(scene), plan.costs[a.to] - plan.costs[a.from])).collect();
        self.plan_first_action = 0;
        let result = self.log_plan(None);
        keep(&mut self.error, result);
    }

    /// The plan panel's markdown: the task, the DFA's size, the plan with its costs, the current action marked.
    fn plan_markdown(&self, current: Option<ActionNumber>) -> String {
        let r = &self.run;
        let mut md = format!("## {}\n\n", r.task);
        if let Some(sentence) = &r.sentence {
            md.push_str(&format!("*{sentence}*\n\n"));
        }
        md.push_str(&format!(
            "`{}`\n\nDFA: {} states, {} edges. Scene: {}.\n\n",
            r.formula, r.dfa_states, r.dfa_edges, r.scene
        ));
        let total: f64 = self.plan.iter().map(|(_, c)| c).sum();
        match self.replans {
            // Bold rather than a heading: the panel's height goes to the table's rows.
            0 => md.push_str(&format!("**Plan (cost {total:.3})**\n\n")),
            n => md.push_str(&format!("**Plan after replan {n} (cost {total:.3})**\n\n")),
        }
        // The current action above the table too: a long plan's table scrolls, this line does not.
        let in_plan = |c: ActionNumber| c.index().checked_sub(self.plan_first_action).and_then(|i| self.plan.get(i));
        if let Some((c, (text, _))) = current.and_then(|c| Some((c, in_plan(c)?))) {
            md.push_str(&format!("**Now: ▶ action {c}, {text}**\n\n"));
        }
        md.push_str("| # | action | cost |\n|---|---|---|\n");
        for (i, (text, cost)) in self.plan.iter().enumerate() {
            let number = ActionNumber::from_index(self.plan_first_action + i);
            if current == Some(number) {
                md.push_str(&format!("| **▶ {number}** | **{text}** | **{cost:.3}** |\n"));
            } else {
                md.push_str(&format!("| {number} | {text} | {cost:.3} |\n"));
            }
        }
        md
    }

    fn log_plan(&self, current: Option<ActionNumber>) -> re_sdk::RecordingStreamResult<()> {
        self.stream.log(paths::PLAN, &TextDocument::from_markdown(self.plan_markdown(current)))
    }

    fn log_static_scene(&mut self, scene: &Scene, model: &RobotModel) -> re_sdk::RecordingStreamResult<()> {
        let s = &self.stream;
        let t = &scene.table;
        s.log_static(
            paths::TABLE,
            &Boxes3D::from_centers_and_sizes(
                [[t.centre[0] as f32, t.centre[1] as f32, (t.top_height - t.thickness / 2.0) as f32]],
                [[t.size[0] as f32, t.size[1] as f32, t.thickness as f32]],
            )
            .with_colors([[150, 120, 90, 255]])
            .with_fill_mode(FillMode::Solid),
        )?;
        // Walls as outlines: a solid wall would hide the table from most eyes.
        for w in &scene.walls {
            s.log_static(
                format!("{}/{}", paths::WALLS, w.name),
                &Boxes3D::from_centers_and_sizes([f32x3(w.centre)], [f32x3(w.size)])
                    .with_colors([[170, 170, 185, 255]])
                    .with_fill_mode(FillMode::MajorWireframe),
            )?;
        }
        for r in scene.regions() {
            let z = scene.table.top_height + 0.001;
            let entity = format!("{}/{}", paths::REGIONS, r.name);
            s.log_static(
                entity.as_str(),
                &Boxes3D::from_centers_and_sizes(
                    [[r.centre[0] as f32, r.centre[1] as f32, z as f32]],
                    [[r.size[0] as f32, r.size[1] as f32, 0.002]],
                )
                .with_colors([rgba(r.colour)])
                .with_fill_mode(FillMode::Solid),
            )?;
            // The label on a point of its own, in white: the viewer writes a label in its instance's colour,
            // which a dark or saturated region's (grey prep, red heat, blue book) makes hard to read.
            s.log_static(
                format!("{entity}/label"),
                &Points3D::new([[r.centre[0] as f32, r.centre[1] as f32, (z + 0.002) as f32]])
                    .with_radii([0.001])
                    .with_colors([[255, 255, 255, 255]])
                    .with_labels([region_text(&r.name, scene.label_name(r.label))]),
            )?;
        }
        for o in scene.objects() {
            s.log_static(
                format!("{}/{}/box", paths::OBJECTS, o.name),
                &Boxes3D::from_sizes([f32x3(o.size)]).with_colors([rgba(o.colour)]).with_fill_mode(FillMode::Solid),
            )?;
        }
        for (i, link) in model.links().iter().enumerate() {
            if link.visuals.is_empty() {
                continue;
            }
            let id = crate::robot::LinkId(i as u16);
            let base = format!("{}/{}", paths::ROBOT, link.name);
            for (k, v) in link.visuals.iter().enumerate() {
                let entity = format!("{base}/shape_{k}");
                s.log_static(entity.as_str(), &transform(&v.link_from_shape))?;
                let colour = visible_colour(v.rgba, i);
                match v.shape {
                    Shape::Cylinder { radius, length } => s.log_static(
                        entity.as_str(),
                        &Cylinders3D::from_lengths_and_radii([length as f32], [radius as f32])
                            .with_colors([colour])
                            .with_fill_mode(FillMode::Solid),
                    )?,
                    Shape::Box { size } => s.log_static(
                        entity.as_str(),
                        &Boxes3D::from_sizes([f32x3(size)]).with_colors([colour]).with_fill_mode(FillMode::Solid),
                    )?,
                    Shape::Sphere { radius } => s.log_static(
                        entity.as_str(),
                        &Points3D::new([[0.0f32, 0.0, 0.0]]).with_radii([radius as f32]).with_colors([colour]),
                    )?,
                }
            }
            self.links.push((id, base));
        }
        Ok(())
    }

    /// The robot's links and the objects at `time`.
    fn log_poses(
        &self,
        time: f64,
        observation: &Observation,
        kinematics: &KinematicsData,
    ) -> re_sdk::RecordingStreamResult<()> {
        let s = &self.stream;
        s.set_duration_secs(paths::SIM_TIME, time);
        for (id, entity) in &self.links {
            s.log(entity.as_str(), &transform(kinematics.world_from_link(*id)))?;
        }
        for (name, pose) in self.objects.iter().zip(&observation.objects) {
            let iso = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::from(nalgebra::Vector3::from(pose.position)),
                nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), pose.yaw),
            );
            s.log(format!("{}/{name}", paths::OBJECTS), &transform(&iso))?;
        }
        Ok(())
    }

    fn log_frame(&mut self, frame: &Frame) -> re_sdk::RecordingStreamResult<()> {
        self.log_poses(frame.time, frame.observation, frame.kinematics)?;
        let s = &self.stream;
        let tool = frame.kinematics.world_from_link(self.tool).translation.vector;
        let tool = [tool.x as f32, tool.y as f32, tool.z as f32];
        s.log(paths::TOOL, &Points3D::new([tool]).with_radii([0.006]).with_colors([[255, 255, 255, 255]]))?;
        match frame.target.region {
            Some([x0, y0, x1, y1]) => s.log(
                paths::CONSTRAINT_REGION,
                &Boxes3D::from_centers_and_sizes(
                    [[((x0 + x1) / 2.0) as f32, ((y0 + y1) / 2.0) as f32, frame.target.height as f32]],
                    [[(x1 - x0).max(0.002) as f32, (y1 - y0).max(0.002) as f32, 0.002]],
                )
                .with_colors([[255, 255, 0, 255]]),
            )?,
            None => s.log(paths::CONSTRAINT_REGION, &Boxes3D::clear_fields())?,
        }
        // Each keep-out cylinder where it acts: from the table top to its cutting plane.
        let table = self.table_top;
        let top = frame.target.obstacles.iter();
        let centres: Vec<[f32; 3]> =
            top.clone().map(|o| [o.centre[0] as f32, o.centre[1] as f32, ((o.top + table) / 2.0) as f32]).collect();
        let lengths: Vec<f32> = top.clone().map(|o| (o.top - table).max(0.0) as f32).collect();
        let radii: Vec<f32> = top.map(|o| o.radius as f32).collect();
        s.log(
            paths::CONSTRAINT_CYLINDERS,
            &Cylinders3D::from_lengths_and_radii(lengths, radii).with_centers(centres).with_colors([[255, 80, 80, 60]]),
        )?;
        s.log(paths::HEIGHT_ERROR, &Scalars::new([frame.tick.height_error]))?;
        s.log(paths::MIN_CLEARANCE, &Scalars::new([frame.tick.min_clearance]))?;
        s.log(paths::QP_SOLVER_US, &Scalars::new([frame.tick.solver_time_s * 1e6]))?;
        let depth = frame.observation.touches.iter().map(|t| t.depth).fold(0.0, f64::max);
        s.log(paths::PENETRATION, &Scalars::new([depth * 1000.0]))?;
        s.log(paths::KNOCK, &Scalars::new([frame.knock * 1000.0]))?;
        s.log(paths::GRASP_SLIP, &Scalars::new([frame.observation.held_slip * 1000.0]))?;
        for (name, v) in self.joint_names.iter().zip(&frame.tick.velocities) {
            s.log(format!("{}/{name}", paths::JOINT_VELOCITY), &Scalars::new([*v]))?;
        }
        Ok(())
    }

    /// Records the outcome and closes the recording, renaming it into place ([`PartialFile::commit`]): on any error
    /// (a full disk, say) nothing is left at the file's name or a partial one.
    pub fn finish(mut self) -> Result<PathBuf, Error> {
        let rerun_error = |message: String| Error::Rerun { path: self.out.clone(), message };
        if let Some(e) = self.error.clone() {
            return Err(rerun_error(e));
        }
        let outcome = self.outcome.clone().unwrap_or_else(|| "success".into());
        self.log_properties(&outcome).map_err(|e| rerun_error(e.to_string()))?;
        // A write error in the sink fails the flush, and `close` returns the error itself (with its cause).
        let flushed = self.stream.flush_blocking();
        let partial = self.output.close().map_err(|e| Error::encoding(&self.out, e))?;
        flushed.map_err(|e| rerun_error(e.to_string()))?;
        partial.commit().map_err(|source| Error::Unwritable { path: self.out.clone(), source })?;
        Ok(std::mem::take(&mut self.out))
    }
}

impl Observer for Recorder {
    fn on_tick(&mut self, frame: &Frame) {
        let tool = frame.kinematics.world_from_link(self.tool).translation.vector;
        self.path.push([tool.x as f32, tool.y as f32, tool.z as f32]);
        if frame.time - self.last_frame >= 1.0 / self.options.display_rate {
            self.last_frame = frame.time;
            // A recording that cannot be written is reported by `finish`; the run itself goes on.
            let result = self.log_frame(frame);
            keep(&mut self.error, result);
        }
    }

    fn on_event(&mut self, time: f64, event: &Event) {
        let s = &self.stream;
        s.set_duration_secs(paths::SIM_TIME, time);
        let text = match event {
            Event::ActionStarted { index, text } => format!("action {index}: {text}"),
            Event::ActionFinished { index, text, duration_s } => {
                let path = std::mem::take(&mut self.path);
                let result = s.log(
                    format!("{}/{}", paths::TOOL_PATH, index.index()),
                    &LineStrips3D::new([path]).with_radii([0.002]),
                );
                keep(&mut self.error, result);
                format!("action {index} done in {duration_s:.2} s: {text}")
            }
            Event::PhaseStarted { index, phase } => format!("action {index}: {phase}"),
            Event::Grasped { object } => format!("grasped {object}"),
            Event::GraspFailed { object, untouched, offset } => format!(
                "grasp failed: no finger on {} touched the {object} (its centre at [{:.3}, {:.3}, {:.3}] m in the tool frame)",
                untouched.describe(),
                offset[0],
                offset[1],
                offset[2]
            ),
            Event::Touched { index, part, object } => {
                format!("action {index}: the {part} touched the {object}, which the action is not about")
            }
            Event::GraspRetried { object } => format!("retrying the grasp of {object} from a fresh approach"),
            Event::Released { object } => format!("released {object}"),
            Event::ObjectLost { object } => format!("{object} slipped from the gripper"),
            Event::Interfered { index, text } => format!("interference in action {index}: {text}"),
            Event::InterferenceSkipped { index, text, reason } => {
                format!("interference in action {index} skipped ({text}): {reason}")
            }
            Event::Monitor { dfa_state, accepting, labels } => {
                format!(
                    "monitor: DFA state {}{} after [{}]",
                    dfa_state.0,
                    if *accepting { " (accepting)" } else { "" },
                    labels.join(", ")
                )
            }
            Event::Replanned(r) => format!(
                "REPLANNED after action {} ({}{}): {}; remaining cost {:.3} → {:.3}; new plan: {}",
                r.after_action,
                r.cause.name(),
                r.planning_ms.map_or(String::new(), |ms| format!(", planned in {ms:.2} ms")),
                if r.differences.is_empty() {
                    "no difference in the state".to_string()
                } else {
                    r.differences.join("; ")
                },
                r.old_remaining_cost,
                r.new_cost,
                r.plan.join(", ")
            ),
            Event::TimedOut { index, text, phase, stopped } => {
                format!("action {index} ({text}) timed out in its {phase} phase: {stopped}")
            }
            Event::Failed { kind, text } => format!("FAILED ({kind}): {text}"),
        };
        let level = match event {
            Event::GraspFailed { .. } | Event::TimedOut { .. } | Event::Failed { .. } | Event::ObjectLost { .. } => {
                "ERROR"
            }
            Event::Replanned(_)
            | Event::Interfered { .. }
            | Event::InterferenceSkipped { .. }
            | Event::GraspRetried { .. }
            | Event::Touched { .. } => "WARN",
            Event::PhaseStarted { .. } => "DEBUG",
            _ => "INFO",
        };
        match event {
            Event::ActionStarted { index, .. } => {
                let result = self.log_plan(Some(*index));
                keep(&mut self.error, result);
            }
            Event::Replanned(r) => {
                self.plan = r.plan.iter().cloned().zip(r.action_costs.iter().copied()).collect();
                self.plan_first_action = r.after_action;
                self.replans = r.number;
                let result = self.log_plan(None);
                keep(&mut self.error, result);
            }
            Event::Monitor { dfa_state, accepting, .. } => {
                let state = s.log(paths::DFA_STATE, &Scalars::new([dfa_state.0 as f64]));
                let accepting = s.log(paths::DFA_ACCEPTING, &Scalars::new([f64::from(u8::from(*accepting))]));
                keep(&mut self.error, state.and(accepting));
            }
            Event::Failed { kind, .. } => self.outcome = Some((*kind).to_string()),
            _ => {}
        }
        self.events += 1;
        s.set_time_sequence(paths::EVENT, self.events);
        let result = s.log(paths::LOG, &TextLog::new(text).with_level(level));
        keep(&mut self.error, result);
    }

    fn on_finish(&mut self, time: f64, observation: &Observation, kinematics: &KinematicsData) {
        let result = self.log_poses(time, observation, kinematics);
        keep(&mut self.error, result);
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn partials(dir: &Path) -> Vec<PathBuf> {
        let names = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path());
        names.filter(|p| p.extension().is_some_and(|e| e == "partial")).collect()
    }

    /// A recorder of the paper's scene into `dir/x.rrd`, its static scene logged and flushed.
    fn paper_recorder(dir: &Path) -> Recorder {
        let scene_text = include_str!("../../scenes/assistive_table.toml");
        let scene = Scene::parse(scene_text, Path::new("scenes/assistive_table.toml")).unwrap();
        let urdf = include_str!("../../assets/jaco/jaco.urdf");
        let model = RobotModel::from_urdf_str(urdf, Path::new("assets/jaco/jaco.urdf")).unwrap();
        let (model, arm) = crate::episode::robot_for(&scene, model).unwrap();
        let run = RunInfo { task: "t".into(), scene: scene.name.clone(), ..RunInfo::default() };
        let recorder = Recorder::create(&dir.join("x.rrd"), &scene, &model, &arm, &run, Default::default()).unwrap();
        recorder.stream.flush_blocking().unwrap();
        recorder
    }

    #[test]
    fn a_region_named_as_its_label_shows_its_name_once() {
        assert_eq!(region_text("prep", "prep"), "prep");
        assert_eq!(region_text("pers_left", "pers"), "pers_left (pers)");
    }

    #[test]
    fn dark_link_colours_are_replaced_by_light_ones_that_alternate_and_light_ones_are_kept() {
        let carbon = [0.15, 0.15, 0.17, 1.0];
        assert_eq!(visible_colour(carbon, 2), LINK_COLOURS[0]);
        assert_eq!(visible_colour(carbon, 3), LINK_COLOURS[1]);
        assert_ne!(LINK_COLOURS[0], LINK_COLOURS[1]);
        assert_eq!(visible_colour([0.55, 0.55, 0.6, 1.0], 3), [140, 140, 153, 255]);
    }

    #[test]
    fn the_recording_streams_to_its_partial_file_and_is_renamed_into_place_only_when_finished() {
        let dir = std::env::temp_dir().join(format!("ltl-twin-recorder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("x.rrd");

        // Written as it is logged (not held in memory), under a partial name.
        let recorder = paper_recorder(&dir);
        let [partial] = partials(&dir).try_into().unwrap();
        let streamed = std::fs::metadata(&partial).unwrap().len();
        assert!(streamed > 10_000, "the static scene is on disk already: {streamed} bytes");
        assert!(!out.exists());
        // Dropped unfinished (an interrupted re-run in a batch): nothing is left.
        drop(recorder);
        assert!(partials(&dir).is_empty() && !out.exists());

        let written = paper_recorder(&dir).finish().unwrap();
        assert_eq!(written, out);
        assert!(partials(&dir).is_empty());
        assert!(std::fs::metadata(&out).unwrap().len() > streamed, "the footer and the outcome follow");
        std::fs::remove_dir_all(&dir).ok();
    }
}
