//! A problem: a task, the scene it runs on and the task's bindings resolved against that scene, with where the
//! robot's URDF comes from. Loaded from files, from a task built in code, or from the defaults built into the
//! library (the paper's Task 2, its scene and the JACO), which a bare `ltl-twin` runs from any folder.

use std::path::Path;

use super::Error;
use crate::episode;
use crate::ltl::{Dfa, TranslateOptions};
use crate::robot::{Arm, RobotModel};
use crate::scene::{BUILTIN_URDF_PREFIX, Scene, TaskBindings, TaskSpec, UrdfSource};
use crate::task::{self, Plan, PlanOptions, Search, SearchStats};

/// The paper's Task 2: what runs when no task is named.
pub const DEFAULT_TASK: &str = "specs/task2.toml";

/// The default task and its scene, built into the library: used only when the default task is not on disk. Files
/// on disk are used whenever they are there or named.
const BUILTIN_TASK: &str = include_str!("../../specs/task2.toml");
const BUILTIN_SCENE: &str = include_str!("../../scenes/assistive_table.toml");
const BUILTIN_SCENE_PATH: &str = "scenes/assistive_table.toml";

/// The URDFs built into the binary, by the name a scene writes after `builtin:` (`urdf = "builtin:jaco"`), so that
/// a scene file works from any folder. Each is a copy of a file under `assets/`; another arm is one more entry.
pub const BUILTIN_URDFS: &[(&str, &str)] =
    &[("jaco", include_str!("../../assets/jaco/jaco.urdf")), ("panda", include_str!("../../assets/panda/panda.urdf"))];

/// The built-in URDFs as a scene writes them: `builtin:jaco`, ….
pub fn builtin_urdf_names() -> Vec<String> {
    BUILTIN_URDFS.iter().map(|(name, _)| format!("{BUILTIN_URDF_PREFIX}{name}")).collect()
}

/// The built-in URDF of the paper's scene (`paper_default` without the scene on disk).
const PAPER_URDF: &str = "jaco";

/// A task on a scene, its bindings resolved.
#[derive(Clone, Debug)]
pub struct Problem {
    pub task: TaskSpec,
    pub scene: Scene,
    pub bindings: TaskBindings,
}

/// The scene's robot: its model and the arm resolved from the scene's names. Loaded once, shared by every
/// episode of a run or batch.
#[derive(Debug)]
pub struct Robot {
    pub model: RobotModel,
    pub arm: Arm,
}

impl Problem {
    /// The task file at `task`, on `scene` (or the scene the task file names).
    pub fn load(task: &Path, scene: Option<&Path>) -> Result<Problem, Error> {
        Problem::new(TaskSpec::load(task)?, scene)
    }

    /// A task already loaded or built in code ([`TaskSpec::in_memory`]), on `scene` (or the scene the task names).
    pub fn new(task: TaskSpec, scene: Option<&Path>) -> Result<Problem, Error> {
        let scene = match (scene, &task.scene) {
            (Some(path), _) => Scene::load(path)?,
            (None, Some(path)) => Scene::load(path)
                .map_err(|source| Error::TaskScene { task: task.path.clone(), source: Box::new(source) })?,
            (None, None) => return Err(Error::NoScene { task: task.path.clone() }),
        };
        Problem::on(task, scene)
    }

    /// What runs when no task is named: the paper's Task 2 from `specs/task2.toml` when that file is there (in
    /// the current folder), otherwise the copy built in; on `scene`, or the task's scene (built in too when the
    /// task is).
    pub fn paper_default(scene: Option<&Path>) -> Result<Problem, Error> {
        if Path::new(DEFAULT_TASK).exists() {
            return Problem::load(Path::new(DEFAULT_TASK), scene);
        }
        let task = TaskSpec::parse(BUILTIN_TASK, Path::new(DEFAULT_TASK))?;
        match scene {
            Some(path) => Problem::on(task, Scene::load(path)?),
            None => {
                // The built-in scene names the JACO's file in the repository, which is not there: its copy is.
                let mut scene = Scene::parse(BUILTIN_SCENE, Path::new(BUILTIN_SCENE_PATH))?;
                scene.robot.urdf = format!("{BUILTIN_URDF_PREFIX}{PAPER_URDF}").into();
                scene.robot.urdf_source = UrdfSource::BuiltIn { name: PAPER_URDF.to_string() };
                Problem::on(task, scene)
            }
        }
    }

    /// The task on the scene, its bindings resolved; a built-in URDF the binary does not have is refused here.
    fn on(task: TaskSpec, scene: Scene) -> Result<Problem, Error> {
        let bindings = scene.bind(&task)?;
        if let UrdfSource::BuiltIn { name } = &scene.robot.urdf_source
            && builtin_urdf(name).is_none()
        {
            let (scene, name, known) = (scene.path.clone(), name.clone(), builtin_urdf_names());
            return Err(Error::UnknownBuiltinUrdf { scene, name, known });
        }
        Ok(Problem { task, scene, bindings })
    }

    /// The scene's robot: its URDF (a file, or one built in) and the arm resolved from the scene's names. An error
    /// names the scene's `robot.urdf`; a file that is not there says where it was looked for and what to write.
    pub fn robot(&self) -> Result<Robot, Error> {
        let mount = &self.scene.robot;
        let urdf_error = |source| Error::Urdf { scene: self.scene.path.clone(), source: Box::new(source) };
        let model = match &mount.urdf_source {
            UrdfSource::BuiltIn { name } => {
                let text = builtin_urdf(name).expect("`Problem::on` refuses an unknown built-in URDF");
                RobotModel::from_urdf_str(text, &mount.urdf).map_err(urdf_error)?
            }
            UrdfSource::File { written } => RobotModel::from_urdf(&mount.urdf).map_err(|e| match e {
                crate::robot::Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                    self.urdf_not_found(written)
                }
                e => urdf_error(e),
            })?,
        };
        let (model, arm) = episode::robot_for(&self.scene, model)?;
        Ok(Robot { model, arm })
    }

    fn urdf_not_found(&self, written: &Path) -> Error {
        let folder = self.scene.path.parent().filter(|f| !f.as_os_str().is_empty()).unwrap_or(Path::new("."));
        Error::UrdfNotFound {
            scene: self.scene.path.clone(),
            written: written.to_owned(),
            folder: std::fs::canonicalize(folder).unwrap_or_else(|_| folder.to_owned()),
            known: builtin_urdf_names(),
        }
    }

    /// The files the problem was read from, with what each is (the built-in files are not on disk, and a built-in
    /// URDF is not listed).
    pub fn inputs(&self) -> Vec<(&'static str, &Path)> {
        let mut inputs =
            vec![("the task file", self.task.path.as_path()), ("the scene file", self.scene.path.as_path())];
        if let UrdfSource::File { .. } = self.scene.robot.urdf_source {
            inputs.push(("the robot's URDF", self.scene.robot.urdf.as_path()));
        }
        inputs
    }

    /// The task's formula as a DFA; errors name the task file.
    pub fn translate(&self, budgets: &TranslateOptions) -> Result<Dfa, Error> {
        Dfa::translate(&self.task.formula, budgets)
            .map_err(|source| Error::Translate { what: self.task.path.display().to_string(), source: Box::new(source) })
    }

    /// The task's plan on the scene; a task no plan satisfies (or that exceeds the budget) is named by its file.
    pub fn plan(&self, dfa: &Dfa, options: &PlanOptions) -> Result<Plan, Error> {
        task::plan(&self.scene, &self.bindings, dfa, options)
            .map_err(|source| Error::Plan { task: self.task.path.clone(), source: Box::new(source) })
    }

    /// Checks `plan` against the abstraction's rules and the formula, independently of the planner.
    pub fn verify(&self, plan: &Plan) -> Result<(), Error> {
        task::verify(&self.scene, &self.bindings, &self.task.formula, plan).map_err(|e| Error::Verify(Box::new(e)))
    }

    /// Where a problem's outputs are named from: the task's name, made safe as a file name.
    pub fn output_stem(&self) -> String {
        super::file_name(&self.task.name)
    }
}

/// The text of the built-in URDF `name` (as written after `builtin:`).
fn builtin_urdf(name: &str) -> Option<&'static str> {
    BUILTIN_URDFS.iter().find(|(n, _)| *n == name).map(|&(_, text)| text)
}

/// How much work translation and search may do before they stop with an error that says what was explored.
#[derive(Clone, Copy, Debug)]
pub struct Budgets {
    /// DFA states, table entries and BDD nodes ([`TranslateOptions`]'s defaults).
    pub translate: TranslateOptions,
    /// Product nodes of the search ([`PlanOptions`]'s default).
    pub max_nodes: usize,
}

impl Default for Budgets {
    fn default() -> Self {
        Budgets { translate: TranslateOptions::default(), max_nodes: PlanOptions::default().max_nodes }
    }
}

impl Budgets {
    /// The search's options under this budget.
    pub fn plan_options(&self, search: Search, progress: Option<fn(&SearchStats)>) -> PlanOptions {
        PlanOptions { search, max_nodes: self.max_nodes, progress }
    }
}
