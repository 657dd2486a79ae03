//! `Task`: a task built in code (a formula and what its propositions mean), and the `task` argument of `plan`,
//! `run` and `batch` (a task file's path, or a `Task`) with the `scene` beside it, as the library's `Problem`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use ltl_twin::api::{self, Problem};
use ltl_twin::scene::{Binding, TaskSpec};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::errors;

/// A task built in code: a co-safe formula in Spot syntax and, for each proposition, the object and the label of
/// the locations where it holds ("object is at a location labelled label").
///
///     Task("F(p_mh & X F p_mp)", {"p_mh": ("meat", "heat"), "p_mp": ("meat", "pers")},
///          scene="scenes/assistive_table.toml", name="meat")
///
/// It is checked as a task file is (the formula parses and is co-safe, every proposition is bound, the name can be
/// printed); `InputError` otherwise. `scene` is the default scene of `plan`, `run` and `batch` (a path relative to
/// the current folder); `name` (default "task") names the task in reports and errors.
#[pyclass(frozen, module = "ltl_twin", name = "Task")]
pub struct Task {
    pub spec: TaskSpec,
}

#[pymethods]
impl Task {
    #[new]
    #[pyo3(signature = (formula, propositions=None, *, scene=None, name=None))]
    fn new(
        py: Python<'_>,
        formula: &str,
        propositions: Option<BTreeMap<String, (String, String)>>,
        scene: Option<PathBuf>,
        name: Option<&str>,
    ) -> PyResult<Task> {
        let bindings = (propositions.unwrap_or_default().into_iter())
            .map(|(p, (object, label))| (p, Binding { object, label }))
            .collect();
        let spec = api::task_from_parts(name, formula, bindings, scene).map_err(|e| errors::to_py(py, &e))?;
        Ok(Task { spec })
    }

    /// The formula as written.
    #[getter]
    fn formula(&self) -> &str {
        &self.spec.formula_text
    }

    /// Each proposition's (object, label).
    #[getter]
    fn propositions(&self) -> BTreeMap<String, (String, String)> {
        (self.spec.bindings.iter()).map(|(p, b)| (p.clone(), (b.object.clone(), b.label.clone()))).collect()
    }

    /// The default scene's path, or None.
    #[getter]
    fn scene(&self) -> Option<String> {
        self.spec.scene.as_ref().map(|s| s.display().to_string())
    }

    #[getter]
    fn name(&self) -> &str {
        &self.spec.name
    }

    fn __repr__(&self) -> String {
        let bindings: Vec<String> =
            (self.spec.bindings.iter()).map(|(p, b)| format!("{p:?}: ({:?}, {:?})", b.object, b.label)).collect();
        let scene = self.spec.scene.as_ref().map_or("None".to_string(), |s| format!("{:?}", s.display().to_string()));
        format!(
            "Task({:?}, {{{}}}, scene={scene}, name={:?})",
            self.spec.formula_text,
            bindings.join(", "),
            self.spec.name
        )
    }
}

/// Where a problem comes from: a task file, or a task built in code; and the scene, if one was given.
pub enum TaskInput {
    File(PathBuf),
    Built(Box<TaskSpec>),
}

impl TaskInput {
    /// The `task` argument: a path (str or os.PathLike) or a `Task`.
    pub fn from_arg(task: &Bound<'_, PyAny>) -> PyResult<TaskInput> {
        if let Ok(built) = task.cast::<Task>() {
            return Ok(TaskInput::Built(Box::new(built.get().spec.clone())));
        }
        match task.extract::<PathBuf>() {
            Ok(path) => Ok(TaskInput::File(path)),
            Err(_) => Err(PyTypeError::new_err(format!(
                "task: expected a task file's path (str or os.PathLike) or an ltl_twin.Task, not {}",
                task.get_type().name()?
            ))),
        }
    }

    /// The problem on `scene` (or the task's own scene). Reads files: call it detached.
    pub fn load(self, scene: Option<&std::path::Path>) -> Result<Problem, api::Error> {
        match self {
            TaskInput::File(path) => Problem::load(&path, scene),
            TaskInput::Built(spec) => Problem::new(*spec, scene),
        }
    }
}
