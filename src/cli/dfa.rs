//! `ltl-twin dfa`: a formula's minimal DFA, as statistics, DOT or HOA.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Result;
use clap::ValueEnum;
use ltl_twin::api::{self, DfaFormat, FormulaInput};

use super::args::TranslateBudgets;

#[derive(clap::Args, Debug)]
#[group(id = "input", required = true, multiple = false)]
pub struct DfaArgs {
    /// A task file (TOML); its formula is translated.
    #[arg(group = "input")]
    task: Option<PathBuf>,
    /// A formula in Spot syntax, instead of a task file.
    #[arg(long, group = "input")]
    formula: Option<String>,
    /// What to print.
    #[arg(long, value_enum, default_value_t = FormatArg::Stats)]
    format: FormatArg,
    /// Print one JSON object: the statistics, plus the DOT or HOA text when --format asks for it.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    budgets: TranslateBudgets,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum FormatArg {
    Stats,
    Dot,
    Hoa,
}

pub fn dfa(args: &DfaArgs) -> Result<ExitCode> {
    let input = match (&args.task, &args.formula) {
        (Some(path), _) => FormulaInput::Task(path),
        (None, Some(text)) => FormulaInput::Text(text),
        (None, None) => unreachable!("clap requires a task or --formula"),
    };
    let translation = api::translate(input, &args.budgets.options(), Instant::now)?;
    let format = match args.format {
        FormatArg::Stats => None,
        FormatArg::Dot => Some(DfaFormat::Dot),
        FormatArg::Hoa => Some(DfaFormat::Hoa),
    };
    if args.json {
        outln!("{}", serde_json::to_string(&translation.report(format))?);
    } else if let Some(format) = format {
        out!("{}", translation.export(format));
    } else {
        let report = translation.report(None);
        outln!("formula:          {}", report.formula);
        outln!("propositions:     {}", report.propositions.join(", "));
        outln!("states:           {}", report.states);
        outln!("edges:            {}", report.edges);
        outln!("accepting states: {}", report.accepting_states);
        outln!("translated in     {}", super::render::duration(report.translate_us / 1e6));
    }
    Ok(ExitCode::SUCCESS)
}
