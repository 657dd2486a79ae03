//! The front door: what a front end (the CLI, the Python package, a test, another tool) calls to do what a user
//! asks, with typed options and results and no printing.
//!
//! A front end parses its own arguments, calls the door, and renders what comes back:
//!
//! | step | call | result |
//! |---|---|---|
//! | load a problem (task, scene, URDF; the built-in defaults when nothing is on disk) | [`Problem::load`], [`Problem::new`], [`Problem::paper_default`] | [`Problem`] |
//! | build a task in code (formula, bindings, scene) | [`task_from_parts`] | [`TaskSpec`] for [`Problem::new`] |
//! | translate a formula | [`translate`] | [`Translation`] → [`DfaReport`] (`dfa --json`) |
//! | read the DFA by proposition names | [`Translation::step`], [`Translation::accepts`] | state ids, acceptance |
//! | plan | [`plan`] | [`Planned`] → [`PlanReport`] (`plan --json`) |
//! | run an episode | [`prepare_run`], then [`PreparedRun::execute`] | [`RunOutcome`] with [`RunReport`] (`run --json`) |
//! | run a batch | [`prepare_batch`], then [`PreparedBatch::execute`] | [`BatchOutcome`]: [`batch::Summary`] (`summary.json`) and [`batch::EpisodeLine`]s (`episodes.jsonl`) |
//! | merge shards | [`merge`], then [`Merge::write`] | [`MergeOutcome`] |
//!
//! Long work is split in two where a front end must act in between: `prepare_*` does everything that can refuse
//! the input (files, values, the plan) and creates no output; `execute` creates the outputs and runs. The CLI arms
//! its signal handling between the two (a signal before then ends the process at once, with nothing written).
//!
//! The JSON objects the CLI prints are the serde types of [`report`] (and [`batch`]'s lines and summaries), one
//! definition each, so every front end hands out the same objects. Errors are [`Error`]: typed, naming the file,
//! key or option (options as the CLI spells them) and, for a formula, the span a caret goes under
//! ([`Error::formula_span`]).
//!
//! Wall-clock time is measured here, with the clock an options struct carries (`clock`, `Instant::now` by
//! default): the algorithms below read no clock.
//!
//! ```
//! use ltl_twin::api::{self, Problem, RunOptions};
//! # let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
//! # let task1 = root.join("specs/task1.toml");
//! // The paper's Task 1 on the scene its file names.
//! let problem = Problem::load(&task1, None)?;
//! let planned = api::plan(&problem, &api::PlanRequest::default())?;
//! assert_eq!(planned.plan.actions.len(), 15);
//! // Run it in the physics twin, without recording.
//! let run = api::prepare_run(&problem, RunOptions::default())?.execute(&mut api::NoObserver)?;
//! assert!(run.report.episode.success);
//! assert_eq!(run.report.episode.final_objects.len(), 4);
//! # Ok::<(), api::Error>(())
//! ```

mod batch_run;
mod dfa;
mod error;
mod inputs;
mod problem;
pub mod report;
mod run;

pub use crate::episode::{NoObserver, Observer};
pub use batch_run::{
    BatchOptions, BatchOutcome, Merge, MergeOutcome, PreparedBatch, RandomizeOverrides, check_threads,
    default_batch_folder, merge, parse_range, parse_shard, prepare_batch,
};
pub use error::{Error, ErrorKind};
pub use inputs::{parse_search, task_from_parts};
pub use problem::{BUILTIN_URDFS, Budgets, Problem, Robot, builtin_urdf_names};
pub use report::{DfaFormat, DfaReport, PlanReport, PlanStats, RunReport, Step};
pub use run::{InterferenceInput, PreparedRun, RunOptions, RunOutcome, default_recording, prepare_run};

use std::path::Path;
use std::time::{Duration, Instant};

use crate::ltl::{self, Dfa, TranslateOptions};
use crate::scene::TaskSpec;
use crate::task::{self, Plan, Search, SearchStats};

/// Where a formula to translate comes from.
#[derive(Clone, Copy, Debug)]
pub enum FormulaInput<'a> {
    /// A task file: its formula (errors name the file).
    Task(&'a Path),
    /// A formula in Spot syntax (errors say `in --formula`).
    Text(&'a str),
    /// A task already loaded or built in code: its formula, already checked (budget errors name the task).
    Spec(&'a TaskSpec),
}

/// A formula translated to its minimal DFA.
#[derive(Clone, Debug)]
pub struct Translation {
    /// The formula as written.
    pub formula: String,
    pub dfa: Dfa,
    pub time: Duration,
}

/// Translates a task's formula, or one given as text, to its minimal DFA within `budgets`.
pub fn translate(
    input: FormulaInput,
    budgets: &TranslateOptions,
    clock: fn() -> Instant,
) -> Result<Translation, Error> {
    let (text, formula, origin) = match input {
        FormulaInput::Task(path) => {
            let task = TaskSpec::load(path)?;
            (task.formula_text, task.formula, path.display().to_string())
        }
        FormulaInput::Text(text) => {
            let formula = ltl::parse_co_safe(text)
                .map_err(|source| Error::Formula { formula: text.to_owned(), source: Box::new(source) })?;
            (text.to_owned(), formula, "--formula".to_string())
        }
        FormulaInput::Spec(task) => (task.formula_text.clone(), task.formula.clone(), task.path.display().to_string()),
    };
    let started = clock();
    let dfa = Dfa::translate(&formula, budgets)
        .map_err(|source| Error::Translate { what: origin, source: Box::new(source) })?;
    Ok(Translation { formula: text, dfa, time: clock() - started })
}

/// What [`plan`] does.
#[derive(Clone, Copy, Debug)]
pub struct PlanRequest {
    /// Default A*.
    pub search: Search,
    pub budgets: Budgets,
    /// Also count every node of the reachable abstraction (a full breadth-first search). Default false.
    pub full_abstraction: bool,
    /// Called with the search's figures now and then while it runs (a spinner). Default none.
    pub progress: Option<fn(&SearchStats)>,
    /// Default `Instant::now`.
    pub clock: fn() -> Instant,
}

impl Default for PlanRequest {
    fn default() -> Self {
        PlanRequest {
            search: Search::AStar,
            budgets: Budgets::default(),
            full_abstraction: false,
            progress: None,
            clock: Instant::now,
        }
    }
}

/// A problem's plan, verified, with what it took.
#[derive(Clone, Debug)]
pub struct Planned {
    pub dfa: Dfa,
    pub plan: Plan,
    pub search: Search,
    pub dfa_time: Duration,
    pub search_time: Duration,
    /// Reachable abstraction nodes, when [`PlanRequest::full_abstraction`] asked for them.
    pub abstraction_nodes: Option<usize>,
}

/// Checks what a run of the problem will need (the robot's URDF loads, the scene's arm and gripper fit it), so that
/// a problem that plans also runs; then translates the problem's formula and searches for the shortest plan, and
/// verifies it independently.
pub fn plan(problem: &Problem, request: &PlanRequest) -> Result<Planned, Error> {
    problem.robot()?;
    let started = (request.clock)();
    let dfa = problem.translate(&request.budgets.translate)?;
    let dfa_time = (request.clock)() - started;
    let options = request.budgets.plan_options(request.search, request.progress);
    let searched = (request.clock)();
    let plan = problem.plan(&dfa, &options)?;
    let search_time = (request.clock)() - searched;
    problem.verify(&plan)?;
    let abstraction_nodes = match request.full_abstraction {
        false => None,
        true => Some(
            task::Abstraction::new(&problem.scene)
                .reachable_node_count(options.max_nodes)
                .ok_or(Error::AbstractionTooLarge { max_nodes: options.max_nodes })?,
        ),
    };
    Ok(Planned { dfa, plan, search: request.search, dfa_time, search_time, abstraction_nodes })
}

/// A duration in µs, to the nanosecond (`32.337`, where `as_secs_f64() * 1e6` gives `32.336999999999996`).
pub fn micros(d: Duration) -> f64 {
    d.as_nanos() as f64 / 1e3
}

/// A task name made safe as one file name: letters, digits, `-`, `_` and `.` kept (no leading dot), the rest `_`.
pub fn file_name(name: &str) -> String {
    let safe: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    let safe = safe.trim_start_matches('.');
    if safe.is_empty() { "task".to_string() } else { safe.to_string() }
}
