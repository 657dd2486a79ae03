//! `ltl-twin batch`: randomised episodes of a task in parallel, their lines, summary and failed recordings.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::Instant;

use anyhow::Result;
use ltl_twin::api::{self, BatchOptions, BatchOutcome, Problem, RandomizeOverrides};
use ltl_twin::batch::{EpisodeLine, Shard};
use ltl_twin::episode::Replanning;

use super::args::{Budgets, SearchArg, from_one, search_progress, whole};
use super::render::{print_summary, progress_bar, search_done};
use super::{Signals, batch_exit_code};

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct BatchArgs {
    #[command(subcommand)]
    pub merge: Option<BatchCommand>,
    /// The task file (TOML).
    #[arg(required = true)]
    task: Option<PathBuf>,
    /// The scene file; by default the one the task file names.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Episodes in the whole batch (all shards together).
    #[arg(long, required = true, value_name = "N", value_parser = from_one)]
    episodes: Option<usize>,
    /// The batch's seed: episode i has seed S + i.
    #[arg(long, default_value_t = 0, value_name = "S", value_parser = whole::<u64>)]
    seed: u64,
    /// Worker threads. Default: one per core.
    #[arg(long, value_name = "T", value_parser = whole::<usize>)]
    threads: Option<usize>,
    /// Run only shard K of M (0-based): the episodes i with i mod M = K.
    #[arg(long, value_name = "K/M")]
    shard: Option<String>,
    /// Output directory: episodes.jsonl, summary.json, failed/episode-<i>.rrd. Default runs/<task>.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The search algorithm of the first plan (replans use A*).
    #[arg(long, value_enum, default_value_t = SearchArg::Astar)]
    search: SearchArg,
    #[command(flatten)]
    budgets: Budgets,
    /// Run every episode open loop: no replanning.
    #[arg(long, conflicts_with = "max_replans")]
    no_replan: bool,
    /// At most this many replans per episode.
    #[arg(long, default_value_t = 8, value_name = "N", value_parser = whole::<usize>)]
    max_replans: usize,
    /// A cuboid no action moved that moves farther than this fails the run as `knocked` (m).
    #[arg(long, default_value_t = 0.01, value_name = "M")]
    knock_limit: f64,
    /// Override the scene's `randomize.start_offset` (m).
    #[arg(long, value_name = "M")]
    start_offset: Option<f64>,
    /// Override the scene's `randomize.start_yaw` (rad).
    #[arg(long, value_name = "RAD")]
    start_yaw: Option<f64>,
    /// Override the scene's `randomize.mass_scale`: LOW,HIGH.
    #[arg(long, value_name = "LOW,HIGH")]
    mass_scale: Option<String>,
    /// Override the scene's `randomize.friction_scale`: LOW,HIGH.
    #[arg(long, value_name = "LOW,HIGH")]
    friction_scale: Option<String>,
    /// Override the scene's `randomize.interference_rate` (probability per action).
    #[arg(long, value_name = "P")]
    interference_rate: Option<f64>,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Subcommand, Debug)]
pub enum BatchCommand {
    /// Combine the output directories of a batch's shards into the files one unsharded run writes.
    Merge(super::merge::MergeArgs),
}

impl BatchArgs {
    /// The batch's options: the text forms (shard, ranges) parsed, in the order the checks have always run.
    fn options(&self, problem: &Problem, signals: &Signals) -> Result<BatchOptions> {
        let shard = self.shard.as_deref().map(api::parse_shard).transpose()?.unwrap_or(Shard::ALL);
        api::check_threads(self.threads)?;
        let range = |option, text: &Option<String>| text.as_deref().map(|t| api::parse_range(option, t)).transpose();
        let randomize = RandomizeOverrides {
            start_offset: self.start_offset,
            start_yaw: self.start_yaw,
            mass_scale: range("--mass-scale", &self.mass_scale)?,
            friction_scale: range("--friction-scale", &self.friction_scale)?,
            interference_rate: self.interference_rate,
        };
        Ok(BatchOptions {
            episodes: self.episodes.expect("clap requires --episodes"),
            seed: self.seed,
            threads: self.threads,
            shard,
            out: Some(self.out.clone().unwrap_or_else(|| api::default_batch_folder(problem))),
            search: self.search.into(),
            budgets: self.budgets.api(),
            search_progress: search_progress(),
            replanning: if self.no_replan { Replanning::Off } else { Replanning::On { limit: self.max_replans } },
            knock_limit: self.knock_limit,
            randomize,
            stop: Some(signals.flag()),
            clock: Instant::now,
        })
    }
}

pub fn batch(args: &BatchArgs, signals: &Signals) -> Result<ExitCode> {
    let task = args.task.as_deref().expect("clap requires the task");
    let problem = Problem::load(task, args.scene.as_deref())?;
    let options = args.options(&problem, signals)?;
    let out = options.out.clone().expect("the CLI always writes a folder");
    let prepared = api::prepare_batch(&problem, options);
    search_done();
    let prepared = prepared?;
    signals.arm();
    let bar = progress_bar(prepared.len(), "{bar:30} {pos}/{len} episodes  {msg}  {elapsed} (eta {eta})");
    let (done, succeeded) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let on_episode = |line: &EpisodeLine| {
        let n = done.fetch_add(1, Relaxed) + 1;
        let k = succeeded.fetch_add(usize::from(line.success), Relaxed) + usize::from(line.success);
        if let Some(bar) = &bar {
            bar.inc(1);
            bar.set_message(format!("{k}/{n} succeeded ({:.1} %)", 100.0 * k as f64 / n as f64));
        }
    };
    let outcome = prepared.execute(&on_episode)?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let result = match outcome {
        BatchOutcome::Interrupted { ran } => {
            let ran = if ran == 1 { "1 episode ran or was".to_string() } else { format!("{ran} episodes ran or were") };
            eprintln!("interrupted: {ran} cut short; nothing written to {}", out.display());
            return Ok(signals.exit_code());
        }
        BatchOutcome::Finished(result) => result,
    };
    for index in &result.differed {
        eprintln!("warning: episode {index} ran differently with the recorder; its recording may not show the failure");
    }
    print_summary(&result.summary, &out, args.json)?;
    for line in result.lines.iter().filter(|l| !l.success && !args.json) {
        let path = ltl_twin::batch::failed_recording(&out, line.index);
        if result.recordings.contains(&path) {
            outln!(
                "recorded:  {}: episode {} (seed {}) failed; recorded as it ran again",
                path.display(),
                line.index,
                line.seed
            );
        }
    }
    if let Some(e) = result.unwritten {
        return Err(e.into());
    }
    if result.recording_interrupted {
        eprintln!("interrupted: the batch's results are written; the failed episodes not yet recorded were not");
        return Ok(signals.exit_code());
    }
    Ok(batch_exit_code(&result.summary))
}
