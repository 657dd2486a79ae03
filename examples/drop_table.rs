//! Every carry of the paper's two tasks dropped at 0.25, 0.5 and 0.75 of its way: one row per carry and fraction,
//! the outcome with replanning (success, or the failure's kind and text), as `ltl-twin run specs/taskN.toml --drop
//! N@F --no-record` reports it.
//!
//! `cargo run --release --example drop_table` prints the README's table; `cargo run --release --example drop_table --
//! 0.1,0.3,0.9` drops at those fractions instead. The carries are the first plan's (`ltl-twin plan
//! specs/taskN.toml`), found by the door's plan; each run is independent.

use std::path::Path;

use ltl_twin::api::{self, InterferenceInput, NoObserver, Problem, RunOptions};
use ltl_twin::task::Action;

const FRACTIONS: [f64; 3] = [0.25, 0.5, 0.75];

fn main() {
    let fractions: Vec<f64> = match std::env::args().nth(1) {
        None => FRACTIONS.to_vec(),
        Some(list) => list
            .split(',')
            .map(|f| match f.trim().parse::<f64>() {
                Ok(f) if f > 0.0 && f < 1.0 => f,
                _ => {
                    eprintln!("drop_table: `{f}` in `{list}` is no fraction between 0 and 1 (e.g. 0.1,0.5,0.9)");
                    std::process::exit(2)
                }
            })
            .collect(),
    };
    println!("| task | carry | dropped at | outcome |");
    println!("|---|---|---|---|");
    let (mut rows, mut successes) = (0, 0);
    for name in ["task1", "task2"] {
        let problem = Problem::load(Path::new(&format!("specs/{name}.toml")), None).expect("run from the repository");
        let plan = api::prepare_run(&problem, RunOptions::default()).expect("the paper's tasks plan").plan;
        let carries: Vec<(usize, String)> = plan
            .actions
            .iter()
            .enumerate()
            .filter(|(_, a)| matches!(a.action, Action::Carry { .. }))
            .map(|(i, a)| (i + 1, a.action.describe(&problem.scene)))
            .collect();
        for (number, text) in carries {
            for &fraction in &fractions {
                let options = RunOptions {
                    interference: vec![InterferenceInput::Drop(format!("{number}@{fraction}"))],
                    ..RunOptions::default()
                };
                let run = api::prepare_run(&problem, options).and_then(|r| r.execute(&mut NoObserver));
                let outcome = match run {
                    Ok(run) => {
                        let report = run.report.episode;
                        match &report.failure {
                            None if report.success => {
                                successes += 1;
                                match report.replans.len() {
                                    1 => "success, 1 replan".to_string(),
                                    n => format!("success, {n} replans"),
                                }
                            }
                            None => "not accepted".to_string(),
                            Some(f) => format!("{}: {f}", f.kind()),
                        }
                    }
                    Err(e) => format!("refused: {}", e.chain_text()),
                };
                rows += 1;
                println!("| {name} | {number}. {text} | {fraction} | {outcome} |");
            }
        }
    }
    println!();
    println!("{successes} of {rows} dropped carries recovered");
}
