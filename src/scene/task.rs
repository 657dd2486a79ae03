//! Task files: a co-safe formula in Spot syntax and what each of its propositions means.
//!
//! ```toml
//! name = "task1"                                  # optional; the file stem otherwise
//! sentence = "First, heat the meat and serve the salad, next serve the meat"   # optional
//! scene = "../scenes/assistive_table.toml"        # optional default scene, relative to this file
//! formula = "F(p_mh & p_sp & X F p_mp)"
//!
//! [propositions]                                  # every proposition of the formula: object o is at label l
//! p_mh = { object = "meat", label = "heat" }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{Error, toml_error};
use crate::ltl::{self, CoSafe};

/// "Object `object` is at a location labelled `label`."
#[derive(Clone, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    pub object: String,
    pub label: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    name: Option<String>,
    sentence: Option<String>,
    scene: Option<PathBuf>,
    formula: toml::Spanned<String>,
    #[serde(default)]
    propositions: BTreeMap<String, Binding>,
}

/// A validated task file.
#[derive(Clone, Debug)]
pub struct TaskSpec {
    pub path: PathBuf,
    pub name: String,
    pub sentence: Option<String>,
    /// The default scene, resolved against the task file's folder.
    pub scene: Option<PathBuf>,
    pub formula_text: String,
    pub formula: CoSafe,
    /// Every binding of the file, by proposition name (a superset of the formula's propositions).
    pub bindings: BTreeMap<String, Binding>,
    /// The file's fingerprint (a batch keeps it, so that shards of edited tasks do not merge); empty in memory.
    pub digest: String,
}

impl TaskSpec {
    /// A task made in memory (generated tasks, tests): named `name`, with no file, sentence or default scene, and
    /// the formula's text as [`std::fmt::Display`] writes it.
    pub fn in_memory(name: &str, formula: CoSafe, bindings: BTreeMap<String, Binding>) -> TaskSpec {
        TaskSpec {
            path: name.into(),
            name: name.into(),
            sentence: None,
            scene: None,
            formula_text: formula.formula().to_string(),
            formula,
            bindings,
            digest: String::new(),
        }
    }

    pub fn load(path: &Path) -> Result<TaskSpec, Error> {
        let text = crate::files::read_input(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
        TaskSpec::parse(&text, path)
    }

    /// Parses the text of a task file; `path` names it in errors and anchors its relative paths.
    pub fn parse(text: &str, path: &Path) -> Result<TaskSpec, Error> {
        let file: TaskFile = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        let formula_text = file.formula.get_ref().clone();
        let formula = ltl::parse_co_safe(&formula_text).map_err(|source| {
            // Point into the file when the TOML string holds the formula verbatim (no escapes).
            let value = file.formula.span();
            let inner = value.start + 1;
            let verbatim = text.get(inner..value.end.saturating_sub(1)) == Some(formula_text.as_str());
            let offset = match (verbatim, source.span()) {
                (true, Some(span)) => inner + span.start,
                _ => value.start,
            };
            let (line, column) = line_column(text, offset);
            Error::Formula {
                path: path.to_owned(),
                line,
                column,
                formula: formula_text.clone(),
                source: Box::new(source),
            }
        })?;
        for name in formula.formula().atoms() {
            if !file.propositions.contains_key(name) {
                return Err(Error::UnboundProposition {
                    path: path.to_owned(),
                    name: name.to_owned(),
                    known: file.propositions.keys().cloned().collect(),
                });
            }
        }
        let name = super::file_or_given_name(file.name, path, "task")?;
        let folder = path.parent().unwrap_or(Path::new(""));
        Ok(TaskSpec {
            path: path.to_owned(),
            name,
            sentence: file.sentence,
            scene: file.scene.map(|s| folder.join(s)),
            formula_text,
            formula,
            bindings: file.propositions,
            digest: crate::files::digest(text),
        })
    }
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_formula_error_points_at_its_column_in_the_file() {
        let text = "formula = \"F(a &)\"\n[propositions]\na = { object = \"meat\", label = \"heat\" }\n";
        let err = TaskSpec::parse(text, Path::new("t.toml")).unwrap_err();
        let Error::Formula { line, column, .. } = &err else { panic!("{err:?}") };
        assert_eq!((*line, *column), (1, 17));
        assert_eq!(err.to_string(), "t.toml:1:17: in `formula`");
    }

    #[test]
    fn the_scene_path_is_relative_to_the_task_file() {
        let text = "scene = \"../scenes/s.toml\"\nformula = \"true\"\n";
        let task = TaskSpec::parse(text, Path::new("specs/t.toml")).unwrap();
        assert_eq!(task.scene, Some(PathBuf::from("specs/../scenes/s.toml")));
        assert_eq!(task.name, "t");
    }

    #[test]
    fn a_name_taken_from_the_file_is_checked_like_one_written_in_it() {
        let text = "formula = \"true\"\n";
        let err = TaskSpec::parse(text, Path::new("specs/t\u{1b}[2J.toml")).unwrap_err().to_string();
        assert!(err.contains("`name`: \"t\\u{1b}[2J\" (or the file's name"), "{err}");
        assert!(err.contains("must not hold control or invisible characters"), "{err}");
        let digest = TaskSpec::parse(text, Path::new("t.toml")).unwrap().digest;
        assert_eq!(digest, TaskSpec::parse("formula = \"true\"\r\n", Path::new("t.toml")).unwrap().digest);
        assert_ne!(digest, TaskSpec::parse("formula = \"false\"\n", Path::new("t.toml")).unwrap().digest);
    }
}
