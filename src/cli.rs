//! The commands of the binary. Only this layer prints, measures wall-clock time and uses `anyhow`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use ltl_twin::ltl::{self, Dfa, TranslateOptions, export};
use ltl_twin::scene::{self, TaskSpec};

/// The paper's Task 2, which a bare `ltl-twin` runs.
const DEFAULT_TASK: &str = "specs/task2.toml";

/// Exit code for input that cannot be used (bad files, bad formulas, unsatisfiable tasks).
pub const EXIT_BAD_INPUT: u8 = 2;

#[derive(Parser, Debug)]
#[command(
    name = "ltl-twin",
    version,
    about = "Plans pick-and-place tasks from co-safe LTL and runs them on a simulated JACO"
)]
pub struct Cli {
    /// Without a command: the paper's Task 2 (`specs/task2.toml`) as far as the pipeline goes.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Translate a task's formula (or one given with --formula) to its minimal DFA.
    Dfa(DfaArgs),
}

#[derive(clap::Args, Debug)]
struct DfaArgs {
    /// A task file (TOML); its formula is translated.
    #[arg(required_unless_present = "formula", conflicts_with = "formula")]
    task: Option<PathBuf>,
    /// A formula in Spot syntax, instead of a task file.
    #[arg(long)]
    formula: Option<String>,
    /// What to print.
    #[arg(long, value_enum, default_value_t = DfaFormat::Stats)]
    format: DfaFormat,
    /// Print one JSON object: the statistics, plus the DOT or HOA text when --format asks for it.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum DfaFormat {
    Stats,
    Dot,
    Hoa,
}

/// A formula given on the command line that does not parse or is not co-safe.
#[derive(Debug, thiserror::Error)]
#[error("in --formula")]
struct FormulaArgError {
    formula: String,
    source: ltl::Error,
}

pub fn run(cli: &Cli) -> Result<ExitCode> {
    match &cli.command {
        Some(Command::Dfa(args)) => dfa(args),
        None => dfa(&DfaArgs {
            task: Some(PathBuf::from(DEFAULT_TASK)),
            formula: None,
            format: DfaFormat::Stats,
            json: false,
        }),
    }
}

fn dfa(args: &DfaArgs) -> Result<ExitCode> {
    let (text, formula) = match (&args.task, &args.formula) {
        (Some(path), _) => {
            let task = TaskSpec::load(path)?;
            (task.formula_text, task.formula)
        }
        (None, Some(text)) => {
            let formula =
                ltl::parse_co_safe(text).map_err(|source| FormulaArgError { formula: text.clone(), source })?;
            (text.clone(), formula)
        }
        (None, None) => unreachable!("clap requires a task or --formula"),
    };
    let started = Instant::now();
    let dfa = Dfa::translate(&formula, &TranslateOptions::default()).context("translating the formula")?;
    let translate_us = started.elapsed().as_secs_f64() * 1e6;
    let stats = dfa.stats();
    let rendered = match args.format {
        DfaFormat::Stats => None,
        DfaFormat::Dot => Some(("dot", export::to_dot(&dfa, &text))),
        DfaFormat::Hoa => Some(("hoa", export::to_hoa(&dfa, &text))),
    };
    if args.json {
        let mut json = serde_json::json!({
            "formula": text,
            "propositions": dfa.propositions(),
            "states": stats.states,
            "edges": stats.edges,
            "accepting_states": stats.accepting_states,
            "translate_us": translate_us,
        });
        if let Some((key, body)) = rendered {
            json[key] = body.into();
        }
        println!("{json}");
    } else if let Some((_, body)) = rendered {
        print!("{body}");
    } else {
        println!("formula:          {text}");
        println!("propositions:     {}", dfa.propositions().join(", "));
        println!("states:           {}", stats.states);
        println!("edges:            {}", stats.edges);
        println!("accepting states: {}", stats.accepting_states);
        println!("translated in     {translate_us:.1} µs");
    }
    Ok(ExitCode::SUCCESS)
}

/// The error for a terminal: the message chain, and a caret under the part of a formula that is wrong.
pub fn describe_error(error: &anyhow::Error) -> String {
    let mut text = format!("error: {error:#}");
    let spanned = if let Some(scene::Error::Formula { formula, source, .. }) = error.downcast_ref::<scene::Error>() {
        Some((formula, &**source))
    } else {
        error.downcast_ref::<FormulaArgError>().map(|e| (&e.formula, &e.source))
    };
    if let Some((formula, source)) = spanned
        && let Some(span) = source.span()
    {
        for line in ltl::caret_lines(formula, span).lines() {
            text.push_str("\n  ");
            text.push_str(line);
        }
    }
    text
}
