//! Scene and task files: serde mirrors of the TOML, validated into immutable values with typed ids.
//!
//! A task file ([`task`]) binds each proposition of a co-safe formula to "object `o` is at a location labelled `l`"
//! (Pereira & Adorno, §II-A). Every problem is an [`Error`] that names the file and the place in it.

pub mod task;

use std::path::{Path, PathBuf};

pub use task::{Binding, TaskSpec};

use crate::ltl;

/// Errors of scene and task files. Each names the file; TOML problems carry a line and column.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: cannot read the file", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}:{column}: {message}", path.display())]
    Toml { path: PathBuf, line: usize, column: usize, message: String },
    #[error("{}:{line}:{column}: in `formula`", path.display())]
    Formula { path: PathBuf, line: usize, column: usize, formula: String, source: Box<ltl::Error> },
    #[error(
        "{}: proposition `{name}` of the formula has no binding under [propositions] (bound: {})",
        path.display(),
        if known.is_empty() { "none".to_string() } else { known.join(", ") }
    )]
    UnboundProposition { path: PathBuf, name: String, known: Vec<String> },
}

/// A TOML syntax or schema error, located in the file.
pub(crate) fn toml_error(path: &Path, text: &str, error: &toml::de::Error) -> Error {
    let (line, column) = error.span().map_or((1, 1), |span| task::line_column(text, span.start));
    Error::Toml { path: path.to_owned(), line, column, message: error.message().trim().to_string() }
}
