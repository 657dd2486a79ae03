//! An episode: the loop that executes a plan in the physics twin (Pereira & Adorno §V).
//!
//! ```text
//! for each plan action, for each of its skill phases, every control period T:
//!     observe the world → forward kinematics → target from the *observed* object poses → QP → joint velocities
//!     → T / physics_step physics steps → observers
//! ```
//!
//! Grasp phases close the gripper and then attach the cuboid if it lies between the fingers; place phases release
//! it and open. After each action a **runtime monitor** labels the observed geometry (an object is at a region
//! when it rests, not attached, with its centre inside the footprint) and steps the task's DFA once per plan node
//! the action covered. The episode succeeds only if every action finished before its timeout and the monitor
//! accepts at the end. Outcomes are values in the [`EpisodeReport`]; errors are reserved for bad input.

use crate::control::skills::{self, Held, Phase, SkillOptions, WorldView};
use crate::control::{Controller, QpStatus, Target, Tick};
use crate::ltl::{Dfa, Letter, StateId};
use crate::robot::{self, Arm, KinematicsData, RobotModel};
use crate::scene::{ObjectId, Scene, TaskBindings};
use crate::sim::{GraspOutcome, GripperCommand, Observation, SimOptions, SimWorld};
use crate::task::{Action, Plan};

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
}

/// An object moved by hand at the start of an action (to show and test that execution follows observations).
#[derive(Clone, Copy, Debug)]
pub struct Disturbance {
    /// Index into the plan's actions.
    pub before_action: usize,
    pub object: ObjectId,
    /// Displacement (m).
    pub delta: [f64; 3],
}

/// Options of [`run`].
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
    /// Default none.
    pub disturbances: Vec<Disturbance>,
}

impl EpisodeOptions {
    pub fn for_scene(scene: &Scene) -> EpisodeOptions {
        EpisodeOptions {
            control_period: scene.simulation.control_period,
            sim: SimOptions::for_scene(scene),
            skills: SkillOptions::default(),
            action_timeout: 40.0,
            settle_time: 0.3,
            disturbances: Vec::new(),
        }
    }
}

/// Something that happened, for logs and recordings.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    ActionStarted { index: usize, text: String },
    ActionFinished { index: usize, text: String, duration_s: f64 },
    PhaseStarted { index: usize, phase: Phase },
    Grasped { object: String },
    GraspFailed { object: String, offset: [f64; 3] },
    Released { object: String },
    Disturbed { object: String, delta: [f64; 3] },
    Monitor { dfa_state: u32, accepting: bool, labels: Vec<String> },
    TimedOut { index: usize, text: String, phase: Phase },
}

/// One control tick, as observers see it.
pub struct Frame<'a> {
    pub time: f64,
    pub observation: &'a Observation,
    pub kinematics: &'a KinematicsData,
    pub target: &'a Target,
    pub tick: &'a Tick,
    pub action: usize,
    pub phase: Phase,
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

#[derive(Clone, Debug, serde::Serialize)]
pub struct ActionReport {
    pub text: String,
    pub completed: bool,
    pub duration_s: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct FinalObject {
    pub name: String,
    /// The region it rests in, if any.
    pub region: Option<String>,
    pub position: [f64; 3],
    pub yaw: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct QpStats {
    pub ticks: usize,
    pub solved: usize,
    pub infeasible: usize,
    pub failed: usize,
    pub mean_iterations: f64,
    /// Clarabel's own timing (setup and solve).
    pub mean_solver_time_us: f64,
    pub max_solver_time_us: f64,
}

/// What an episode did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EpisodeReport {
    /// Every action completed and the monitor accepts.
    pub success: bool,
    /// The runtime monitor's DFA accepts the observed label trace.
    pub accepted: bool,
    /// Why it failed, when it did.
    pub failure: Option<String>,
    pub actions: Vec<ActionReport>,
    /// The labels observed after each plan node, as the monitor read them.
    pub observed_trace: Vec<Vec<String>>,
    pub dfa_states: Vec<u32>,
    pub final_objects: Vec<FinalObject>,
    /// Smallest safety clearance over the run (m).
    pub min_constraint_distance_m: f64,
    pub qp: QpStats,
    pub sim_time_s: f64,
}

/// The region each object rests in (centre inside the footprint, not attached, slow, on the table).
fn resting_regions(scene: &Scene, obs: &Observation) -> Vec<Option<crate::scene::RegionId>> {
    scene
        .object_ids()
        .map(|o| {
            let pose = obs.objects[o.index()];
            let resting_height = scene.table.top_height + scene.object(o).size[2] / 2.0;
            let resting = obs.attached != Some(o)
                && obs.object_speeds[o.index()] < 0.05
                && (pose.position[2] - resting_height).abs() < 0.01;
            resting.then(|| scene.region_at([pose.position[0], pose.position[1]])).flatten()
        })
        .collect()
}

/// `L(observed world)` over the DFA's propositions, and their names.
fn observed_letter(scene: &Scene, bindings: &TaskBindings, dfa: &Dfa, obs: &Observation) -> (Letter, Vec<String>) {
    let regions = resting_regions(scene, obs);
    let mut bits = 0;
    let mut names = Vec::new();
    for (i, name) in dfa.propositions().iter().enumerate() {
        let Some(p) = bindings.get(name) else { continue };
        if regions[p.object.index()].is_some_and(|r| scene.region(r).label == p.label) {
            bits |= 1 << i;
            names.push(name.clone());
        }
    }
    (Letter(bits), names)
}

struct Loop<'a, O: Observer> {
    scene: &'a Scene,
    model: &'a RobotModel,
    arm: &'a Arm,
    options: &'a EpisodeOptions,
    sim: SimWorld,
    controller: Controller<'a>,
    kinematics: KinematicsData,
    observer: &'a mut O,
    held: Option<Held>,
    substeps: usize,
    min_clearance: f64,
    qp: QpStats,
    iterations: u64,
    solver_time: f64,
}

enum PhaseEnd {
    Done,
    TimedOut,
}

impl<'a, O: Observer> Loop<'a, O> {
    fn tool(&self) -> [f64; 3] {
        self.kinematics.world_from_link(self.arm.tool).translation.vector.into()
    }

    /// One control period under `phase` of `action`; returns the tick and the observation it acted on.
    fn tick(&mut self, action: &Action, index: usize, phase: Phase) -> (Tick, Observation) {
        let obs = self.sim.observe();
        // The hand reaches deepest either as it is or with the fingers closed: descend no lower than both allow,
        // so that closing the fingers (which the QP does not steer) keeps the fingertips off the table.
        let mut closed = obs.q.clone();
        for (i, j) in self.arm.gripper_joints.iter().enumerate() {
            closed[self.model.joint(*j).coordinate.expect("gripper joints move")] =
                self.options.sim.finger_closed[i % 2];
        }
        robot::forward_kinematics(self.model, &mut self.kinematics, &closed);
        let closed_depth = self.controller.hand_depth(&self.kinematics);
        robot::forward_kinematics(self.model, &mut self.kinematics, &obs.q);
        let view = WorldView {
            scene: self.scene,
            objects: &obs.objects,
            held: self.held,
            hand_depth: self.controller.hand_depth(&self.kinematics).max(closed_depth),
        };
        let target = skills::target(phase, action, &view, self.tool(), &self.options.skills);
        let tick = self.controller.step(&self.kinematics, &target);
        self.sim.command(&tick.velocities);
        for _ in 0..self.substeps {
            self.sim.step();
        }
        self.min_clearance = self.min_clearance.min(tick.min_clearance);
        self.qp.ticks += 1;
        match tick.status {
            QpStatus::Solved => self.qp.solved += 1,
            QpStatus::Infeasible => self.qp.infeasible += 1,
            QpStatus::Failed => self.qp.failed += 1,
        }
        self.iterations += tick.iterations as u64;
        self.solver_time += tick.solver_time_s;
        self.qp.max_solver_time_us = self.qp.max_solver_time_us.max(tick.solver_time_s * 1e6);
        let frame = Frame {
            time: self.sim.time(),
            observation: &obs,
            kinematics: &self.kinematics,
            target: &target,
            tick: &tick,
            action: index,
            phase,
        };
        self.observer.on_tick(&frame);
        (tick, obs)
    }

    fn run_phase(&mut self, action: &Action, index: usize, phase: Phase, deadline: f64) -> PhaseEnd {
        self.observer.on_event(self.sim.time(), &Event::PhaseStarted { index, phase });
        match phase {
            Phase::CloseGripper => self.sim.set_gripper(GripperCommand::Close),
            Phase::OpenGripper => {
                self.sim.release();
                self.sim.set_gripper(GripperCommand::Open);
            }
            _ => {}
        }
        loop {
            let (tick, _) = self.tick(action, index, phase);
            let gripper_done = self.sim.observe().gripper_settled;
            if skills::phase_done(phase, &tick, self.scene, &self.options.skills, gripper_done) {
                return PhaseEnd::Done;
            }
            if self.sim.time() > deadline {
                return PhaseEnd::TimedOut;
            }
        }
    }
}

/// Executes `plan` in a new physics twin of `scene` (module docs).
#[allow(clippy::too_many_arguments)]
pub fn run<O: Observer>(
    scene: &Scene,
    model: &RobotModel,
    arm: &Arm,
    bindings: &TaskBindings,
    dfa: &Dfa,
    plan: &Plan,
    options: &EpisodeOptions,
    observer: &mut O,
) -> Result<EpisodeReport, Error> {
    let ratio = options.control_period / options.sim.physics_step;
    let substeps = ratio.round() as usize;
    if substeps == 0 || (ratio - substeps as f64).abs() > 1e-6 {
        return Err(Error::Timing { control: options.control_period, physics: options.sim.physics_step });
    }
    if let Some(p) = dfa.propositions().iter().find(|p| bindings.get(p).is_none()) {
        return Err(Error::Unbound(p.clone()));
    }
    let sim = SimWorld::new(scene, model, arm, options.sim)?;
    let mut kinematics = KinematicsData::new(model);
    kinematics.world_from_root = robot::mount_pose(scene.robot.base, scene.robot.yaw);
    let mut l = Loop {
        scene,
        model,
        arm,
        options,
        sim,
        controller: Controller::new(model, arm, scene)?,
        kinematics,
        observer,
        held: None,
        substeps,
        min_clearance: f64::INFINITY,
        qp: QpStats::default(),
        iterations: 0,
        solver_time: 0.0,
    };

    let monitor = |l: &mut Loop<O>, z: StateId, steps: usize, trace: &mut Vec<Vec<String>>, states: &mut Vec<u32>| {
        let obs = l.sim.observe();
        let (letter, names) = observed_letter(scene, bindings, dfa, &obs);
        let mut z = z;
        for _ in 0..steps {
            z = dfa.step(z, letter);
            trace.push(names.clone());
            states.push(z.0);
        }
        let event = Event::Monitor { dfa_state: z.0, accepting: dfa.is_accepting(z), labels: names };
        l.observer.on_event(l.sim.time(), &event);
        z
    };
    let mut trace = Vec::new();
    let mut states = Vec::new();
    let mut z = monitor(&mut l, dfa.start(), 1, &mut trace, &mut states);
    let mut actions = Vec::new();
    let mut failure = None;
    'actions: for (index, planned) in plan.actions.iter().enumerate() {
        let text = planned.action.describe(scene);
        for d in options.disturbances.iter().filter(|d| d.before_action == index) {
            l.sim.nudge(d.object, d.delta);
            let event = Event::Disturbed { object: scene.object(d.object).name.clone(), delta: d.delta };
            l.observer.on_event(l.sim.time(), &event);
        }
        l.observer.on_event(l.sim.time(), &Event::ActionStarted { index, text: text.clone() });
        let started = l.sim.time();
        let deadline = started + options.action_timeout;
        for &phase in skills::phases(&planned.action) {
            if let PhaseEnd::TimedOut = l.run_phase(&planned.action, index, phase, deadline) {
                l.observer.on_event(l.sim.time(), &Event::TimedOut { index, text: text.clone(), phase });
                failure = Some(format!("action {} ({text}) timed out in its {phase:?} phase", index + 1));
                actions.push(ActionReport { text, completed: false, duration_s: l.sim.time() - started });
                break 'actions;
            }
            match (phase, planned.action) {
                (Phase::CloseGripper, Action::Grasp { object, .. }) => match l.sim.try_grasp(object) {
                    GraspOutcome::Attached { tool_above_bottom } => {
                        l.held = Some(Held { object, tool_above_bottom });
                        let event = Event::Grasped { object: scene.object(object).name.clone() };
                        l.observer.on_event(l.sim.time(), &event);
                    }
                    GraspOutcome::NotBetweenFingers { offset } => {
                        let name = scene.object(object).name.clone();
                        l.observer.on_event(l.sim.time(), &Event::GraspFailed { object: name.clone(), offset });
                        failure = Some(format!(
                            "action {} ({text}): the grasp failed, {name} is not between the fingers (offset {:.3}, {:.3}, {:.3} m in the tool frame)",
                            index + 1,
                            offset[0],
                            offset[1],
                            offset[2]
                        ));
                        actions.push(ActionReport { text, completed: false, duration_s: l.sim.time() - started });
                        break 'actions;
                    }
                },
                (Phase::OpenGripper, Action::Place { object, .. }) => {
                    l.held = None;
                    l.observer.on_event(l.sim.time(), &Event::Released { object: scene.object(object).name.clone() });
                    let until = l.sim.time() + options.settle_time;
                    while l.sim.time() < until {
                        l.tick(&planned.action, index, Phase::OpenGripper);
                    }
                }
                _ => {}
            }
        }
        let duration_s = l.sim.time() - started;
        l.observer.on_event(l.sim.time(), &Event::ActionFinished { index, text: text.clone(), duration_s });
        actions.push(ActionReport { text, completed: true, duration_s });
        z = monitor(&mut l, z, planned.to - planned.from, &mut trace, &mut states);
    }

    let obs = l.sim.observe();
    robot::forward_kinematics(model, &mut l.kinematics, &obs.q);
    l.observer.on_finish(l.sim.time(), &obs, &l.kinematics);
    let regions = resting_regions(scene, &obs);
    let final_objects = scene
        .object_ids()
        .map(|o| FinalObject {
            name: scene.object(o).name.clone(),
            region: regions[o.index()].map(|r| scene.region(r).name.clone()),
            position: obs.objects[o.index()].position,
            yaw: obs.objects[o.index()].yaw,
        })
        .collect();
    let accepted = dfa.is_accepting(z);
    if failure.is_none() && !accepted {
        failure = Some("every action finished but the monitor does not accept the observed label trace".into());
    }
    let mut qp = l.qp.clone();
    if qp.ticks > 0 {
        qp.mean_iterations = l.iterations as f64 / qp.ticks as f64;
        qp.mean_solver_time_us = l.solver_time * 1e6 / qp.ticks as f64;
    }
    Ok(EpisodeReport {
        success: failure.is_none(),
        accepted,
        failure,
        actions,
        observed_trace: trace,
        dfa_states: states,
        final_objects,
        min_constraint_distance_m: l.min_clearance,
        qp,
        sim_time_s: l.sim.time(),
    })
}
