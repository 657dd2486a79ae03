//! The commands of the binary. Only this layer prints, measures wall-clock time and uses `anyhow`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::SeqCst};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use ltl_twin::episode::{self, EpisodeOptions, Outcome, Replanning};
use ltl_twin::ltl::{self, Dfa, TranslateOptions, export};
use ltl_twin::scene::{self, Scene, TaskBindings, TaskSpec};
use ltl_twin::task::{self, Action, Location, Plan, PlanOptions, Search, SearchStats};
use serde_json::json;
use signal_hook::consts::{SIGINT, SIGTERM};
use std::io::IsTerminal;

/// Exit code of a run whose episode failed.
pub const EXIT_EPISODE_FAILED: u8 = 1;

/// The paper's Task 2, which a bare `ltl-twin` runs.
const DEFAULT_TASK: &str = "specs/task2.toml";

/// The default task, its scene and the JACO, built into the binary: a bare `ltl-twin` runs from any folder.
/// Files on disk are used whenever they are there or named.
const BUILTIN_TASK: &str = include_str!("../specs/task2.toml");
const BUILTIN_SCENE: &str = include_str!("../scenes/assistive_table.toml");
const BUILTIN_SCENE_PATH: &str = "scenes/assistive_table.toml";
const BUILTIN_URDF: &str = include_str!("../assets/jaco/jaco.urdf");

/// Exit code for input that cannot be used (bad files, bad formulas, unsatisfiable tasks).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Exit code of `run --expect` when an object is not where its golden says.
pub const EXIT_GOLDEN_MISMATCH: u8 = 3;

#[derive(Parser, Debug)]
#[command(
    name = "ltl-twin",
    version,
    about = "Plans pick-and-place tasks from co-safe LTL and runs them on a simulated JACO",
    after_help = "Without a command, ltl-twin runs the paper's Task 2 on the paper's scene (as `ltl-twin run`)."
)]
pub struct Cli {
    /// Without a command: `run`, on the paper's Task 2 (`specs/task2.toml`) and scene.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Translate a task's formula (or one given with --formula) to its minimal DFA.
    Dfa(DfaArgs),
    /// Plan a task on a scene: the shortest pick-and-place plan whose label trace satisfies the formula.
    Plan(PlanArgs),
    /// Plan a task and execute it in the physics twin, recording the run for Rerun.
    Run(RunArgs),
    /// Run many randomised episodes of a task in parallel (Monte Carlo), or merge the outputs of shards.
    Batch(BatchArgs),
}

#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct BatchArgs {
    #[command(subcommand)]
    merge: Option<BatchCommand>,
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

#[derive(Subcommand, Debug)]
enum BatchCommand {
    /// Combine the output directories of a batch's shards into the files one unsharded run writes.
    Merge(MergeArgs),
}

#[derive(clap::Args, Debug)]
struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Where to write the merged episodes.jsonl and summary.json.
    #[arg(long, required = true, value_name = "DIR")]
    out: PathBuf,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    /// The task file (TOML). Default: the paper's Task 2.
    task: Option<PathBuf>,
    /// The scene file; by default the one the task file names.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Where to write the recording. Default: recordings/<task>.rrd.
    #[arg(long, conflicts_with = "no_record")]
    out: Option<PathBuf>,
    /// Do not record.
    #[arg(long)]
    no_record: bool,
    /// Open the recording in the Rerun viewer (`rerun` on PATH) once it is written.
    #[arg(long, conflicts_with = "no_record")]
    view: bool,
    /// The search algorithm for planning.
    #[arg(long, value_enum, default_value_t = SearchArg::Astar)]
    search: SearchArg,
    #[command(flatten)]
    budgets: Budgets,
    /// Print the episode report as one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Slide an object as an action starts, to watch the run react: OBJECT@ACTION:DX,DY,DZ (metres), e.g.
    /// `salad@5:0.03,0,0`. Actions count from 1 over every action the run starts. May be repeated.
    #[arg(long, value_name = "OBJECT@ACTION:DX,DY,DZ")]
    nudge: Vec<String>,
    /// A person sets OBJECT down at the centre of REGION as action ACTION starts, e.g. `salad@4:cool`. May be
    /// repeated.
    #[arg(long = "move", value_name = "OBJECT@ACTION:REGION")]
    moves: Vec<String>,
    /// The held cuboid slips from the gripper halfway through action ACTION (a carry). May be repeated.
    #[arg(long = "drop", value_name = "ACTION")]
    drops: Vec<String>,
    /// Run the first plan open loop: no replanning when the world leaves it (for comparison).
    #[arg(long, conflicts_with = "max_replans")]
    no_replan: bool,
    /// At most this many replans per episode.
    #[arg(long, default_value_t = 8, value_name = "N", value_parser = whole::<usize>)]
    max_replans: usize,
    /// A cuboid no action moved that moves farther than this fails the run as `knocked` (m).
    #[arg(long, default_value_t = 0.01, value_name = "M")]
    knock_limit: f64,
    /// Write the final placement of every object to FILE (the golden format of tests/golden/).
    #[arg(long, value_name = "FILE")]
    write_golden: Option<PathBuf>,
    /// Compare the final placements with the golden FILE; exit 3 if any object is elsewhere.
    #[arg(long, value_name = "FILE")]
    expect: Option<PathBuf>,
    /// How far (m) an object may lie from its golden position under --expect.
    #[arg(long, default_value_t = 0.005, value_name = "METRES", requires = "expect")]
    tolerance: f64,
}

#[derive(clap::Args, Debug)]
struct PlanArgs {
    /// The task file (TOML).
    task: PathBuf,
    /// The scene file; by default the one the task file names.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The search algorithm.
    #[arg(long, value_enum, default_value_t = SearchArg::Astar)]
    search: SearchArg,
    #[command(flatten)]
    budgets: Budgets,
    /// Also count every node of the reachable abstraction (a full breadth-first search).
    #[arg(long)]
    full_abstraction: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// How much the translation of a formula may build before it stops with a clear error.
#[derive(clap::Args, Clone, Copy, Debug)]
struct TranslateBudgets {
    /// Stop translating the formula past this many DFA states (exit 2).
    #[arg(long, default_value_t = TranslateOptions::default().max_states, value_name = "N", value_parser = from_one)]
    max_states: usize,
    /// Stop translating once the DFA states found × letters (2^propositions) pass this many transition-table
    /// entries (exit 2); 20 million take about 240 MB.
    #[arg(long, default_value_t = TranslateOptions::default().max_table, value_name = "N", value_parser = from_one)]
    max_table: usize,
    /// Stop translating once the formula's residuals hold this many BDD nodes (exit 2); 4 million take about
    /// 320 MB.
    #[arg(long, default_value_t = TranslateOptions::default().max_bdd_nodes, value_name = "N", value_parser = from_one)]
    max_bdd_nodes: usize,
}

impl Default for TranslateBudgets {
    fn default() -> Self {
        let TranslateOptions { max_states, max_table, max_bdd_nodes, .. } = TranslateOptions::default();
        TranslateBudgets { max_states, max_table, max_bdd_nodes }
    }
}

impl TranslateBudgets {
    fn options(&self) -> TranslateOptions {
        let TranslateBudgets { max_states, max_table, max_bdd_nodes } = *self;
        TranslateOptions { max_states, max_table, max_bdd_nodes, ..TranslateOptions::default() }
    }
}

/// How much work translation and search may do before they stop with a clear error.
#[derive(clap::Args, Clone, Copy, Debug)]
struct Budgets {
    #[command(flatten)]
    translate: TranslateBudgets,
    /// Stop the product search past this many product nodes (exit 2); 50 million take about 3 GB.
    #[arg(long, default_value_t = PlanOptions::default().max_nodes, value_name = "N", value_parser = from_one)]
    max_nodes: usize,
}

impl Default for Budgets {
    fn default() -> Self {
        Budgets { translate: TranslateBudgets::default(), max_nodes: PlanOptions::default().max_nodes }
    }
}

impl Budgets {
    fn translate(&self) -> TranslateOptions {
        self.translate.options()
    }

    fn plan(&self, search: SearchArg) -> PlanOptions {
        let progress = std::io::stderr().is_terminal().then_some(search_progress as fn(&SearchStats));
        PlanOptions { search: search.into(), max_nodes: self.max_nodes, progress }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SearchArg {
    Dijkstra,
    Astar,
}

impl From<SearchArg> for Search {
    fn from(s: SearchArg) -> Search {
        match s {
            SearchArg::Dijkstra => Search::Dijkstra,
            SearchArg::Astar => Search::AStar,
        }
    }
}

#[derive(clap::Args, Debug)]
#[group(id = "input", required = true, multiple = false)]
struct DfaArgs {
    /// A task file (TOML); its formula is translated.
    #[arg(group = "input")]
    task: Option<PathBuf>,
    /// A formula in Spot syntax, instead of a task file.
    #[arg(long, group = "input")]
    formula: Option<String>,
    /// What to print.
    #[arg(long, value_enum, default_value_t = DfaFormat::Stats)]
    format: DfaFormat,
    /// Print one JSON object: the statistics, plus the DOT or HOA text when --format asks for it.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    budgets: TranslateBudgets,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum DfaFormat {
    Stats,
    Dot,
    Hoa,
}

/// A duration in µs, to the nanosecond (`32.337`, where `as_secs_f64() * 1e6` printed `32.336999999999996`).
fn micros(d: std::time::Duration) -> f64 {
    d.as_nanos() as f64 / 1e3
}

/// A count or seed: a whole number from 0 (clap's own message for `-1` or `2.5` is "invalid digit found in string").
fn whole<T: std::str::FromStr>(text: &str) -> Result<T, String> {
    text.parse().map_err(|_| "expected a whole number: 0, 1, 2, … (at most 2^64 - 1)".to_string())
}

/// A budget or an episode count: a whole number from 1 (a budget of 0 would refuse every input).
fn from_one(text: &str) -> Result<usize, String> {
    match whole::<usize>(text) {
        Ok(n) if n > 0 => Ok(n),
        _ => Err("expected a whole number from 1".to_string()),
    }
}

/// The command line with each negative number given as a flag's value joined to its flag (`--knock-limit -1e-3` →
/// `--knock-limit=-1e-3`, also `-1,2` and `-1/2`), so that it reaches the flag's own check, which names the flag
/// and its range. Clap takes a value starting with `-` for a flag, and suggests `-- -1`, which makes it a
/// positional argument instead. Only flags that take a value are joined (`--json -1` stays two arguments, and
/// clap says that `-1` is unexpected). Nothing after a bare `--` is touched.
pub fn join_negative_values(args: impl IntoIterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let takes_value = value_flags(&<Cli as clap::CommandFactory>::command());
    let long_flag = |a: &str| a.strip_prefix("--").is_some_and(|name| takes_value.iter().any(|f| f == name));
    let negative = |v: &str| v.starts_with('-') && v.split([',', '/']).all(|part| part.parse::<f64>().is_ok());
    let mut joined = Vec::new();
    let mut args = args.into_iter().peekable();
    while let Some(arg) = args.next() {
        if arg == "--" {
            joined.push(arg);
            joined.extend(args);
            break;
        }
        let value = args.peek().and_then(|v| v.to_str()).filter(|v| negative(v)).map(str::to_owned);
        match (arg.to_str().filter(|a| long_flag(a)), value) {
            (Some(flag), Some(value)) => {
                joined.push(format!("{flag}={value}").into());
                args.next();
            }
            _ => joined.push(arg),
        }
    }
    joined
}

/// The long names of the flags that take a value, in `command` and its subcommands.
fn value_flags(command: &clap::Command) -> Vec<String> {
    let own = command.get_arguments().filter(|a| a.get_action().takes_values() && !a.is_positional());
    let mut names: Vec<String> = own.filter_map(|a| a.get_long().map(str::to_owned)).collect();
    names.extend(command.get_subcommands().flat_map(value_flags));
    names
}

/// A formula given on the command line that does not parse or is not co-safe.
#[derive(Debug, thiserror::Error)]
#[error("in --formula")]
struct FormulaArgError {
    formula: String,
    source: ltl::Error,
}

/// SIGINT and SIGTERM. Until [`Signals::arm`], either ends the process at once with 130 or 143 (translation and
/// search do not poll, and nothing has been written yet). Once armed, they are flags: the first stops a run at its
/// next control tick (its recording closed whole, exit 130 or 143); a second one ends the process at once, leaving
/// no partial file ([`ltl_twin::abandon_unfinished_outputs`]).
///
/// On Unix a thread of its own counts them, so that removing files is not work for a signal handler: each
/// delivery's handler sends one byte on a socket the thread reads (signal-hook's self-pipe), so two deliveries are
/// two bytes (signal-hook's iterator merged a signal still pending in its own flag). The kernel itself still merges
/// a signal sent again before the first was delivered (two `kill`s in a row to a process not yet scheduled): that
/// second one is never seen, and the first stops the run as usual. Elsewhere, or if the
/// thread cannot be started, the handlers themselves set the flags and end the process, leaving the partial files.
pub struct Signals {
    /// True until the run polls `stop`.
    idle: Arc<AtomicBool>,
    /// Set by either signal.
    stop: Arc<AtomicBool>,
    /// Set by SIGTERM (to tell the exit codes apart).
    term: Arc<AtomicBool>,
}

impl Signals {
    pub fn install() -> Signals {
        let signals = Signals {
            idle: Arc::new(AtomicBool::new(true)),
            stop: Arc::new(AtomicBool::new(false)),
            term: Arc::new(AtomicBool::new(false)),
        };
        // Registration fails only for signals that may not be handled; these two may. A signal's actions run in
        // the order they were registered: SIGTERM's flag is set before anything acts on it.
        let _ = signal_hook::flag::register(SIGTERM, Arc::clone(&signals.term));
        #[cfg(unix)]
        if signals.count_in_a_thread().is_ok() {
            return signals;
        }
        for (signal, code) in [(SIGINT, 130), (SIGTERM, 143)] {
            let _ = signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(&signals.idle));
            let _ = signal_hook::flag::register_conditional_shutdown(signal, code, Arc::clone(&signals.stop));
            let _ = signal_hook::flag::register(signal, Arc::clone(&signals.stop));
        }
        signals
    }

    /// Starts the thread that receives the signals (see [`Signals`]).
    #[cfg(unix)]
    fn count_in_a_thread(&self) -> std::io::Result<()> {
        use std::io::Read;
        let (mut received, sender) = std::os::unix::net::UnixStream::pair()?;
        let (idle, stop, term) = (Arc::clone(&self.idle), Arc::clone(&self.stop), Arc::clone(&self.term));
        let receive = move || {
            let mut byte = [0];
            while received.read_exact(&mut byte).is_ok() {
                if idle.load(SeqCst) || stop.swap(true, SeqCst) {
                    ltl_twin::abandon_unfinished_outputs();
                    std::process::exit(if term.load(SeqCst) { 143 } else { 130 });
                }
            }
        };
        std::thread::Builder::new().name("signals".into()).spawn(receive)?;
        for signal in [SIGINT, SIGTERM] {
            signal_hook::low_level::pipe::register(signal, sender.try_clone()?)?;
        }
        Ok(())
    }

    /// From now on a signal stops the run at its next control tick instead of ending the process: call it just
    /// before the run creates its outputs.
    fn arm(&self) {
        self.idle.store(false, SeqCst);
    }

    fn stopped(&self) -> bool {
        self.stop.load(SeqCst)
    }

    /// 143 after SIGTERM, 130 after SIGINT.
    fn exit_code(&self) -> ExitCode {
        ExitCode::from(if self.term.load(SeqCst) { 143 } else { 130 })
    }
}

pub fn run(cli: &Cli, signals: &Signals) -> Result<ExitCode> {
    match &cli.command {
        Some(Command::Dfa(args)) => dfa(args),
        Some(Command::Plan(args)) => plan(args),
        Some(Command::Run(args)) => run_episode(args, signals),
        None => {
            // `ltl-twin run` with every default, as clap gives them (so that they are written once).
            let Cli { command: Some(Command::Run(defaults)) } = Cli::parse_from(["ltl-twin", "run"]) else {
                unreachable!("`run` parses as the run command")
            };
            run_episode(&defaults, signals)
        }
        Some(Command::Batch(args)) => match &args.merge {
            Some(BatchCommand::Merge(m)) => batch_merge(m, signals),
            None => batch(args, signals),
        },
    }
}

fn dfa(args: &DfaArgs) -> Result<ExitCode> {
    let (text, formula, source) = match (&args.task, &args.formula) {
        (Some(path), _) => {
            let task = TaskSpec::load(path)?;
            (task.formula_text, task.formula, path.display().to_string())
        }
        (None, Some(text)) => {
            let formula =
                ltl::parse_co_safe(text).map_err(|source| FormulaArgError { formula: text.clone(), source })?;
            (text.clone(), formula, "--formula".to_string())
        }
        (None, None) => unreachable!("clap requires a task or --formula"),
    };
    let started = Instant::now();
    let dfa = Dfa::translate(&formula, &args.budgets.options())
        .with_context(|| format!("{source}: translating its formula"))?;
    let translate_us = micros(started.elapsed());
    let stats = dfa.stats();
    let rendered = match args.format {
        DfaFormat::Stats => None,
        DfaFormat::Dot => Some(("dot", export::to_dot(&dfa, &text))),
        DfaFormat::Hoa => Some(("hoa", export::to_hoa(&dfa, &text))),
    };
    if args.json {
        let mut json = serde_json::json!({
            "formula": text,
            "propositions": dfa.propositions(),
            "states": stats.states,
            "edges": stats.edges,
            "accepting_states": stats.accepting_states,
            "translate_us": translate_us,
        });
        if let Some((key, body)) = rendered {
            json[key] = body.into();
        }
        println!("{json}");
    } else if let Some((_, body)) = rendered {
        print!("{body}");
    } else {
        println!("formula:          {text}");
        println!("propositions:     {}", dfa.propositions().join(", "));
        println!("states:           {}", stats.states);
        println!("edges:            {}", stats.edges);
        println!("accepting states: {}", stats.accepting_states);
        println!("translated in     {translate_us:.1} µs");
    }
    Ok(ExitCode::SUCCESS)
}

/// A task, the scene it runs on (`--scene` or the task's own), and its bindings resolved against that scene.
fn load_problem(
    task_path: &std::path::Path,
    scene_path: Option<&std::path::Path>,
) -> Result<(TaskSpec, Scene, TaskBindings)> {
    let task = TaskSpec::load(task_path)?;
    let scene = match (scene_path, &task.scene) {
        (Some(path), _) => Scene::load(path)?,
        (None, Some(path)) => {
            Scene::load(path).with_context(|| format!("{}: `scene`: the scene the task names", task_path.display()))?
        }
        (None, None) => anyhow::bail!(
            "{}: the task names no scene; give one with --scene or set `scene = \"…\"` in the task file",
            task_path.display()
        ),
    };
    let bindings = scene.bind(&task)?;
    Ok((task, scene, bindings))
}

/// The task's plan on the scene; a task no plan satisfies (or that exceeds the budget) is bad input, named by its
/// file (exit 2).
fn plan_task(
    task: &TaskSpec,
    scene: &Scene,
    bindings: &TaskBindings,
    dfa: &Dfa,
    options: &PlanOptions,
) -> Result<Plan> {
    let plan = task::plan(scene, bindings, dfa, options).with_context(|| task.path.display().to_string());
    if let Some(bar) = SEARCH_PROGRESS.get() {
        bar.finish_and_clear();
    }
    plan
}

/// The spinner of a long search, on a terminal (made at the first progress call).
static SEARCH_PROGRESS: std::sync::OnceLock<indicatif::ProgressBar> = std::sync::OnceLock::new();

fn search_progress(stats: &SearchStats) {
    let bar = SEARCH_PROGRESS.get_or_init(|| {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        bar
    });
    bar.set_message(format!(
        "searching the product: {} nodes generated, {} settled, {} MiB (budget --max-nodes)",
        stats.product_nodes_generated,
        stats.product_nodes_settled,
        stats.memory_bytes >> 20
    ));
}

fn location_name(scene: &Scene, location: Location) -> String {
    match location {
        Location::Transit => "gripper".to_string(),
        other => other.describe(scene),
    }
}

fn action_json(scene: &Scene, action: &Action) -> serde_json::Value {
    let text = action.describe(scene);
    match *action {
        Action::Move { to } => json!({"kind": "move", "to": location_name(scene, to), "text": text}),
        Action::Grasp { object, at } => json!({
            "kind": "grasp", "object": scene.object(object).name, "region": location_name(scene, at), "text": text
        }),
        Action::Carry { object, to } => json!({
            "kind": "carry", "object": scene.object(object).name, "to": location_name(scene, to), "text": text
        }),
        Action::Place { object, region } => json!({
            "kind": "place", "object": scene.object(object).name, "region": scene.region(region).name, "text": text
        }),
    }
}

fn final_locations(scene: &Scene, plan: &Plan) -> serde_json::Map<String, serde_json::Value> {
    scene
        .object_ids()
        .map(|o| (scene.object(o).name.clone(), location_name(scene, plan.final_locations()[o.index()]).into()))
        .collect()
}

fn plan(args: &PlanArgs) -> Result<ExitCode> {
    let (task, scene, bindings) = load_problem(&args.task, args.scene.as_deref())?;
    let started = Instant::now();
    let dfa = translate_task(&task, &args.budgets)?;
    let dfa_time = started.elapsed();
    let dfa_us = micros(dfa_time);
    let options = args.budgets.plan(args.search);
    let searched = Instant::now();
    let plan = plan_task(&task, &scene, &bindings, &dfa, &options)?;
    let search_time = searched.elapsed();
    let search_us = micros(search_time);
    task::verify(&scene, &bindings, &task.formula, &plan).context("the plan failed its own verification (a bug)")?;
    let abstraction_nodes = match args.full_abstraction {
        false => None,
        true => Some(task::Abstraction::new(&scene).reachable_node_count(options.max_nodes).ok_or_else(|| {
            anyhow::anyhow!(
                "--full-abstraction: the reachable abstraction has more than {} nodes, the --max-nodes budget; raise \
                 --max-nodes, or count it on a scene with fewer objects or regions",
                options.max_nodes
            )
        })?),
    };
    let dfa_stats = dfa.stats();
    let accepted = plan.nodes.last().is_some_and(|n| dfa.is_accepting(n.dfa_state));
    if args.json {
        let out = json!({
            "task": task.name,
            "scene": scene.name,
            "search": options.search,
            "accepted": accepted,
            "verified": true,
            "cost": plan.cost,
            "steps": plan.actions.iter().map(|a| action_json(&scene, &a.action)).collect::<Vec<_>>(),
            "nodes": plan.nodes.len(),
            "final_locations": final_locations(&scene, &plan),
            "label_trace": plan.label_trace(),
            "dfa_states": plan.nodes.iter().map(|n| n.dfa_state.0).collect::<Vec<_>>(),
            "stats": {
                "product_nodes_generated": plan.stats.product_nodes_generated,
                "product_nodes_settled": plan.stats.product_nodes_settled,
                "memory_bytes": plan.stats.memory_bytes,
                "dfa_states": dfa_stats.states,
                "dfa_edges": dfa_stats.edges,
                "abstraction_nodes": abstraction_nodes,
                "dfa_us": dfa_us,
                "search_us": search_us,
                "plan_us": micros(dfa_time + search_time),
            },
        });
        println!("{out}");
        return Ok(ExitCode::SUCCESS);
    }
    println!("task:   {} ({})", task.name, task.formula_text);
    if let Some(sentence) = &task.sentence {
        println!("        \"{sentence}\"");
    }
    println!("scene:  {} ({} regions, {} objects)", scene.name, scene.regions().len(), scene.objects().len());
    println!(
        "plan:   {} actions over {} abstraction nodes, cost {:.3}",
        plan.actions.len(),
        plan.nodes.len(),
        plan.cost
    );
    for (i, a) in plan.actions.iter().enumerate() {
        println!("  {:>2}. {}", i + 1, a.action.describe(&scene));
    }
    let finals: Vec<String> = final_locations(&scene, &plan)
        .iter()
        .map(|(o, l)| format!("{o} → {}", l.as_str().unwrap_or_default()))
        .collect();
    println!("final:  {}", finals.join(", "));
    println!("dfa:    {} states, {} edges, {dfa_us:.0} µs", dfa_stats.states, dfa_stats.edges);
    println!(
        "search: {}, {} product nodes generated, {} settled, {:.2} ms, {:.1} MiB",
        options.search.name(),
        plan.stats.product_nodes_generated,
        plan.stats.product_nodes_settled,
        search_us / 1e3,
        plan.stats.memory_bytes as f64 / (1 << 20) as f64
    );
    if let Some(n) = abstraction_nodes {
        println!("abstraction: {n} reachable nodes");
    }
    println!("verified: every step obeys the abstraction and the label trace satisfies the formula");
    Ok(ExitCode::SUCCESS)
}

/// The error for a terminal: the message chain, and a caret under the part of a formula that is wrong.
pub fn describe_error(error: &anyhow::Error) -> String {
    let mut text = format!("error: {error:#}");
    let spanned = if let Some(scene::Error::Formula { formula, source, .. }) = error.downcast_ref::<scene::Error>() {
        Some((formula, &**source))
    } else {
        error.downcast_ref::<FormulaArgError>().map(|e| (&e.formula, &e.source))
    };
    if let Some((formula, source)) = spanned
        && let Some(span) = source.span()
    {
        for line in ltl::caret_lines(formula, span).lines() {
            text.push_str("\n  ");
            text.push_str(line);
        }
    }
    text
}

/// Observers side by side: the recorder and the progress bar.
struct Observers {
    recorder: Option<ltl_twin::record::Recorder>,
    progress: Option<indicatif::ProgressBar>,
    actions: usize,
}

impl episode::Observer for Observers {
    fn on_tick(&mut self, frame: &episode::Frame) {
        if let Some(r) = &mut self.recorder {
            r.on_tick(frame);
        }
        if let Some(p) = &self.progress
            && self.actions > 0
        {
            p.set_message(format!("action {}/{}, sim {:.1} s", frame.action + 1, self.actions, frame.time));
        }
    }

    fn on_event(&mut self, time: f64, event: &episode::Event) {
        if let Some(r) = &mut self.recorder {
            r.on_event(time, event);
        }
        match (&self.progress, event) {
            (Some(p), episode::Event::ActionFinished { .. }) => p.inc(1),
            // A new plan: the actions done so far and the new plan's.
            (Some(p), episode::Event::Replanned(r)) => {
                self.actions = r.after_action + r.plan.len();
                p.set_length(self.actions as u64);
            }
            _ => {}
        }
    }

    fn on_finish(
        &mut self,
        time: f64,
        observation: &ltl_twin::sim::Observation,
        kinematics: &ltl_twin::robot::KinematicsData,
    ) {
        if let Some(r) = &mut self.recorder {
            r.on_finish(time, observation, kinematics);
        }
    }
}

/// `ACTION` (1-based, as the user counts) → the 0-based action number.
fn parse_action(flag: &str, text: &str, action: &str, usage: &str) -> Result<usize> {
    match action.trim().parse::<usize>() {
        Ok(n) if n > 0 => Ok(n - 1),
        _ => anyhow::bail!("{flag} `{text}`: `{action}` is not an action number (they count from 1); expected {usage}"),
    }
}

fn parse_object(flag: &str, text: &str, scene: &Scene, name: &str) -> Result<scene::ObjectId> {
    scene.find_object(name).ok_or_else(|| {
        let known: Vec<&str> = scene.objects().iter().map(|o| o.name.as_str()).collect();
        anyhow::anyhow!("{flag} `{text}`: the scene has no object `{name}` (objects: {})", known.join(", "))
    })
}

/// The interference flags of `run`, each parsed and checked against the plan before anything runs.
fn parse_disturbances(args: &RunArgs, scene: &Scene, plan: &Plan) -> Result<Vec<episode::Disturbance>> {
    use episode::{Disturbance, Interference};
    let mut out = Vec::new();
    const NUDGE: &str = "OBJECT@ACTION:DX,DY,DZ, e.g. salad@5:0.03,0,0";
    for text in &args.nudge {
        let bad = || anyhow::anyhow!("--nudge `{text}`: expected {NUDGE}");
        let (object, rest) = text.rsplit_once('@').ok_or_else(bad)?;
        let (action, delta) = rest.split_once(':').ok_or_else(bad)?;
        let object = parse_object("--nudge", text, scene, object)?;
        let action = parse_action("--nudge", text, action, NUDGE)?;
        let values: Vec<f64> =
            delta.split(',').map(|v| v.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let [dx, dy, dz] = values[..] else { return Err(bad()) };
        out.push((
            "--nudge",
            text,
            Disturbance { action, interference: Interference::Nudge { object, delta: [dx, dy, dz] } },
        ));
    }
    const MOVE: &str = "OBJECT@ACTION:REGION, e.g. salad@4:cool";
    for text in &args.moves {
        let bad = || anyhow::anyhow!("--move `{text}`: expected {MOVE}");
        let (object, rest) = text.rsplit_once('@').ok_or_else(bad)?;
        let (action, region) = rest.split_once(':').ok_or_else(bad)?;
        let object = parse_object("--move", text, scene, object)?;
        let action = parse_action("--move", text, action, MOVE)?;
        let region = scene.find_region(region).ok_or_else(|| {
            let known: Vec<&str> = scene.regions().iter().map(|r| r.name.as_str()).collect();
            anyhow::anyhow!("--move `{text}`: the scene has no region `{region}` (regions: {})", known.join(", "))
        })?;
        out.push(("--move", text, Disturbance { action, interference: Interference::Move { object, region } }));
    }
    for text in &args.drops {
        let action = parse_action("--drop", text, text, "ACTION, e.g. --drop 6")?;
        out.push(("--drop", text, Disturbance { action, interference: Interference::Drop }));
    }
    for (flag, text, d) in &out {
        d.check_values(scene).map_err(|reason| anyhow::anyhow!("{flag} `{text}`: {reason}"))?;
    }
    let disturbances: Vec<Disturbance> = out.iter().map(|(_, _, d)| *d).collect();
    // What is left is about the plan's actions.
    if let Err((i, reason)) = episode::check_all(scene, plan, &disturbances) {
        let (flag, text, _) = out[i];
        anyhow::bail!("{flag} `{text}`: {reason} (`ltl-twin plan` lists the plan's actions)");
    }
    Ok(disturbances)
}

/// The default problem when its files are not on disk here: the built-in task, the named or built-in scene, and
/// whether the scene is the built-in one (whose URDF is built in too).
fn builtin_problem(scene_path: Option<&std::path::Path>) -> Result<(TaskSpec, Scene, TaskBindings, bool)> {
    let task = TaskSpec::parse(BUILTIN_TASK, std::path::Path::new(DEFAULT_TASK))?;
    let (scene, builtin) = match scene_path {
        Some(path) => (Scene::load(path)?, false),
        None => (Scene::parse(BUILTIN_SCENE, std::path::Path::new(BUILTIN_SCENE_PATH))?, true),
    };
    let bindings = scene.bind(&task)?;
    Ok((task, scene, bindings, builtin))
}

fn run_episode(args: &RunArgs, signals: &Signals) -> Result<ExitCode> {
    let task_path = args.task.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_TASK));
    let builtin = args.task.is_none() && !task_path.exists();
    let (task, scene, bindings, builtin_scene) = if builtin {
        builtin_problem(args.scene.as_deref())?
    } else {
        let (task, scene, bindings) = load_problem(&task_path, args.scene.as_deref())?;
        (task, scene, bindings, false)
    };
    let out = (!args.no_record).then(|| {
        args.out.clone().unwrap_or_else(|| PathBuf::from(format!("recordings/{}.rrd", file_name(&task.name))))
    });
    if let Some(out) = &out {
        ltl_twin::record::check_writable(out)?;
    }
    let golden = match args.expect.as_deref() {
        Some(path) => {
            let golden = episode::Golden::load(path)?;
            golden.check_scene(path, &scene)?;
            Some(golden)
        }
        None => None,
    };
    if let Some(path) = &args.write_golden {
        // Refused now rather than after the run, and never a directory or a special file.
        ltl_twin::record::check_writable(path).with_context(|| "--write-golden".to_string())?;
    }
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        anyhow::bail!("--tolerance {}: expected a distance in metres ≥ 0", args.tolerance);
    }
    let outputs = [("--out", out.as_deref()), ("--write-golden", args.write_golden.as_deref())];
    let inputs = [
        ("the task file", Some(task.path.as_path())),
        ("the scene file", Some(scene.path.as_path())),
        ("the robot's URDF", Some(scene.robot.urdf.as_path())),
        ("the --expect golden", args.expect.as_deref()),
    ];
    refuse_overwriting_inputs(&outputs, &inputs)?;
    let golden_target = args.write_golden.as_deref().and_then(canonical_target);
    if golden_target.is_some() && golden_target == out.as_deref().and_then(canonical_target) {
        anyhow::bail!("--write-golden: the same path as --out (the golden would replace the recording)");
    }
    let (model, arm) = scene_robot(&scene, builtin_scene)?;
    let planning = Instant::now();
    let dfa = translate_task(&task, &args.budgets)?;
    let plan = plan_task(&task, &scene, &bindings, &dfa, &args.budgets.plan(args.search))?;
    let planning_s = planning.elapsed().as_secs_f64();
    task::verify(&scene, &bindings, &task.formula, &plan).context("the plan failed its own verification (a bug)")?;
    let mut options = EpisodeOptions::for_scene(&scene);
    options.disturbances = parse_disturbances(args, &scene, &plan)?;
    options.replanning = if args.no_replan { Replanning::Off } else { Replanning::On { limit: args.max_replans } };
    options.knock_limit = knock_limit(args.knock_limit)?;
    options.clock = Some(Instant::now);
    options.stop = Some(Arc::clone(&signals.stop));

    let info = run_info(&task, &scene, &dfa, None);
    signals.arm();
    let recorder = match &out {
        Some(out) => {
            let mut recorder =
                ltl_twin::record::Recorder::create(out, &scene, &model, &arm, &info, Default::default())?;
            recorder.set_plan(&scene, &plan);
            Some(recorder)
        }
        None => None,
    };
    let progress = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(plan.actions.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} actions  {msg}").expect("a valid template"),
        );
        bar
    });
    let mut observers = Observers { recorder, progress, actions: plan.actions.len() };
    let started = Instant::now();
    let setup = episode::Setup { scene: &scene, model: &model, arm: &arm, bindings: &bindings, dfa: &dfa };
    let report = episode::run(&setup, &plan, &options, &mut observers)?;
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(p) = &observers.progress {
        p.finish_and_clear();
    }
    // A recording or golden that cannot be written (a full disk) is the run's error, given after its report.
    let mut unwritten: Option<anyhow::Error> = None;
    let recording = match observers.recorder.take().map(|r| r.finish()) {
        Some(Ok(path)) => Some(path),
        Some(Err(e)) => {
            unwritten = Some(e.into());
            None
        }
        None => None,
    };
    if let Some(r) = recording.as_deref().filter(|_| args.view) {
        open_viewer(r);
    }
    let rtf = report.sim_time_s / wall_s;
    match &args.write_golden {
        Some(path) if report.success => {
            if let Err(e) = episode::Golden::of(&report).save(path) {
                unwritten.get_or_insert(e.into());
            }
        }
        Some(path) => eprintln!("--write-golden: not written to {}: the episode failed", path.display()),
        None => {}
    }
    let code_or_unwritten = |code| unwritten.map_or(Ok(code), Err);
    let checks = golden.as_ref().map(|g| g.compare(&report, args.tolerance));
    let golden_ok = checks.as_ref().is_none_or(|c| c.iter().all(|row| row.ok));
    let code = match (report.success, golden_ok) {
        _ if signals.stopped() => signals.exit_code(),
        (false, _) => ExitCode::from(EXIT_EPISODE_FAILED),
        (true, false) => ExitCode::from(EXIT_GOLDEN_MISMATCH),
        (true, true) => ExitCode::SUCCESS,
    };
    if let Some(checks) = checks.as_ref().filter(|_| !golden_ok) {
        eprint!("{}", golden_table(checks, args.tolerance));
    }
    let recording_bytes = recording.as_ref().and_then(|p| std::fs::metadata(p).ok()).map(|m| m.len());
    if args.json {
        let finals: serde_json::Map<String, serde_json::Value> = report
            .final_objects
            .iter()
            .map(|o| {
                let placement = json!({"region": o.region, "held": o.held, "position": o.position, "yaw": o.yaw});
                (o.name.clone(), placement)
            })
            .collect();
        let mut value = serde_json::to_value(&report)?;
        value["task"] = task.name.clone().into();
        value["final_objects"] = finals.into();
        value["plan_length"] = plan.actions.len().into();
        value["planning_time_s"] = planning_s.into();
        value["wall_time_s"] = wall_s.into();
        value["real_time_factor"] = rtf.into();
        value["recording"] = recording.as_ref().map(|p| p.display().to_string()).into();
        value["recording_bytes"] = recording_bytes.into();
        if let Some(checks) = &checks {
            value["golden"] = serde_json::to_value(checks)?;
        }
        println!("{value}");
        return code_or_unwritten(code);
    }
    println!("task:      {} ({})", task.name, task.formula_text);
    println!("plan:      {} actions, planned in {:.1} ms", plan.actions.len(), planning_s * 1e3);
    for i in &report.interferences {
        match &i.skipped {
            None => println!("interfered: action {} at {:.1} s: {}", i.action, i.time_s, i.text),
            Some(why) => println!("skipped:   action {}: {} ({why})", i.action, i.text),
        }
    }
    let mut replans = report.replans.iter().peekable();
    while let Some(r) = replans.next_if(|r| r.after_action == 0) {
        print_replan(r);
    }
    for (i, a) in report.actions.iter().enumerate() {
        let mark = match (a.outcome, a.retried) {
            (Outcome::Finished, false) => "ok".to_string(),
            (Outcome::Finished, true) => "ok (grasp retried)".to_string(),
            (outcome, _) => format!("{outcome:?}"),
        };
        println!("  {:>2}. {:<32} {:>6.2} s  {mark}", i + 1, a.text, a.duration_s);
        while let Some(r) = replans.next_if(|r| r.after_action == i + 1) {
            print_replan(r);
        }
    }
    println!("time:      {:.1} s simulated in {:.2} s wall, {:.0}x real time", report.sim_time_s, wall_s, rtf);
    println!(
        "control:   {} ticks, {} QP failures, min clearance {:+.1} mm, {:.0} µs mean QP",
        report.qp.ticks,
        report.qp.infeasible + report.qp.failed,
        report.min_constraint_distance_m * 1e3,
        report.qp.mean_solver_time_us
    );
    let c = &report.contacts;
    println!(
        "contacts:  deepest {:.1} mm, {} unplanned touches, largest knock {:.1} mm{}, grasp slip {:.1} mm",
        c.max_penetration_m * 1e3,
        c.unplanned_touches,
        c.max_knock_m * 1e3,
        c.knocked_object.as_ref().filter(|_| c.max_knock_m >= 0.0005).map_or(String::new(), |o| format!(" ({o})")),
        c.max_grasp_slip_m * 1e3
    );
    for o in &report.final_objects {
        let p = o.position;
        let region = o.region.as_deref().unwrap_or(if o.held { "gripper" } else { "no region" });
        println!("  {:<6} {region:<11} at ({:.3}, {:.3}, {:.3})", o.name, p[0], p[1], p[2]);
    }
    if let Some(r) = &recording {
        println!(
            "recording: {} ({:.1} KiB); view it with `rerun {}`",
            r.display(),
            recording_bytes.unwrap_or(0) as f64 / 1024.0,
            shell_quoted(r)
        );
    }
    match &report.failure {
        None if report.replans.is_empty() => println!("success:   every action finished and the monitor accepts"),
        None => println!("success:   the monitor accepts, after {} replans", report.replans.len()),
        Some(why) => println!("FAILED:    {why} ({})", why.kind()),
    }
    code_or_unwritten(code)
}

fn print_replan(r: &episode::Replan) {
    let timing = r.planning_ms.map_or(String::new(), |ms| format!(" in {ms:.2} ms"));
    println!(
        "      replanned ({}) at {:.1} s{timing}: remaining cost {:.3} → {:.3}",
        r.cause.name(),
        r.time_s,
        r.old_remaining_cost,
        r.new_cost
    );
    for d in &r.differences {
        println!("        {d}");
    }
}

/// The per-object table of a golden comparison, for stderr.
fn golden_table(checks: &[episode::PlacementCheck], tolerance: f64) -> String {
    let mut out = format!("placements differ from the golden (tolerance {:.1} mm):\n", tolerance * 1e3);
    out.push_str(&format!("  {:<8} {:<24} {:<24} {:>10}\n", "object", "expected", "got", "distance"));
    let at = |region: &Option<String>, p: Option<[f64; 3]>| match p {
        Some(p) => format!("{} ({:.3}, {:.3})", region.as_deref().unwrap_or("no region"), p[0], p[1]),
        None => "missing".to_string(),
    };
    for c in checks {
        let got_region = c.got_region.clone().flatten();
        if c.expected[0].is_nan() {
            out.push_str(&format!(
                "  {:<8} {:<24} {:<24} {:>10}  <- not in the golden\n",
                c.object,
                "–",
                at(&got_region, c.got),
                "–"
            ));
            continue;
        }
        let mark = if c.ok { "" } else { "  <- differs" };
        out.push_str(&format!(
            "  {:<8} {:<24} {:<24} {:>7.1} mm{mark}\n",
            c.object,
            at(&c.expected_region, Some(c.expected)),
            at(&got_region, c.got),
            c.distance_m * 1e3
        ));
    }
    out
}

/// `LOW,HIGH` → `[low, high]`.
fn parse_range(flag: &str, text: &str) -> Result<[f64; 2]> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{flag} `{text}`: expected LOW,HIGH, e.g. 0.8,1.2"))?;
    match values[..] {
        [low, high] => Ok([low, high]),
        _ => anyhow::bail!("{flag} `{text}`: expected two numbers LOW,HIGH, e.g. 0.8,1.2"),
    }
}

fn parse_shard(text: &str) -> Result<ltl_twin::batch::Shard> {
    let bad = || anyhow::anyhow!("--shard `{text}`: expected K/M with 0 ≤ K < M, e.g. 0/4");
    let (k, m) = text.split_once('/').ok_or_else(bad)?;
    let (k, m) = (k.trim().parse().map_err(|_| bad())?, m.trim().parse().map_err(|_| bad())?);
    ltl_twin::batch::Shard::new(k, m).map_err(|_| bad())
}

fn batch(args: &BatchArgs, signals: &Signals) -> Result<ExitCode> {
    use ltl_twin::batch::{self, BatchConfig, Shard};
    let task_path = args.task.clone().expect("clap requires the task");
    let episodes = args.episodes.expect("clap requires --episodes");
    let (task, scene, bindings) = load_problem(&task_path, args.scene.as_deref())?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?.unwrap_or(Shard::ALL);
    if let Some(threads) = args.threads.filter(|t| !(1..=batch::MAX_THREADS).contains(t)) {
        anyhow::bail!("--threads {threads}: expected 1 to {} worker threads", batch::MAX_THREADS);
    }
    let mut randomize = scene.randomize.clone();
    // `-0` is 0: adding +0 turns -0.0 into 0.0 (and leaves every other number as it is), so that the shards of a
    // batch given `0` and `-0` merge.
    if let Some(v) = args.start_offset {
        randomize.start_offset = v + 0.0;
    }
    if let Some(v) = args.start_yaw {
        randomize.start_yaw = v + 0.0;
    }
    if let Some(v) = &args.mass_scale {
        randomize.mass_scale = parse_range("--mass-scale", v)?;
    }
    if let Some(v) = &args.friction_scale {
        randomize.friction_scale = parse_range("--friction-scale", v)?;
    }
    if let Some(v) = args.interference_rate {
        randomize.interference_rate = v + 0.0;
    }
    randomize.check().map_err(|(key, why)| anyhow::anyhow!("--{}: {why}", key.replace('_', "-")))?;
    if episodes > batch::MAX_EPISODES {
        anyhow::bail!("--episodes {episodes}: expected 1 to {}", batch::MAX_EPISODES);
    }
    if args.seed.checked_add(episodes as u64 - 1).is_none() {
        anyhow::bail!(
            "--seed {}: episode i has seed S + i, and the last of {episodes} episodes would pass 2^64 - 1; give a smaller \
             --seed",
            args.seed
        );
    }
    let knock = knock_limit(args.knock_limit)?;
    let (model, arm) = scene_robot(&scene, false)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("runs/{}", file_name(&task.name))));
    let mut lock = batch::prepare_output(&out)?;
    let inputs = [
        ("the task file", task.path.as_path()),
        ("the scene file", scene.path.as_path()),
        ("the robot's URDF", scene.robot.urdf.as_path()),
    ];
    let [episodes_file, summary_file] = batch::output_files(&out);
    let outputs = [("--out", Some(episodes_file.as_path())), ("--out", Some(summary_file.as_path()))];
    refuse_overwriting_inputs(&outputs, &inputs.map(|(what, path)| (what, Some(path))))?;
    let recordings = std::fs::canonicalize(batch::recordings_dir(&out))?;
    for (what, path) in inputs {
        let canonical = std::fs::canonicalize(path)?;
        if canonical.extension().is_some_and(|x| x == "rrd") && canonical.parent() == Some(recordings.as_path()) {
            anyhow::bail!(
                "--out {}: {what} ({}) is in its failed/ folder, whose .rrd files a batch replaces; give another \
                 --out",
                out.display(),
                path.display()
            );
        }
    }

    let dfa = translate_task(&task, &args.budgets)?;
    let plan = plan_task(&task, &scene, &bindings, &dfa, &args.budgets.plan(args.search))?;
    let mut base = EpisodeOptions::for_scene(&scene);
    base.replanning = if args.no_replan { Replanning::Off } else { Replanning::On { limit: args.max_replans } };
    base.knock_limit = knock;
    base.clock = Some(Instant::now);
    base.stop = Some(Arc::clone(&signals.stop));
    signals.arm();
    let config = BatchConfig {
        task: task.name.clone(),
        scene: scene.name.clone(),
        task_digest: task.digest.clone(),
        scene_digest: scene.digest.clone(),
        urdf_digest: model.digest().to_owned(),
        seed: args.seed,
        episodes,
        shard,
        randomize,
        max_replans: (!args.no_replan).then_some(args.max_replans),
        knock_limit: base.knock_limit,
        search: args.search.into(),
    };
    let setup = episode::Setup { scene: &scene, model: &model, arm: &arm, bindings: &bindings, dfa: &dfa };
    let count = config.shard_len();
    let progress = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(count as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} episodes  {msg}  {elapsed} (eta {eta})")
                .expect("a valid template"),
        );
        bar
    });
    let done = std::sync::atomic::AtomicUsize::new(0);
    let succeeded = std::sync::atomic::AtomicUsize::new(0);
    let on_episode = |line: &batch::EpisodeLine| {
        use std::sync::atomic::Ordering::Relaxed;
        let n = done.fetch_add(1, Relaxed) + 1;
        let k = succeeded.fetch_add(usize::from(line.success), Relaxed) + usize::from(line.success);
        if let Some(bar) = &progress {
            bar.inc(1);
            bar.set_message(format!("{k}/{n} succeeded ({:.1} %)", 100.0 * k as f64 / n as f64));
        }
    };
    let threads = args.threads.unwrap_or_else(default_threads);
    let started = Instant::now();
    let lines = batch::run(&setup, &plan, &base, &config, Some(threads), &on_episode)?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(bar) = &progress {
        bar.finish_and_clear();
    }
    if signals.stopped() {
        // Interrupted episodes are no results: nothing is written that would pass for a batch, and an earlier
        // batch's output in the folder stays as it was.
        eprintln!("interrupted: {} episodes ran or were cut short; nothing written to {}", lines.len(), out.display());
        return Ok(signals.exit_code());
    }
    let summary = batch::summarize(&config, &lines, Some(wall), Some(threads));
    lock.keep();
    batch::write(&out, &lines, &summary)?;
    // An earlier batch's recordings in the folder would pass for this one's.
    batch::clear_recordings(&out)?;
    // Episodes are deterministic: a failed one runs again, the same, with the recorder.
    let mut recordings = Vec::new();
    // A recording that cannot be written (a full disk) ends the recording, and is the batch's error after its
    // summary: the results are written already.
    let mut record_failures = || -> Result<()> {
        for line in lines.iter().filter(|l| !l.success) {
            if signals.stopped() {
                break;
            }
            let path = batch::failed_recording(&out, line.index);
            let info = run_info(&task, &scene, &dfa, Some(line.seed));
            let mut recorder =
                ltl_twin::record::Recorder::create(&path, &scene, &model, &arm, &info, Default::default())?;
            recorder.set_plan(&scene, &plan);
            let again =
                batch::run_episode(&setup, &plan, &base, &config.randomize, line.index, config.seed, &mut recorder)?;
            if signals.stopped() {
                // An interrupted re-run does not show the failure: its recording is dropped, not kept under the
                // failed episode's name.
                break;
            }
            recordings.push(recorder.finish()?);
            let timeless = |l: &batch::EpisodeLine| batch::EpisodeLine { wall_time_s: None, ..l.clone() };
            if timeless(&again) != timeless(line) {
                eprintln!(
                    "warning: episode {} ran differently with the recorder; its recording may not show the failure",
                    line.index
                );
            }
        }
        Ok(())
    };
    let recorded = record_failures();
    print_summary(&summary, &out, args.json)?;
    for r in recordings.iter().filter(|_| !args.json) {
        println!("recorded:  {} (a failed episode, run again)", r.display());
    }
    recorded?;
    if signals.stopped() {
        eprintln!("interrupted: the batch's results are written; the failed episodes not yet recorded were not");
        return Ok(signals.exit_code());
    }
    Ok(if summary.successes == summary.episodes { ExitCode::SUCCESS } else { ExitCode::from(EXIT_EPISODE_FAILED) })
}

/// One worker per core, as rayon would.
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn batch_merge(args: &MergeArgs, signals: &Signals) -> Result<ExitCode> {
    let merged = ltl_twin::batch::merge(&args.dirs)?;
    // The shards' recordings of this batch's failed episodes come along.
    signals.arm();
    let Some(recordings) = ltl_twin::batch::write_merged(&args.out, &merged, &|| signals.stopped())? else {
        eprintln!("interrupted: nothing written to {}; what was there is as it was", args.out.display());
        return Ok(signals.exit_code());
    };
    print_summary(&merged.summary, &args.out, args.json)?;
    for r in recordings.iter().filter(|_| !args.json) {
        println!("recorded:  {} (copied from its shard)", r.display());
    }
    // A shard interrupted while it recorded its failures lacks some recordings: say which, rather than nothing.
    let unrecorded: Vec<String> = (merged.lines.iter().filter(|l| !l.success))
        .filter(|l| !recordings.contains(&ltl_twin::batch::failed_recording(&args.out, l.index)))
        .map(|l| l.index.to_string())
        .collect();
    if !unrecorded.is_empty() {
        eprintln!(
            "warning: the shards hold no recording of failed episodes {} (a shard interrupted while it recorded them?)",
            unrecorded.join(", ")
        );
    }
    let summary = merged.summary;
    Ok(if summary.successes == summary.episodes { ExitCode::SUCCESS } else { ExitCode::from(EXIT_EPISODE_FAILED) })
}

fn print_summary(s: &ltl_twin::batch::Summary, out: &std::path::Path, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(s)?);
        return Ok(());
    }
    let c = &s.config;
    let shard = if c.shard.count > 1 { format!(", shard {}/{}", c.shard.index, c.shard.count) } else { String::new() };
    println!("batch:     {} on {}, seed {}, {} episodes{shard}", c.task, c.scene, c.seed, s.episodes);
    match s.success_rate {
        Some(rate) => println!(
            "success:   {}/{} = {:.1} % (95 % Wilson interval {:.1}–{:.1} %)",
            s.successes,
            s.episodes,
            rate * 100.0,
            s.success_rate_95[0] * 100.0,
            s.success_rate_95[1] * 100.0
        ),
        None => {
            println!("success:   no episodes in this shard ({} episodes over {} shards)", c.episodes, c.shard.count)
        }
    }
    for (kind, n) in &s.failures_by_kind {
        println!("  failed:  {n} × {kind}");
    }
    let mm = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.1}", v * 1e3));
    println!(
        "placement: distance from region centre p50 {} mm, p95 {} mm, max {} mm",
        mm(s.placement_error_m.p50),
        mm(s.placement_error_m.p95),
        mm(s.placement_error_m.max)
    );
    let clearance = s.min_clearance_m.map_or("–".to_string(), |c| format!("{:+.1} mm", c * 1e3));
    println!("clearance: smallest {clearance}; {} replans in all", s.replans);
    println!(
        "contacts:  deepest {} mm, largest knock {} mm, {} unplanned touches in all",
        mm(s.max_penetration_m),
        mm(s.max_knock_m),
        s.unplanned_touches
    );
    if let (Some(wall), Some(rate)) = (s.wall_time_s, s.episodes_per_minute) {
        let threads = s.threads.map_or(String::new(), |t| format!(" on {t} threads"));
        println!(
            "time:      {:.1} s simulated in {wall:.1} s wall{threads}, {rate:.1} episodes per minute",
            s.sim_time_s
        );
    }
    println!("output:    {}/episodes.jsonl, {}/summary.json", out.display(), out.display());
    Ok(())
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
fn refuse_overwriting_inputs(outputs: &[(&str, Option<&Path>)], inputs: &[(&str, Option<&Path>)]) -> Result<()> {
    let inputs: Vec<(&str, &Path, PathBuf)> =
        inputs.iter().filter_map(|&(what, path)| Some((what, path?, std::fs::canonicalize(path?).ok()?))).collect();
    for &(flag, output) in outputs {
        let Some(target) = output.and_then(canonical_target) else { continue };
        if let Some((what, input, _)) = inputs.iter().find(|(_, _, canonical)| *canonical == target) {
            let output = output.map_or_else(String::new, |p| p.display().to_string());
            anyhow::bail!("{flag} {output}: that is {what} ({}); give another path", input.display());
        }
    }
    Ok(())
}

/// The task's formula as a DFA, errors naming the task file.
fn translate_task(task: &TaskSpec, budgets: &Budgets) -> anyhow::Result<Dfa> {
    Dfa::translate(&task.formula, &budgets.translate())
        .with_context(|| format!("{}: translating its formula", task.path.display()))
}

/// `--knock-limit`, checked: a distance in metres above 0.
fn knock_limit(metres: f64) -> anyhow::Result<f64> {
    if !(metres.is_finite() && metres > 0.0) {
        anyhow::bail!("--knock-limit {metres}: expected a distance in metres above 0");
    }
    Ok(metres)
}

/// What the recording says about the run.
fn run_info(task: &TaskSpec, scene: &Scene, dfa: &Dfa, seed: Option<u64>) -> ltl_twin::record::RunInfo {
    let stats = dfa.stats();
    ltl_twin::record::RunInfo {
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

/// `path` as a POSIX shell word, for a command the user may paste: as it is when every character is safe, else in
/// single quotes (a quote inside written `'\''`); a path that starts with `-` is prefixed with `./` so that it is no
/// option.
fn shell_quoted(path: &Path) -> String {
    let text = path.display().to_string();
    let text = if text.starts_with('-') { format!("./{text}") } else { text };
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./-+,:@%".contains(c);
    if !text.is_empty() && text.chars().all(safe) {
        return text;
    }
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// The scene's robot: its URDF (the one built into the binary for the built-in scene; an error names the scene's
/// key that names the file) and the arm resolved from the scene's names.
fn scene_robot(scene: &Scene, builtin: bool) -> Result<(ltl_twin::robot::RobotModel, ltl_twin::robot::Arm)> {
    use ltl_twin::robot::RobotModel;
    let urdf = &scene.robot.urdf;
    let model = if builtin { RobotModel::from_urdf_str(BUILTIN_URDF, urdf) } else { RobotModel::from_urdf(urdf) };
    let model = model.with_context(|| format!("{}: `robot.urdf`: the URDF the scene names", scene.path.display()))?;
    Ok(episode::robot_for(scene, model)?)
}

/// Opens `recording` in the Rerun viewer if one is on PATH (without waiting for it to close, but telling a viewer
/// that exits at once with an error), or says how to get one.
fn open_viewer(recording: &std::path::Path) {
    // The first `rerun` on PATH that can run, as the shell would pick it (a file without execute permission is
    // passed over).
    let executable = |path: &Path| {
        let Ok(meta) = std::fs::metadata(path) else { return false };
        #[cfg(unix)]
        let runs = std::os::unix::fs::PermissionsExt::mode(&meta.permissions()) & 0o111 != 0;
        #[cfg(not(unix))]
        let runs = true;
        meta.is_file() && runs
    };
    // An empty entry is the current folder; `./rerun` keeps `Command` from searching PATH again for a bare name.
    let here = |d: PathBuf| if d.as_os_str().is_empty() { PathBuf::from(".") } else { d };
    let found = std::env::var_os("PATH")
        .and_then(|paths| std::env::split_paths(&paths).map(|d| here(d).join("rerun")).find(|p| executable(p)));
    let Some(viewer) = found else {
        eprintln!(
            "--view: no `rerun` viewer on PATH; install it with `pip install rerun-sdk==0.36.3`, then `rerun {}`",
            shell_quoted(recording)
        );
        return;
    };
    let started = std::process::Command::new(viewer)
        .arg(recording)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    let mut child = match started {
        Ok(child) => child,
        Err(e) => return eprintln!("--view: could not start `rerun`: {e}"),
    };
    // A viewer that cannot open a window (no display) exits at once: wait a moment to tell that apart.
    let deadline = std::time::Instant::now() + std::time::Duration::from_millis(1500);
    let status = loop {
        match child.try_wait() {
            Ok(None) if std::time::Instant::now() < deadline => {
                std::thread::sleep(std::time::Duration::from_millis(50))
            }
            Ok(status) => break status,
            Err(_) => break None,
        }
    };
    match status {
        Some(status) if !status.success() => eprintln!(
            "--view: the Rerun viewer exited at once ({status}); run `rerun {}` to see why (is there a display?)",
            shell_quoted(recording)
        ),
        _ => eprintln!("--view: opened {} in the Rerun viewer", recording.display()),
    }
}

/// A task name made safe as one file name: letters, digits, `-`, `_` and `.` kept (no leading dot), the rest `_`.
fn file_name(name: &str) -> String {
    let safe: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    let safe = safe.trim_start_matches('.');
    if safe.is_empty() { "task".to_string() } else { safe.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_in_a_command_to_paste_is_quoted_only_when_the_shell_would_split_or_expand_it() {
        assert_eq!(shell_quoted(Path::new("recordings/task2.rrd")), "recordings/task2.rrd");
        assert_eq!(shell_quoted(Path::new("sp ace/o u t.rrd")), "'sp ace/o u t.rrd'");
        assert_eq!(shell_quoted(Path::new("it's $HOME.rrd")), r"'it'\''s $HOME.rrd'");
        assert_eq!(shell_quoted(Path::new("")), "''");
        assert_eq!(shell_quoted(Path::new("-x.rrd")), "./-x.rrd");
    }

    #[test]
    fn a_negative_number_after_a_long_flag_is_joined_to_it_and_nothing_else_is() {
        let joined = |args: &[&str]| -> Vec<String> {
            let args = args.iter().map(std::ffi::OsString::from);
            join_negative_values(args).into_iter().map(|a| a.into_string().unwrap()).collect()
        };
        assert_eq!(joined(&["ltl-twin", "run", "--knock-limit", "-1e-3"]), ["ltl-twin", "run", "--knock-limit=-1e-3"]);
        assert_eq!(joined(&["--start-yaw", "-.5", "--json"]), ["--start-yaw=-.5", "--json"]);
        assert_eq!(joined(&["--mass-scale", "-1,2", "--shard", "-1/2"]), ["--mass-scale=-1,2", "--shard=-1/2"]);
        assert_eq!(joined(&["--tolerance", "-inf"]), ["--tolerance=-inf"]);
        // A flag after a flag, a value that is no number, a flag with its value, a short flag, after `--`, a flag
        // that takes no value, a flag that does not exist: as given.
        for args in [
            &["--knock-limit", "--json"][..],
            &["--json", "-1"],
            &["--no-such-flag", "-1"],
            &["--nudge", "-salad@5:0,0,0"],
            &["--out=x", "-1"],
            &["-h", "-1"],
            &["--", "--seed", "-1"],
        ] {
            assert_eq!(joined(args), args);
        }
    }
}
