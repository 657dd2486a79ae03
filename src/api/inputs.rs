//! Inputs a front end builds from its own values instead of reading them from a file or a command line: a task
//! built in code, a search named in text, budgets checked. Each is refused in the words a task file or the CLI's
//! flags would be (options as the CLI spells them).

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::{Budgets, Error};
use crate::ltl;
use crate::scene::{self, Binding, TaskSpec};
use crate::task::Search;

/// A task built in code, checked as a task file is: the formula parses and is co-safe, every proposition of it is
/// bound, and the name is one a report can print. `name` defaults to `task`; `scene` is the task's default scene
/// (relative to the current folder, as a path given on the command line). The formula's text is kept as written.
pub fn task_from_parts(
    name: Option<&str>,
    formula: &str,
    propositions: BTreeMap<String, Binding>,
    scene: Option<PathBuf>,
) -> Result<TaskSpec, Error> {
    let name = name.unwrap_or("task");
    // Where a file's errors name the file, this task's name it: ``task `kitchen`: no plan: …``. No file has that
    // path, so it is never taken for an input that an output would replace.
    if let Some(problem) = scene::name_problem(name) {
        return Err(super::run::bad_value("name", &format!("{name:?}"), &format!("a task's name {problem}")));
    }
    let path = PathBuf::from(format!("task `{name}`"));
    let name = name.to_owned();
    let parsed = ltl::parse_co_safe(formula).map_err(|source| Error::TaskFormula {
        task: name.clone(),
        formula: formula.to_owned(),
        source: Box::new(source),
    })?;
    for atom in parsed.formula().atoms() {
        if !propositions.contains_key(atom) {
            let known = propositions.keys().cloned().collect();
            return Err(scene::Error::UnboundProposition { path, name: atom.to_owned(), known }.into());
        }
    }
    // The fingerprint a batch keeps (shards of different tasks do not merge), over everything that defines it.
    let described: Vec<String> = propositions.iter().map(|(p, b)| format!("{p}={}@{}", b.object, b.label)).collect();
    let scene_text = scene.as_ref().map(|s| s.display().to_string()).unwrap_or_default();
    let digest = crate::files::digest(&format!("{name}\n{formula}\n{}\n{scene_text}", described.join("\n")));
    Ok(TaskSpec {
        path,
        name,
        sentence: None,
        scene,
        formula_text: formula.to_owned(),
        formula: parsed,
        bindings: propositions,
        digest,
    })
}

/// The forms `--drop` takes.
pub(super) const DROP: &str = "ACTION or ACTION@FRACTION, e.g. --drop 6 or --drop 6@0.25";

/// `--drop`'s text split into its action (still text) and the fraction of the carry (0.5 when none is given).
pub(super) fn parse_drop(text: &str) -> Result<(&str, f64), String> {
    let Some((action, fraction)) = text.split_once('@') else { return Ok((text, 0.5)) };
    match fraction.trim().parse::<f64>() {
        Ok(f) if f > 0.0 && f < 1.0 => Ok((action, f)),
        _ => Err(format!("`{fraction}` is not a fraction of the carry between 0 and 1 (exclusive); expected {DROP}")),
    }
}

/// `astar` or `dijkstra` (as `--search` takes them).
pub fn parse_search(text: &str) -> Result<Search, Error> {
    [Search::AStar, Search::Dijkstra].into_iter().find(|s| s.name() == text).ok_or_else(|| Error::BadText {
        option: "--search",
        text: text.to_owned(),
        reason: "expected astar or dijkstra".to_string(),
    })
}

impl Budgets {
    /// Refuses a budget of 0, which would refuse every input (the CLI's flags refuse it as they parse).
    pub fn check(&self) -> Result<(), Error> {
        let t = &self.translate;
        let budgets = [
            ("--max-states", t.max_states),
            ("--max-table", t.max_table),
            ("--max-bdd-nodes", t.max_bdd_nodes),
            ("--max-nodes", self.max_nodes),
        ];
        match budgets.into_iter().find(|&(_, n)| n == 0) {
            Some((option, n)) => Err(super::run::bad_value(option, &n, "expected a whole number from 1")),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bindings(pairs: &[(&str, &str, &str)]) -> BTreeMap<String, Binding> {
        pairs.iter().map(|&(p, o, l)| (p.into(), Binding { object: o.into(), label: l.into() })).collect()
    }

    #[test]
    fn a_task_built_in_code_is_checked_as_a_task_file_is() {
        let task = task_from_parts(None, "F p", bindings(&[("p", "meat", "heat")]), None).unwrap();
        assert_eq!((task.name.as_str(), task.formula_text.as_str()), ("task", "F p"));
        let err = task_from_parts(Some("t"), "F(p & q)", bindings(&[("p", "meat", "heat")]), None).unwrap_err();
        let expected = "task `t`: proposition `q` of the formula has no binding under [propositions] (bound: p)";
        assert_eq!(err.to_string(), expected);
        let err = task_from_parts(Some("t"), "F p & G q", bindings(&[]), None).unwrap_err();
        assert!(err.chain_text().starts_with("task `t`: in `formula`: `G q` is not co-safe"), "{}", err.chain_text());
        let (formula, span) = err.formula_span().unwrap();
        assert_eq!((formula, span.start), ("F p & G q", 6));
        let err = task_from_parts(Some(""), "F p", bindings(&[("p", "meat", "heat")]), None).unwrap_err();
        assert_eq!(err.to_string(), "name \"\": a task's name must not be empty");
    }

    #[test]
    fn tasks_that_differ_have_different_fingerprints() {
        let one = task_from_parts(None, "F p", bindings(&[("p", "meat", "heat")]), None).unwrap();
        let other = task_from_parts(None, "F p", bindings(&[("p", "meat", "pers")]), None).unwrap();
        assert_ne!(one.digest, other.digest);
        assert_eq!(one.digest, task_from_parts(None, "F p", one.bindings.clone(), None).unwrap().digest);
    }

    #[test]
    fn a_drop_names_its_action_and_optionally_the_fraction_of_the_carry() {
        assert_eq!(parse_drop("3"), Ok(("3", 0.5)));
        assert_eq!(parse_drop("3@0.25"), Ok(("3", 0.25)));
        assert_eq!(parse_drop("12@ 0.75"), Ok(("12", 0.75)));
        for bad in ["3@0", "3@1", "3@-0.2", "3@1.5", "3@half", "3@", "3@NaN", "3@inf"] {
            let err = parse_drop(bad).unwrap_err();
            assert!(err.contains("between 0 and 1") && err.contains("ACTION@FRACTION"), "{bad}: {err}");
        }
    }

    #[test]
    fn a_search_is_named_as_the_cli_names_it_and_a_zero_budget_is_refused() {
        assert_eq!(parse_search("dijkstra").unwrap(), Search::Dijkstra);
        assert_eq!(parse_search("A*").unwrap_err().to_string(), "--search `A*`: expected astar or dijkstra");
        let zero = Budgets { max_nodes: 0, ..Budgets::default() };
        assert_eq!(zero.check().unwrap_err().to_string(), "--max-nodes 0: expected a whole number from 1");
        assert!(Budgets::default().check().is_ok());
    }
}
