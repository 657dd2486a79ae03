//! The exception classes and the one conversion of the library's errors into them.
//!
//! | class | bases | raised for ([`api::ErrorKind`]) |
//! |---|---|---|
//! | `Error` | `Exception` | the base of all below |
//! | `InputError` | `Error`, `ValueError` | bad files, formulas, values, interference (`Input`) |
//! | `BudgetError` | `InputError` | a translation or search budget ran out; the message names the option (`Budget`) |
//! | `NoPlanError` | `Error` | no plan satisfies the task on the scene (`NoPlan`) |
//! | `OutputError` | `Error`, `OSError` | an output that cannot be written (`Output`); `.result` holds what the call would have returned when it ran |
//! | `InternalError` | `Error` | a bug: a Rust panic, or a plan that failed its own verification (`Bug`) |
//!
//! The message is the CLI's without its `error: ` prefix: the chain of causes, and for a formula the two caret
//! lines under the part that is wrong.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};

use ltl_twin::api::{self, ErrorKind};
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// The classes, made once per interpreter when the module is first imported.
struct Classes {
    error: Py<PyType>,
    input: Py<PyType>,
    budget: Py<PyType>,
    no_plan: Py<PyType>,
    output: Py<PyType>,
    internal: Py<PyType>,
}

static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();

/// A class made as `class name(*bases)` would make it, in module `ltl_twin` (two bases need `type`, which
/// `create_exception!` cannot call).
fn class<'py>(py: Python<'py>, name: &str, bases: &[&Bound<'py, PyType>], doc: &str) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "ltl_twin")?;
    namespace.set_item("__doc__", doc)?;
    let made = py.get_type::<PyType>().call1((name, PyTuple::new(py, bases)?, namespace))?;
    Ok(made.cast_into::<PyType>()?.unbind())
}

fn classes(py: Python<'_>) -> PyResult<&Classes> {
    CLASSES.get_or_try_init(py, || {
        let error = class(py, "Error", &[&py.get_type::<PyException>()], ERROR_DOC)?;
        let input = class(py, "InputError", &[error.bind(py), &py.get_type::<PyValueError>()], INPUT_DOC)?;
        let budget = class(py, "BudgetError", &[input.bind(py)], BUDGET_DOC)?;
        let no_plan = class(py, "NoPlanError", &[error.bind(py)], NO_PLAN_DOC)?;
        let output = class(py, "OutputError", &[error.bind(py), &py.get_type::<PyOSError>()], OUTPUT_DOC)?;
        let internal = class(py, "InternalError", &[error.bind(py)], INTERNAL_DOC)?;
        Ok(Classes { error, input, budget, no_plan, output, internal })
    })
}

const ERROR_DOC: &str = "The base of every error ltl_twin raises; its message is the CLI's (without `error: `).";
const INPUT_DOC: &str = "Bad input: an unreadable or invalid task, scene or URDF file, a formula that does not parse \
    or is not co-safe (the message ends with the formula and a caret line under the wrong part), a value out of its \
    range, an interference that cannot apply, an output path that names an input. Also a ValueError.";
const BUDGET_DOC: &str = "A translation or search budget ran out (max_states, max_table, max_bdd_nodes, max_nodes); \
    the message says what was explored and which budget to raise.";
const NO_PLAN_DOC: &str = "No plan satisfies the task on the scene; the message says how many product nodes were \
    explored.";
const OUTPUT_DOC: &str = "An output cannot be written (a recording, a batch folder, a folder another batch is \
    writing). When the work itself ran, `.result` holds what the call would have returned. Also an OSError.";
const INTERNAL_DOC: &str = "A bug in ltl_twin (a Rust panic, or a plan that failed its own verification).";

/// Adds the classes to the module.
pub fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = module.py();
    let c = classes(py)?;
    for (name, class) in [
        ("Error", &c.error),
        ("InputError", &c.input),
        ("BudgetError", &c.budget),
        ("NoPlanError", &c.no_plan),
        ("OutputError", &c.output),
        ("InternalError", &c.internal),
    ] {
        module.add(name, class.bind(py))?;
    }
    Ok(())
}

/// The message of `error` as the CLI prints it, without `error: `: the chain, then the caret lines of a formula.
pub fn message(error: &api::Error) -> String {
    let mut text = error.chain_text();
    if let Some((formula, span)) = error.formula_span() {
        for line in ltl_twin::ltl::caret_lines(formula, span).lines() {
            text.push_str("\n  ");
            text.push_str(line);
        }
    }
    text
}

/// The library's error as the exception of its kind.
pub fn to_py(py: Python<'_>, error: &api::Error) -> PyErr {
    let classes = match classes(py) {
        Ok(c) => c,
        Err(e) => return e,
    };
    let class = match error.kind() {
        ErrorKind::Input => &classes.input,
        ErrorKind::Budget => &classes.budget,
        ErrorKind::NoPlan => &classes.no_plan,
        ErrorKind::Output => &classes.output,
        ErrorKind::Bug => &classes.internal,
    };
    PyErr::from_type(class.bind(py).clone(), message(error))
}

/// `error` raised after the work ran, with what the call would have returned as the exception's `result`.
pub fn with_result(py: Python<'_>, error: &api::Error, result: Bound<'_, PyAny>) -> PyErr {
    let err = to_py(py, error);
    // Setting an attribute on a fresh exception fails only without memory; the exception is raised either way.
    let _ = err.value(py).setattr("result", result);
    err
}

/// A panic's payload as the `InternalError` it is raised as.
pub fn panicked(py: Python<'_>, payload: &(dyn Any + Send)) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string());
    internal(py, &format!("internal error (a bug in ltl_twin; please report it): {what}"))
}

/// An `InternalError` with `text`.
pub fn internal(py: Python<'_>, text: &str) -> PyErr {
    match classes(py) {
        Ok(c) => PyErr::from_type(c.internal.bind(py).clone(), text.to_owned()),
        Err(e) => e,
    }
}

/// Runs `work` (library code) on this thread detached from the interpreter, so that other Python threads run
/// meanwhile, turning a panic into an `InternalError`: no Rust panic crosses into Python as anything else (pyo3
/// would raise its `PanicException`, a `BaseException`).
pub fn detached<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(move || catch_unwind(AssertUnwindSafe(work))).map_err(|payload| panicked(py, &*payload))
}
