//! Throughput of the twin on the paper's two tasks: the real-time factor of one episode without and with
//! recording, and the episodes per minute of a small batch on 1 and 2 worker threads; then the cost of one control
//! tick and of one physics step mid-carry (as `cargo bench -p ltl-twin-benches --bench physics` measures them, here
//! the best of 5 rounds), the step beside MuJoCo's on the same scene.
//!
//! `cargo run --release --example throughput [EPISODES]` (default 8 episodes per batch). Run it from the
//! repository. Timings vary with the machine's load: compare figures measured side by side.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ltl_twin::api::{self, BatchOptions, BatchOutcome, NoObserver, Problem, RunOptions};

#[path = "common/mid_carry.rs"]
mod mid_carry;

/// MuJoCo 4.1's step of the same scene as measured on the developers' 2-core machine (`benches/mujoco_anchor.py`:
/// 20.7–27.3 µs over four runs; issue 30's anchor), µs. On another machine run the script beside this example.
const MUJOCO_STEP_US: f64 = 25.0;

fn main() -> Result<(), api::Error> {
    let episodes: usize = std::env::args().nth(1).map_or(8, |n| n.parse().expect("EPISODES is a whole number"));
    println!("| task | sim time | real time, no recording | with recording | episodes/min, 1 thread | 2 threads |");
    println!("|---|---|---|---|---|---|");
    for task in ["specs/task1.toml", "specs/task2.toml"] {
        let problem = Problem::load(Path::new(task), None)?;
        let plain = run(&problem, None)?;
        let recording = std::env::temp_dir().join(format!("ltl-twin-throughput-{}.rrd", std::process::id()));
        let recorded = run(&problem, Some(recording.clone()));
        std::fs::remove_file(&recording).ok();
        let recorded = recorded?;
        let rates: Vec<String> = [1, 2]
            .into_iter()
            .map(|threads| batch_rate(&problem, episodes, threads).map(|r| format!("{r:.1}")))
            .collect::<Result<_, _>>()?;
        println!(
            "| {} | {:.1} s | {:.0}× ({:.2} s) | {:.0}× ({:.2} s) | {} | {} |",
            problem.task.name,
            plain.episode.sim_time_s,
            plain.real_time_factor(),
            plain.wall_time_s,
            recorded.real_time_factor(),
            recorded.wall_time_s,
            rates[0],
            rates[1]
        );
    }
    println!("\n{episodes} episodes per batch (seed 0, the scene's randomisation).");
    let (tick, step) = mid_carry::with_mid_carry(Path::new("."), |carry| {
        (
            best_of(5, 500, || carry.tick()),
            best_of(5, 1000, || {
                std::hint::black_box(carry.step());
            }),
        )
    });
    println!(
        "\nMid-carry (Task 1, the salad held): one control tick {tick:.1} µs (observe, kinematics, QP, physics); one \
         physics step {step:.1} µs, {:.1}× the {MUJOCO_STEP_US} µs MuJoCo took on the same scene on the developers' \
         machine (run benches/mujoco_anchor.py beside this for yours).",
        step / MUJOCO_STEP_US
    );
    Ok(())
}

/// The mean time of one call of `f` (µs), the best of `rounds` rounds of `calls` calls.
fn best_of(rounds: usize, calls: usize, mut f: impl FnMut()) -> f64 {
    (0..rounds)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..calls {
                f();
            }
            start.elapsed().as_secs_f64() * 1e6 / calls as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// One episode of `problem`, recorded to `record` when given; it must succeed.
fn run(problem: &Problem, record: Option<PathBuf>) -> Result<api::RunReport, api::Error> {
    let options = RunOptions { record, ..RunOptions::default() };
    let outcome = api::prepare_run(problem, options)?.execute(&mut NoObserver)?;
    assert!(outcome.report.episode.success, "{}: {:?}", problem.task.name, outcome.report.episode.failure);
    Ok(outcome.report)
}

/// Episodes per minute of a batch of `episodes` on `threads` workers (writing no folder).
fn batch_rate(problem: &Problem, episodes: usize, threads: usize) -> Result<f64, api::Error> {
    let options = BatchOptions { episodes, threads: Some(threads), ..BatchOptions::default() };
    match api::prepare_batch(problem, options)?.execute(&|_| {})? {
        BatchOutcome::Finished(result) => Ok(result.summary.episodes_per_minute.unwrap_or(f64::NAN)),
        BatchOutcome::Interrupted { .. } => unreachable!("nothing stops the batch"),
    }
}
