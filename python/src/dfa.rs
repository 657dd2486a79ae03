//! `dfa()` and the `Dfa` it returns: a formula's minimal DFA, read by proposition names.

use std::path::PathBuf;
use std::time::Instant;

use ltl_twin::api::{self, DfaFormat, FormulaInput, Translation};
use ltl_twin::ltl::{DfaStats, TranslateOptions};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::errors;
use crate::task::Task;

/// The minimal DFA of a co-safe formula, as `ltl-twin dfa` builds it.
///
/// States are ints from 0 (the initial state) to `state_count - 1`, the rejecting sink included when the formula
/// has one; `states` and `edges` count as the CLI and Spot count (sink left out, one edge per source and
/// destination). A letter is the set of propositions that hold (any iterable of names but a str); a name the
/// formula does not have raises `InputError`.
#[pyclass(frozen, module = "ltl_twin", name = "Dfa")]
pub struct Dfa {
    translation: Translation,
    stats: DfaStats,
}

/// What `step` and `accepts` take as a letter: an iterable of proposition names, not a str (whose iteration would
/// give its characters).
fn letter(names: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if names.is_instance_of::<pyo3::types::PyString>() {
        return Err(PyTypeError::new_err(
            "a letter is a set of proposition names, e.g. {\"p_mh\", \"p_sp\"}, not a str",
        ));
    }
    names.try_iter()?.map(|name| name?.extract::<String>()).collect()
}

#[pymethods]
impl Dfa {
    /// The formula as written.
    #[getter]
    fn formula(&self) -> &str {
        &self.translation.formula
    }

    /// States, as the CLI counts them (without the rejecting sink).
    #[getter]
    fn states(&self) -> usize {
        self.stats.states
    }

    /// Edges, as the CLI counts them (one per source and destination, none to the rejecting sink).
    #[getter]
    fn edges(&self) -> usize {
        self.stats.edges
    }

    /// Every state id, the rejecting sink included: ids run from 0 to state_count - 1.
    #[getter]
    fn state_count(&self) -> usize {
        self.translation.state_count()
    }

    /// The formula's propositions, in order of first appearance.
    #[getter]
    fn propositions(&self) -> Vec<String> {
        self.translation.dfa.propositions().to_vec()
    }

    /// The initial state (0).
    #[getter]
    fn initial(&self) -> u32 {
        self.translation.dfa.start().0
    }

    /// The accepting states, in increasing order.
    #[getter]
    fn accepting(&self) -> Vec<u32> {
        self.translation.accepting_states()
    }

    /// The rejecting sink (no accepting state can be reached from it), or None.
    #[getter]
    fn rejecting_sink(&self) -> Option<u32> {
        self.translation.rejecting_sink()
    }

    /// Translation time in µs (as `dfa --json`'s `translate_us`).
    #[getter]
    fn translate_us(&self) -> f64 {
        api::micros(self.translation.time)
    }

    /// The state reached from `state` when exactly the propositions in `true_props` hold.
    fn step(&self, py: Python<'_>, state: u32, true_props: &Bound<'_, PyAny>) -> PyResult<u32> {
        let names = letter(true_props)?;
        self.translation.step(state, &names).map_err(|e| errors::to_py(py, &e))
    }

    /// Whether the DFA accepts `trace`, a list of letters (sets of true propositions) read from the initial state.
    /// The empty trace is never accepted.
    fn accepts(&self, py: Python<'_>, trace: &Bound<'_, PyAny>) -> PyResult<bool> {
        let letters = trace.try_iter()?.map(|l| letter(&l?)).collect::<PyResult<Vec<_>>>()?;
        self.translation.accepts(&letters).map_err(|e| errors::to_py(py, &e))
    }

    /// The DFA in Graphviz DOT (`ltl-twin dfa --format dot`).
    fn to_dot(&self) -> String {
        self.translation.export(DfaFormat::Dot)
    }

    /// The DFA in HOA v1 (`ltl-twin dfa --format hoa`), readable by Spot's autfilt.
    fn to_hoa(&self) -> String {
        self.translation.export(DfaFormat::Hoa)
    }

    /// The object of `ltl-twin dfa --json`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::json::loads(py, &crate::json::text(&self.translation.report(None)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Dfa({:?}, states={}, edges={}, propositions={:?})",
            self.translation.formula,
            self.stats.states,
            self.stats.edges,
            self.translation.dfa.propositions()
        )
    }
}

/// The translation budgets of a call, the library's defaults where not given, checked.
pub fn translate_budgets(
    max_states: Option<usize>,
    max_table: Option<usize>,
    max_bdd_nodes: Option<usize>,
) -> TranslateOptions {
    let d = TranslateOptions::default();
    TranslateOptions {
        max_states: max_states.unwrap_or(d.max_states),
        max_table: max_table.unwrap_or(d.max_table),
        max_bdd_nodes: max_bdd_nodes.unwrap_or(d.max_bdd_nodes),
        ..d
    }
}

/// What `dfa()` translates: a formula's text, a task file's formula, a `Task`'s formula.
enum Source {
    Text(String),
    File(PathBuf),
    Built(Py<Task>),
}

/// Translates a co-safe formula (Spot syntax) to its minimal DFA, as `ltl-twin dfa --formula` does; or, with
/// `task=`, the formula of a task file (a path) or of a `Task`, as `ltl-twin dfa TASK` does. Give one of the two.
///
/// The budgets (defaults 1 000 000 states, 20 000 000 table entries, 4 000 000 BDD nodes) stop a translation that
/// grows too large with `BudgetError`; a formula that does not parse or is not co-safe raises `InputError`, its
/// message ending with the formula and a caret line under the part that is wrong.
#[pyfunction]
#[pyo3(signature = (formula=None, *, task=None, max_states=None, max_table=None, max_bdd_nodes=None))]
pub fn dfa(
    py: Python<'_>,
    formula: Option<String>,
    task: Option<&Bound<'_, PyAny>>,
    max_states: Option<usize>,
    max_table: Option<usize>,
    max_bdd_nodes: Option<usize>,
) -> PyResult<Dfa> {
    let source = match (formula, task) {
        (Some(text), None) => Source::Text(text),
        (None, Some(task)) => match task.cast::<Task>() {
            Ok(built) => Source::Built(built.clone().unbind()),
            Err(_) => Source::File(task.extract::<PathBuf>().map_err(|_| {
                PyTypeError::new_err("task: expected a task file's path (str or os.PathLike) or an ltl_twin.Task")
            })?),
        },
        _ => return Err(PyTypeError::new_err("dfa() takes a formula or task=, exactly one of the two")),
    };
    let budgets = translate_budgets(max_states, max_table, max_bdd_nodes);
    let checked = api::Budgets { translate: budgets, ..api::Budgets::default() };
    checked.check().map_err(|e| errors::to_py(py, &e))?;
    let translated = errors::detached(py, || {
        let input = match &source {
            Source::Text(text) => FormulaInput::Text(text),
            Source::File(path) => FormulaInput::Task(path),
            Source::Built(task) => FormulaInput::Spec(&task.get().spec),
        };
        api::translate(input, &budgets, Instant::now)
    })?;
    let translation = translated.map_err(|e| errors::to_py(py, &e))?;
    let stats = translation.dfa.stats();
    Ok(Dfa { translation, stats })
}
