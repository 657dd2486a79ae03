//! Translation time over random nested `U`/`M` formulas (issue 12): how many take over a second, and the slowest.
//!
//! `cargo run --release --example ltl_fuzz [-- COUNT [SEED]]` (defaults 600 and 1): formulas of 8–12 atoms with
//! `U`, `M`, `F`, `X`, `&`, `|` nested 7 deep, each translated with the default budgets. The slowest five are
//! printed, or as many as `LTL_FUZZ_SHOW` says.

use std::time::Instant;

use ltl_twin::ltl::{Dfa, TranslateOptions, parse_co_safe};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn formula(rng: &mut ChaCha8Rng, atoms: usize, depth: usize) -> String {
    if depth == 0 || rng.random_bool(0.15) {
        let atom = format!("a{}", rng.random_range(0..atoms));
        return if rng.random_bool(0.7) { atom } else { format!("!{atom}") };
    }
    let op = ["U", "M", "U", "M", "F", "X", "&", "|"][rng.random_range(0..8)];
    match op {
        "F" | "X" => format!("{op}({})", formula(rng, atoms, depth - 1)),
        _ => format!("({} {op} {})", formula(rng, atoms, depth - 1), formula(rng, atoms, depth - 1)),
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let count: usize = args.next().map_or(600, |a| a.parse().expect("COUNT: a number"));
    let seed: u64 = args.next().map_or(1, |a| a.parse().expect("SEED: a number"));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut results = Vec::new();
    for _ in 0..count {
        let atoms = rng.random_range(8..=12);
        let text = formula(&mut rng, atoms, 7);
        let Ok(co_safe) = parse_co_safe(&text) else { continue };
        let started = Instant::now();
        let outcome = match Dfa::translate(&co_safe, &TranslateOptions::default()) {
            Ok(dfa) => format!("{} states", dfa.state_count()),
            Err(e) => format!("refused: {e}"),
        };
        results.push((started.elapsed().as_secs_f64(), outcome, text));
    }
    results.sort_by(|a, b| b.0.total_cmp(&a.0));
    let over = results.iter().filter(|r| r.0 > 1.0).count();
    println!("{} co-safe formulas translated; {over} took over 1 s", results.len());
    let show = std::env::var("LTL_FUZZ_SHOW").ok().and_then(|v| v.parse().ok()).unwrap_or(5);
    for (seconds, outcome, text) in results.iter().take(show) {
        let outcome: String = outcome.chars().take(70).collect();
        println!("{seconds:7.3} s  {outcome}\n           {text}");
    }
}
