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
    self, ContactReport, Disturbance, EpisodeOptions, EpisodeReport, FinalObject, Interference, NoObserver,
    ObjectVariation, Observer, Setup,
};
use crate::scene::{RandomizeParams, Scene};
use crate::task::Plan;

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
    #[error("{}: not a batch summary: {message}", path.display())]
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
    /// [`digest`]s of the task file, the scene file and the robot's URDF as the batch read them: shards run on
    /// edited files (a task of the same name with another formula) do not merge.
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
    /// The search of the first plan (its length sets how many actions random interference is drawn for).
    /// The knock limit of every episode (m): `EpisodeOptions::knock_limit`.
    pub knock_limit: f64,
    pub search: crate::task::Search,
}

/// The most episodes one batch may have.
pub const MAX_EPISODES: usize = 10_000_000;

/// The most worker threads one batch may start (more than any machine's cores; each holds a physics world).
pub const MAX_THREADS: usize = 1024;

/// A file's fingerprint for [`BatchConfig`]: 64-bit FNV-1a over its bytes, carriage returns left out (a checkout with
/// Windows line endings is the same file), as 16 hex digits. Not cryptographic: it tells edits apart, not attacks.
pub fn digest(bytes: &[u8]) -> String {
    let hash = bytes
        .iter()
        .filter(|&&b| b != b'\r')
        .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3));
    format!("{hash:016x}")
}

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
    pub position: [f64; 3],
    pub yaw: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    pub config: BatchConfig,
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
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

/// The episode options of a drawn episode: `base` with the draw's variation and interference added.
fn episode_options(scene: &Scene, base: &EpisodeOptions, draw: &Draw) -> EpisodeOptions {
    let mut options = base.clone();
    options.variation = scene
        .objects()
        .iter()
        .map(|o| {
            let d = draw.objects[&o.name];
            ObjectVariation { offset: d.offset, yaw: d.yaw, mass_scale: d.mass_scale, friction_scale: d.friction_scale }
        })
        .collect();
    options.disturbances.extend(
        draw.interference
            .iter()
            .map(|&(action, pick)| Disturbance { action: action - 1, interference: Interference::MoveAny { pick } }),
    );
    options
}

/// Horizontal distance from its region's centre of every cuboid a completed place action put down, by name.
fn placement_errors(scene: &Scene, report: &EpisodeReport) -> BTreeMap<String, f64> {
    let placed = |o: &FinalObject| {
        report.actions.iter().any(|a| a.completed && a.text.starts_with(&format!("place {} at ", o.name)))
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
            .map(|o| (o.name.clone(), FinalPlacement { region: o.region.clone(), position: o.position, yaw: o.yaw }))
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
        success_rate: if episodes == 0 { 0.0 } else { successes as f64 / episodes as f64 },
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

/// The longest line of `episodes.jsonl` read back (a line is a few KB): a file that is no batch output is refused
/// at its first line, not read whole.
const MAX_LINE_BYTES: usize = 1 << 20;

/// Where a batch output in `dir` keeps the recording of failed episode `index`.
pub fn failed_recording(dir: &Path, index: usize) -> PathBuf {
    recordings_dir(dir).join(format!("episode-{index}.rrd"))
}

/// Makes the output directory `dir` and its `failed/` folder, and checks that files can be written there, before
/// any work is done.
pub fn prepare_output(dir: &Path) -> Result<(), Error> {
    let failed = recordings_dir(dir);
    let unwritable = |source| Error::Write { path: failed.clone(), source };
    std::fs::create_dir_all(&failed).map_err(unwritable)?;
    crate::files::check_dir_writable(&failed).map_err(unwritable)
}

/// The files a batch output in `dir` writes: `episodes.jsonl` and `summary.json`.
pub fn output_files(dir: &Path) -> [PathBuf; 2] {
    [dir.join(EPISODES_FILE), dir.join(SUMMARY_FILE)]
}

/// The folder of a batch output's failed-episode recordings (where every `*.rrd` is replaced).
pub fn recordings_dir(dir: &Path) -> PathBuf {
    dir.join(FAILED_DIR)
}

/// Removes what an earlier batch wrote in `dir`, which would pass for this batch's output: `episodes.jsonl`,
/// `summary.json` and the regular files named `*.rrd` in `failed/` (anything else is left alone).
pub fn clear_output(dir: &Path) -> Result<(), Error> {
    let remove = |path: PathBuf| match std::fs::remove_file(&path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::Write { path, source: e }),
        _ => Ok(()),
    };
    let failed = recordings_dir(dir);
    let entries = std::fs::read_dir(&failed).map_err(|source| Error::Write { path: failed.clone(), source })?;
    for entry in entries.flatten() {
        if entry.path().extension().is_some_and(|x| x == "rrd") && entry.file_type().is_ok_and(|t| t.is_file()) {
            remove(entry.path())?;
        }
    }
    output_files(dir).into_iter().filter(|p| p.is_file()).try_for_each(remove)
}

/// Writes `file` in `dir` whole or not at all.
fn write_whole(dir: &Path, file: &str, text: &str) -> Result<(), Error> {
    let path = dir.join(file);
    crate::files::write_whole(&path, text).map_err(|source| Error::Write { path, source })
}

/// Writes `episodes.jsonl` (one line per episode, in episode order) and `summary.json` into `dir` (created), both
/// or neither.
pub fn write(dir: &Path, lines: &[EpisodeLine], summary: &Summary) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Write { path: dir.to_owned(), source })?;
    let mut text = String::new();
    for line in lines {
        text.push_str(&serde_json::to_string(line).expect("a line serialises"));
        text.push('\n');
    }
    write_whole(dir, EPISODES_FILE, &text)?;
    let summary = serde_json::to_string_pretty(summary).expect("a summary serialises") + "\n";
    write_whole(dir, SUMMARY_FILE, &summary).inspect_err(|_| {
        let _ = std::fs::remove_file(dir.join(EPISODES_FILE));
    })
}

/// `path` if it is a regular file (a FIFO would block the read, a device never end it).
fn regular_file(path: &Path) -> Result<&Path, Error> {
    let meta = std::fs::metadata(path).map_err(|source| Error::Read { path: path.to_owned(), source })?;
    if meta.is_file() {
        Ok(path)
    } else {
        let source = std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file");
        Err(Error::Read { path: path.to_owned(), source })
    }
}

/// Reads a batch output directory: its summary and episode lines, checked for shape (not yet against the other
/// shards: [`merge`]).
pub fn read(dir: &Path) -> Result<(Summary, Vec<EpisodeLine>), Error> {
    use std::io::{BufRead, Read};
    let path = dir.join(SUMMARY_FILE);
    let text =
        crate::files::read_input(regular_file(&path)?).map_err(|source| Error::Read { path: path.clone(), source })?;
    let bad_summary = |message: String| Error::BadSummary { path: path.clone(), message };
    let summary: Summary = serde_json::from_str(&text).map_err(|e| bad_summary(e.to_string()))?;
    let c = &summary.config;
    Shard::new(c.shard.index, c.shard.count).map_err(|e| bad_summary(format!("`config.shard`: {e}")))?;
    if c.episodes == 0 || c.episodes > MAX_EPISODES {
        return Err(bad_summary(format!("`config.episodes` {}: a batch has 1 to {MAX_EPISODES}", c.episodes)));
    }
    let path = dir.join(EPISODES_FILE);
    let read_error = |source| Error::Read { path: path.clone(), source };
    let bad_line = |line, message| Error::BadLine { path: path.clone(), line, message };
    let mut reader = std::io::BufReader::new(std::fs::File::open(regular_file(&path)?).map_err(read_error)?);
    let mut lines = Vec::new();
    let mut buffer = Vec::new();
    for n in 1.. {
        buffer.clear();
        if (&mut reader).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', &mut buffer).map_err(read_error)? == 0 {
            break;
        }
        if buffer.len() > MAX_LINE_BYTES {
            return Err(bad_line(n, format!("longer than {} MiB", MAX_LINE_BYTES >> 20)));
        }
        let line = std::str::from_utf8(&buffer).map_err(|e| bad_line(n, e.to_string()))?;
        if line.trim().is_empty() {
            continue;
        }
        if lines.len() == c.shard_len() {
            return Err(bad_line(n, format!("more lines than the shard's {} episodes", c.shard_len())));
        }
        lines.push(serde_json::from_str(line).map_err(|e| bad_line(n, e.to_string()))?);
    }
    Ok((summary, lines))
}

/// Combines shard outputs into what the unsharded batch writes: the lines in episode order and their summary
/// (wall time summed over the shards). Refuses shards of different batches, overlapping shards and an incomplete
/// set.
pub fn merge(dirs: &[PathBuf]) -> Result<(Vec<EpisodeLine>, Summary), Error> {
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
        let c = &summary.config;
        let mismatch = |what, ours: String, theirs: String| Error::Mismatched {
            first: first_dir.clone(),
            other: dir.clone(),
            what,
            ours,
            theirs,
        };
        let checks: [(&'static str, String, String); 11] = [
            ("search", format!("{:?}", c.search), format!("{:?}", reference.search)),
            ("task", c.task.clone(), reference.task.clone()),
            ("scene", c.scene.clone(), reference.scene.clone()),
            ("a task file of digest", c.task_digest.clone(), reference.task_digest.clone()),
            ("a scene file of digest", c.scene_digest.clone(), reference.scene_digest.clone()),
            ("a URDF of digest", c.urdf_digest.clone(), reference.urdf_digest.clone()),
            ("knock limit", c.knock_limit.to_string(), reference.knock_limit.to_string()),
            ("seed", c.seed.to_string(), reference.seed.to_string()),
            ("episodes", c.episodes.to_string(), reference.episodes.to_string()),
            ("shard count", c.shard.count.to_string(), reference.shard.count.to_string()),
            (
                "randomisation or replan limit",
                format!("{:?} {:?}", c.randomize, c.max_replans),
                format!("{:?} {:?}", reference.randomize, reference.max_replans),
            ),
        ];
        for (what, ours, theirs) in checks {
            if ours != theirs {
                return Err(mismatch(what, ours, theirs));
            }
        }
        // Whatever else a config holds (the checks above name the fields of today's).
        let unsharded = |c: &BatchConfig| BatchConfig { shard: Shard { index: 0, ..c.shard }, ..c.clone() };
        if unsharded(c) != unsharded(&reference) {
            return Err(mismatch("config", format!("{c:?}"), format!("{reference:?}")));
        }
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
        for line in shard_lines {
            if line.index >= c.episodes
                || !c.shard.contains(line.index)
                || line.seed != episode_seed(c.seed, line.index)
            {
                return Err(bad(format!(
                    "episode {} (seed {}) does not belong to shard {}/{} of seed {}",
                    line.index, line.seed, c.shard.index, c.shard.count, c.seed
                )));
            }
            if let Some(other) = owner.insert(line.index, dir.clone()) {
                if other == *dir {
                    return Err(bad(format!("episode {} is there twice", line.index)));
                }
                return Err(Error::Overlapping { first: other, other: dir.clone(), index: line.index });
            }
        }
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
    Ok((lines, summary))
}

/// Writes a merge into `dir`: what an earlier batch left there removed, then the shards' recordings of the failed
/// episodes copied (each whole), then `episodes.jsonl` and `summary.json`. On an error the recordings copied are
/// removed again, so that a merge that fails leaves no output that would pass for a batch's. Returns the recordings.
pub fn write_merged(
    dir: &Path,
    shards: &[PathBuf],
    lines: &[EpisodeLine],
    summary: &Summary,
) -> Result<Vec<PathBuf>, Error> {
    prepare_output(dir)?;
    clear_output(dir)?;
    let mut copied = Vec::new();
    let mut copy_all = || {
        for line in lines.iter().filter(|l| !l.success) {
            let found = shards.iter().map(|d| failed_recording(d, line.index)).find(|p| p.is_file());
            let Some(from) = found else { continue };
            let to = failed_recording(dir, line.index);
            crate::files::copy_whole(&from, &to).map_err(|source| Error::Copy { from, to: to.clone(), source })?;
            copied.push(to);
        }
        write(dir, lines, summary)
    };
    match copy_all() {
        Ok(()) => Ok(copied),
        Err(e) => {
            for path in &copied {
                let _ = std::fs::remove_file(path);
            }
            Err(e)
        }
    }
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
