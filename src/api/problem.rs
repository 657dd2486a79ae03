//! A problem: a task, the scene it runs on and the task's bindings resolved against that scene, with where the
//! robot's URDF comes from. Loaded from files, from a task built in code, or from the defaults built into the
//! library (the paper's Task 2, its scene and the JACO), which a bare `ltl-twin` runs from any folder.

use std::path::Path;

use super::Error;
use crate::episode;
use crate::ltl::{Dfa, TranslateOptions};
use crate::robot::{Arm, RobotModel};
use crate::scene::{Scene, TaskBindings, TaskSpec};
use crate::task::{self, Plan, PlanOptions, Search, SearchStats};

/// The paper's Task 2: what runs when no task is named.
pub const DEFAULT_TASK: &str = "specs/task2.toml";

/// The default task, its scene and its robot, built into the library: used only when the default task is not on
/// disk. Files on disk are used whenever they are there or named.
const BUILTIN_TASK: &str = include_str!("../../specs/task2.toml");
const BUILTIN_SCENE: &str = include_str!("../../scenes/assistive_table.toml");
const BUILTIN_SCENE_PATH: &str = "scenes/assistive_table.toml";
const BUILTIN_URDF: &str = include_str!("../../assets/jaco/jaco.urdf");

/// A task on a scene, its bindings resolved.
#[derive(Clone, Debug)]
pub struct Problem {
    pub task: TaskSpec,
    pub scene: Scene,
    pub bindings: TaskBindings,
    /// The scene is the built-in one, whose URDF is built in too.
    builtin_robot: bool,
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
        Problem::on(task, scene, false)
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
            Some(path) => Problem::on(task, Scene::load(path)?, false),
            None => Problem::on(task, Scene::parse(BUILTIN_SCENE, Path::new(BUILTIN_SCENE_PATH))?, true),
        }
    }

    fn on(task: TaskSpec, scene: Scene, builtin_robot: bool) -> Result<Problem, Error> {
        let bindings = scene.bind(&task)?;
        Ok(Problem { task, scene, bindings, builtin_robot })
    }

    /// The scene's robot: its URDF (the one built in for the built-in scene; an error names the scene's key that
    /// names the file) and the arm resolved from the scene's names.
    pub fn robot(&self) -> Result<Robot, Error> {
        let urdf = &self.scene.robot.urdf;
        let model = if self.builtin_robot {
            RobotModel::from_urdf_str(BUILTIN_URDF, urdf)
        } else {
            RobotModel::from_urdf(urdf)
        };
        let model = model.map_err(|source| Error::Urdf { scene: self.scene.path.clone(), source: Box::new(source) })?;
        let (model, arm) = episode::robot_for(&self.scene, model)?;
        Ok(Robot { model, arm })
    }

    /// The files the problem was read from, with what each is (the built-in files are not on disk).
    pub fn inputs(&self) -> [(&'static str, &Path); 3] {
        [
            ("the task file", self.task.path.as_path()),
            ("the scene file", self.scene.path.as_path()),
            ("the robot's URDF", self.scene.robot.urdf.as_path()),
        ]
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
