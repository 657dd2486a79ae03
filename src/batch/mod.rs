//! Monte Carlo batches: many episodes of one task on one scene, each varied from its own seed, run in parallel,
//! shardable across machines, summarised with a confidence interval.
//!
//! **Seeds.** Episode `i` of a batch with seed `S` has seed `S + i` (the CLI refuses a batch whose last seed would pass
//! `u64::MAX`) and draws everything from `ChaCha8Rng::seed_from_u64(S + i)`, in this order: per object (by id) the
//! start yaw, the start offset in x and y, the mass and friction factors (each uniform in the scene's `[randomize]`
//! ranges, the offset narrowed so that the footprint at that yaw stays inside the start region); then, for each action
//! number `2 … 2·L` (`L` the first plan's length), whether a person moves a cuboid as it starts (probability
//! `interference_rate`) and which (cuboid, free region) pair. An episode is thus fully determined by (task, scene,
//! seed): the same line comes out whatever the thread count or shard.
//!
//! **Shards.** Shard `K/M` runs the episodes `i` with `i mod M = K`: `M` machines together run exactly the
//! episodes one machine would; [`merge`] puts their outputs back together (refusing overlapping or mismatched
//! shards).
//!
//! **Statistics.** The success rate comes with its 95 % Wilson score interval, for `k` successes in `n`:
//! centre `(k + z²/2)/(n + z²)`, half-width `z·√(k(n−k)/n + z²/4)/(n + z²)`, `z = 1.96` (defined at `k = 0` and
//! `k = n`). Placement errors are the horizontal distances of placed cuboids from their region's centre.
//!
//! Only this module uses rayon. Every episode owns its world; the models ([`crate::episode::Setup`]) are shared
//! read-only.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::episode::{
    self, ActionNumber, ContactReport, Disturbance, EpisodeOptions, EpisodeReport, FinalObject, Interference,
    NoObserver, ObjectVariation, Observer, Setup,
};
use crate::scene::{Face, RandomizeParams, Scene};
use crate::task::{Action, Plan};

/// Errors of a batch: bad options, unreadable or mismatched shard outputs, files that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("shard {index}/{count}: expected K/M with 0 ≤ K < M")]
    BadShard { index: usize, count: usize },
    #[error("{episodes} episodes: a batch has 1 to {max}")]
    BadSize { episodes: usize, max: usize },
    #[error("{}: {message}", path.display())]
    BadShardContents { path: PathBuf, message: String },
    #[error("could not start {threads} worker threads: {message}")]
    Threads { threads: usize, message: String },
    #[error(transparent)]
    Episode(#[from] episode::Error),
    #[error("{}: cannot read the batch output", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}: not an episode line of a batch: {message}", path.display())]
    BadLine { path: PathBuf, line: usize, message: String },
    #[error("{}: not a summary this ltl-twin can merge: {message}", path.display())]
    BadSummary { path: PathBuf, message: String },
    #[error("{}: cannot write the batch output", path.display())]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{}: cannot copy the recording to {}", from.display(), to.display())]
    Copy { from: PathBuf, to: PathBuf, source: std::io::Error },
    #[error("the shards do not belong to one batch: {} has {what} {theirs}, {} has {ours}", first.display(), other.display())]
    Mismatched { first: PathBuf, other: PathBuf, what: &'static str, ours: String, theirs: String },
    #[error("{} and {} overlap: both hold episode {index}", first.display(), other.display())]
    Overlapping { first: PathBuf, other: PathBuf, index: usize },
    #[error("the shards are incomplete: episodes {missing} of the batch's {episodes} are in none of them")]
    Incomplete { missing: String, episodes: usize },
    #[error("nothing to merge: name at least one shard directory")]
    NothingToMerge,
    #[error("--out {}: is one of the shards being merged ({}); merge into a new directory", out.display(), shard.display())]
    IntoShard { out: PathBuf, shard: PathBuf },
    #[error("{}: another batch or merge is writing this folder; wait for it, or give another --out", path.display())]
    Busy { path: PathBuf },
}

/// Which part of a batch to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// 0-based.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    pub fn new(index: usize, count: usize) -> Result<Shard, Error> {
        if count == 0 || index >= count { Err(Error::BadShard { index, count }) } else { Ok(Shard { index, count }) }
    }

    pub fn contains(&self, episode: usize) -> bool {
        episode % self.count == self.index
    }
}

/// What identifies a batch: every shard of one batch has the same config but for its shard.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BatchConfig {
    pub task: String,
    pub scene: String,
    /// Fingerprints of the task file, the scene file and the robot's URDF as the batch read them
    /// ([`crate::scene::TaskSpec::digest`] and the like): shards run on edited files (a task of the same name with
    /// another formula) do not merge.
    pub task_digest: String,
    pub scene_digest: String,
    pub urdf_digest: String,
    pub seed: u64,
    /// Episodes in the whole batch (all shards).
    pub episodes: usize,
    pub shard: Shard,
    pub randomize: RandomizeParams,
    /// Replans allowed per episode; `None` runs open loop.
    pub max_replans: Option<usize>,
    /// The knock limit of every episode (m): `EpisodeOptions::knock_limit`.
    pub knock_limit: f64,
    /// The search of the first plan (its length sets how many actions random interference is drawn for).
    pub search: crate::task::Search,
}

/// The most episodes one batch may have.
pub const MAX_EPISODES: usize = 10_000_000;

/// The most worker threads one batch may start (more than any machine's cores; each holds a physics world).
pub const MAX_THREADS: usize = 1024;

impl BatchConfig {
    /// The episodes of this config's shard, in order.
    pub fn shard_episodes(&self) -> impl Iterator<Item = usize> + use<> {
        let Shard { index, count } = self.shard;
        (index..self.episodes).step_by(count)
    }

    /// How many episodes this config's shard has.
    pub fn shard_len(&self) -> usize {
        self.episodes.saturating_sub(self.shard.index).div_ceil(self.shard.count)
    }
}

/// What was drawn for one episode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Draw {
    /// Per object name.
    pub objects: BTreeMap<String, DrawnObject>,
    /// Action numbers (1-based) before which a person moves a cuboid, with the pick among the pairs possible then.
    pub interference: Vec<(usize, u64)>,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DrawnObject {
    pub offset: [f64; 2],
    pub yaw: f64,
    pub mass_scale: f64,
    pub friction_scale: f64,
}

/// One episode's line of `episodes.jsonl`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeLine {
    pub index: usize,
    pub seed: u64,
    pub randomization: Draw,
    pub success: bool,
    pub failure_kind: Option<String>,
    pub failure: Option<String>,
    pub replans: usize,
    /// Interferences that happened (skipped ones not counted).
    pub interferences: usize,
    pub final_objects: BTreeMap<String, FinalPlacement>,
    /// Horizontal distance of each cuboid the episode placed from the centre of the region it rests in (m).
    pub placement_errors_m: BTreeMap<String, f64>,
    /// Smallest safety clearance (m); `None` if the episode never ran a control tick.
    pub min_clearance_m: Option<f64>,
    /// What the hand touched (the run report's `contacts`).
    pub contacts: ContactReport,
    pub sim_time_s: f64,
    /// Wall time of the episode (s), when the batch was given a clock; the only field that differs between runs.
    pub wall_time_s: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FinalPlacement {
    pub region: Option<String>,
    /// In the gripper as the episode ended (lines written before this field read as `false`).
    #[serde(default)]
    pub held: bool,
    pub position: [f64; 3],
    pub yaw: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    pub config: BatchConfig,
    pub episodes: usize,
    pub successes: usize,
    /// `None` without episodes (a shard of more shards than episodes).
    pub success_rate: Option<f64>,
    /// 95 % Wilson score interval of the success rate.
    pub success_rate_95: [f64; 2],
    pub failures_by_kind: BTreeMap<String, usize>,
    /// Placement distance from region centre over every placed cuboid of every episode (m).
    pub placement_error_m: Percentiles,
    /// The smallest safety clearance of any episode (m); `None` without episodes.
    pub min_clearance_m: Option<f64>,
    /// The deepest hand contact of any episode (m); `None` without episodes.
    pub max_penetration_m: Option<f64>,
    /// The largest knock of a cuboid no action moved, over every episode (m); `None` without episodes.
    pub max_knock_m: Option<f64>,
    /// Unplanned touches over every episode.
    pub unplanned_touches: usize,
    pub replans: usize,
    pub sim_time_s: f64,
    /// Wall time of the batch or, merged, the sum of its shards' (s).
    pub wall_time_s: Option<f64>,
    /// Episodes per minute of wall time; `None` for a merge (its shards ran side by side).
    pub episodes_per_minute: Option<f64>,
    pub threads: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Percentiles {
    pub p50: Option<f64>,
    pub p95: Option<f64>,
    pub max: Option<f64>,
}

/// The 95 % Wilson score interval of `k` successes in `n` trials (module docs); `[0, 1]` for `n = 0`.
pub fn wilson_95(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (k, n, z) = (k as f64, n as f64, 1.96f64);
    let z2 = z * z;
    let centre = (k + z2 / 2.0) / (n + z2);
    let half = z * (k * (n - k) / n + z2 / 4.0).sqrt() / (n + z2);
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// Nearest-rank percentile of sorted values.
fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// The seed of episode `index` of a batch seeded `seed`.
pub fn episode_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_add(index as u64)
}

/// Draws the variation of one episode from its seed (module docs).
pub fn draw(scene: &Scene, plan: &Plan, randomize: &RandomizeParams, seed: u64) -> Draw {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Always one draw per value, so that changing one range leaves every other draw as it was.
    let mut uniform = |low: f64, high: f64| low + (high - low) * rng.random::<f64>();
    let mut objects = BTreeMap::new();
    for o in scene.object_ids() {
        let object = scene.object(o);
        let region = scene.region(object.start);
        let yaw = uniform(-randomize.start_yaw, randomize.start_yaw);
        // The footprint's axis-aligned half extents at this yaw, and the room left in the region.
        let (c, s) = (yaw.cos().abs(), yaw.sin().abs());
        let half = [(c * object.size[0] + s * object.size[1]) / 2.0, (s * object.size[0] + c * object.size[1]) / 2.0];
        let room = [0, 1].map(|i| (region.size[i] / 2.0 - half[i]).max(0.0).min(randomize.start_offset));
        let (yaw, room) = if half[0] <= region.size[0] / 2.0 && half[1] <= region.size[1] / 2.0 {
            (yaw, room)
        } else {
            // Turned, it would not fit: it starts axis aligned and centred.
            (0.0, [0.0, 0.0])
        };
        let offset = [uniform(-room[0], room[0]), uniform(-room[1], room[1])];
        let mass_scale = uniform(randomize.mass_scale[0], randomize.mass_scale[1]);
        let friction_scale = uniform(randomize.friction_scale[0], randomize.friction_scale[1]);
        objects.insert(object.name.clone(), DrawnObject { offset, yaw, mass_scale, friction_scale });
    }
    let mut interference = Vec::new();
    for action in 2..=2 * plan.actions.len() {
        let happens = rng.random_bool(randomize.interference_rate);
        let pick: u64 = rng.random();
        if happens {
            interference.push((action, pick));
        }
    }
    Draw { objects, interference }
}

/// The episode options of a drawn episode: `base` with the draw's variation and interference added (after `base`'s
/// own disturbances). `run --seed` replays a batch's episode through this too.
pub fn episode_options(scene: &Scene, base: &EpisodeOptions, draw: &Draw) -> EpisodeOptions {
    let mut options = base.clone();
    options.variation = scene
        .objects()
        .iter()
        .map(|o| {
            let d = draw.objects[&o.name];
            ObjectVariation {
                offset: d.offset,
                yaw: d.yaw,
                mass_scale: d.mass_scale,
                friction_scale: d.friction_scale,
                face_down: Face::Bottom,
            }
        })
        .collect();
    options.disturbances.extend(draw.interference.iter().map(|&(n, pick)| Disturbance {
        action: ActionNumber::from_index(n - 1),
        interference: Interference::MoveAny { pick },
    }));
    options
}

/// Horizontal distance from its region's centre of every cuboid a completed place action put down, by name.
fn placement_errors(scene: &Scene, report: &EpisodeReport) -> BTreeMap<String, f64> {
    let placed = |o: &FinalObject| {
        let object = scene.find_object(&o.name);
        report
            .actions
            .iter()
            .any(|a| a.completed && matches!(a.action, Action::Place { object: p, .. } if Some(p) == object))
    };
    report
        .final_objects
        .iter()
        .filter(|o| placed(o))
        .filter_map(|o| {
            let region = scene.find_region(o.region.as_deref()?)?;
            let c = scene.region(region).centre;
            Some((o.name.clone(), (o.position[0] - c[0]).hypot(o.position[1] - c[1])))
        })
        .collect()
}

/// One episode of a batch: drawn, run, reduced to its line (the same line for the same index and seed).
/// `observer` watches it: none in a batch, the recorder when the binary runs a failed episode again.
pub fn run_episode<O: Observer>(
    setup: &Setup,
    plan: &Plan,
    base: &EpisodeOptions,
    randomize: &RandomizeParams,
    index: usize,
    seed: u64,
    observer: &mut O,
) -> Result<EpisodeLine, episode::Error> {
    let seed = episode_seed(seed, index);
    let draw = draw(setup.scene, plan, randomize, seed);
    let options = episode_options(setup.scene, base, &draw);
    let started = base.clock.map(|now| now());
    let report = episode::run(setup, plan, &options, observer)?;
    let wall_time_s = started.zip(base.clock).map(|(t, now)| (now() - t).as_secs_f64());
    Ok(EpisodeLine {
        index,
        seed,
        randomization: draw,
        success: report.success,
        failure_kind: report.failure.as_ref().map(|f| f.kind().to_string()),
        failure: report.failure.as_ref().map(|f| f.to_string()),
        replans: report.replans.len(),
        interferences: report.interferences.iter().filter(|i| i.skipped.is_none()).count(),
        final_objects: report
            .final_objects
            .iter()
            .map(|o| {
                (
                    o.name.clone(),
                    FinalPlacement { region: o.region.clone(), held: o.held, position: o.position, yaw: o.yaw },
                )
            })
            .collect(),
        placement_errors_m: placement_errors(setup.scene, &report),
        min_clearance_m: Some(report.min_constraint_distance_m).filter(|c| c.is_finite()),
        contacts: report.contacts.clone(),
        sim_time_s: report.sim_time_s,
        wall_time_s,
    })
}

/// Runs the episodes of `config.shard` on `threads` worker threads (all cores when `None`); `progress` is called
/// as each episode ends, from the worker that ran it. Lines come back in episode order.
pub fn run(
    setup: &Setup,
    plan: &Plan,
    base: &EpisodeOptions,
    config: &BatchConfig,
    threads: Option<usize>,
    progress: &(dyn Fn(&EpisodeLine) + Sync),
) -> Result<Vec<EpisodeLine>, Error> {
    if config.episodes == 0 || config.episodes > MAX_EPISODES {
        return Err(Error::BadSize { episodes: config.episodes, max: MAX_EPISODES });
    }
    let indices: Vec<usize> = config.shard_episodes().collect();
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        pool = pool.num_threads(t);
    }
    let pool = pool.build().map_err(|e| Error::Threads { threads: threads.unwrap_or(0), message: e.to_string() })?;
    pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                let line = run_episode(setup, plan, base, &config.randomize, i, config.seed, &mut NoObserver)?;
                progress(&line);
                Ok(line)
            })
            .collect()
    })
}

/// The summary of a batch's lines (module docs); `wall_time_s` and `threads` as measured by the caller.
pub fn summarize(
    config: &BatchConfig,
    lines: &[EpisodeLine],
    wall_time_s: Option<f64>,
    threads: Option<usize>,
) -> Summary {
    let episodes = lines.len();
    let successes = lines.iter().filter(|l| l.success).count();
    let mut failures_by_kind = BTreeMap::new();
    for kind in lines.iter().filter_map(|l| l.failure_kind.clone()) {
        *failures_by_kind.entry(kind).or_insert(0) += 1;
    }
    let mut errors: Vec<f64> = lines.iter().flat_map(|l| l.placement_errors_m.values().copied()).collect();
    errors.sort_by(f64::total_cmp);
    Summary {
        config: config.clone(),
        episodes,
        successes,
        success_rate: (episodes > 0).then(|| successes as f64 / episodes as f64),
        success_rate_95: wilson_95(successes, episodes),
        failures_by_kind,
        placement_error_m: Percentiles {
            p50: percentile(&errors, 50.0),
            p95: percentile(&errors, 95.0),
            max: errors.last().copied(),
        },
        min_clearance_m: lines.iter().filter_map(|l| l.min_clearance_m).min_by(f64::total_cmp),
        max_penetration_m: lines.iter().map(|l| l.contacts.max_penetration_m).max_by(f64::total_cmp),
        max_knock_m: lines.iter().map(|l| l.contacts.max_knock_m).max_by(f64::total_cmp),
        unplanned_touches: lines.iter().map(|l| l.contacts.unplanned_touches).sum(),
        replans: lines.iter().map(|l| l.replans).sum(),
        // From +0: a float sum starts at -0, which an empty shard would print as "-0.0 s".
        sim_time_s: lines.iter().map(|l| l.sim_time_s).fold(0.0, |a, b| a + b),
        wall_time_s,
        episodes_per_minute: wall_time_s.filter(|w| *w > 0.0).map(|w| episodes as f64 * 60.0 / w),
        threads,
    }
}

const EPISODES_FILE: &str = "episodes.jsonl";
const SUMMARY_FILE: &str = "summary.json";
const FAILED_DIR: &str = "failed";
/// A merge's staging folder inside its output folder (on the same file system, so that its files move by renaming).
const STAGING_DIR: &str = ".merging";

/// The longest line of `episodes.jsonl` read back (a line is a few KB): a file that is no batch output is refused
/// at its first line, not read whole.
const MAX_LINE_BYTES: usize = 1 << 20;

/// Where a batch output in `dir` keeps the recording of failed episode `index`.
pub fn failed_recording(dir: &Path, index: usize) -> PathBuf {
    recordings_dir(dir).join(recording_name(index))
}

/// The file name of failed episode `index`'s recording, in `failed/` and in a merge's staging folder.
fn recording_name(index: usize) -> String {
    format!("episode-{index}.rrd")
}

/// An exclusive lock on a batch output folder, held while a batch or a merge writes it (released when dropped):
/// two batches into one folder would leave one's summary beside the other's recordings. Dropped before
/// [`OutputLock::keep`], it removes the folders [`prepare_output`] made (those still empty), so that a batch
/// refused after its checks (no plan, say) or stopped before it wrote leaves no folder behind.
#[derive(Debug)]
pub struct OutputLock {
    folder: std::fs::File,
    /// The folders `prepare_output` made.
    made: crate::files::MadeFolders,
}

impl OutputLock {
    /// The batch writes its output: its folders stay.
    pub fn keep(&mut self) {
        std::mem::take(&mut self.made).keep();
    }
}

/// Makes the output directory `dir` and its `failed/` folder, checks that files can be written there, and locks
/// the folder ([`OutputLock`]), before any work is done. The folders it made are removed again unless the lock is
/// kept.
pub fn prepare_output(dir: &Path) -> Result<OutputLock, Error> {
    let failed = recordings_dir(dir);
    let unwritable = |source| Error::Write { path: failed.clone(), source };
    // A folder linked elsewhere (into a shard being merged, say) would have its recordings replaced or removed.
    if std::fs::symlink_metadata(&failed).is_ok_and(|m| m.file_type().is_symlink()) {
        let message = "is a symbolic link; a batch replaces the recordings in it";
        return Err(unwritable(std::io::Error::new(std::io::ErrorKind::InvalidInput, message)));
    }
    // A refusal from here on removes the folders just made.
    let made = crate::files::MadeFolders::make(&failed).map_err(unwritable)?;
    let folder = std::fs::File::open(dir).map_err(write_error(dir))?;
    let lock = OutputLock { folder, made };
    match lock.folder.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => return Err(Error::Busy { path: dir.to_owned() }),
        Err(std::fs::TryLockError::Error(source)) => return Err(write_error(dir)(source)),
    }
    crate::files::check_creatable(&failed_recording(dir, usize::MAX)).map_err(unwritable)?;
    // The lock keeps other merges out: a staging folder there is a merge's that was killed.
    let staging = dir.join(STAGING_DIR);
    if std::fs::symlink_metadata(&staging).is_ok() {
        std::fs::remove_dir_all(&staging).map_err(write_error(&staging))?;
    }
    Ok(lock)
}

/// The files a batch output in `dir` writes: `episodes.jsonl` and `summary.json`.
pub fn output_files(dir: &Path) -> [PathBuf; 2] {
    [dir.join(EPISODES_FILE), dir.join(SUMMARY_FILE)]
}

/// The folder of a batch output's failed-episode recordings (where every `*.rrd` is replaced).
pub fn recordings_dir(dir: &Path) -> PathBuf {
    dir.join(FAILED_DIR)
}

/// Removes the recordings an earlier batch left in `dir/failed`, which would pass for this batch's: the regular
/// files named `*.rrd` (anything else there is left alone; no folder, nothing to remove).
pub fn clear_recordings(dir: &Path) -> Result<(), Error> {
    let failed = recordings_dir(dir);
    let entries = match std::fs::read_dir(&failed) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        entries => entries.map_err(write_error(&failed))?,
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.extension().is_some_and(|x| x == "rrd") && entry.file_type().is_ok_and(|t| t.is_file()) {
            remove_file(path)?;
        }
    }
    Ok(())
}

/// The error of writing `path` (for `map_err`).
fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error + use<> {
    let path = path.to_owned();
    move |source| Error::Write { path, source }
}

/// The error of reading `path` (for `map_err`).
fn read_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error + use<> {
    let path = path.to_owned();
    move |source| Error::Read { path, source }
}

/// Removes `path` if it is there.
fn remove_file(path: PathBuf) -> Result<(), Error> {
    match std::fs::remove_file(&path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::Write { path, source: e }),
        _ => Ok(()),
    }
}

/// Writes `episodes.jsonl` (one line per episode, in episode order) and `summary.json` into `dir` (created), both
/// or neither: both are written and synced first (a full disk leaves an earlier output as it was), then the
/// earlier summary is removed before the episodes replace the earlier ones, so that a process ended between the
/// two renames leaves new episodes with no summary, never beside the earlier batch's summary.
pub fn write(dir: &Path, lines: &[EpisodeLine], summary: &Summary) -> Result<(), Error> {
    let mut text = String::new();
    for line in lines {
        text.push_str(&serde_json::to_string(line).expect("a line serialises"));
        text.push('\n');
    }
    let summary = serde_json::to_string_pretty(summary).expect("a summary serialises") + "\n";
    let [episodes_path, summary_path] = output_files(dir);
    let filled = |path: &Path, text: &str| {
        let mut file = crate::files::PartialFile::create(path)?;
        std::io::Write::write_all(&mut file, text.as_bytes())?;
        file.sync()?;
        Ok(file)
    };
    let episodes = filled(&episodes_path, &text).map_err(write_error(&episodes_path))?;
    let summary = filled(&summary_path, &summary).map_err(write_error(&summary_path))?;
    remove_file(summary_path.clone())?;
    episodes.commit().map_err(write_error(&episodes_path))?;
    summary.commit().map_err(write_error(&summary_path)).inspect_err(|_| {
        let _ = std::fs::remove_file(&episodes_path);
    })
}

/// Reads a batch output directory: its summary and episode lines, checked for shape (not yet against the other
/// shards: [`merge`]).
pub fn read(dir: &Path) -> Result<(Summary, Vec<EpisodeLine>), Error> {
    use std::io::{BufRead, Read};
    let path = dir.join(SUMMARY_FILE);
    crate::files::open_regular(&path).map_err(read_error(&path))?;
    let text = crate::files::read_input(&path).map_err(read_error(&path))?;
    let bad_summary = |message: String| Error::BadSummary { path: path.clone(), message };
    let summary: Summary = serde_json::from_str(&text).map_err(|e| {
        // A summary of an ltl-twin from before the file digests: say so, rather than "missing field".
        let value: Option<serde_json::Value> = serde_json::from_str(&text).ok();
        let config = value.as_ref().and_then(|v| v.get("config")).filter(|c| c.is_object());
        match config {
            Some(c) if c.get("task_digest").is_none() => bad_summary(
                "written by an earlier ltl-twin (its `config` has no `task_digest`); run this shard again with this one"
                    .into(),
            ),
            _ => bad_summary(e.to_string()),
        }
    })?;
    let c = &summary.config;
    Shard::new(c.shard.index, c.shard.count).map_err(|e| bad_summary(format!("`config.shard`: {e}")))?;
    if c.episodes == 0 || c.episodes > MAX_EPISODES {
        return Err(bad_summary(format!("`config.episodes` {}: a batch has 1 to {MAX_EPISODES}", c.episodes)));
    }
    // What the batch itself refuses, a summary may not hold either (equal configs of two shards can both be wrong).
    if !(c.knock_limit.is_finite() && c.knock_limit > 0.0) {
        return Err(bad_summary(format!("`config.knock_limit` {}: expected a distance above 0 (m)", c.knock_limit)));
    }
    c.randomize.check().map_err(|(key, why)| bad_summary(format!("`config.randomize.{key}`: {why}")))?;
    let path = dir.join(EPISODES_FILE);
    let bad_line = |line, message| Error::BadLine { path: path.clone(), line, message };
    let mut reader = std::io::BufReader::new(crate::files::open_regular(&path).map_err(read_error(&path))?);
    let mut lines = Vec::new();
    let mut buffer = Vec::new();
    for n in 1.. {
        buffer.clear();
        let got = (&mut reader).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', &mut buffer);
        if got.map_err(read_error(&path))? == 0 {
            break;
        }
        if buffer.len() > MAX_LINE_BYTES {
            return Err(bad_line(n, format!("longer than {} MiB", MAX_LINE_BYTES >> 20)));
        }
        let line = std::str::from_utf8(&buffer).map_err(|e| bad_line(n, e.to_string()))?;
        // A batch writes no blank line; a few (a hand edit) are let pass, not a file of them.
        if line.trim().is_empty() && n <= c.shard_len() + 100 {
            continue;
        }
        if lines.len() == c.shard_len() {
            return Err(bad_line(n, format!("more lines than the shard's {} episodes", c.shard_len())));
        }
        lines.push(serde_json::from_str(line).map_err(|e| bad_line(n, e.to_string()))?);
    }
    Ok((summary, lines))
}

/// A merge of shards ([`merge`]), to write with [`write_merged`].
#[derive(Clone, Debug)]
pub struct Merged {
    /// In episode order.
    pub lines: Vec<EpisodeLine>,
    pub summary: Summary,
    /// The shard directories, and the one each episode came from (where its recording is, if it failed).
    shards: Vec<PathBuf>,
    owners: BTreeMap<usize, PathBuf>,
}

/// Combines shard outputs into what the unsharded batch writes: the lines in episode order and their summary
/// (wall time summed over the shards). Refuses shards of different batches, overlapping shards and an incomplete
/// set.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, Error> {
    let first_dir = dirs.first().ok_or(Error::NothingToMerge)?;
    let mut shards = Vec::new();
    for dir in dirs {
        shards.push((dir.clone(), read(dir)?));
    }
    let reference = shards[0].1.0.config.clone();
    let mut owner: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut lines = Vec::new();
    let mut wall = Some(0.0);
    for (dir, (summary, shard_lines)) in &shards {
        check_same_batch(first_dir, dir, &summary.config, &reference)?;
        check_shard_lines(dir, summary, shard_lines, &mut owner)?;
        lines.extend(shard_lines.iter().cloned());
        wall = wall.zip(summary.wall_time_s).map(|(a, b)| a + b);
    }
    let missing: Vec<String> =
        (0..reference.episodes).filter(|i| !owner.contains_key(i)).map(|i| i.to_string()).take(20).collect();
    if !missing.is_empty() {
        return Err(Error::Incomplete { missing: missing.join(", "), episodes: reference.episodes });
    }
    lines.sort_by_key(|l| l.index);
    let config = BatchConfig { shard: Shard::ALL, ..reference };
    let summary = Summary { episodes_per_minute: None, ..summarize(&config, &lines, wall, None) };
    Ok(Merged { lines, summary, shards: dirs.to_vec(), owners: owner })
}

/// The shard in `dir` (config `c`) is of the same batch as the first shard, in `first_dir` (config `reference`):
/// every field of the config equal but the shard's index.
fn check_same_batch(first_dir: &Path, dir: &Path, c: &BatchConfig, reference: &BatchConfig) -> Result<(), Error> {
    let mismatch = |what, ours: String, theirs: String| Error::Mismatched {
        first: first_dir.to_owned(),
        other: dir.to_owned(),
        what,
        ours,
        theirs,
    };
    // Every field but the shard's index, named so that a field added to the config must be added here.
    let BatchConfig {
        task,
        scene,
        task_digest,
        scene_digest,
        urdf_digest,
        seed,
        episodes,
        shard: Shard { index: _, count },
        randomize,
        max_replans,
        knock_limit,
        search,
    } = c;
    let RandomizeParams { start_offset, start_yaw, mass_scale, friction_scale, interference_rate } = randomize;
    let r = &reference.randomize;
    let replans = |m: &Option<usize>| m.map_or_else(|| "none (no replanning)".to_string(), |n| n.to_string());
    let checks: [(&'static str, String, String); 16] = [
        ("search", search.name().to_string(), reference.search.name().to_string()),
        ("task", task.clone(), reference.task.clone()),
        ("scene", scene.clone(), reference.scene.clone()),
        ("a task file of digest", task_digest.clone(), reference.task_digest.clone()),
        ("a scene file of digest", scene_digest.clone(), reference.scene_digest.clone()),
        ("a URDF of digest", urdf_digest.clone(), reference.urdf_digest.clone()),
        ("knock limit", knock_limit.to_string(), reference.knock_limit.to_string()),
        ("seed", seed.to_string(), reference.seed.to_string()),
        ("episodes", episodes.to_string(), reference.episodes.to_string()),
        ("shard count", count.to_string(), reference.shard.count.to_string()),
        ("randomize.start_offset", start_offset.to_string(), r.start_offset.to_string()),
        ("randomize.start_yaw", start_yaw.to_string(), r.start_yaw.to_string()),
        ("randomize.mass_scale", format!("{mass_scale:?}"), format!("{:?}", r.mass_scale)),
        ("randomize.friction_scale", format!("{friction_scale:?}"), format!("{:?}", r.friction_scale)),
        ("randomize.interference_rate", interference_rate.to_string(), r.interference_rate.to_string()),
        ("replan limit", replans(max_replans), replans(&reference.max_replans)),
    ];
    for (what, ours, theirs) in checks {
        if ours != theirs {
            return Err(mismatch(what, ours, theirs));
        }
    }
    Ok(())
}

/// The shard in `dir` holds exactly its episodes (as many lines as its config and its summary say, each episode
/// once, each of the shard with its own seed) and none that an earlier shard held; `owner` gets each episode's
/// shard.
fn check_shard_lines(
    dir: &Path,
    summary: &Summary,
    shard_lines: &[EpisodeLine],
    owner: &mut BTreeMap<usize, PathBuf>,
) -> Result<(), Error> {
    let c = &summary.config;
    let bad = |message: String| Error::BadShardContents { path: dir.join(EPISODES_FILE), message };
    if shard_lines.len() != c.shard_len() || summary.episodes != shard_lines.len() {
        return Err(bad(format!(
            "shard {}/{} of {} episodes has {} lines (its summary says {}); it should have {}",
            c.shard.index,
            c.shard.count,
            c.episodes,
            shard_lines.len(),
            summary.episodes,
            c.shard_len()
        )));
    }
    let mut here = std::collections::BTreeSet::new();
    for line in shard_lines {
        if !here.insert(line.index) {
            return Err(bad(format!("episode {} is there twice", line.index)));
        }
        if line.index >= c.episodes || !c.shard.contains(line.index) || line.seed != episode_seed(c.seed, line.index) {
            return Err(bad(format!(
                "episode {} (seed {}) does not belong to shard {}/{} of seed {}",
                line.index, line.seed, c.shard.index, c.shard.count, c.seed
            )));
        }
        if let Some(other) = owner.insert(line.index, dir.to_owned()) {
            return Err(Error::Overlapping { first: other, other: dir.to_owned(), index: line.index });
        }
    }
    Ok(())
}

/// Writes a merge into `dir`, which may not be one of its shards: the failed episodes' recordings (copied whole
/// from their own shards) and `episodes.jsonl` and `summary.json` are made in a staging folder in `dir`, then moved
/// into place, the summary last, with what an earlier batch left there removed. A merge that fails, or is stopped
/// (`stopped` is asked before each file), before it moves anything leaves the earlier output as it was; `None`
/// when stopped. Returns the recordings.
pub fn write_merged(dir: &Path, merged: &Merged, stopped: &dyn Fn() -> bool) -> Result<Option<Vec<PathBuf>>, Error> {
    let canonical = |d: &Path| std::fs::canonicalize(d).ok();
    if let Some(shard) = merged.shards.iter().find(|d| canonical(d).is_some_and(|d| Some(d) == canonical(dir))) {
        return Err(Error::IntoShard { out: dir.to_owned(), shard: shard.clone() });
    }
    let mut lock = prepare_output(dir)?;
    let staging_folder = dir.join(STAGING_DIR);
    let staging_folder = crate::files::StagingFolder::make(&staging_folder).map_err(write_error(&staging_folder))?;
    let staging = staging_folder.path();
    let stage = || -> Result<Option<Vec<usize>>, Error> {
        let mut recorded = Vec::new();
        for line in merged.lines.iter().filter(|l| !l.success) {
            if stopped() {
                return Ok(None);
            }
            let from = failed_recording(&merged.owners[&line.index], line.index);
            if from.is_file() {
                let to = staging.join(recording_name(line.index));
                crate::files::copy_whole(&from, &to).map_err(|source| Error::Copy { from, to, source })?;
                recorded.push(line.index);
            }
        }
        write(staging, &merged.lines, &merged.summary)?;
        Ok((!stopped()).then_some(recorded))
    };
    let recorded = match stage() {
        Ok(Some(recorded)) => recorded,
        // The staging folder is removed when dropped.
        other => return other.map(|_| None),
    };
    // Moved into place, the summary last: until then there is none to pass for this merge.
    lock.keep();
    let [episodes, summary] = output_files(dir);
    remove_file(summary.clone())?;
    clear_recordings(dir)?;
    let mut recordings = Vec::new();
    for index in recorded {
        let (from, to) = (staging.join(recording_name(index)), failed_recording(dir, index));
        std::fs::rename(&from, &to).map_err(write_error(&to))?;
        recordings.push(to);
    }
    for target in [episodes, summary] {
        let from = staging.join(target.file_name().expect("a file name"));
        std::fs::rename(&from, &target).map_err(write_error(&target))?;
    }
    drop(staging_folder);
    Ok(Some(recordings))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wilson_interval_matches_its_formula_and_stays_inside_zero_one() {
        let [lo, hi] = wilson_95(0, 10);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.2775).abs() < 1e-3, "{hi}");
        let [lo, hi] = wilson_95(10, 10);
        assert!((lo - 0.7225).abs() < 1e-3 && hi == 1.0, "{lo} {hi}");
        let [lo, hi] = wilson_95(50, 100);
        assert!((lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3, "{lo} {hi}");
    }

    #[test]
    fn shards_partition_the_episodes() {
        let shards: Vec<Shard> = (0..3).map(|k| Shard::new(k, 3).unwrap()).collect();
        for i in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.contains(i)).count(), 1);
        }
        assert!(Shard::new(3, 3).is_err() && Shard::new(0, 0).is_err());
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), Some(10.0));
        assert_eq!(percentile(&v, 95.0), Some(19.0));
        assert_eq!(percentile(&[], 50.0), None);
    }
}
