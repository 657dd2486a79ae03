//! What the commands' flags share: the budgets, the search, number parsers, and negative numbers as values.

use std::io::IsTerminal;

use clap::ValueEnum;
use ltl_twin::api;
use ltl_twin::ltl::TranslateOptions;
use ltl_twin::task::{PlanOptions, Search};

/// How much the translation of a formula may build before it stops with a clear error.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct TranslateBudgets {
    /// Stop translating the formula past this many DFA states (exit 2).
    #[arg(long, default_value_t = TranslateOptions::default().max_states, value_name = "N", value_parser = from_one)]
    max_states: usize,
    /// Stop translating once the DFA states found × letters (2^propositions) pass this many transition-table
    /// entries (exit 2); 20 million take about 240 MB.
    #[arg(long, default_value_t = TranslateOptions::default().max_table, value_name = "N", value_parser = from_one)]
    max_table: usize,
    /// Stop translating once the formula's residuals hold this many BDD nodes (exit 2); 4 million take about
    /// 320 MB.
    #[arg(long, default_value_t = TranslateOptions::default().max_bdd_nodes, value_name = "N", value_parser = from_one)]
    max_bdd_nodes: usize,
}

impl TranslateBudgets {
    pub fn options(&self) -> TranslateOptions {
        let TranslateBudgets { max_states, max_table, max_bdd_nodes } = *self;
        TranslateOptions { max_states, max_table, max_bdd_nodes, ..TranslateOptions::default() }
    }
}

/// How much work translation and search may do before they stop with a clear error.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct Budgets {
    #[command(flatten)]
    translate: TranslateBudgets,
    /// Stop the product search past this many product nodes (exit 2); 50 million take about 3 GB.
    #[arg(long, default_value_t = PlanOptions::default().max_nodes, value_name = "N", value_parser = from_one)]
    max_nodes: usize,
}

impl Budgets {
    pub fn api(&self) -> api::Budgets {
        api::Budgets { translate: self.translate.options(), max_nodes: self.max_nodes }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SearchArg {
    Dijkstra,
    Astar,
}

impl From<SearchArg> for Search {
    fn from(s: SearchArg) -> Search {
        match s {
            SearchArg::Dijkstra => Search::Dijkstra,
            SearchArg::Astar => Search::AStar,
        }
    }
}

/// The spinner of a long search, on a terminal only.
pub fn search_progress() -> Option<fn(&ltl_twin::task::SearchStats)> {
    std::io::stderr().is_terminal().then_some(super::render::search_progress as fn(&ltl_twin::task::SearchStats))
}

/// A count or seed: a whole number from 0 (clap's own message for `-1` or `2.5` is "invalid digit found in string").
pub fn whole<T: std::str::FromStr>(text: &str) -> Result<T, String> {
    text.parse().map_err(|_| "expected a whole number: 0, 1, 2, … (at most 2^64 - 1)".to_string())
}

/// A budget or an episode count: a whole number from 1 (a budget of 0 would refuse every input).
pub fn from_one(text: &str) -> Result<usize, String> {
    match whole::<usize>(text) {
        Ok(n) if n > 0 => Ok(n),
        _ => Err("expected a whole number from 1".to_string()),
    }
}

/// The command line with each negative number given as a flag's value joined to its flag (`--knock-limit -1e-3` →
/// `--knock-limit=-1e-3`, also `-1,2` and `-1/2`), so that it reaches the flag's own check, which names the flag
/// and its range. Clap takes a value starting with `-` for a flag, and suggests `-- -1`, which makes it a
/// positional argument instead. Only flags that take a value are joined (`--json -1` stays two arguments, and
/// clap says that `-1` is unexpected). Nothing after a bare `--` is touched.
pub fn join_negative_values(args: impl IntoIterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let takes_value = value_flags(&<super::Cli as clap::CommandFactory>::command());
    let long_flag = |a: &str| a.strip_prefix("--").is_some_and(|name| takes_value.iter().any(|f| f == name));
    let negative = |v: &str| v.starts_with('-') && v.split([',', '/']).all(|part| part.parse::<f64>().is_ok());
    let mut joined = Vec::new();
    let mut args = args.into_iter().peekable();
    while let Some(arg) = args.next() {
        if arg == "--" {
            joined.push(arg);
            joined.extend(args);
            break;
        }
        let value = args.peek().and_then(|v| v.to_str()).filter(|v| negative(v)).map(str::to_owned);
        match (arg.to_str().filter(|a| long_flag(a)), value) {
            (Some(flag), Some(value)) => {
                joined.push(format!("{flag}={value}").into());
                args.next();
            }
            _ => joined.push(arg),
        }
    }
    joined
}

/// The long names of the flags that take a value, in `command` and its subcommands.
fn value_flags(command: &clap::Command) -> Vec<String> {
    let own = command.get_arguments().filter(|a| a.get_action().takes_values() && !a.is_positional());
    let mut names: Vec<String> = own.filter_map(|a| a.get_long().map(str::to_owned)).collect();
    names.extend(command.get_subcommands().flat_map(value_flags));
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_negative_number_after_a_long_flag_is_joined_to_it_and_nothing_else_is() {
        let joined = |args: &[&str]| -> Vec<String> {
            let args = args.iter().map(std::ffi::OsString::from);
            join_negative_values(args).into_iter().map(|a| a.into_string().unwrap()).collect()
        };
        assert_eq!(joined(&["ltl-twin", "run", "--knock-limit", "-1e-3"]), ["ltl-twin", "run", "--knock-limit=-1e-3"]);
        assert_eq!(joined(&["--start-yaw", "-.5", "--json"]), ["--start-yaw=-.5", "--json"]);
        assert_eq!(joined(&["--mass-scale", "-1,2", "--shard", "-1/2"]), ["--mass-scale=-1,2", "--shard=-1/2"]);
        assert_eq!(joined(&["--tolerance", "-inf"]), ["--tolerance=-inf"]);
        // A flag after a flag, a value that is no number, a flag with its value, a short flag, after `--`, a flag
        // that takes no value, a flag that does not exist: as given.
        for args in [
            &["--knock-limit", "--json"][..],
            &["--json", "-1"],
            &["--no-such-flag", "-1"],
            &["--nudge", "-salad@5:0,0,0"],
            &["--out=x", "-1"],
            &["-h", "-1"],
            &["--", "--seed", "-1"],
        ] {
            assert_eq!(joined(args), args);
        }
    }
}
