//! An episode: a plan executed in the physics twin, closed at the task level by a runtime monitor and replanning
//! (Pereira & Adorno §V for the motion level; the task-level loop is ours).
//!
//! ```text
//! plan from the observed start
//! loop:
//!     accepting?  → success            rejecting sink? → the task can no longer be met
//!     execute the next action: for each of its skill phases, every control period T:
//!         observe → forward kinematics → target from the *observed* object poses → QP → joint velocities
//!         → T / physics_step physics steps → observers
//!     a missed grasp whose object still lies where planned is retried once, from a fresh approach
//!     let the world settle; observe the abstract state (node, monitor's DFA state)
//!     on the plan's expected (node, DFA state)?  → next action
//!     otherwise (the world left the plan, a grasp missed, the held object slipped)
//!         → replan from the observed node and the monitor's DFA state (at most `limit` times)
//! ```
//!
//! [`Episode`] owns the world, the controller, the held object, the monitor and the statistics; it executes one
//! action at a time ([`Episode::execute`]) and says where the world stands ([`Episode::observed_state`]). [`run`]
//! is the loop above. The observed abstract state comes from [`observe`]; the monitor is [`monitor`].
//! Grasp phases close the gripper and then attach the cuboid if fingers on both sides touch it (the simulator's
//! rule); place phases release it and open. What the hand touched is watched every tick ([`contacts`]): a cuboid
//! no action moved that is knocked more than [`EpisodeOptions::knock_limit`] ends the episode
//! ([`Failure::Knocked`]). Outcomes are values in the [`EpisodeReport`] (typed [`Failure`]s); errors are reserved for bad
//! input. With [`Replanning::Off`] the episode runs its first plan open loop, as the paper does.

pub mod contacts;
pub mod golden;
mod interference;
pub mod monitor;
pub mod observe;
mod report;
#[cfg(test)]
mod testkit;

use std::time::Instant;

pub use contacts::ContactReport;
pub use golden::{Golden, GoldenObject, PlacementCheck};
pub use interference::{Disturbance, Foresight, Interference, check_all};
pub use monitor::Monitor;
pub use observe::{ObservedState, RestOptions};
pub use report::{
    ActionNumber, ActionReport, EpisodeReport, Failure, FinalObject, InterferenceRecord, Outcome, QpStats, Replan,
    ReplanCause,
};

use crate::control::skills::{self, Held, Phase, SkillOptions, WorldView};
use crate::control::{Clearance, Controller, QpStatus, Target, Tick};
use crate::ltl::{Dfa, StateId};
use crate::robot::{self, Arm, FingerNames, GripperNames, KinematicsData, LinkId, RobotModel, Sides};
use crate::scene::{Face, ObjectId, ObjectPose, Scene, TaskBindings};
use crate::sim::{GraspOutcome, GripperCommand, Observation, SimOptions, SimWorld};
use crate::task::{self, AbstractNode, Action, Labeller, Location, Plan, PlanNode, PlanOptions, Search, Start};
use contacts::ContactWatch;

/// Errors of setting an episode up (bad input); what happens during the run is in the report.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Sim(#[from] crate::sim::Error),
    #[error(transparent)]
    Controller(#[from] crate::control::controller::Error),
    #[error("the control period {control:.4} s is not a whole number of physics steps of {physics:.4} s")]
    Timing { control: f64, physics: f64 },
    #[error("proposition `{0}` of the DFA has no binding")]
    Unbound(String),
    #[error("the interference in action {action}: {reason}")]
    Interference { action: ActionNumber, reason: String },
    #[error(transparent)]
    Robot(#[from] crate::robot::Error),
    #[error("the plan grasps `{object}`, but {reason}")]
    TooWide { object: String, reason: String },
}

/// Replans an episode may make after deviations the task cannot tell from its plan (only cuboids no proposition
/// names moved) before such replans count against the replan limit too.
pub const FREE_REPLANS: usize = 8;

/// Refuses a plan that grasps a cuboid the gripper cannot close on ([`crate::robot::Gripper::refuses`]: its
/// narrower side wider than the opening), naming the cuboid and both widths.
pub fn check_grasps(scene: &Scene, arm: &Arm, plan: &Plan) -> Result<(), Error> {
    for action in &plan.actions {
        if let Action::Grasp { object, .. } = &action.action {
            let size = scene.object(*object).size;
            if let Some(reason) = arm.gripper.refuses([size[0], size[1]]) {
                return Err(Error::TooWide { object: scene.object(*object).name.clone(), reason });
            }
        }
    }
    Ok(())
}

/// The scene's robot: its model from the URDF the scene names, and the arm with the scene's tool frame and
/// gripper. Done once per process; every episode shares both.
/// Refuses a tool frame with no moving joint above it, a home configuration that is not one value per arm joint
/// within that joint's limits, and a gripper that does not fit the model ([`Arm::new`]), naming the scene key.
pub fn load_robot(scene: &Scene) -> Result<(RobotModel, Arm), Error> {
    robot_for(scene, RobotModel::from_urdf(&scene.robot.urdf)?)
}

/// [`load_robot`] with the model already read (e.g. from a URDF built into the binary).
pub fn robot_for(scene: &Scene, model: RobotModel) -> Result<(RobotModel, Arm), Error> {
    let g = &scene.robot.gripper;
    let names = GripperNames {
        fingers: g.fingers.iter().map(|f| FingerNames { joints: &f.joints, tip: &f.tip }).collect(),
        open: &g.open,
        closed: &g.closed,
        speed: g.speed,
        approach_axis: g.approach_axis,
        closing_axis: g.closing_axis,
        tip_radius: scene.robot.fingertip_radius,
    };
    let bad = |key: &str, message: String| {
        Error::Robot(crate::robot::Error::Invalid { path: scene.path.clone(), message: format!("`{key}`: {message}") })
    };
    let arm = match Arm::new(&model, &scene.robot.tool_frame, &names) {
        Ok(arm) => arm,
        Err(crate::robot::Error::Arm(e)) => return Err(bad(e.key, e.message)),
        Err(e) => return Err(e.into()),
    };
    let home = &scene.robot.home;
    if home.len() != arm.joints.len() {
        let message = format!(
            "has {} values; the arm up to `{}` has {} joints",
            home.len(),
            scene.robot.tool_frame,
            arm.joints.len()
        );
        return Err(bad("robot.home", message));
    }
    // The scene checked that robot.preferred has as many values as robot.home.
    for (key, pose) in [("robot.home", home), ("robot.preferred", &scene.robot.preferred)] {
        for (i, (&j, &q)) in arm.joints.iter().zip(pose).enumerate() {
            let joint = model.joint(j);
            if let Some((lower, upper)) = joint.limits()
                && !(lower..=upper).contains(&q)
            {
                let message =
                    format!("value {} ({q}) lies outside joint `{}`'s limits {lower}..{upper}", i + 1, joint.name);
                return Err(bad(key, message));
            }
        }
    }
    Ok((model, arm))
}

/// Whether the episode replans when the world leaves its plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Replanning {
    /// Run the first plan open loop (the paper's behaviour); a missed grasp or a lost object ends the episode.
    Off,
    /// Replan at most `limit` times.
    On { limit: usize },
}

/// Options of an episode. Defaults are stated per field.
#[derive(Clone, Debug)]
pub struct EpisodeOptions {
    /// Control period (s). Default: the scene's `simulation.control_period`.
    pub control_period: f64,
    pub sim: SimOptions,
    pub skills: SkillOptions,
    /// Simulated time an action may take before the episode fails (s). Default 40.
    pub action_timeout: f64,
    /// Simulated time to let a released cuboid settle (s). Default 0.3.
    pub settle_time: f64,
    /// Longest the episode waits for every object to come to rest before it observes (s). Default 3.
    pub settle_timeout: f64,
    /// When an observed object rests. Default [`RestOptions::default`].
    pub rest: RestOptions,
    /// Default none.
    pub disturbances: Vec<Disturbance>,
    /// Per object (by id), how it starts and what it is made of; empty (the default) for the scene as written.
    pub variation: Vec<ObjectVariation>,
    /// A random interference (`MoveAny`) sets no cuboid down in a region whose footprint comes within this
    /// distance of the tool (m), out of the fingers' reach. Default 0.1. (No move or nudge sets a cuboid into the
    /// hand: one that would is skipped, [`interference::HandOverlap`].)
    pub hand_clearance: f64,
    /// Default `On { limit: 8 }`.
    pub replanning: Replanning,
    /// A cuboid no action moved that moves farther than this fails the episode ([`Failure::Knocked`]) (m).
    /// Default 0.01.
    pub knock_limit: f64,
    /// The search of replans. Default A* (the same cost as Dijkstra, a fraction of the nodes).
    pub search: Search,
    /// A monotonic clock for measuring replanning time; the library reads no clock of its own. Default none
    /// (`planning_ms` is then absent).
    pub clock: Option<fn() -> Instant>,
    /// A flag that, once set (by the binary's SIGINT/SIGTERM handler), ends the episode at its next control tick
    /// with [`Failure::Interrupted`]. Default none.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl EpisodeOptions {
    pub fn for_scene(scene: &Scene) -> EpisodeOptions {
        EpisodeOptions {
            control_period: scene.simulation.control_period,
            sim: SimOptions::for_scene(scene),
            skills: SkillOptions::default(),
            action_timeout: 40.0,
            settle_time: 0.3,
            settle_timeout: 3.0,
            rest: RestOptions::default(),
            disturbances: Vec::new(),
            variation: Vec::new(),
            hand_clearance: 0.1,
            replanning: Replanning::On { limit: 8 },
            knock_limit: 0.01,
            search: Search::AStar,
            clock: None,
            stop: None,
        }
    }
}

/// How one episode's cuboids differ from the scene as written (a batch draws it from the episode's seed).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ObjectVariation {
    /// Start offset from the region's centre, world `[x, y]` (m).
    pub offset: [f64; 2],
    /// Start yaw (rad): of the cuboid's first horizontal axis on the face it lies on ([`Face::axes`]).
    pub yaw: f64,
    pub mass_scale: f64,
    pub friction_scale: f64,
    /// The face it lies on at the start ([`Face::Bottom`]: upright, as the scene places it).
    pub face_down: Face,
}

/// The immutable models an episode runs on, shared by reference.
#[derive(Clone, Copy)]
pub struct Setup<'a> {
    pub scene: &'a Scene,
    pub model: &'a RobotModel,
    pub arm: &'a Arm,
    pub bindings: &'a TaskBindings,
    pub dfa: &'a Dfa,
}

/// Something that happened, for logs and recordings. `index` is the action's number.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    ActionStarted {
        index: ActionNumber,
        text: String,
    },
    ActionFinished {
        index: ActionNumber,
        text: String,
        duration_s: f64,
    },
    PhaseStarted {
        index: ActionNumber,
        phase: Phase,
    },
    Grasped {
        object: String,
    },
    GraspFailed {
        object: String,
        untouched: Sides,
        offset: [f64; 3],
    },
    /// The hand or the held cuboid began touching a cuboid the action is not about.
    Touched {
        index: ActionNumber,
        part: String,
        object: String,
    },
    GraspRetried {
        object: String,
    },
    Released {
        object: String,
    },
    ObjectLost {
        object: String,
    },
    Interfered {
        index: ActionNumber,
        text: String,
    },
    InterferenceSkipped {
        index: ActionNumber,
        text: String,
        reason: String,
    },
    Monitor {
        dfa_state: StateId,
        accepting: bool,
        labels: Vec<String>,
    },
    Replanned(Replan),
    TimedOut {
        index: ActionNumber,
        text: String,
        phase: Phase,
        /// Where the arm stopped and what held it ([`Failure::TimedOut`]'s `stopped`).
        stopped: String,
    },
    Failed {
        kind: &'static str,
        text: String,
    },
}

/// One control tick, as observers see it.
pub struct Frame<'a> {
    /// The time of `observation`, the world the tick was computed from (s); its physics steps follow.
    pub time: f64,
    pub observation: &'a Observation,
    pub kinematics: &'a KinematicsData,
    pub target: &'a Target,
    pub tick: &'a Tick,
    pub action: ActionNumber,
    pub phase: Phase,
    /// The largest displacement of a cuboid no action moved, in `observation` (m).
    pub knock: f64,
}

/// Watches an episode: the recorder, or a test collector.
pub trait Observer {
    fn on_tick(&mut self, frame: &Frame);
    fn on_event(&mut self, time: f64, event: &Event);
    /// The world as the episode ends (after its last action, or its failure).
    fn on_finish(&mut self, _time: f64, _observation: &Observation, _kinematics: &KinematicsData) {}
}

/// An observer that watches nothing.
pub struct NoObserver;

impl Observer for NoObserver {
    fn on_tick(&mut self, _: &Frame) {}
    fn on_event(&mut self, _: f64, _: &Event) {}
}

/// How [`Episode::execute`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionOutcome {
    Finished,
    TimedOut {
        phase: Phase,
        /// Where the arm stopped and what held it ([`Failure::TimedOut`]'s `stopped`).
        stopped: String,
    },
    /// No finger on the `untouched` sides touched the cuboid; `offset` is its centre in the tool frame (m).
    GraspMissed {
        object: ObjectId,
        untouched: Sides,
        offset: [f64; 3],
    },
    /// A cuboid no action moved was knocked farther than the limit (m).
    Knocked {
        object: ObjectId,
        displacement: f64,
    },
    /// The held cuboid left the gripper.
    ObjectLost {
        object: ObjectId,
    },
    /// The stop flag was set ([`EpisodeOptions::stop`]).
    Interrupted,
}

/// A safety constraint this near its safe distance holds the arm back, for [`Episode::where_stopped`] (m).
const HELD_CLEARANCE: f64 = 0.002;

/// A tool less than this outside its area is within it, for [`Episode::where_stopped`]'s text (which shows tenths
/// of a millimetre) (m).
const OUTSIDE_AREA: f64 = 0.0005;

/// What one control tick aims at.
#[derive(Clone, Copy)]
enum Goal<'b> {
    Phase(Phase, &'b Action),
    /// Keep the tool where it is, e.g. while the world settles.
    HoldStill,
}

/// Whether the held cuboid slips during a carry (a `Drop` interference, by its index in the options): once the
/// tool has travelled `at` metres of the carry's way (`covered` so far).
#[derive(Clone, Copy, PartialEq)]
enum Slip {
    Never,
    At { index: usize, at: f64, covered: f64 },
}

enum PhaseEnd {
    Done,
    Knocked(ObjectId, f64),
    /// With where the arm stopped ([`Episode::where_stopped`]).
    TimedOut(String),
    Lost(ObjectId),
    Interrupted,
}

/// The running tallies behind the report's `min_constraint_distance_m` and `qp`.
struct Stats {
    min_clearance: f64,
    qp: QpStats,
    iterations: u64,
    solver_time: f64,
}

impl Stats {
    fn new() -> Stats {
        Stats { min_clearance: f64::INFINITY, qp: QpStats::default(), iterations: 0, solver_time: 0.0 }
    }

    /// Counts one control tick.
    fn record(&mut self, tick: &Tick) {
        self.min_clearance = self.min_clearance.min(tick.min_clearance);
        let qp = &mut self.qp;
        qp.ticks += 1;
        match tick.status {
            QpStatus::Solved => qp.solved += 1,
            QpStatus::Infeasible => qp.infeasible += 1,
            QpStatus::Failed => qp.failed += 1,
        }
        qp.max_solver_time_us = qp.max_solver_time_us.max(tick.solver_time_s * 1e6);
        self.iterations += u64::from(tick.iterations);
        self.solver_time += tick.solver_time_s;
    }

    /// The QP statistics of the ticks so far, with their means.
    fn qp(&self) -> QpStats {
        let mut qp = self.qp.clone();
        if qp.ticks > 0 {
            qp.mean_iterations = self.iterations as f64 / qp.ticks as f64;
            qp.mean_solver_time_us = self.solver_time * 1e6 / qp.ticks as f64;
        }
        qp
    }
}

/// The world, the controller and the monitor of one episode (module docs). Owned by the episode loop.
pub struct Episode<'a, O: Observer> {
    setup: Setup<'a>,
    options: &'a EpisodeOptions,
    sim: SimWorld,
    controller: Controller<'a>,
    kinematics: KinematicsData,
    observer: &'a mut O,
    labeller: Labeller,
    monitor: Monitor<'a>,
    held: Option<Held>,
    /// Where the hand is, in the abstraction's terms.
    end_effector: Location,
    substeps: usize,
    stats: Stats,
    actions: Vec<ActionReport>,
    interferences: Vec<InterferenceRecord>,
    /// Per disturbance of the options: applied or skipped already.
    disturbances_settled: Vec<bool>,
    /// A person changed the world since the last tick: its speeds say nothing until physics has run.
    edited: bool,
    watch: ContactWatch,
    /// The A* heuristic's costs, built once for the episode's replans.
    heuristic: task::HeuristicCache,
    /// How wide a cuboid the open gripper takes ([`crate::robot::Gripper::opening`]) (m).
    opening: f64,
}

/// The cuboids `action` may move ([`contacts`]): the one it grasps, carries or places, or the one lying where a
/// move goes (observed in `now`).
fn about(scene: &Scene, action: &Action, now: &Observation) -> Vec<ObjectId> {
    match *action {
        Action::Grasp { object, .. } | Action::Place { object, .. } | Action::Carry { object, .. } => vec![object],
        Action::Move { to: Location::Spot(o) } => vec![o],
        Action::Move { to: Location::Region(r) } => scene
            .object_ids()
            .filter(|o| {
                let p = now.objects[o.index()].position;
                scene.region(r).contains_xy([p[0], p[1]])
            })
            .collect(),
        Action::Move { to: Location::Transit } => Vec::new(),
    }
}

/// The location an action leaves the hand at.
fn destination(action: &Action) -> Location {
    match *action {
        Action::Move { to } | Action::Carry { to, .. } => to,
        Action::Grasp { at, .. } => at,
        Action::Place { region, .. } => Location::Region(region),
    }
}

impl<'a, O: Observer> Episode<'a, O> {
    /// A new twin of the scene with the arm at home; the monitor has read nothing yet.
    pub fn new(setup: Setup<'a>, options: &'a EpisodeOptions, observer: &'a mut O) -> Result<Self, Error> {
        let ratio = options.control_period / options.sim.physics_step;
        let substeps = ratio.round() as usize;
        if substeps == 0 || (ratio - substeps as f64).abs() > 1e-6 {
            return Err(Error::Timing { control: options.control_period, physics: options.sim.physics_step });
        }
        let labeller = Labeller::new(setup.scene, setup.bindings, setup.dfa).map_err(|e| match e {
            task::Error::UnboundProposition { name } => Error::Unbound(name),
            other => Error::Unbound(other.to_string()),
        })?;
        let mut sim = SimWorld::new(setup.scene, setup.model, setup.arm, options.sim)?;
        for (o, v) in setup.scene.object_ids().zip(&options.variation) {
            let (object, region) = (setup.scene.object(o), setup.scene.region(setup.scene.object(o).start));
            let ([_, _], vertical) = v.face_down.axes();
            let height = setup.scene.table.top_height + object.size[vertical] / 2.0;
            let position = [region.centre[0] + v.offset[0], region.centre[1] + v.offset[1], height];
            sim.set_object_lying(o, ObjectPose { position, yaw: v.yaw }, v.face_down);
            sim.set_object_material(o, object.mass * v.mass_scale, object.friction * v.friction_scale);
        }
        let mut kinematics = KinematicsData::new(setup.model);
        kinematics.world_from_root = robot::mount_pose(setup.scene.robot.base, setup.scene.robot.yaw);
        let watch = ContactWatch::new(&sim.observe(), options.knock_limit);
        Ok(Episode {
            setup,
            options,
            sim,
            controller: Controller::new(setup.model, setup.arm, setup.scene)?,
            kinematics,
            observer,
            labeller,
            monitor: Monitor::new(setup.dfa),
            held: None,
            end_effector: Location::Transit,
            substeps,
            stats: Stats::new(),
            actions: Vec::new(),
            interferences: Vec::new(),
            disturbances_settled: vec![false; options.disturbances.len()],
            edited: false,
            watch,
            heuristic: task::HeuristicCache::default(),
            opening: setup.arm.gripper.opening,
        })
    }

    pub fn monitor(&self) -> &Monitor<'a> {
        &self.monitor
    }

    /// One control period toward `phase` of `action`, counted as the last action started: what every tick of
    /// [`Episode::execute`] does (observe, kinematics, target, QP, physics steps, observers), without its phase
    /// bookkeeping. For benches and tests that measure or drive a tick alone.
    pub fn tick_toward(&mut self, phase: Phase, action: &Action) {
        let number = ActionNumber::from_index(self.actions.len().saturating_sub(1));
        self.tick(Goal::Phase(phase, action), number);
    }

    /// The physics world, for benches and tests that step it alone (an episode's own steps go through its ticks).
    pub fn world(&mut self) -> &mut SimWorld {
        &mut self.sim
    }

    /// The abstract state of the world as observed now, and the monitor's DFA state.
    pub fn observed_state(&self) -> (ObservedState<'a>, StateId) {
        let obs = self.sim.observe();
        let observed =
            observe::observed_state(self.setup.scene, &obs, self.end_effector, &self.options.rest, self.opening);
        (observed, self.monitor.state())
    }

    /// The monitor reads the observed world's label `times` times (module docs of [`monitor`]).
    pub fn read(&mut self, times: usize) -> StateId {
        let (observed, _) = self.observed_state();
        let letter = self.labeller.letter(&observed.node);
        let z = self.monitor.read(letter, times);
        let event =
            Event::Monitor { dfa_state: z, accepting: self.monitor.accepting(), labels: self.monitor.names(letter) };
        self.event(&event);
        z
    }

    fn event(&mut self, event: &Event) {
        let record = |index: &ActionNumber, text: &String, skipped: Option<String>| InterferenceRecord {
            action: *index,
            text: text.clone(),
            time_s: self.sim.time(),
            skipped,
        };
        match event {
            Event::Interfered { index, text } => self.interferences.push(record(index, text, None)),
            Event::InterferenceSkipped { index, text, reason } => {
                self.interferences.push(record(index, text, Some(reason.clone())))
            }
            _ => {}
        }
        self.observer.on_event(self.sim.time(), event);
    }

    fn tool(&self) -> [f64; 3] {
        self.kinematics.world_from_link(self.setup.arm.tool).translation.vector.into()
    }

    /// One control period toward `goal`; returns the target, the tick and the world as observed after it.
    fn tick(&mut self, goal: Goal, number: ActionNumber) -> (Target, Tick, Observation) {
        let (model, arm) = (self.setup.model, self.setup.arm);
        let obs = self.sim.observe();
        // The hand reaches deepest either as it is or with the fingers closed: descend no lower than both allow,
        // so that closing the fingers (which the QP does not steer) keeps the fingertips off the table.
        let mut closed = obs.q.clone();
        arm.set_fingers(model, &mut closed, &arm.gripper.closed);
        robot::forward_kinematics(model, &mut self.kinematics, &closed);
        let closed_depth = self.controller.hand_depth(&self.kinematics);
        robot::forward_kinematics(model, &mut self.kinematics, &obs.q);
        let view = WorldView {
            scene: self.setup.scene,
            objects: &obs.objects,
            boxes: &obs.object_boxes,
            held: self.held,
            hand_depth: self.controller.hand_depth(&self.kinematics).max(closed_depth),
        };
        let (target, phase) = match goal {
            Goal::Phase(phase, action) => {
                (skills::target(phase, action, &view, self.tool(), &self.options.skills), phase)
            }
            Goal::HoldStill => (skills::hold_still(&view, self.tool(), &self.options.skills), Phase::Settle),
        };
        let tick = self.controller.step(&self.kinematics, &target);
        self.sim.command(&tick.velocities);
        for _ in 0..self.substeps {
            self.sim.step();
        }
        // The knock in `obs`, the world the frame shows (the watch last observed it after the previous tick).
        let knock = self.watch.current_knock();
        let after = self.sim.observe();
        let scene = self.setup.scene;
        let name = |o: ObjectId| scene.object(o).name.clone();
        for touch in self.watch.observe(&after, name) {
            let part = contacts::part_name(touch.part, name);
            self.event(&Event::Touched { index: number, part, object: name(touch.object) });
        }
        self.stats.record(&tick);
        let frame = Frame {
            time: obs.time,
            observation: &obs,
            kinematics: &self.kinematics,
            target: &target,
            tick: &tick,
            action: number,
            phase,
            knock,
        };
        self.observer.on_tick(&frame);
        self.edited = false;
        (target, tick, after)
    }

    /// Where the arm stopped short of `target` on the last tick of a phase that timed out, and what held it: "the
    /// arm came to rest with the tool 31 mm above its target height and the hand tilted 7°, joint `j3` at its
    /// limit". What holds it is a limited joint within the skills' `stall_limit_margin` of its limit and a safety
    /// constraint within [`HELD_CLEARANCE`] of its safe distance.
    fn where_stopped(&self, tick: &Tick, target: &Target) -> String {
        let (scene, model) = (self.setup.scene, self.setup.model);
        let g = &scene.controller;
        let mut off = Vec::new();
        if tick.height_error.abs() >= g.position_tolerance {
            let side = if tick.height_error > 0.0 { "above" } else { "below" };
            off.push(format!("the tool {:.0} mm {side} its target height", tick.height_error.abs() * 1e3));
        }
        if tick.region_excess >= OUTSIDE_AREA {
            off.push(format!("{:.1} mm outside its area", tick.region_excess * 1e3));
        }
        if tick.tilt >= g.orientation_tolerance {
            off.push(format!("the hand tilted {:.0}°", tick.tilt.to_degrees()));
        }
        if tick.yaw_error >= g.orientation_tolerance {
            off.push(format!("turned {:.0}° from its closing direction", tick.yaw_error.to_degrees()));
        }
        let mut held_by = Vec::new();
        if let Some(j) = tick.nearest_limit.filter(|_| tick.joint_limit_margin < self.options.skills.stall_limit_margin)
        {
            held_by.push(format!("joint `{}` at its limit", model.joint(j).name));
        }
        if let Some(clearance) = tick.tightest.filter(|_| tick.min_clearance < HELD_CLEARANCE) {
            held_by.push(self.describe_clearance(clearance, target));
        }
        let state = if tick.status != QpStatus::Solved {
            format!("the arm was stopped by a QP that did not solve ({:?})", tick.status)
        } else if skills::at_rest(tick, scene) {
            "the arm came to rest".to_string()
        } else {
            "the arm was still moving".to_string()
        };
        let mut text = match off.as_slice() {
            [] => format!("{state} at its target"),
            [one] => format!("{state} with {one}"),
            [rest @ .., last] => format!("{state} with {} and {last}", rest.join(", ")),
        };
        if !held_by.is_empty() {
            text = format!("{text}, {}", held_by.join(" and "));
        }
        text
    }

    /// A safety constraint at its limit, in words: "`link_4` at its clearance above the table".
    fn describe_clearance(&self, clearance: Clearance, target: &Target) -> String {
        let (scene, model) = (self.setup.scene, self.setup.model);
        let link = |l: LinkId| format!("`{}`", model.link(l).name);
        match clearance {
            Clearance::Table { link: l } => format!("{} at its clearance above the table", link(l)),
            Clearance::Wall { wall, link: l } => {
                format!("{} at its distance from the {} wall", link(l), scene.walls[wall].name)
            }
            Clearance::Obstacle { obstacle, link: l } => {
                let name = target.obstacles[obstacle]
                    .object
                    .map_or_else(|| "an obstacle".to_string(), |o| scene.object(o).name.clone());
                format!("{} at its distance from {name}", link(l))
            }
        }
    }

    /// Runs `phase` of `action` until it is done, the deadline passes, or the held object is lost; with
    /// `Slip::At(_, f)`, the held cuboid is released once the tool has covered the fraction `f` of the distance to the
    /// phase's goal.
    fn run_phase(
        &mut self,
        action: &Action,
        number: ActionNumber,
        phase: Phase,
        deadline: f64,
        slip: &mut Slip,
    ) -> PhaseEnd {
        self.event(&Event::PhaseStarted { index: number, phase });
        match phase {
            Phase::CloseGripper => self.sim.set_gripper(GripperCommand::Close),
            Phase::OpenGripper => {
                // Letting go on purpose: the cuboid is no longer held, so its leaving is no loss.
                self.held = None;
                self.sim.release();
                self.sim.set_gripper(GripperCommand::Open);
            }
            _ => {}
        }
        loop {
            let before = self.tool();
            let (target, tick, obs) = self.tick(Goal::Phase(phase, action), number);
            if let Some(held) = self.held
                && obs.attached != Some(held.object)
            {
                return PhaseEnd::Lost(held.object);
            }
            if let Slip::At { index, at, covered } = slip {
                *covered += contacts::distance(before, self.tool());
                if *covered >= *at {
                    let i = *index;
                    *slip = Slip::Never;
                    self.settle_disturbance(i, None);
                    self.sim.release();
                }
            }
            if let Some((object, displacement)) = self.watch.knocked() {
                return PhaseEnd::Knocked(object, displacement);
            }
            if skills::phase_done(phase, &tick, self.setup.scene, &self.options.skills, obs.gripper_settled) {
                return PhaseEnd::Done;
            }
            if self.sim.time() > deadline {
                return PhaseEnd::TimedOut(self.where_stopped(&tick, &target));
            }
            if self.stopped() {
                return PhaseEnd::Interrupted;
            }
        }
    }

    /// Has the stop flag been set?
    pub fn stopped(&self) -> bool {
        self.options.stop.as_ref().is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }

    fn phase_needed(&mut self, phase: Phase, action: &Action) -> bool {
        let obs = self.sim.observe();
        robot::forward_kinematics(self.setup.model, &mut self.kinematics, &obs.q);
        let view = WorldView {
            scene: self.setup.scene,
            objects: &obs.objects,
            boxes: &obs.object_boxes,
            held: self.held,
            hand_depth: 0.0,
        };
        skills::phase_needed(phase, action, &view, self.tool(), &self.options.skills)
    }

    /// Lets the world come to rest, holding the arm still, for at most [`EpisodeOptions::settle_timeout`]. After an
    /// interference it holds still for at least one control period: a cuboid a person set down (or lifted) starts
    /// at rest, and only physics says whether it stays there.
    pub fn settle(&mut self, number: ActionNumber) {
        let until = self.sim.time() + self.options.settle_timeout;
        loop {
            let obs = self.sim.observe();
            let moving = self.edited
                || self.setup.scene.object_ids().any(|o| {
                    obs.attached != Some(o) && observe::settling(self.setup.scene, &obs, o, &self.options.rest)
                });
            if !moving || self.sim.time() >= until || self.stopped() {
                return;
            }
            self.tick(Goal::HoldStill, number);
        }
    }

    /// The move a `MoveAny { pick }` stands for in the world as observed now ([`interference::resolve_move_any`]).
    fn resolve_move_any(&mut self, pick: u64) -> Option<Interference> {
        let (observed, _) = self.observed_state();
        let obs = self.sim.observe();
        robot::forward_kinematics(self.setup.model, &mut self.kinematics, &obs.q);
        let (tool, clearance) = (self.tool(), self.options.hand_clearance);
        interference::resolve_move_any(self.setup.scene, &observed.node, obs.attached, tool, clearance, pick)
    }

    /// How deep `object` reaches into the hand as it lies in `obs`, and would at `to`.
    fn hand_overlap(&self, obs: &Observation, object: ObjectId, to: ObjectPose) -> interference::HandOverlap {
        let now = self.sim.hand_overlap(object, obs.objects[object.index()]);
        interference::HandOverlap { now, then: self.sim.hand_overlap(object, to) }
    }

    /// Records disturbance `i` as applied (`None`) or skipped (with why), once, as an event and in the report.
    fn settle_disturbance(&mut self, i: usize, skipped: Option<String>) {
        if std::mem::replace(&mut self.disturbances_settled[i], true) {
            return;
        }
        let d = self.options.disturbances[i];
        let event = match skipped {
            None => Event::Interfered { index: d.action, text: d.describe(self.setup.scene) },
            // Not in the words of one that happened ("salad moved to cool"): what it was to do.
            Some(reason) => Event::InterferenceSkipped { index: d.action, text: d.intent(self.setup.scene), reason },
        };
        self.event(&event);
    }

    /// Applies what a person does as the next action starts (its `Nudge`, `Move` and `MoveAny` interference, each
    /// once); returns whether the world changed.
    pub fn interfere(&mut self) -> bool {
        let scene = self.setup.scene;
        let number = ActionNumber::from_index(self.actions.len());
        let mut changed = false;
        for i in 0..self.options.disturbances.len() {
            let mut d = self.options.disturbances[i];
            if self.disturbances_settled[i] || d.action != number || d.interference.is_drop() {
                continue;
            }
            if let Interference::MoveAny { pick } = d.interference {
                match self.resolve_move_any(pick) {
                    Some(concrete) => d.interference = concrete,
                    None => {
                        let reason = "every cuboid is in the gripper or no free region fits one".to_string();
                        self.settle_disturbance(i, Some(reason));
                        continue;
                    }
                }
            }
            let skipped = match d.interference {
                Interference::Nudge { object, delta } => {
                    let obs = self.sim.observe();
                    let from = obs.objects[object.index()];
                    let p = from.position;
                    let to = ObjectPose { position: [p[0] + delta[0], p[1] + delta[1], p[2] + delta[2]], ..from };
                    let hand = Some(self.hand_overlap(&obs, object, to));
                    let boxes: Vec<(ObjectId, interference::BoxAt)> = scene
                        .object_ids()
                        .map(|o| {
                            (o, interference::box_at(obs.objects[o.index()].position, &obs.object_boxes[o.index()]))
                        })
                        .collect();
                    let blocked =
                        interference::nudge_blocker(scene, obs.attached, hand, object, Some([p[0], p[1]]), delta)
                            .and_then(|()| {
                                let here = boxes[object.index()].1;
                                interference::nudge_into_cuboid(scene, object, here, delta, &boxes)
                            });
                    match blocked {
                        Ok(()) => {
                            self.sim.nudge(object, delta);
                            self.watch.moved_by_person(object);
                            None
                        }
                        Err(reason) => Some(reason),
                    }
                }
                Interference::Move { object, region } => {
                    let (observed, _) = self.observed_state();
                    let obs = self.sim.observe();
                    let c = scene.region(region).centre;
                    let pose = ObjectPose { position: [c[0], c[1], scene.resting_height(object)], yaw: 0.0 };
                    let hand = Some(self.hand_overlap(&obs, object, pose));
                    let occupant = |r| observed.node.object_at(r);
                    match interference::move_blocker(scene, obs.attached, occupant, hand, object, region) {
                        Ok(()) => {
                            self.sim.set_object_pose(object, pose);
                            self.watch.moved_by_person(object);
                            None
                        }
                        Err(reason) => Some(reason),
                    }
                }
                Interference::Drop { .. } | Interference::MoveAny { .. } => unreachable!("resolved above"),
            };
            changed |= skipped.is_none();
            match (skipped, self.options.disturbances[i].interference) {
                // The event names the concrete move a random one became.
                (None, Interference::MoveAny { .. }) => {
                    self.disturbances_settled[i] = true;
                    self.event(&Event::Interfered { index: number, text: d.describe(scene) });
                }
                (skipped, _) => self.settle_disturbance(i, skipped),
            }
        }
        self.edited |= changed;
        changed
    }

    /// Executes `action` as the episode's next action (module docs). The interference due as it starts is
    /// applied first, unless [`Episode::interfere`] applied it already.
    pub fn execute(&mut self, action: &Action) -> ActionOutcome {
        let number = ActionNumber::from_index(self.actions.len());
        self.interfere();
        let text = action.describe(self.setup.scene);
        self.event(&Event::ActionStarted { index: number, text: text.clone() });
        let now = self.sim.observe();
        self.watch.start_action(about(self.setup.scene, action, &now), &now);
        let started = self.sim.time();
        let drop = (0..self.options.disturbances.len()).find(|&i| {
            let d = self.options.disturbances[i];
            !self.disturbances_settled[i] && d.action == number && d.interference.is_drop()
        });
        let slip = match (drop.map(|i| (i, self.options.disturbances[i].interference)), action) {
            (Some((index, Interference::Drop { fraction })), Action::Carry { to, .. }) => {
                Slip::At { index, at: fraction * self.carry_way(*to), covered: 0.0 }
            }
            _ => Slip::Never,
        };
        let outcome = self.perform(number, action, skills::phases(action), started, slip);
        if let Some(i) = drop.filter(|&i| !self.disturbances_settled[i]) {
            let reason = match action {
                Action::Carry { .. } => "the carry ended before the cuboid was to slip",
                _ => "the action carries nothing (the plan changed)",
            };
            self.settle_disturbance(i, Some(reason.to_string()));
        }
        self.actions.push(ActionReport {
            action: *action,
            text,
            completed: outcome == ActionOutcome::Finished,
            outcome: outcome_kind(&outcome),
            retried: false,
            duration_s: self.sim.time() - started,
        });
        self.finish_action(number, action, &outcome);
        outcome
    }

    /// Retries the grasp that just missed (the last action executed): open, approach the object afresh (rise,
    /// enter, descend onto it as observed now), close.
    pub fn retry_grasp(&mut self, action: &Action) -> ActionOutcome {
        let number = ActionNumber::from_index(self.actions.len() - 1);
        let Action::Grasp { object, at } = *action else { return ActionOutcome::Finished };
        self.event(&Event::GraspRetried { object: self.setup.scene.object(object).name.clone() });
        let started = self.sim.time();
        let mut outcome = self.perform(number, action, &[Phase::OpenGripper], started, Slip::Never);
        if outcome == ActionOutcome::Finished {
            let approach = Action::Move { to: at };
            outcome = self.perform(number, &approach, skills::phases(&approach), started, Slip::Never);
        }
        if outcome == ActionOutcome::Finished {
            outcome = self.perform(number, action, &[Phase::CloseGripper], started, Slip::Never);
        }
        let report = self.actions.last_mut().expect("the grasp that missed");
        report.retried = true;
        report.completed = outcome == ActionOutcome::Finished;
        report.outcome = outcome_kind(&outcome);
        report.duration_s += self.sim.time() - started;
        self.finish_action(number, action, &outcome);
        outcome
    }

    fn finish_action(&mut self, number: ActionNumber, action: &Action, outcome: &ActionOutcome) {
        let text = action.describe(self.setup.scene);
        self.end_effector = match outcome {
            ActionOutcome::Finished | ActionOutcome::GraspMissed { .. } => destination(action),
            ActionOutcome::ObjectLost { .. }
            | ActionOutcome::TimedOut { .. }
            | ActionOutcome::Interrupted
            | ActionOutcome::Knocked { .. } => Location::Transit,
        };
        if *outcome == ActionOutcome::Finished {
            let duration_s = self.actions[number.index()].duration_s;
            self.event(&Event::ActionFinished { index: number, text, duration_s });
        }
    }

    /// The length of the tool's way on a carry to `to` from where it is now (m): up to transit height, across (via
    /// the transit point when the carry passes it) and down again to the height it starts at (where a placed
    /// cuboid hangs about as it hung when grasped). A drop's fraction is of this way.
    fn carry_way(&mut self, to: Location) -> f64 {
        let tool = {
            let obs = self.sim.observe();
            robot::forward_kinematics(self.setup.model, &mut self.kinematics, &obs.q);
            self.tool()
        };
        let scene = self.setup.scene;
        let rise = (skills::transit_height(scene) - tool[2]).max(0.0);
        let goal = match to {
            Location::Region(r) => scene.region(r).centre,
            Location::Spot(o) => {
                let p = self.sim.observe().objects[o.index()].position;
                [p[0], p[1]]
            }
            Location::Transit => return rise,
        };
        let carry = Action::Carry { object: ObjectId(0), to };
        let across = if self.phase_needed(Phase::Via, &carry) {
            let t = scene.planner.transit;
            (t[0] - tool[0]).hypot(t[1] - tool[1]) + (goal[0] - t[0]).hypot(goal[1] - t[1])
        } else {
            (goal[0] - tool[0]).hypot(goal[1] - tool[1])
        };
        2.0 * rise + across
    }

    /// Runs `phases` of `action`; `started` is when the action began (its timeout counts from there).
    fn perform(
        &mut self,
        number: ActionNumber,
        action: &Action,
        phases: &[Phase],
        started: f64,
        mut slip: Slip,
    ) -> ActionOutcome {
        let scene = self.setup.scene;
        let deadline = started + self.options.action_timeout;
        for &phase in phases {
            if !self.phase_needed(phase, action) {
                continue;
            }
            match self.run_phase(action, number, phase, deadline, &mut slip) {
                PhaseEnd::Done => {}
                PhaseEnd::TimedOut(stopped) => {
                    let text = action.describe(scene);
                    self.event(&Event::TimedOut { index: number, text, phase, stopped: stopped.clone() });
                    return ActionOutcome::TimedOut { phase, stopped };
                }
                PhaseEnd::Interrupted => return ActionOutcome::Interrupted,
                PhaseEnd::Knocked(object, displacement) => return ActionOutcome::Knocked { object, displacement },
                PhaseEnd::Lost(object) => {
                    // Open, ready for a fresh grasp.
                    self.held = None;
                    self.sim.release();
                    self.sim.set_gripper(GripperCommand::Open);
                    self.event(&Event::ObjectLost { object: scene.object(object).name.clone() });
                    return ActionOutcome::ObjectLost { object };
                }
            }
            match (phase, *action) {
                (Phase::CloseGripper, Action::Grasp { object, .. }) => match self.sim.try_grasp(object) {
                    GraspOutcome::Attached { tool_above_bottom } => {
                        let lying = self.sim.observe().object_boxes[object.index()];
                        self.held = Some(Held::across_narrow_side(object, &lying, tool_above_bottom));
                        self.event(&Event::Grasped { object: scene.object(object).name.clone() });
                    }
                    GraspOutcome::NoContact { sides, offset } => {
                        let name = scene.object(object).name.clone();
                        self.event(&Event::GraspFailed { object: name, untouched: sides, offset });
                        return ActionOutcome::GraspMissed { object, untouched: sides, offset };
                    }
                },
                (Phase::OpenGripper, Action::Place { object, .. }) => {
                    self.event(&Event::Released { object: scene.object(object).name.clone() });
                    let until = self.sim.time() + self.options.settle_time;
                    while self.sim.time() < until {
                        self.tick(Goal::Phase(Phase::OpenGripper, action), number);
                    }
                }
                _ => {}
            }
        }
        ActionOutcome::Finished
    }

    /// Plans anew from the observed state; `Err` says why the task can no longer be met.
    fn replan(
        &mut self,
        cause: ReplanCause,
        old: Option<(&Plan, usize)>,
        replans_so_far: usize,
    ) -> Result<(Plan, Replan), String> {
        let setup = self.setup;
        let (observed, z) = self.observed_state();
        let (differences, old_remaining_cost) = match old {
            Some((plan, node)) => (
                observe::differences(setup.scene, &plan.nodes[node].node, &observed.node),
                plan.cost - plan.costs[node],
            ),
            None => (Vec::new(), 0.0),
        };
        let started = self.options.clock.map(|now| now());
        let start = Start { node: observed.node, dfa_state: z };
        let result = task::plan_from_with(
            &observed.abstraction,
            setup.bindings,
            setup.dfa,
            start,
            &PlanOptions::with(self.options.search),
            &mut self.heuristic,
        );
        let planning_ms = started.zip(self.options.clock).map(|(t, now)| (now() - t).as_secs_f64() * 1e3);
        let plan = result.map_err(|e| match e {
            task::Error::NoPlan { explored, .. } => {
                let facts: Vec<&str> = observed.unreachable.iter().chain(&differences).map(String::as_str).collect();
                format!(
                    "none satisfies the task (explored {explored} product nodes){}",
                    if facts.is_empty() { String::new() } else { format!(": {}", facts.join("; ")) }
                )
            }
            // The observation made a node the planner refuses: a bug, reported rather than panicking a batch.
            other => format!("{other} (a bug in observing the world)"),
        })?;
        let record = Replan {
            cause,
            time_s: self.sim.time(),
            after_action: self.actions.len(),
            differences,
            old_remaining_cost,
            new_cost: plan.cost,
            planning_ms,
            product_nodes: plan.stats.product_nodes_generated,
            plan: plan.actions.iter().map(|a| a.action.describe(setup.scene)).collect(),
            action_costs: plan.actions.iter().map(|a| plan.costs[a.to] - plan.costs[a.from]).collect(),
            number: replans_so_far + 1,
        };
        self.event(&Event::Replanned(record.clone()));
        Ok((plan, record))
    }

    /// Ends the episode: the final world to the observers, and the report.
    fn finish(mut self, failure: Option<Failure>, replans: Vec<Replan>) -> EpisodeReport {
        let scene = self.setup.scene;
        for i in 0..self.options.disturbances.len() {
            // A batch's random interference is drawn for more actions than most episodes run: only those reached count.
            if !matches!(self.options.disturbances[i].interference, Interference::MoveAny { .. }) {
                let reason = format!("the episode ended after {} actions", self.actions.len());
                self.settle_disturbance(i, Some(reason));
            }
        }
        if let Some(f) = &failure {
            self.event(&Event::Failed { kind: f.kind(), text: f.to_string() });
        }
        let obs = self.sim.observe();
        robot::forward_kinematics(self.setup.model, &mut self.kinematics, &obs.q);
        self.observer.on_finish(self.sim.time(), &obs, &self.kinematics);
        let observed = observe::observed_state(scene, &obs, self.end_effector, &self.options.rest, self.opening);
        let final_objects = scene
            .object_ids()
            .map(|o| FinalObject {
                name: scene.object(o).name.clone(),
                region: observed.node.object_location(o).region().map(|r| scene.region(r).name.clone()),
                held: obs.attached == Some(o),
                position: obs.objects[o.index()].position,
                yaw: obs.objects[o.index()].yaw,
            })
            .collect();
        let accepted = self.monitor.accepting();
        EpisodeReport {
            success: failure.is_none() && accepted,
            accepted,
            failure,
            actions: self.actions,
            replans,
            interferences: self.interferences,
            observed_trace: self.monitor.trace().to_vec(),
            dfa_states: self.monitor.states().iter().map(|z| z.0).collect(),
            final_objects,
            min_constraint_distance_m: self.stats.min_clearance,
            contacts: self.watch.report().clone(),
            qp: self.stats.qp(),
            sim_time_s: self.sim.time(),
        }
    }
}

/// Do `observed` and `expected` differ only in where cuboids lie that no proposition of the task is about (the
/// hand and the gripper as expected)? Such a deviation changes nothing the task can tell: its replan does not count
/// against the limit.
fn unbound_only(setup: &Setup, observed: &AbstractNode, expected: &AbstractNode) -> bool {
    let bound = |o: ObjectId| setup.bindings.propositions.values().any(|p| p.object == o);
    observed.end_effector == expected.end_effector
        && observed.held == expected.held
        && observed.action == expected.action
        && setup.scene.object_ids().all(|o| !bound(o) || observed.object_location(o) == expected.object_location(o))
}

/// Does the cuboid of `action`, a grasp, still lie where the grasp expects it in the world observed as `now`? (A
/// missed grasp is retried only then.)
fn still_where_planned(now: &AbstractNode, action: &Action) -> bool {
    let Action::Grasp { object, at } = *action else { return false };
    now.object_location(object) == at
}

/// Why the episode replans after an action that ended in `outcome`, with the world observed at node `now.0` and the
/// monitor in state `now.1`, where the plan expected `expected`; `None`: it goes on with the plan. (A timed-out,
/// interrupted or knocked action ends the episode before this is asked.)
fn replan_cause(outcome: &ActionOutcome, now: (&AbstractNode, StateId), expected: &PlanNode) -> Option<ReplanCause> {
    let on_plan = *now.0 == expected.node && now.1 == expected.dfa_state;
    match outcome {
        ActionOutcome::Finished if on_plan => None,
        ActionOutcome::Finished => Some(ReplanCause::Deviation),
        ActionOutcome::GraspMissed { .. } => Some(ReplanCause::GraspMissed),
        ActionOutcome::ObjectLost { .. } => Some(ReplanCause::ObjectLost),
        ActionOutcome::TimedOut { .. } | ActionOutcome::Interrupted | ActionOutcome::Knocked { .. } => {
            unreachable!("{outcome:?} ends the episode before a replan is considered")
        }
    }
}

fn outcome_kind(outcome: &ActionOutcome) -> Outcome {
    match outcome {
        ActionOutcome::Finished => Outcome::Finished,
        ActionOutcome::TimedOut { .. } => Outcome::TimedOut,
        ActionOutcome::GraspMissed { .. } => Outcome::GraspMissed,
        ActionOutcome::ObjectLost { .. } => Outcome::ObjectLost,
        ActionOutcome::Interrupted => Outcome::Interrupted,
        ActionOutcome::Knocked { .. } => Outcome::Knocked,
    }
}

/// The failure an action's outcome is, when the episode does not replan.
fn failure_of(scene: &Scene, number: ActionNumber, action: &Action, outcome: ActionOutcome) -> Option<Failure> {
    let text = action.describe(scene);
    let name = |o: ObjectId| scene.object(o).name.clone();
    let action = number;
    match outcome {
        ActionOutcome::Finished => None,
        ActionOutcome::TimedOut { phase, stopped } => Some(Failure::TimedOut { action, text, phase, stopped }),
        ActionOutcome::GraspMissed { object, untouched, offset } => {
            Some(Failure::GraspMissed { action, text, object: name(object), untouched, offset })
        }
        ActionOutcome::Knocked { object, displacement } => {
            Some(Failure::Knocked { action, text, object: name(object), displacement_m: displacement })
        }
        ActionOutcome::ObjectLost { object } => Some(Failure::ObjectLost { action, text, object: name(object) }),
        ActionOutcome::Interrupted => Some(Failure::Interrupted { action }),
    }
}

/// Executes the task in a new physics twin, starting from `plan` (made from the scene's start), replanning as
/// the options say (module docs).
pub fn run<O: Observer>(
    setup: &Setup,
    plan: &Plan,
    options: &EpisodeOptions,
    observer: &mut O,
) -> Result<EpisodeReport, Error> {
    let scene = setup.scene;
    interference::check_all(scene, plan, &options.disturbances)
        .map_err(|(i, reason)| Error::Interference { action: options.disturbances[i].action, reason })?;
    check_grasps(scene, setup.arm, plan)?;
    let mut episode = Episode::new(*setup, options, observer)?;
    episode.read(1);
    let mut plan = plan.clone();
    let mut replans = Vec::new();
    // The plan node the world should be at, and why it is not, when it is not.
    let mut pending = {
        let (observed, z) = episode.observed_state();
        // A cuboid the plan grasps that the hand cannot take from its region makes that grasp void: plan around it.
        let grasped = |o| plan.actions.iter().any(|a| matches!(a.action, Action::Grasp { object, .. } if object == o));
        let ungraspable = scene.object_ids().any(|o| grasped(o) && observed.abstraction.ungraspable_in_region(o));
        (observed.node != plan.nodes[0].node || z != plan.nodes[0].dfa_state || ungraspable)
            .then_some(ReplanCause::Deviation)
    };
    let mut expected_node = 0;
    let mut next = 0;
    // Replans that count against the limit: not those after a deviation the task cannot tell from the plan, of which
    // at most `FREE_REPLANS` are free (so that a cuboid no proposition names cannot keep an episode replanning).
    let (mut counted, mut free, mut pending_free) = (0, 0, false);
    let failure = loop {
        if episode.monitor.accepting() {
            break None;
        }
        if episode.stopped() {
            break Some(Failure::Interrupted { action: ActionNumber::from_index(episode.actions.len()) });
        }
        if episode.monitor.rejected() {
            let reason = "the observed label trace drove the task's DFA into its rejecting sink".to_string();
            break Some(Failure::TaskUnsatisfiable { reason });
        }
        if let (Some(cause), Replanning::On { limit }) = (pending.take(), options.replanning) {
            let is_free = pending_free && free < FREE_REPLANS;
            if !is_free && counted >= limit {
                break Some(Failure::ReplanLimit { limit });
            }
            counted += usize::from(!is_free);
            free += usize::from(is_free);
            match episode.replan(cause, Some((&plan, expected_node)), replans.len()) {
                Ok((new, record)) => {
                    replans.push(record);
                    plan = new;
                    next = 0;
                }
                Err(reason) => break Some(Failure::NoPlan { reason }),
            }
        }
        let Some(planned) = plan.actions.get(next).copied() else { break Some(Failure::NotAccepted) };
        let number = ActionNumber::from_index(episode.actions.len());
        // What a person does as the action starts is seen before the action runs: a plan for the old world
        // would carry on into a region that is no longer free, or grasp where nothing lies.
        if episode.interfere() {
            episode.settle(number);
            let (observed, z) = episode.observed_state();
            if observed.node != plan.nodes[planned.from].node {
                episode.read(1);
                if options.replanning != Replanning::Off {
                    pending = Some(ReplanCause::Deviation);
                    expected_node = planned.from;
                    let expected = &plan.nodes[planned.from];
                    pending_free = z == expected.dfa_state && unbound_only(setup, &observed.node, &expected.node);
                }
                continue;
            }
        }
        let mut outcome = episode.execute(&planned.action);
        if matches!(outcome, ActionOutcome::GraspMissed { .. })
            && options.replanning != Replanning::Off
            && still_where_planned(&episode.observed_state().0.node, &planned.action)
        {
            outcome = episode.retry_grasp(&planned.action);
        }
        let stop = match outcome {
            ActionOutcome::TimedOut { .. } | ActionOutcome::Interrupted | ActionOutcome::Knocked { .. } => true,
            ActionOutcome::Finished => false,
            ActionOutcome::GraspMissed { .. } | ActionOutcome::ObjectLost { .. } => {
                options.replanning == Replanning::Off
            }
        };
        if stop {
            break failure_of(scene, number, &planned.action, outcome);
        }
        episode.settle(number);
        if let Some((object, displacement)) = episode.watch.knocked() {
            break failure_of(scene, number, &planned.action, ActionOutcome::Knocked { object, displacement });
        }
        let covered = if outcome == ActionOutcome::Finished { planned.to - planned.from } else { 1 };
        episode.read(covered);
        let (observed, z) = episode.observed_state();
        let expected = &plan.nodes[planned.to];
        pending = replan_cause(&outcome, (&observed.node, z), expected);
        pending_free = pending == Some(ReplanCause::Deviation)
            && z == expected.dfa_state
            && unbound_only(setup, &observed.node, &expected.node);
        expected_node = planned.to;
        if pending.is_none() || options.replanning == Replanning::Off {
            pending = None;
            next += 1;
        }
    };
    Ok(episode.finish(failure, replans))
}

#[cfg(test)]
mod tests {
    use super::*;
    use testkit::{BOOK, MEAT, PEN, SALAD, at_rest, paper_scene, region};

    #[test]
    fn an_action_is_about_its_cuboid_or_for_a_move_the_cuboids_lying_where_it_goes() {
        let scene = paper_scene();
        let mut now = at_rest(&scene);
        let (prep, cool) = (region(&scene, "prep"), region(&scene, "cool"));
        assert_eq!(about(&scene, &Action::Grasp { object: SALAD, at: Location::Region(prep) }, &now), [SALAD]);
        assert_eq!(about(&scene, &Action::Carry { object: BOOK, to: Location::Transit }, &now), [BOOK]);
        assert_eq!(about(&scene, &Action::Place { object: PEN, region: cool }, &now), [PEN]);
        assert_eq!(about(&scene, &Action::Move { to: Location::Spot(BOOK) }, &now), [BOOK]);
        assert_eq!(about(&scene, &Action::Move { to: Location::Transit }, &now), []);
        assert_eq!(about(&scene, &Action::Move { to: Location::Region(prep) }, &now), [MEAT]);
        assert_eq!(about(&scene, &Action::Move { to: Location::Region(cool) }, &now), []);
        // Where they lie now, not where they started.
        now.objects[PEN.index()].position = now.objects[MEAT.index()].position;
        assert_eq!(about(&scene, &Action::Move { to: Location::Region(prep) }, &now), [MEAT, PEN]);
    }

    #[test]
    fn a_missed_grasp_is_retried_only_while_its_cuboid_lies_where_the_grasp_expects_it() {
        let scene = paper_scene();
        let mut now = at_rest(&scene);
        let observed =
            |now: &Observation| observe::observed_state(&scene, now, Location::Transit, &RestOptions::default(), 0.08);
        let (wait, cool) = (Location::Region(region(&scene, "wait")), Location::Region(region(&scene, "cool")));
        let grasp = |at| Action::Grasp { object: SALAD, at };
        assert!(still_where_planned(&observed(&now).node, &grasp(wait)));
        assert!(!still_where_planned(&observed(&now).node, &grasp(cool)));
        assert!(!still_where_planned(&observed(&now).node, &Action::Move { to: wait }));
        let c = scene.region(region(&scene, "cool")).centre;
        now.objects[SALAD.index()].position = [c[0], c[1], scene.resting_height(SALAD)];
        assert!(!still_where_planned(&observed(&now).node, &grasp(wait)));
        assert!(still_where_planned(&observed(&now).node, &grasp(cool)));
    }

    #[test]
    fn an_action_is_replanned_from_when_it_missed_lost_its_cuboid_or_finished_off_the_plan() {
        // Task 1's plan: nodes 1 and 2 (at wait, then grasping the salad there) in the same DFA state.
        let scene = paper_scene();
        let (_, plan) = testkit::task1(&scene);
        let (expected, elsewhere) = (&plan.nodes[1], &plan.nodes[2].node);
        assert!(expected.node != *elsewhere && expected.dfa_state == plan.nodes[2].dfa_state);
        let z = expected.dfa_state;
        let other_z = StateId(z.0 + 1);
        let missed = ActionOutcome::GraspMissed { object: SALAD, untouched: Sides::default(), offset: [0.0; 3] };
        let lost = ActionOutcome::ObjectLost { object: SALAD };
        let finished = ActionOutcome::Finished;
        for now in [(&expected.node, z), (&expected.node, other_z), (elsewhere, z), (elsewhere, other_z)] {
            assert_eq!(replan_cause(&missed, now, expected), Some(ReplanCause::GraspMissed));
            assert_eq!(replan_cause(&lost, now, expected), Some(ReplanCause::ObjectLost));
            let on_plan = now == (&expected.node, z);
            assert_eq!(replan_cause(&finished, now, expected), (!on_plan).then_some(ReplanCause::Deviation), "{now:?}");
        }
    }

    fn tick(status: QpStatus, min_clearance: f64, iterations: u32, solver_time_s: f64) -> Tick {
        Tick {
            velocities: vec![0.0; 6],
            status,
            height_error: 0.0,
            tilt: 0.0,
            yaw_error: 0.0,
            region_excess: 0.0,
            min_clearance,
            tightest: None,
            joint_limit_margin: 1.0,
            nearest_limit: None,
            rows: 0,
            iterations,
            solver_time_s,
        }
    }

    #[test]
    fn the_qp_statistics_count_every_status_and_average_over_every_tick() {
        let mut stats = Stats::new();
        let empty = stats.qp();
        assert_eq!((empty.ticks, empty.mean_iterations, empty.mean_solver_time_us), (0, 0.0, 0.0));
        assert_eq!(stats.min_clearance, f64::INFINITY);
        for t in [
            tick(QpStatus::Solved, 0.04, 8, 0.000_25),
            tick(QpStatus::Infeasible, 0.01, 20, 0.001),
            tick(QpStatus::Solved, 0.03, 9, 0.000_5),
            tick(QpStatus::Failed, 0.02, 3, 0.000_25),
        ] {
            stats.record(&t);
        }
        let qp = stats.qp();
        assert_eq!((qp.ticks, qp.solved, qp.infeasible, qp.failed), (4, 2, 1, 1));
        assert_eq!(qp.mean_iterations, 10.0);
        assert!((qp.mean_solver_time_us - 500.0).abs() < 1e-9, "{qp:?}");
        assert!((qp.max_solver_time_us - 1000.0).abs() < 1e-9, "{qp:?}");
        assert_eq!(stats.min_clearance, 0.01);
    }

    #[test]
    fn an_action_leaves_the_hand_where_it_goes_grasps_or_places() {
        let scene = paper_scene();
        let prep = region(&scene, "prep");
        assert_eq!(destination(&Action::Move { to: Location::Spot(PEN) }), Location::Spot(PEN));
        assert_eq!(destination(&Action::Carry { object: PEN, to: Location::Transit }), Location::Transit);
        assert_eq!(destination(&Action::Grasp { object: MEAT, at: Location::Region(prep) }), Location::Region(prep));
        assert_eq!(destination(&Action::Place { object: MEAT, region: prep }), Location::Region(prep));
    }

    #[test]
    fn every_outcome_but_finishing_is_the_failure_of_its_kind_numbered_from_one() {
        let scene = paper_scene();
        let action = Action::Grasp { object: MEAT, at: Location::Region(region(&scene, "prep")) };
        let untouched = Sides { positive: false, negative: true };
        let outcomes = [
            (ActionOutcome::Finished, Outcome::Finished, None),
            (
                ActionOutcome::TimedOut { phase: Phase::Descend, stopped: "the arm came to rest".into() },
                Outcome::TimedOut,
                Some("timed_out"),
            ),
            (
                ActionOutcome::GraspMissed { object: MEAT, untouched, offset: [0.0, 0.03, 0.0] },
                Outcome::GraspMissed,
                Some("grasp_missed"),
            ),
            (ActionOutcome::ObjectLost { object: MEAT }, Outcome::ObjectLost, Some("object_lost")),
            (ActionOutcome::Interrupted, Outcome::Interrupted, Some("interrupted")),
            (ActionOutcome::Knocked { object: PEN, displacement: 0.02 }, Outcome::Knocked, Some("knocked")),
        ];
        for (outcome, kind, failure) in outcomes {
            assert_eq!(outcome_kind(&outcome), kind);
            assert_eq!(
                failure_of(&scene, ActionNumber::from_index(4), &action, outcome).as_ref().map(Failure::kind),
                failure
            );
        }
        let missed = ActionOutcome::GraspMissed { object: MEAT, untouched, offset: [0.0, 0.03, 0.0] };
        assert_eq!(
            failure_of(&scene, ActionNumber::from_index(4), &action, missed),
            Some(Failure::GraspMissed {
                action: ActionNumber::from_ordinal(5).unwrap(),
                text: "grasp meat at prep".into(),
                object: "meat".into(),
                untouched,
                offset: [0.0, 0.03, 0.0]
            })
        );
        assert_eq!(
            failure_of(
                &scene,
                ActionNumber::from_index(0),
                &action,
                ActionOutcome::Knocked { object: PEN, displacement: 0.02 }
            ),
            Some(Failure::Knocked {
                action: ActionNumber::from_ordinal(1).unwrap(),
                text: "grasp meat at prep".into(),
                object: "pen".into(),
                displacement_m: 0.02
            })
        );
        assert_eq!(
            failure_of(&scene, ActionNumber::from_index(2), &action, ActionOutcome::Interrupted),
            Some(Failure::Interrupted { action: ActionNumber::from_ordinal(3).unwrap() })
        );
        let stopped = "the arm was still moving with the tool 12 mm below its target height".to_string();
        assert_eq!(
            failure_of(
                &scene,
                ActionNumber::from_index(2),
                &action,
                ActionOutcome::TimedOut { phase: Phase::Rise, stopped: stopped.clone() }
            ),
            Some(Failure::TimedOut {
                action: ActionNumber::from_ordinal(3).unwrap(),
                text: "grasp meat at prep".into(),
                phase: Phase::Rise,
                stopped,
            })
        );
        assert_eq!(
            failure_of(&scene, ActionNumber::from_index(2), &action, ActionOutcome::ObjectLost { object: MEAT }),
            Some(Failure::ObjectLost {
                action: ActionNumber::from_ordinal(3).unwrap(),
                text: "grasp meat at prep".into(),
                object: "meat".into()
            })
        );
    }
}
