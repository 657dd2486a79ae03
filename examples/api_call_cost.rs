//! What a call of the front door costs in Rust, for comparison with the same call through the Python package
//! (`examples/python_call_cost.py` runs this and prints both; the README's "Python" section has the figures).
//!
//! ```sh
//! cargo run --release --example api_call_cost -- dfa   # api::translate of φ2 from its text: median µs per call
//! cargo run --release --example api_call_cost -- run   # load Task 1, prepare and execute its run: wall s
//! ```

use std::path::Path;
use std::time::Instant;

use ltl_twin::api::{self, FormulaInput, Problem, RunOptions};
use ltl_twin::ltl::TranslateOptions;

const PHI2: &str = "F(p_ob & !p_sp & !p_mh & X F(p_ob & F p_sp & F p_mh & X F(p_ob & p_sp & X F(p_sp & p_mp))))";

fn main() -> Result<(), api::Error> {
    let what = std::env::args().nth(1).unwrap_or_default();
    match what.as_str() {
        "dfa" => {
            let budgets = TranslateOptions::default();
            let mut times: Vec<f64> = (0..20_000)
                .map(|_| {
                    let started = Instant::now();
                    let t = api::translate(FormulaInput::Text(PHI2), &budgets, Instant::now);
                    let elapsed = started.elapsed();
                    assert!(t.is_ok());
                    api::micros(elapsed)
                })
                .collect();
            times.sort_by(f64::total_cmp);
            println!("{:.2}", times[times.len() / 2]);
        }
        "run" => {
            let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/task1.toml");
            let started = Instant::now();
            let problem = Problem::load(&task, None)?;
            let run = api::prepare_run(&problem, RunOptions::default())?.execute(&mut api::NoObserver)?;
            let elapsed = started.elapsed().as_secs_f64();
            assert!(run.report.episode.success);
            println!("{elapsed:.4}");
        }
        _ => eprintln!("usage: api_call_cost dfa|run"),
    }
    Ok(())
}
