//! The front door's errors: every way a request can be refused, each naming the file, key or option (options as
//! the CLI spells them: `--knock-limit`). A wrapper's message does not repeat its source; a front end prints the
//! chain (`std::error::Error::source`), as `anyhow`'s `{:#}` does: `specs/t.toml: translating its formula: …`.

use std::path::PathBuf;

use crate::ltl::{self, Span};
use crate::{batch, episode, record, robot, scene, task};

/// Why the front door refused a request (bad input, or an output that cannot be written).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A task or scene file that cannot be read or is not valid (with the file, line and key).
    #[error(transparent)]
    Scene(Box<scene::Error>),
    /// The scene a task file names could not be loaded.
    #[error("{}: `scene`: the scene the task names", task.display())]
    TaskScene { task: PathBuf, source: Box<scene::Error> },
    #[error("{}: the task names no scene; give one with --scene or set `scene = \"…\"` in the task file", task.display())]
    NoScene { task: PathBuf },
    /// A formula given as text does not parse or is not co-safe.
    #[error("in --formula")]
    Formula { formula: String, source: Box<ltl::Error> },
    /// The formula of a task built in code ([`super::task_from_parts`]) does not parse or is not co-safe.
    #[error("task `{task}`: in `formula`")]
    TaskFormula { task: String, formula: String, source: Box<ltl::Error> },
    /// Translation refused the formula (a budget); `what` names its source (a task file, or `--formula`).
    #[error("{what}: translating its formula")]
    Translate { what: String, source: Box<ltl::Error> },
    /// No plan, or a search budget; named by the task file.
    #[error("{}", task.display())]
    Plan { task: PathBuf, source: Box<task::Error> },
    /// The planner's plan failed the independent verifier.
    #[error("the plan failed its own verification (a bug)")]
    Verify(#[source] Box<task::VerifyError>),
    #[error(
        "--full-abstraction: the reachable abstraction has more than {max_nodes} nodes, the --max-nodes budget; raise \
         --max-nodes, or count it on a scene with fewer objects or regions"
    )]
    AbstractionTooLarge { max_nodes: usize },
    /// The robot's URDF, named by the scene key that names it.
    #[error("{}: `robot.urdf`: the URDF the scene names", scene.display())]
    Urdf { scene: PathBuf, source: Box<robot::Error> },
    /// The scene's URDF file is not there.
    #[error(
        "{}: `robot.urdf = {:?}`: no such file; a relative path is read from the scene file's folder ({}), not from \
         the current folder: write the URDF's path from there or an absolute path, or name a URDF built into \
         ltl-twin ({}), e.g. `urdf = \"{}\"`",
        scene.display(), written.display().to_string(), folder.display(), known.join(", "), known[0]
    )]
    UrdfNotFound { scene: PathBuf, written: PathBuf, folder: PathBuf, known: Vec<String> },
    /// `robot.urdf = "builtin:NAME"` with a name the binary has no URDF for.
    #[error(
        "{}: `robot.urdf`: ltl-twin has no built-in URDF `{name}`; the built-in ones are {}, or give a file's path \
         (relative to the scene file's folder)",
        scene.display(), known.join(", ")
    )]
    UnknownBuiltinUrdf { scene: PathBuf, name: String, known: Vec<String> },
    /// `run --seed` on a scene without `[randomize]`, which is what the seed draws from.
    #[error(
        "--seed: {} has no `[randomize]` table (a batch of it draws each start from the defaults): to replay a \
         batch's episode, add the table (every key optional: `[randomize]` alone takes the defaults, as the batch \
         did), or run without --seed",
        scene.display()
    )]
    SeedWithoutRandomize { scene: PathBuf },
    /// An episode could not be set up (the robot does not fit the scene, an interference that cannot apply).
    #[error(transparent)]
    Episode(Box<episode::Error>),
    /// A recording that cannot be created or written.
    #[error(transparent)]
    Record(Box<record::Error>),
    /// The golden file to write cannot be written there.
    #[error("--write-golden")]
    GoldenOutput(#[source] Box<record::Error>),
    #[error(transparent)]
    Golden(Box<episode::golden::Error>),
    #[error(transparent)]
    Batch(Box<batch::Error>),
    /// A numeric option out of its range: `--knock-limit 0: expected a distance in metres above 0`.
    #[error("{option} {value}: {reason}")]
    BadValue { option: &'static str, value: String, reason: String },
    /// An option given in a text form that does not parse or does not fit: ``--move `salad@0:cool`: …``.
    #[error("{option} `{text}`: {reason}")]
    BadText { option: &'static str, text: String, reason: String },
    /// A randomisation override out of its range (`key` as the scene file spells it: `start_offset`).
    #[error("--{}: {reason}", key.replace('_', "-"))]
    BadRandomize { key: &'static str, reason: String },
    /// An output path that names one of the run's inputs.
    #[error("{option} {}: that is {what} ({}); give another path", output.display(), input.display())]
    OverwritesInput { option: &'static str, output: PathBuf, what: &'static str, input: PathBuf },
    #[error("--write-golden: the same path as --out (the golden would replace the recording)")]
    GoldenOverRecording,
    /// An input file inside a batch folder's `failed/`, whose recordings the batch replaces.
    #[error(
        "--out {}: {what} ({}) is in its failed/ folder, whose .rrd files a batch replaces; give another --out",
        out.display(),
        input.display()
    )]
    InputInFailedFolder { out: PathBuf, what: &'static str, input: PathBuf },
    /// A proposition name given to a DFA ([`super::Translation::step`]) that its formula does not have.
    #[error("`{name}` is not a proposition of the formula (its propositions: {})", known.join(", "))]
    UnknownProposition { name: String, known: Vec<String> },
    /// A DFA state id out of range.
    #[error("state {state}: the DFA has states 0 to {}", count - 1)]
    NoSuchState { state: u32, count: usize },
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// What kind of refusal an [`Error`] is, for a front end that maps errors to its own classes (the Python
/// package's exceptions); the CLI exits 2 for all of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a file, a formula, a value, an interference, a path that names an input.
    Input,
    /// A translation or search budget ran out (the message names the option to raise).
    Budget,
    /// No plan satisfies the task on the scene.
    NoPlan,
    /// An output that cannot be written, or what the system refused (a folder another batch holds, a thread).
    Output,
    /// The plan failed its own verification: a bug.
    Bug,
}

impl Error {
    /// The formula and the span of it that is wrong, where the error is about a formula (to put a caret under
    /// it: [`ltl::caret_lines`]).
    pub fn formula_span(&self) -> Option<(&str, Span)> {
        let (formula, source) = match self {
            Error::Scene(e) => match &**e {
                scene::Error::Formula { formula, source, .. } => (formula, &**source),
                _ => return None,
            },
            Error::Formula { formula, source } | Error::TaskFormula { formula, source, .. } => (formula, &**source),
            _ => return None,
        };
        Some((formula.as_str(), source.span()?))
    }

    /// What kind of refusal this is.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::Translate { source, .. } => match **source {
                ltl::Error::TooLarge { .. } | ltl::Error::TooManyBddNodes { .. } => ErrorKind::Budget,
                _ => ErrorKind::Input,
            },
            Error::Plan { source, .. } => match **source {
                task::Error::NoPlan { .. } => ErrorKind::NoPlan,
                task::Error::Budget { .. } => ErrorKind::Budget,
                _ => ErrorKind::Input,
            },
            Error::AbstractionTooLarge { .. } => ErrorKind::Budget,
            Error::Verify(_) => ErrorKind::Bug,
            Error::Record(_) | Error::GoldenOutput(_) | Error::Io(_) => ErrorKind::Output,
            Error::Batch(e) => match **e {
                batch::Error::Write { .. }
                | batch::Error::Copy { .. }
                | batch::Error::Busy { .. }
                | batch::Error::Threads { .. } => ErrorKind::Output,
                _ => ErrorKind::Input,
            },
            // Listed, so that a new variant is sorted when it is added.
            Error::Scene(_)
            | Error::TaskScene { .. }
            | Error::NoScene { .. }
            | Error::Formula { .. }
            | Error::TaskFormula { .. }
            | Error::Urdf { .. }
            | Error::UrdfNotFound { .. }
            | Error::UnknownBuiltinUrdf { .. }
            | Error::SeedWithoutRandomize { .. }
            | Error::Episode(_)
            | Error::Golden(_)
            | Error::BadValue { .. }
            | Error::BadText { .. }
            | Error::BadRandomize { .. }
            | Error::OverwritesInput { .. }
            | Error::GoldenOverRecording
            | Error::InputInFailedFolder { .. }
            | Error::UnknownProposition { .. }
            | Error::NoSuchState { .. } => ErrorKind::Input,
        }
    }

    /// The error's message and the chain of its causes, joined by `: ` (what the CLI prints after `error: `).
    pub fn chain_text(&self) -> String {
        let mut text = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(e) = cause {
            text.push_str(": ");
            text.push_str(&e.to_string());
            cause = e.source();
        }
        text
    }
}

/// Errors of the modules below, boxed (they are large, and a request's error is rare).
macro_rules! boxed_from {
    ($($variant:ident($error:ty)),* $(,)?) => {$(
        impl From<$error> for Error {
            fn from(e: $error) -> Error {
                Error::$variant(Box::new(e))
            }
        }
    )*};
}

boxed_from!(
    Scene(scene::Error),
    Episode(episode::Error),
    Record(record::Error),
    Golden(episode::golden::Error),
    Batch(batch::Error),
);
