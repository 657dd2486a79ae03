//! The `ltl-twin` command line: parses the arguments, runs the command, prints, and maps outcomes to exit codes
//! (0 success, 1 a run that failed, 2 bad input or output that cannot be written, 3 placements off their golden,
//! 130/143 interrupted by SIGINT/SIGTERM, 141 standard output closed before everything was printed).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse_from(cli::join_negative_values(std::env::args_os()));
    let signals = cli::Signals::install();
    match cli::run(&args, &signals) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("{}", cli::describe_error(&error));
            ExitCode::from(cli::EXIT_BAD_INPUT)
        }
    }
}
