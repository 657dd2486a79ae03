//! Success with and without replanning over a fixed list of interference cases on the paper's two tasks, and the
//! replanning latency (wall time of each replan, median and max).
//!
//! `cargo run --release --example interference` prints one row per case. Each case is what
//! `ltl-twin run specs/taskN.toml FLAGS` runs (with `--no-replan` for the open-loop column).

use std::path::Path;

use ltl_twin::api::{self, InterferenceInput, NoObserver, Problem, RunOptions};
use ltl_twin::episode::Replanning;
use ltl_twin::task::Search;

/// (task file, the `ltl-twin run` flags of the case)
const CASES: &[(&str, &str)] = &[
    ("task1", "--move salad@2:cool"),
    ("task1", "--move salad@5:wait"),
    ("task1", "--move meat@9:cool"),
    ("task1", "--move book@5:book"),
    ("task1", "--move pen@3:cool"),
    ("task1", "--move meat@13:prep"),
    ("task1", "--drop 3"),
    ("task1", "--drop 7"),
    ("task1", "--drop 11"),
    ("task1", "--drop 14"),
    ("task1", "--nudge salad@2:0.04,0,0"),
    ("task1", "--nudge meat@10:0,0.04,0"),
    ("task2", "--move salad@4:cool"),
    ("task2", "--move salad@4:cool --drop 7"),
    ("task2", "--move salad@9:wait"),
    ("task2", "--move book@5:pers_right"),
    ("task2", "--move meat@10:cool"),
    ("task2", "--move pen@2:cool"),
    ("task2", "--move meat@13:prep"),
    ("task2", "--drop 3"),
    ("task2", "--drop 7"),
    ("task2", "--drop 11"),
    ("task2", "--drop 14"),
    ("task2", "--nudge salad@6:0,0.05,0"),
];

/// The flags as the front door takes them, in the order given.
fn parse(flags: &str) -> Vec<InterferenceInput> {
    let words: Vec<&str> = flags.split_whitespace().collect();
    (words.chunks(2))
        .map(|pair| match (pair[0], pair[1].to_string()) {
            ("--move", value) => InterferenceInput::Move(value),
            ("--nudge", value) => InterferenceInput::Nudge(value),
            ("--drop", value) => InterferenceInput::Drop(value),
            (flag, _) => panic!("{flag}: not an interference flag"),
        })
        .collect()
}

fn main() {
    let mut latencies = Vec::new();
    let (mut closed_ok, mut open_ok) = (0, 0);
    println!("| task | interference | replanning: outcome, replans | open loop (`--no-replan`) |");
    println!("|---|---|---|---|");
    for (name, flags) in CASES {
        let problem = Problem::load(Path::new(&format!("specs/{name}.toml")), None).expect("run from the repository");
        let mut outcomes = Vec::new();
        for replanning in [Replanning::On { limit: 8 }, Replanning::Off] {
            let options = RunOptions {
                search: Search::Dijkstra,
                interference: parse(flags),
                replanning,
                ..RunOptions::default()
            };
            let run = api::prepare_run(&problem, options).and_then(|r| r.execute(&mut NoObserver)).unwrap();
            let report = run.report.episode;
            if replanning != Replanning::Off {
                latencies.extend(report.replans.iter().filter_map(|r| r.planning_ms));
                closed_ok += usize::from(report.success);
            } else {
                open_ok += usize::from(report.success);
            }
            let verdict = match &report.failure {
                None if report.success => "success".to_string(),
                None => "not accepted".to_string(),
                Some(f) => f.kind().to_string(),
            };
            outcomes.push((verdict, report.replans.len()));
        }
        println!("| {name} | `{flags}` | {}, {} | {} |", outcomes[0].0, outcomes[0].1, outcomes[1].0);
    }
    latencies.sort_by(f64::total_cmp);
    let median = latencies.get(latencies.len() / 2).copied().unwrap_or(f64::NAN);
    let max = latencies.last().copied().unwrap_or(f64::NAN);
    println!();
    println!("cases: {}; success with replanning {closed_ok}, open loop {open_ok}", CASES.len());
    println!("replans: {}; planning time median {median:.2} ms, max {max:.2} ms", latencies.len());
}
