//! A Monte Carlo batch, as `ltl-twin batch` runs it: the checks ([`prepare_batch`]), the episodes in parallel, the
//! output folder, and each failed episode run again with the recorder ([`PreparedBatch::execute`]: episodes are
//! deterministic, so only failures cost a recording); and the merge of shards ([`merge`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::run::{bad_value, knock_limit, refuse_overwriting_inputs, run_info};
use super::{Budgets, Error, Problem, Robot};
use crate::batch::{self, BatchConfig, EpisodeLine, Merged, Shard, Summary};
use crate::episode::{self, EpisodeOptions, Replanning};
use crate::ltl::Dfa;
use crate::record::Recorder;
use crate::scene::RandomizeParams;
use crate::task::{Plan, Search, SearchStats};

/// Overrides of the scene's `[randomize]`, each as the scene file would give it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RandomizeOverrides {
    pub start_offset: Option<f64>,
    pub start_yaw: Option<f64>,
    pub mass_scale: Option<[f64; 2]>,
    pub friction_scale: Option<[f64; 2]>,
    pub interference_rate: Option<f64>,
}

impl RandomizeOverrides {
    /// The scene's parameters with these overrides, checked.
    fn apply(&self, scene: &RandomizeParams) -> Result<RandomizeParams, Error> {
        let mut randomize = scene.clone();
        // `-0` is 0: adding +0 turns -0.0 into 0.0 (and leaves every other number as it is), so that the shards of
        // a batch given `0` and `-0` merge.
        if let Some(v) = self.start_offset {
            randomize.start_offset = v + 0.0;
        }
        if let Some(v) = self.start_yaw {
            randomize.start_yaw = v + 0.0;
        }
        if let Some(v) = self.mass_scale {
            randomize.mass_scale = v;
        }
        if let Some(v) = self.friction_scale {
            randomize.friction_scale = v;
        }
        if let Some(v) = self.interference_rate {
            randomize.interference_rate = v + 0.0;
        }
        randomize.check().map_err(|(key, reason)| Error::BadRandomize { key, reason })?;
        Ok(randomize)
    }
}

/// What a batch does, besides the problem. Defaults are stated per field.
#[derive(Clone, Debug)]
pub struct BatchOptions {
    /// Episodes in the whole batch (all shards together). Default 1.
    pub episodes: usize,
    /// Episode i has seed `seed + i`. Default 0.
    pub seed: u64,
    /// Worker threads. Default none: one per core.
    pub threads: Option<usize>,
    /// Default the whole batch.
    pub shard: Shard,
    /// The output folder (`episodes.jsonl`, `summary.json`, `failed/episode-<i>.rrd`); [`default_batch_folder`]
    /// is the CLI's default. Default none: nothing is written.
    pub out: Option<PathBuf>,
    /// The first plan's search (replans use A*). Default A*.
    pub search: Search,
    pub budgets: Budgets,
    pub search_progress: Option<fn(&SearchStats)>,
    /// Default `On { limit: 8 }`.
    pub replanning: Replanning,
    /// Default 0.01 m.
    pub knock_limit: f64,
    pub randomize: RandomizeOverrides,
    /// Once set, no further episode starts and running ones stop at their next tick; nothing is written. Default
    /// none.
    pub stop: Option<Arc<AtomicBool>>,
    /// Default `Instant::now`.
    pub clock: fn() -> Instant,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            episodes: 1,
            seed: 0,
            threads: None,
            shard: Shard::ALL,
            out: None,
            search: Search::AStar,
            budgets: Budgets::default(),
            search_progress: None,
            replanning: Replanning::On { limit: 8 },
            knock_limit: 0.01,
            randomize: RandomizeOverrides::default(),
            stop: None,
            clock: Instant::now,
        }
    }
}

/// Where the CLI writes a problem's batch unless told otherwise: `runs/<task>`.
pub fn default_batch_folder(problem: &Problem) -> PathBuf {
    PathBuf::from(format!("runs/{}", problem.output_stem()))
}

/// `K/M` → shard K of M (0-based).
pub fn parse_shard(text: &str) -> Result<Shard, Error> {
    let bad = || Error::BadText {
        option: "--shard",
        text: text.to_owned(),
        reason: "expected K/M with 0 ≤ K < M, e.g. 0/4".to_string(),
    };
    let (k, m) = text.split_once('/').ok_or_else(bad)?;
    let (k, m) = (k.trim().parse().map_err(|_| bad())?, m.trim().parse().map_err(|_| bad())?);
    Shard::new(k, m).map_err(|_| bad())
}

/// `LOW,HIGH` → `[low, high]`; `option` names it in errors.
pub fn parse_range(option: &'static str, text: &str) -> Result<[f64; 2], Error> {
    let bad = |reason: &str| Error::BadText { option, text: text.to_owned(), reason: reason.to_string() };
    let values: Vec<f64> = (text.split(',').map(|v| v.trim().parse::<f64>()))
        .collect::<Result<_, _>>()
        .map_err(|_| bad("expected LOW,HIGH, e.g. 0.8,1.2"))?;
    match values[..] {
        [low, high] => Ok([low, high]),
        _ => Err(bad("expected two numbers LOW,HIGH, e.g. 0.8,1.2")),
    }
}

/// Refuses a worker count of 0 or more than [`batch::MAX_THREADS`].
pub fn check_threads(threads: Option<usize>) -> Result<(), Error> {
    match threads.filter(|t| !(1..=batch::MAX_THREADS).contains(t)) {
        Some(t) => Err(bad_value("--threads", &t, &format!("expected 1 to {} worker threads", batch::MAX_THREADS))),
        None => Ok(()),
    }
}

/// A batch whose inputs are checked, whose output folder is locked and whose plan is made.
pub struct PreparedBatch<'p> {
    problem: &'p Problem,
    robot: Robot,
    dfa: Dfa,
    plan: Plan,
    base: EpisodeOptions,
    pub config: BatchConfig,
    out: Option<(PathBuf, batch::OutputLock)>,
    threads: usize,
}

/// How a batch ended.
#[derive(Debug)]
pub enum BatchOutcome {
    /// Stopped: the episodes that ran or were cut short; nothing was written.
    Interrupted {
        ran: usize,
    },
    Finished(Box<BatchResult>),
}

/// A finished batch.
#[derive(Debug)]
pub struct BatchResult {
    pub summary: Summary,
    /// In episode order.
    pub lines: Vec<EpisodeLine>,
    /// The recordings of failed episodes written into the output folder.
    pub recordings: Vec<PathBuf>,
    /// Failed episodes that ran differently when run again with the recorder (their recording may not show the
    /// failure).
    pub differed: Vec<usize>,
    /// A recording that could not be written (a full disk): the batch's error, to give after its summary (the
    /// results are written).
    pub unwritten: Option<Error>,
    /// Stopped while recording the failed episodes (the results are written; some failures are not recorded).
    pub recording_interrupted: bool,
}

/// Checks the options, the robot and the output folder (locked, so no other batch writes it), and plans: all that
/// can refuse the batch. The folders it made go again if the batch is dropped before it writes.
pub fn prepare_batch(problem: &Problem, options: BatchOptions) -> Result<PreparedBatch<'_>, Error> {
    check_threads(options.threads)?;
    let randomize = options.randomize.apply(&problem.scene.randomize)?;
    let episodes = options.episodes;
    if episodes == 0 || episodes > batch::MAX_EPISODES {
        return Err(bad_value("--episodes", &episodes, &format!("expected 1 to {}", batch::MAX_EPISODES)));
    }
    if options.seed.checked_add(episodes as u64 - 1).is_none() {
        let reason = format!(
            "episode i has seed S + i, and the last of {episodes} episodes would pass 2^64 - 1; give a smaller --seed"
        );
        return Err(bad_value("--seed", &options.seed, &reason));
    }
    let knock_limit = knock_limit(options.knock_limit)?;
    let robot = problem.robot()?;
    let out = match &options.out {
        Some(out) => Some((out.clone(), lock_output(problem, out)?)),
        None => None,
    };
    let dfa = problem.translate(&options.budgets.translate)?;
    let plan = problem.plan(&dfa, &options.budgets.plan_options(options.search, options.search_progress))?;
    crate::episode::check_grasps(&problem.scene, &robot.arm, &plan)?;
    let mut base = EpisodeOptions::for_scene(&problem.scene);
    base.replanning = options.replanning;
    base.knock_limit = knock_limit;
    base.clock = Some(options.clock);
    base.stop = options.stop.clone();
    let (task, scene) = (&problem.task, &problem.scene);
    let config = BatchConfig {
        task: task.name.clone(),
        scene: scene.name.clone(),
        task_digest: task.digest.clone(),
        scene_digest: scene.digest.clone(),
        urdf_digest: robot.model.digest().to_owned(),
        seed: options.seed,
        episodes,
        shard: options.shard,
        randomize,
        max_replans: match options.replanning {
            Replanning::Off => None,
            Replanning::On { limit } => Some(limit),
        },
        knock_limit,
        search: options.search,
    };
    let threads = options.threads.unwrap_or_else(default_threads);
    Ok(PreparedBatch { problem, robot, dfa, plan, base, config, out, threads })
}

/// Locks the output folder and refuses one whose files would replace an input.
fn lock_output(problem: &Problem, out: &Path) -> Result<batch::OutputLock, Error> {
    let lock = batch::prepare_output(out)?;
    let inputs = problem.inputs();
    let [episodes_file, summary_file] = batch::output_files(out);
    let outputs = [("--out", Some(episodes_file.as_path())), ("--out", Some(summary_file.as_path()))];
    let given: Vec<(&str, Option<&Path>)> = inputs.iter().map(|&(what, path)| (what, Some(path))).collect();
    refuse_overwriting_inputs(&outputs, &given)?;
    let recordings = std::fs::canonicalize(batch::recordings_dir(out))?;
    for (what, path) in inputs {
        // An input not on disk (a task built in code, the built-in defaults) is in no folder.
        let Ok(canonical) = std::fs::canonicalize(path) else { continue };
        if canonical.extension().is_some_and(|x| x == "rrd") && canonical.parent() == Some(recordings.as_path()) {
            return Err(Error::InputInFailedFolder { out: out.to_owned(), what, input: path.to_owned() });
        }
    }
    Ok(lock)
}

/// One worker per core, as rayon would.
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl PreparedBatch<'_> {
    /// The episodes this shard runs.
    pub fn len(&self) -> usize {
        self.config.shard_len()
    }

    /// This shard has no episodes (a batch of fewer episodes than shards).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn stopped(&self) -> bool {
        self.base.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }

    /// Runs the shard's episodes in parallel (`on_episode` is called as each ends, from its worker), writes the
    /// output folder, and runs each failed episode again with the recorder.
    pub fn execute(mut self, on_episode: &(dyn Fn(&EpisodeLine) + Sync)) -> Result<BatchOutcome, Error> {
        let Robot { model, arm } = &self.robot;
        let problem = self.problem;
        let setup = episode::Setup { scene: &problem.scene, model, arm, bindings: &problem.bindings, dfa: &self.dfa };
        let clock = self.base.clock.unwrap_or(Instant::now);
        let started = clock();
        let lines = batch::run(&setup, &self.plan, &self.base, &self.config, Some(self.threads), on_episode)?;
        let wall = (clock() - started).as_secs_f64();
        if self.stopped() {
            // Interrupted episodes are no results: nothing is written that would pass for a batch, and an earlier
            // batch's output in the folder stays as it was.
            return Ok(BatchOutcome::Interrupted { ran: lines.len() });
        }
        let summary = batch::summarize(&self.config, &lines, Some(wall), Some(self.threads));
        let mut result = BatchResult {
            summary,
            lines,
            recordings: Vec::new(),
            differed: Vec::new(),
            unwritten: None,
            recording_interrupted: false,
        };
        if let Some((out, mut lock)) = self.out.take() {
            lock.keep();
            batch::write(&out, &result.lines, &result.summary)?;
            // An earlier batch's recordings in the folder would pass for this one's.
            batch::clear_recordings(&out)?;
            if let Err(e) = self.record_failures(&out, &mut result) {
                result.unwritten = Some(e);
            }
            result.recording_interrupted = self.stopped();
        }
        Ok(BatchOutcome::Finished(Box::new(result)))
    }

    /// Runs each failed episode again with the recorder, into the output folder's `failed/`. A recording that
    /// cannot be written ends the recording.
    fn record_failures(&self, out: &Path, result: &mut BatchResult) -> Result<(), Error> {
        let (problem, Robot { model, arm }) = (self.problem, &self.robot);
        let setup = episode::Setup { scene: &problem.scene, model, arm, bindings: &problem.bindings, dfa: &self.dfa };
        for line in result.lines.iter().filter(|l| !l.success) {
            if self.stopped() {
                break;
            }
            let path = batch::failed_recording(out, line.index);
            let info = run_info(problem, &self.dfa, Some(line.seed));
            let mut recorder = Recorder::create(&path, &problem.scene, model, arm, &info, Default::default())?;
            recorder.set_plan(&problem.scene, &self.plan);
            let randomize = &self.config.randomize;
            let again = batch::run_episode(
                &setup,
                &self.plan,
                &self.base,
                randomize,
                line.index,
                self.config.seed,
                &mut recorder,
            )?;
            if self.stopped() {
                // An interrupted re-run does not show the failure: its recording is dropped, not kept under the
                // failed episode's name.
                break;
            }
            result.recordings.push(recorder.finish()?);
            let timeless = |l: &EpisodeLine| EpisodeLine { wall_time_s: None, ..l.clone() };
            if timeless(&again) != timeless(line) {
                result.differed.push(line.index);
            }
        }
        Ok(())
    }
}

/// Shards' outputs read and checked to belong to one batch, ready to write ([`Merge::write`]).
#[derive(Clone, Debug)]
pub struct Merge {
    pub merged: Merged,
}

/// A written merge.
#[derive(Clone, Debug)]
pub struct MergeOutcome {
    /// The failed episodes' recordings, copied from their shards.
    pub recordings: Vec<PathBuf>,
    /// Failed episodes of which no shard holds a recording (a shard interrupted while it recorded them).
    pub unrecorded: Vec<usize>,
}

/// Reads the shards' output folders and combines them into what the unsharded batch writes.
pub fn merge(dirs: &[PathBuf]) -> Result<Merge, Error> {
    Ok(Merge { merged: batch::merge(dirs)? })
}

impl Merge {
    pub fn summary(&self) -> &Summary {
        &self.merged.summary
    }

    /// Writes the merge into `out` with the shards' recordings of its failed episodes; `stopped` is asked before
    /// each file. `None` when stopped before anything moved (what was in `out` is as it was).
    pub fn write(&self, out: &Path, stopped: &dyn Fn() -> bool) -> Result<Option<MergeOutcome>, Error> {
        let Some(recordings) = batch::write_merged(out, &self.merged, stopped)? else { return Ok(None) };
        let unrecorded = (self.merged.lines.iter().filter(|l| !l.success))
            .filter(|l| !recordings.contains(&batch::failed_recording(out, l.index)))
            .map(|l| l.index)
            .collect();
        Ok(Some(MergeOutcome { recordings, unrecorded }))
    }
}
