//! `plan()`, `run()` and `batch()`: a call of the front door each, returning the object the CLI prints with
//! `--json` (for a batch, the summary and the episode lines), as Python dicts and lists.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::time::Instant;

use ltl_twin::api::{
    self, BatchOptions, BatchOutcome, Budgets, InterferenceInput, PlanRequest, RandomizeOverrides, RunOptions,
};
use ltl_twin::batch::{EpisodeLine, Shard};
use ltl_twin::episode::Replanning;
use pyo3::exceptions::{PyKeyboardInterrupt, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};

use crate::dfa::translate_budgets;
use crate::errors;
use crate::json;
use crate::long_call::long_call;
use crate::task::TaskInput;

/// The budgets of a call (the library's defaults where not given) and its search, checked before anything is
/// read, as the CLI's flags are.
fn budgets_and_search(
    py: Python<'_>,
    search: &str,
    max_nodes: Option<usize>,
    translate: [Option<usize>; 3],
) -> PyResult<(Budgets, ltl_twin::task::Search)> {
    let [max_states, max_table, max_bdd_nodes] = translate;
    let budgets = Budgets {
        translate: translate_budgets(max_states, max_table, max_bdd_nodes),
        max_nodes: max_nodes.unwrap_or(Budgets::default().max_nodes),
    };
    budgets.check().map_err(|e| errors::to_py(py, &e))?;
    let search = api::parse_search(search).map_err(|e| errors::to_py(py, &e))?;
    Ok((budgets, search))
}

/// Plans a task on a scene: the shortest pick-and-place plan whose label trace satisfies the task's formula,
/// verified independently, as `ltl-twin plan TASK --json` does. Returns that command's object (`cost`, `steps`,
/// `final_locations`, `label_trace`, `dfa_states`, `stats`, …).
///
/// `task` is a task file's path (str or os.PathLike) or a `Task`; `scene` a scene file's path, by default the
/// task's own. `search` is "astar" (default) or "dijkstra" (the paper's; same cost, more nodes). `max_nodes`
/// (default 50 000 000 product nodes) and the translation budgets (see `dfa`) raise `BudgetError` when they run out;
/// a task no plan satisfies raises `NoPlanError`; bad files `InputError`. `full_abstraction=True` also counts the
/// reachable abstraction (`stats["abstraction_nodes"]`). The interpreter is released while it works.
#[pyfunction]
#[pyo3(signature = (
    task, scene=None, *, search="astar", max_nodes=None, max_states=None, max_table=None, max_bdd_nodes=None,
    full_abstraction=false
))]
#[allow(clippy::too_many_arguments)]
pub fn plan<'py>(
    py: Python<'py>,
    task: &Bound<'py, PyAny>,
    scene: Option<PathBuf>,
    search: &str,
    max_nodes: Option<usize>,
    max_states: Option<usize>,
    max_table: Option<usize>,
    max_bdd_nodes: Option<usize>,
    full_abstraction: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let input = TaskInput::from_arg(task)?;
    let (budgets, search) = budgets_and_search(py, search, max_nodes, [max_states, max_table, max_bdd_nodes])?;
    let request = PlanRequest { search, budgets, full_abstraction, progress: None, clock: Instant::now };
    let planned = errors::detached(py, move || -> Result<String, api::Error> {
        let problem = input.load(scene.as_deref())?;
        let planned = api::plan(&problem, &request)?;
        Ok(json::text(&planned.report(&problem)))
    })?;
    json::loads(py, &planned.map_err(|e| errors::to_py(py, &e))?)
}

/// The texts of an interference argument: one text (a str, or an int for `drop`) or an iterable of them.
fn texts(arg: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Vec<String>> {
    let one = |item: &Bound<'_, PyAny>| -> PyResult<String> {
        if item.is_instance_of::<PyString>() || item.extract::<i64>().is_ok() {
            Ok(item.str()?.to_string())
        } else {
            Err(PyTypeError::new_err(format!(
                "{name}: expected its text form (a str such as the CLI's --{name} takes) or a list of them, not {}",
                item.get_type().name()?
            )))
        }
    };
    match arg {
        None => Ok(Vec::new()),
        Some(arg) if arg.is_instance_of::<PyString>() || arg.extract::<i64>().is_ok() => Ok(vec![one(arg)?]),
        Some(arg) => arg.try_iter()?.map(|item| one(&item?)).collect(),
    }
}

/// Where `run` records.
enum Record {
    No,
    /// `recordings/<task>.rrd`, as the CLI records by default.
    Default,
    At(PathBuf),
}

impl Record {
    fn from_arg(arg: Option<&Bound<'_, PyAny>>) -> PyResult<Record> {
        let Some(arg) = arg else { return Ok(Record::No) };
        if let Ok(flag) = arg.cast::<PyBool>() {
            return Ok(if flag.is_true() { Record::Default } else { Record::No });
        }
        arg.extract::<PathBuf>().map(Record::At).map_err(|_| {
            PyTypeError::new_err("record: expected a path (str or os.PathLike), True (recordings/<task>.rrd) or None")
        })
    }
}

fn replanning(replan: bool, max_replans: usize) -> Replanning {
    if replan { Replanning::On { limit: max_replans } } else { Replanning::Off }
}

/// What a run's worker hands back.
enum RunDone {
    /// Interrupted before the episode started.
    Stopped,
    Ran {
        report: String,
        unwritten: Option<api::Error>,
    },
}

/// Plans a task and executes it in the physics twin (one episode), as `ltl-twin run TASK --json` does. Returns
/// that command's object: `success`, `accepted`, `failure` (None or `{kind, text, …}`), `actions`, `replans`,
/// `interferences`, `final_objects`, `contacts`, `qp`, `sim_time_s`, `wall_time_s`, `recording`, ….
///
/// `record` is where to write the Rerun recording (a path), True for `recordings/<task>.rrd`, None (default) for
/// none. `move`, `drop` and `nudge` take the CLI's text forms, one or a list: `"salad@4:cool"` (a person sets the
/// salad down in region cool as action 4 starts), `7` (the held cuboid slips halfway through action 7),
/// `"salad@5:0.03,0,0"` (slide the salad 3 cm as action 5 starts); actions count from 1. `replan=False` runs the
/// first plan open loop; `max_replans` bounds the replans; a cuboid no action moved that moves farther than
/// `knock_limit` metres fails the run as `knocked`. `seed` replays the episode of that seed of a batch (its
/// start drawn from the scene's `[randomize]`, as `run --seed`). `search` and the budgets are as for `plan`.
///
/// A failed episode is a report (`success` False), not an exception. Bad input raises before anything runs
/// (`InputError`, `NoPlanError`, `BudgetError`); a recording that cannot be written raises `OutputError` after the
/// run, with the report as its `result`. The interpreter is released while it works; Ctrl-C stops the run at its
/// next control tick and raises `KeyboardInterrupt`, writing no recording (a file already at `record` stays).
#[pyfunction]
#[pyo3(signature = (
    task, scene=None, *, record=None, r#move=None, drop=None, nudge=None, replan=true, max_replans=8,
    knock_limit=0.01, seed=None, search="astar", max_nodes=None, max_states=None, max_table=None, max_bdd_nodes=None
))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    task: &Bound<'py, PyAny>,
    scene: Option<PathBuf>,
    record: Option<&Bound<'py, PyAny>>,
    r#move: Option<&Bound<'py, PyAny>>,
    drop: Option<&Bound<'py, PyAny>>,
    nudge: Option<&Bound<'py, PyAny>>,
    replan: bool,
    max_replans: usize,
    knock_limit: f64,
    seed: Option<u64>,
    search: &str,
    max_nodes: Option<usize>,
    max_states: Option<usize>,
    max_table: Option<usize>,
    max_bdd_nodes: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let input = TaskInput::from_arg(task)?;
    let record = Record::from_arg(record)?;
    // In the CLI's order: nudges, moves, drops.
    let interference: Vec<InterferenceInput> = (texts(nudge, "nudge")?.into_iter().map(InterferenceInput::Nudge))
        .chain(texts(r#move, "move")?.into_iter().map(InterferenceInput::Move))
        .chain(texts(drop, "drop")?.into_iter().map(InterferenceInput::Drop))
        .collect();
    let (budgets, search) = budgets_and_search(py, search, max_nodes, [max_states, max_table, max_bdd_nodes])?;
    let stop = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        search,
        budgets,
        interference,
        replanning: replanning(replan, max_replans),
        knock_limit,
        seed,
        stop: Some(Arc::clone(&stop)),
        ..RunOptions::default()
    };
    let flag = Arc::clone(&stop);
    let work = move |_: &Sender<()>| -> Result<RunDone, api::Error> {
        let problem = input.load(scene.as_deref())?;
        let record = match record {
            Record::No => None,
            Record::Default => Some(api::default_recording(&problem)),
            Record::At(path) => Some(path),
        };
        let prepared = api::prepare_run(&problem, RunOptions { record, ..options })?.discard_interrupted_recording();
        if flag.load(Ordering::SeqCst) {
            return Ok(RunDone::Stopped);
        }
        let outcome = prepared.execute(&mut api::NoObserver)?;
        let report = outcome.report.to_json().expect("a run report serialises to JSON").to_string();
        Ok(RunDone::Ran { report, unwritten: outcome.unwritten })
    };
    match long_call(py, &stop, work, |_, ()| Ok(()))? {
        Err(e) => Err(errors::to_py(py, &e)),
        Ok(RunDone::Stopped) => Err(PyKeyboardInterrupt::new_err(())),
        Ok(RunDone::Ran { report, unwritten: Some(e) }) => Err(errors::with_result(py, &e, json::loads(py, &report)?)),
        Ok(RunDone::Ran { report, unwritten: None }) => json::loads(py, &report),
    }
}

/// A `LOW,HIGH` range: the CLI's text, or a pair of numbers.
enum Range {
    Text(String),
    Pair([f64; 2]),
}

impl Range {
    fn from_arg(value: &Bound<'_, PyAny>, key: &str) -> PyResult<Range> {
        if let Ok(text) = value.extract::<String>() {
            return Ok(Range::Text(text));
        }
        value.extract::<(f64, f64)>().map(|(low, high)| Range::Pair([low, high])).map_err(|_| {
            PyTypeError::new_err(format!("{key}: expected (low, high) or the text \"LOW,HIGH\", e.g. (0.8, 1.2)"))
        })
    }

    fn value(self, option: &'static str) -> Result<[f64; 2], api::Error> {
        match self {
            Range::Text(text) => api::parse_range(option, &text),
            Range::Pair(pair) => Ok(pair),
        }
    }
}

/// The `**randomize` overrides of a batch, as given (checked by the library, in the CLI's order).
#[derive(Default)]
struct Randomize {
    start_offset: Option<f64>,
    start_yaw: Option<f64>,
    mass_scale: Option<Range>,
    friction_scale: Option<Range>,
    interference_rate: Option<f64>,
}

impl Randomize {
    fn from_kwargs(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Randomize> {
        let mut r = Randomize::default();
        for (key, value) in kwargs.into_iter().flat_map(|d| d.iter()) {
            let key: String = key.extract()?;
            let number = || value.extract::<f64>().map(Some);
            match key.as_str() {
                "start_offset" => r.start_offset = number()?,
                "start_yaw" => r.start_yaw = number()?,
                "mass_scale" => r.mass_scale = Some(Range::from_arg(&value, &key)?),
                "friction_scale" => r.friction_scale = Some(Range::from_arg(&value, &key)?),
                "interference_rate" => r.interference_rate = number()?,
                _ => {
                    return Err(PyTypeError::new_err(format!(
                        "batch() got an unexpected keyword argument '{key}' (the scene's [randomize] keys are \
                         start_offset, start_yaw, mass_scale, friction_scale, interference_rate)"
                    )));
                }
            }
        }
        Ok(r)
    }

    fn overrides(self) -> Result<RandomizeOverrides, api::Error> {
        Ok(RandomizeOverrides {
            start_offset: self.start_offset,
            start_yaw: self.start_yaw,
            mass_scale: self.mass_scale.map(|r| r.value("--mass-scale")).transpose()?,
            friction_scale: self.friction_scale.map(|r| r.value("--friction-scale")).transpose()?,
            interference_rate: self.interference_rate,
        })
    }
}

/// How a batch shows its progress.
enum Progress<'py> {
    Quiet,
    /// A line on `sys.stderr`, rewritten as each episode ends.
    Line {
        total: usize,
        done: usize,
        succeeded: usize,
    },
    /// Called with each episode's line (a dict) as it ends.
    Call(Bound<'py, PyAny>),
}

impl<'py> Progress<'py> {
    fn from_arg(arg: Option<&Bound<'py, PyAny>>) -> PyResult<Progress<'py>> {
        match arg {
            None => Ok(Progress::Quiet),
            Some(arg) if arg.is_callable() && !arg.is_instance_of::<PyBool>() => Ok(Progress::Call(arg.clone())),
            Some(arg) => match arg.extract::<bool>() {
                Ok(true) => Ok(Progress::Line { total: 0, done: 0, succeeded: 0 }),
                Ok(false) => Ok(Progress::Quiet),
                Err(_) => Err(PyTypeError::new_err("progress: expected True, False or a callable")),
            },
        }
    }

    fn wanted(&self) -> bool {
        !matches!(self, Progress::Quiet)
    }

    fn on(&mut self, py: Python<'py>, message: BatchMessage) -> PyResult<()> {
        match (self, message) {
            (Progress::Line { total, .. }, BatchMessage::Started(n)) => {
                *total = n;
                Ok(())
            }
            (Progress::Line { total, done, succeeded }, BatchMessage::Episode(line)) => {
                *done += 1;
                *succeeded += usize::from(line.success);
                let end = if *done == *total { "\n" } else { "" };
                let text = format!("\rbatch: {done}/{total} episodes, {succeeded} succeeded{end}");
                let stderr = py.import("sys")?.getattr("stderr")?;
                stderr.call_method1("write", (text,))?;
                stderr.call_method0("flush").map(|_| ())
            }
            (Progress::Call(callback), BatchMessage::Episode(line)) => {
                callback.call1((json::loads(py, &json::text(&*line))?,)).map(|_| ())
            }
            _ => Ok(()),
        }
    }
}

enum BatchMessage {
    /// The shard's episode count, once the batch is prepared.
    Started(usize),
    Episode(Box<EpisodeLine>),
}

/// The shard argument: None (the whole batch), "K/M", or (K, M).
fn shard_text(arg: Option<&Bound<'_, PyAny>>) -> PyResult<Option<String>> {
    let Some(arg) = arg else { return Ok(None) };
    if let Ok(text) = arg.extract::<String>() {
        return Ok(Some(text));
    }
    match arg.extract::<(usize, usize)>() {
        Ok((k, m)) => Ok(Some(format!("{k}/{m}"))),
        Err(_) => Err(PyTypeError::new_err("shard: expected \"K/M\" or (K, M), e.g. \"0/4\" or (0, 4)")),
    }
}

/// What a batch's worker hands back: the result's JSON, the episodes that ran differently when recorded, and an
/// output that could not be written.
struct BatchDone {
    result: String,
    differed: Vec<usize>,
    unwritten: Option<api::Error>,
}

/// Runs randomised episodes of a task in parallel (Monte Carlo), as `ltl-twin batch TASK --episodes N` does.
/// Returns {"summary": the summary.json object, "episodes": the episodes.jsonl objects in episode order,
/// "recordings": the paths of the failed episodes' recordings}.
///
/// Episode i has seed `seed + i`; `threads` workers (default one per core); `shard` ("K/M" or (K, M)) runs the
/// episodes i with i % M == K. `out` also writes the CLI's folder (episodes.jsonl, summary.json, and
/// failed/episode-<i>.rrd for each failed episode, run again with the recorder); None (default) writes nothing.
/// `**randomize` overrides the scene's [randomize]: start_offset (m), start_yaw (rad), mass_scale and
/// friction_scale ((low, high) or "LOW,HIGH"), interference_rate (per action). `replan`, `max_replans`,
/// `knock_limit`, `search` and the budgets are as for `run`. `progress=True` shows a line on stderr as episodes end;
/// a callable is called with each episode's line (a dict); by default nothing is shown.
///
/// The interpreter is released while it works; Ctrl-C stops the batch (running episodes at their next control
/// tick, no further episode starts) and raises `KeyboardInterrupt`, writing nothing (an earlier batch's output in
/// `out` stays as it was).
#[pyfunction]
#[pyo3(signature = (
    task, scene=None, *, episodes, seed=0, threads=None, shard=None, out=None, replan=true, max_replans=8,
    knock_limit=0.01, search="astar", max_nodes=None, max_states=None, max_table=None, max_bdd_nodes=None,
    progress=None, **randomize
))]
#[allow(clippy::too_many_arguments)]
pub fn batch<'py>(
    py: Python<'py>,
    task: &Bound<'py, PyAny>,
    scene: Option<PathBuf>,
    episodes: usize,
    seed: u64,
    threads: Option<usize>,
    shard: Option<&Bound<'py, PyAny>>,
    out: Option<PathBuf>,
    replan: bool,
    max_replans: usize,
    knock_limit: f64,
    search: &str,
    max_nodes: Option<usize>,
    max_states: Option<usize>,
    max_table: Option<usize>,
    max_bdd_nodes: Option<usize>,
    progress: Option<&Bound<'py, PyAny>>,
    randomize: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let input = TaskInput::from_arg(task)?;
    let shard = shard_text(shard)?;
    let randomize = Randomize::from_kwargs(randomize)?;
    let mut progress = Progress::from_arg(progress)?;
    let (budgets, search) = budgets_and_search(py, search, max_nodes, [max_states, max_table, max_bdd_nodes])?;
    let stop = Arc::new(AtomicBool::new(false));
    let options = BatchOptions {
        episodes,
        seed,
        threads,
        out,
        search,
        budgets,
        replanning: replanning(replan, max_replans),
        knock_limit,
        stop: Some(Arc::clone(&stop)),
        ..BatchOptions::default()
    };
    let report_episodes = progress.wanted();
    let work = move |messages: &Sender<BatchMessage>| -> Result<Option<BatchDone>, api::Error> {
        let problem = input.load(scene.as_deref())?;
        // The CLI's order: the shard, the threads, the ranges, then the rest in prepare_batch.
        let shard = shard.as_deref().map(api::parse_shard).transpose()?.unwrap_or(Shard::ALL);
        api::check_threads(options.threads)?;
        let randomize = randomize.overrides()?;
        let prepared = api::prepare_batch(&problem, BatchOptions { shard, randomize, ..options })?;
        let _ = messages.send(BatchMessage::Started(prepared.len()));
        let on_episode = |line: &EpisodeLine| {
            if report_episodes {
                // The receiver lives until the work ends.
                let _ = messages.send(BatchMessage::Episode(Box::new(line.clone())));
            }
        };
        let result = match prepared.execute(&on_episode)? {
            BatchOutcome::Interrupted { .. } => return Ok(None),
            BatchOutcome::Finished(result) => result,
        };
        let value = serde_json::json!({
            "summary": result.summary,
            "episodes": result.lines,
            "recordings": result.recordings,
        });
        Ok(Some(BatchDone { result: value.to_string(), differed: result.differed, unwritten: result.unwritten }))
    };
    let done = long_call(py, &stop, work, |py, message| progress.on(py, message))?;
    // Only long_call sets the stop flag, and it then raises what made it stop (Ctrl-C, or the progress callable's
    // exception): a batch that comes back interrupted is answered as Ctrl-C is.
    let done = match done {
        Err(e) => return Err(errors::to_py(py, &e)),
        Ok(None) => return Err(PyKeyboardInterrupt::new_err(())),
        Ok(Some(done)) => done,
    };
    let result = json::loads(py, &done.result)?;
    for index in done.differed {
        let text = format!("episode {index} ran differently with the recorder; its recording may not show the failure");
        let warnings = py.import("warnings")?;
        warnings.call_method1("warn", (text, py.get_type::<pyo3::exceptions::PyRuntimeWarning>()))?;
    }
    match done.unwritten {
        Some(e) => Err(errors::with_result(py, &e, result)),
        None => Ok(result),
    }
}
