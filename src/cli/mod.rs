//! The commands of the binary, one file each (`dfa`, `plan`, `run`, `batch`, `merge`), over the library's front door
//! ([`ltl_twin::api`]). A command parses its flags, calls the door and prints. Only this layer prints, owns the
//! signal handling and uses `anyhow`.

/// Prints to standard output like `print!`; see [`write_stdout`].
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli::write_stdout(format_args!($($arg)*)) };
}

/// Prints a line to standard output like `println!`; see [`write_stdout`].
macro_rules! outln {
    ($($arg:tt)*) => { $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

mod args;
mod batch;
mod dfa;
mod merge;
mod plan;
mod render;
mod run;
mod signals;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

pub use args::join_negative_values;
pub use render::describe_error;
pub use signals::Signals;

/// Exit code of a run whose episode failed.
pub const EXIT_EPISODE_FAILED: u8 = 1;

/// Exit code for input that cannot be used (bad files, bad formulas, unsatisfiable tasks).
pub const EXIT_BAD_INPUT: u8 = 2;

/// Exit code of `run --expect` when an object is not where its golden says.
pub const EXIT_GOLDEN_MISMATCH: u8 = 3;

/// Exit code when standard output is closed before everything is printed (`ltl-twin dfa … | head -1`): 128 +
/// SIGPIPE, as a shell reports a program that signal stopped; nothing more is printed.
pub const EXIT_STDOUT_CLOSED: u8 = 141;

/// Writes what a command prints. Every file a command writes is whole before it prints about it, so when standard
/// output is closed (a pipe's reader gone) the process ends there, quietly, with [`EXIT_STDOUT_CLOSED`]; when it
/// cannot take the text (a full disk) it says so and ends with [`EXIT_BAD_INPUT`], as other output errors do.
/// `println!` would panic in both cases.
pub fn write_stdout(text: std::fmt::Arguments) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    if let Err(error) = stdout.write_fmt(text).and_then(|()| stdout.flush()) {
        if error.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(EXIT_STDOUT_CLOSED.into());
        }
        eprintln!("ltl-twin: cannot write to standard output: {error}");
        std::process::exit(EXIT_BAD_INPUT.into());
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "ltl-twin",
    version,
    about = "Plans pick-and-place tasks from co-safe LTL and runs them on a simulated robot arm",
    after_help = "Without a command, ltl-twin runs the paper's Task 2 on the paper's scene (as `ltl-twin run`)."
)]
pub struct Cli {
    /// Without a command: `run`, on the paper's Task 2 (`specs/task2.toml`) and scene.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Translate a task's formula (or one given with --formula) to its minimal DFA.
    Dfa(dfa::DfaArgs),
    /// Plan a task on a scene: the shortest pick-and-place plan whose label trace satisfies the formula.
    Plan(plan::PlanArgs),
    /// Plan a task and execute it in the physics twin, recording the run for Rerun.
    Run(run::RunArgs),
    /// Run many randomised episodes of a task in parallel (Monte Carlo), or merge the outputs of shards.
    Batch(batch::BatchArgs),
}

pub fn run(cli: &Cli, signals: &Signals) -> Result<ExitCode> {
    match &cli.command {
        Some(Command::Dfa(args)) => dfa::dfa(args),
        Some(Command::Plan(args)) => plan::plan(args),
        Some(Command::Run(args)) => run::run(args, signals),
        None => {
            // `ltl-twin run` with every default, as clap gives them (so that they are written once).
            let Cli { command: Some(Command::Run(defaults)) } = Cli::parse_from(["ltl-twin", "run"]) else {
                unreachable!("`run` parses as the run command")
            };
            run::run(&defaults, signals)
        }
        Some(Command::Batch(args)) => match &args.merge {
            Some(batch::BatchCommand::Merge(m)) => merge::merge(m, signals),
            None => batch::batch(args, signals),
        },
    }
}

/// The exit code of a batch or merge: 0 when every episode succeeded, 1 otherwise.
fn batch_exit_code(summary: &ltl_twin::batch::Summary) -> ExitCode {
    if summary.successes == summary.episodes { ExitCode::SUCCESS } else { ExitCode::from(EXIT_EPISODE_FAILED) }
}
