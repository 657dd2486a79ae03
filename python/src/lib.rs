//! The Python package `ltl_twin`: a thin layer over the library's front door (`ltl_twin::api`), converting
//! arguments, results (the CLI's JSON objects, through `json.loads`) and errors (exception classes with the CLI's
//! messages), releasing the interpreter around long calls and turning Ctrl-C into the library's stop flag. It
//! knows nothing of the library's insides and has no logic of its own: what a front end needs that the door lacks
//! is added to the door.
//!
//! One file per part: `dfa` (`dfa()`, `Dfa`), `task` (`Task`, the task argument), `calls` (`plan`, `run`,
//! `batch`), `errors` (the classes, the mapping, panics), `long_call` (the worker thread, the wait, Ctrl-C), `json`.

mod calls;
mod dfa;
mod errors;
mod json;
mod long_call;
mod task;

use pyo3::prelude::*;

/// Plan pick-and-place tasks from co-safe LTL and run them on a simulated robot arm (a physics digital twin).
///
/// dfa(formula) translates a formula to its minimal DFA; plan(task), run(task) and batch(task, episodes=N) return
/// the objects `ltl-twin plan --json`, `run --json` and `batch` write, as dicts and lists. A task is a task file's
/// path or a Task built in code. Errors are ltl_twin.Error and its subclasses, with the CLI's messages.
#[pymodule]
#[pyo3(name = "ltl_twin")]
fn ltl_twin_module(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add("__version__", env!("CARGO_PKG_VERSION"))?;
    module.add_class::<task::Task>()?;
    module.add_class::<dfa::Dfa>()?;
    module.add_function(wrap_pyfunction!(dfa::dfa, module)?)?;
    module.add_function(wrap_pyfunction!(calls::plan, module)?)?;
    module.add_function(wrap_pyfunction!(calls::run, module)?)?;
    module.add_function(wrap_pyfunction!(calls::batch, module)?)?;
    module.add_function(wrap_pyfunction!(raise_panic, module)?)?;
    errors::register(module)
}

/// For the tests: panics in Rust with `message`, to show that a panic reaches Python as `InternalError`.
#[pyfunction]
#[pyo3(name = "_panic")]
fn raise_panic(py: Python<'_>, message: String) -> PyResult<()> {
    errors::detached(py, move || panic!("{message}"))
}
