//! One episode, as `ltl-twin run` does it: the checks of everything the user gave ([`prepare_run`]: outputs,
//! golden, robot, plan, interference), then the run with its recording and golden ([`PreparedRun::execute`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use super::report::RunReport;
use super::{Budgets, Error, Problem, Robot};
use crate::batch::{self, Draw};
use crate::episode::{self, ActionNumber, Disturbance, EpisodeOptions, Golden, Interference, Observer, Replanning};
use crate::ltl::Dfa;
use crate::record::{self, Recorder, RunInfo};
use crate::scene::{ObjectId, Scene};
use crate::task::{Plan, Search, SearchStats};

/// An interference of a run: in one of the CLI's text forms, or as a value.
#[derive(Clone, Debug, PartialEq)]
pub enum InterferenceInput {
    /// `OBJECT@ACTION:DX,DY,DZ` (metres), e.g. `salad@5:0.03,0,0`: slide an object as an action starts.
    Nudge(String),
    /// `OBJECT@ACTION:REGION`, e.g. `salad@4:cool`: a person sets the object down in the region.
    Move(String),
    /// `ACTION` or `ACTION@FRACTION`, e.g. `7` or `7@0.25`: the held cuboid slips from the gripper once that
    /// fraction of the carry's way is covered (halfway without one).
    Drop(String),
    /// Already a value.
    Given(Disturbance),
}

/// What a run does, besides the problem. Defaults are stated per field.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The first plan's search (replans use A*). Default A*.
    pub search: Search,
    pub budgets: Budgets,
    /// Called now and then during a long search. Default none.
    pub search_progress: Option<fn(&SearchStats)>,
    /// Where to write the recording ([`default_recording`] is the CLI's default). Default none: no recording.
    pub record: Option<PathBuf>,
    /// Checked against the plan before anything runs. Default none.
    pub interference: Vec<InterferenceInput>,
    /// Default `On { limit: 8 }`.
    pub replanning: Replanning,
    /// A cuboid no action moved that moves farther than this fails the run as `knocked` (m). Default 0.01.
    pub knock_limit: f64,
    /// Write the final placements here (the golden format) when the run succeeds. Default none.
    pub write_golden: Option<PathBuf>,
    /// Compare the final placements with this golden. Default none.
    pub expect: Option<PathBuf>,
    /// How far (m) an object may lie from its golden position. Default 0.005.
    pub tolerance: f64,
    /// Replays the episode of this seed of a batch (`batch --seed S` gives episode `i` the seed `S + i`): the
    /// variation and the people's moves drawn from the scene's `[randomize]`, as the batch draws them
    /// ([`batch::draw`]), added to `interference`. A scene without `[randomize]` is refused. Default none: the
    /// scene as written.
    pub seed: Option<u64>,
    /// Once set, the run stops at its next control tick (its recording closed whole). Default none.
    pub stop: Option<Arc<AtomicBool>>,
    /// Default `Instant::now`.
    pub clock: fn() -> Instant,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            search: Search::AStar,
            budgets: Budgets::default(),
            search_progress: None,
            record: None,
            interference: Vec::new(),
            replanning: Replanning::On { limit: 8 },
            knock_limit: 0.01,
            write_golden: None,
            expect: None,
            tolerance: 0.005,
            seed: None,
            stop: None,
            clock: Instant::now,
        }
    }
}

/// Where the CLI records a problem's run unless told otherwise: `recordings/<task>.rrd`.
pub fn default_recording(problem: &Problem) -> PathBuf {
    PathBuf::from(format!("recordings/{}.rrd", problem.output_stem()))
}

/// A run whose inputs are all checked and whose plan is made; nothing is written yet.
pub struct PreparedRun<'p> {
    problem: &'p Problem,
    pub robot: Robot,
    pub dfa: Dfa,
    /// The first plan.
    pub plan: Plan,
    /// Translation and search (s).
    pub planning_time_s: f64,
    episode: EpisodeOptions,
    golden: Option<Golden>,
    record: Option<PathBuf>,
    write_golden: Option<PathBuf>,
    tolerance: f64,
    /// `seed` and what was drawn from it.
    drawn: Option<(u64, Draw)>,
    discard_interrupted: bool,
}

/// What a run gives back.
pub struct RunOutcome {
    pub report: RunReport,
    /// `write_golden` was given, but the episode failed, so no golden was written.
    pub golden_not_written: bool,
    /// A recording or golden that could not be written (a full disk): the run's error, to give after its report.
    pub unwritten: Option<Error>,
}

/// Checks the outputs, the golden and the robot, plans (and verifies the plan), and checks the interference
/// against the plan: everything that can refuse the run, in that order. Writes nothing.
pub fn prepare_run(problem: &Problem, options: RunOptions) -> Result<PreparedRun<'_>, Error> {
    let RunOptions { record, expect, write_golden, tolerance, .. } = &options;
    if let Some(out) = record {
        record::check_writable(out)?;
    }
    let golden = match expect.as_deref() {
        Some(path) => {
            let golden = Golden::load(path)?;
            golden.check_scene(path, &problem.scene)?;
            Some(golden)
        }
        None => None,
    };
    if let Some(path) = write_golden {
        // Refused now rather than after the run, and never a directory or a special file.
        record::check_writable(path).map_err(|e| Error::GoldenOutput(Box::new(e)))?;
    }
    if !(tolerance.is_finite() && *tolerance >= 0.0) {
        return Err(bad_value("--tolerance", tolerance, "expected a distance in metres ≥ 0"));
    }
    check_outputs(problem, &options)?;
    if options.seed.is_some() && !problem.scene.randomize_given {
        return Err(Error::SeedWithoutRandomize { scene: problem.scene.path.clone() });
    }
    let robot = problem.robot()?;
    let planning = (options.clock)();
    let dfa = problem.translate(&options.budgets.translate)?;
    let plan = problem.plan(&dfa, &options.budgets.plan_options(options.search, options.search_progress))?;
    let planning_time_s = ((options.clock)() - planning).as_secs_f64();
    problem.verify(&plan)?;
    episode::check_grasps(&problem.scene, &robot.arm, &plan)?;
    let mut episode = EpisodeOptions::for_scene(&problem.scene);
    episode.disturbances = parse_all(&options.interference, &problem.scene, &plan)?;
    episode.replanning = options.replanning;
    episode.knock_limit = knock_limit(options.knock_limit)?;
    episode.clock = Some(options.clock);
    episode.stop = options.stop.clone();
    // As `batch` sets up the episode of this seed: the draw needs the plan (its length bounds the people's moves).
    let drawn = options.seed.map(|seed| (seed, batch::draw(&problem.scene, &plan, &problem.scene.randomize, seed)));
    if let Some((_, draw)) = &drawn {
        episode = batch::episode_options(&problem.scene, &episode, draw);
    }
    Ok(PreparedRun {
        problem,
        robot,
        dfa,
        plan,
        planning_time_s,
        episode,
        golden,
        record: options.record,
        write_golden: options.write_golden,
        tolerance: options.tolerance,
        drawn,
        discard_interrupted: false,
    })
}

/// Refuses outputs that would replace an input, or each other.
fn check_outputs(problem: &Problem, options: &RunOptions) -> Result<(), Error> {
    let outputs = [("--out", options.record.as_deref()), ("--write-golden", options.write_golden.as_deref())];
    let mut inputs: Vec<(&str, Option<&Path>)> = problem.inputs().iter().map(|&(what, p)| (what, Some(p))).collect();
    inputs.push(("the --expect golden", options.expect.as_deref()));
    refuse_overwriting_inputs(&outputs, &inputs)?;
    let golden_target = options.write_golden.as_deref().and_then(canonical_target);
    if golden_target.is_some() && golden_target == options.record.as_deref().and_then(canonical_target) {
        return Err(Error::GoldenOverRecording);
    }
    Ok(())
}

impl PreparedRun<'_> {
    /// Makes an interrupted run (stopped by its `stop` flag) write no recording: its partial file is removed, and a
    /// file already at the recording's path stays as it was. For a front end that raises on an interrupt instead
    /// of reporting the interrupted run (the Python package); by default an interrupted run's recording is closed
    /// whole and kept, as the CLI keeps it.
    pub fn discard_interrupted_recording(mut self) -> Self {
        self.discard_interrupted = true;
        self
    }

    /// Runs the episode (watched by `observer`, and by the recorder when there is one), then writes the
    /// recording and the golden, and compares with the expected golden.
    pub fn execute<O: Observer>(self, observer: &mut O) -> Result<RunOutcome, Error> {
        let problem = self.problem;
        let (scene, Robot { model, arm }) = (&problem.scene, &self.robot);
        let recorder = match &self.record {
            Some(out) => {
                let info = run_info(problem, &self.dfa, self.drawn.as_ref().map(|(seed, _)| *seed));
                let mut recorder = Recorder::create(out, scene, model, arm, &info, Default::default())?;
                recorder.set_plan(scene, &self.plan);
                Some(recorder)
            }
            None => None,
        };
        let mut observers = Both { recorder, other: observer };
        let clock = self.episode.clock.unwrap_or(Instant::now);
        let started = clock();
        let setup = episode::Setup { scene, model, arm, bindings: &problem.bindings, dfa: &self.dfa };
        let report = episode::run(&setup, &self.plan, &self.episode, &mut observers)?;
        let wall_time_s = (clock() - started).as_secs_f64();
        // A recording or golden that cannot be written is the run's error, given after its report.
        let mut unwritten: Option<Error> = None;
        let interrupted = matches!(report.failure, Some(episode::Failure::Interrupted { .. }));
        // A recorder dropped unfinished removes its partial file.
        let recorder = observers.recorder.take().filter(|_| !(interrupted && self.discard_interrupted));
        let recording = match recorder.map(Recorder::finish) {
            Some(Ok(path)) => Some(path),
            Some(Err(e)) => {
                unwritten = Some(e.into());
                None
            }
            None => None,
        };
        let golden_not_written = self.write_golden.is_some() && !report.success;
        if let Some(path) = self.write_golden.as_deref().filter(|_| report.success)
            && let Err(e) = Golden::of(&report).save(path)
        {
            unwritten.get_or_insert(e.into());
        }
        let golden = self.golden.as_ref().map(|g| g.compare(&report, self.tolerance));
        let recording_bytes = recording.as_ref().and_then(|p| std::fs::metadata(p).ok()).map(|m| m.len());
        let report = RunReport {
            task: problem.task.name.clone(),
            episode: report,
            plan_length: self.plan.actions.len(),
            planning_time_s: self.planning_time_s,
            wall_time_s,
            recording,
            recording_bytes,
            golden,
            seed: self.drawn.as_ref().map(|(seed, _)| *seed),
            randomization: self.drawn.map(|(_, draw)| draw),
        };
        Ok(RunOutcome { report, golden_not_written, unwritten })
    }
}

/// Two observers side by side: the recorder (when there is one) and the caller's.
struct Both<'o, O> {
    recorder: Option<Recorder>,
    other: &'o mut O,
}

impl<O: Observer> Observer for Both<'_, O> {
    fn on_tick(&mut self, frame: &episode::Frame) {
        if let Some(r) = &mut self.recorder {
            r.on_tick(frame);
        }
        self.other.on_tick(frame);
    }

    fn on_event(&mut self, time: f64, event: &episode::Event) {
        if let Some(r) = &mut self.recorder {
            r.on_event(time, event);
        }
        self.other.on_event(time, event);
    }

    fn on_finish(
        &mut self,
        time: f64,
        observation: &crate::sim::Observation,
        kinematics: &crate::robot::KinematicsData,
    ) {
        if let Some(r) = &mut self.recorder {
            r.on_finish(time, observation, kinematics);
        }
        self.other.on_finish(time, observation, kinematics);
    }
}

/// What the recording says about the run (`seed`: a batch's episode).
pub(super) fn run_info(problem: &Problem, dfa: &Dfa, seed: Option<u64>) -> RunInfo {
    let (task, scene) = (&problem.task, &problem.scene);
    let stats = dfa.stats();
    RunInfo {
        task: task.name.clone(),
        task_file: task.path.clone(),
        scene: scene.name.clone(),
        scene_file: scene.path.clone(),
        sentence: task.sentence.clone(),
        formula: task.formula_text.clone(),
        dfa_states: stats.states,
        dfa_edges: stats.edges,
        seed,
    }
}

/// `--knock-limit`, checked: a distance in metres above 0.
pub(super) fn knock_limit(metres: f64) -> Result<f64, Error> {
    if !(metres.is_finite() && metres > 0.0) {
        return Err(bad_value("--knock-limit", &metres, "expected a distance in metres above 0"));
    }
    Ok(metres)
}

pub(super) fn bad_value(option: &'static str, value: &dyn std::fmt::Display, reason: &str) -> Error {
    Error::BadValue { option, value: value.to_string(), reason: reason.to_string() }
}

const NUDGE: &str = "OBJECT@ACTION:DX,DY,DZ, e.g. salad@5:0.03,0,0";
const MOVE: &str = "OBJECT@ACTION:REGION, e.g. salad@4:cool";

impl InterferenceInput {
    /// The CLI's flag for this form, and the text as given.
    fn label(&self, scene: &Scene) -> (&'static str, String) {
        match self {
            InterferenceInput::Nudge(text) => ("--nudge", text.clone()),
            InterferenceInput::Move(text) => ("--move", text.clone()),
            InterferenceInput::Drop(text) => ("--drop", text.clone()),
            InterferenceInput::Given(d) => ("interference", d.describe(scene)),
        }
    }

    /// The interference as a value, its form and names checked against the scene (not yet against a plan).
    pub fn parse(&self, scene: &Scene) -> Result<Disturbance, Error> {
        let (option, text) = self.label(scene);
        let bad = |reason: String| Error::BadText { option, text: text.clone(), reason };
        let usage = |usage: &str| bad(format!("expected {usage}"));
        match self {
            InterferenceInput::Nudge(_) => {
                let (object, rest) = text.rsplit_once('@').ok_or_else(|| usage(NUDGE))?;
                let (action, delta) = rest.split_once(':').ok_or_else(|| usage(NUDGE))?;
                let object = parse_object(scene, object).map_err(bad)?;
                let action = parse_action(action, NUDGE).map_err(bad)?;
                let values: Vec<f64> = (delta.split(',').map(|v| v.trim().parse::<f64>()))
                    .collect::<Result<_, _>>()
                    .map_err(|_| usage(NUDGE))?;
                let [dx, dy, dz] = values[..] else { return Err(usage(NUDGE)) };
                Ok(Disturbance { action, interference: Interference::Nudge { object, delta: [dx, dy, dz] } })
            }
            InterferenceInput::Move(_) => {
                let (object, rest) = text.rsplit_once('@').ok_or_else(|| usage(MOVE))?;
                let (action, region) = rest.split_once(':').ok_or_else(|| usage(MOVE))?;
                let object = parse_object(scene, object).map_err(bad)?;
                let action = parse_action(action, MOVE).map_err(bad)?;
                let region = scene.find_region(region).ok_or_else(|| {
                    let known: Vec<&str> = scene.regions().iter().map(|r| r.name.as_str()).collect();
                    bad(format!("the scene has no region `{region}` (regions: {})", known.join(", ")))
                })?;
                Ok(Disturbance { action, interference: Interference::Move { object, region } })
            }
            InterferenceInput::Drop(_) => {
                let (action, fraction) = super::inputs::parse_drop(&text).map_err(bad)?;
                let action = parse_action(action, super::inputs::DROP).map_err(bad)?;
                Ok(Disturbance { action, interference: Interference::Drop { fraction } })
            }
            InterferenceInput::Given(d) => Ok(*d),
        }
    }
}

/// `ACTION`, as the user counts (from 1).
pub(super) fn parse_action(action: &str, usage: &str) -> Result<ActionNumber, String> {
    match action.trim().parse::<usize>().ok().and_then(ActionNumber::from_ordinal) {
        Some(n) => Ok(n),
        None => Err(format!("`{action}` is not an action number (they count from 1); expected {usage}")),
    }
}

fn parse_object(scene: &Scene, name: &str) -> Result<ObjectId, String> {
    scene.find_object(name).ok_or_else(|| {
        let known: Vec<&str> = scene.objects().iter().map(|o| o.name.as_str()).collect();
        format!("the scene has no object `{name}` (objects: {})", known.join(", "))
    })
}

/// Every interference parsed, then checked in itself, then against the plan (in that order over all of them).
fn parse_all(inputs: &[InterferenceInput], scene: &Scene, plan: &Plan) -> Result<Vec<Disturbance>, Error> {
    let disturbances = inputs.iter().map(|i| i.parse(scene)).collect::<Result<Vec<_>, _>>()?;
    let refuse = |i: usize, reason: String| {
        let (option, text) = inputs[i].label(scene);
        Error::BadText { option, text, reason }
    };
    for (i, d) in disturbances.iter().enumerate() {
        d.check_values(scene).map_err(|reason| refuse(i, reason))?;
    }
    // What is left is about the plan's actions.
    episode::check_all(scene, plan, &disturbances)
        .map_err(|(i, reason)| refuse(i, format!("{reason} (`ltl-twin plan` lists the plan's actions)")))?;
    Ok(disturbances)
}

/// The file `path` names, however spelled (`./a/x`, `a/../a/x`, a symlinked folder), once its folder exists: the
/// canonical folder and the file name. `None` if the folder does not exist.
fn canonical_target(path: &Path) -> Option<PathBuf> {
    if let Ok(canonical) = std::fs::canonicalize(path) {
        return Some(canonical);
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    Some(std::fs::canonicalize(parent).ok()?.join(path.file_name()?))
}

/// Refuses an output path that names one of the run's input files (which it would replace). Paths that do not
/// exist yet name no input; the built-in files are not on disk.
pub(super) fn refuse_overwriting_inputs(
    outputs: &[(&'static str, Option<&Path>)],
    inputs: &[(&'static str, Option<&Path>)],
) -> Result<(), Error> {
    let inputs: Vec<(&str, &Path, PathBuf)> =
        inputs.iter().filter_map(|&(what, path)| Some((what, path?, std::fs::canonicalize(path?).ok()?))).collect();
    for &(option, output) in outputs {
        let Some(target) = output.and_then(canonical_target) else { continue };
        if let Some(&(what, input, _)) = inputs.iter().find(|(_, _, canonical)| *canonical == target) {
            let output = output.map(Path::to_path_buf).unwrap_or_default();
            return Err(Error::OverwritesInput { option, output, what, input: input.to_owned() });
        }
    }
    Ok(())
}
