//! Planning time, product nodes and search memory on generated scenes (objects 2…6 × regions 4…12) for the task
//! "put every object at its own label" (`ltl_twin::scene::synthetic`).
//!
//! `cargo run --release --example scale_sweep [-- --dijkstra]` prints one row per scene. Timings here are single
//! runs (wall clock); `cargo bench -p ltl-twin-benches --bench planner` measures the paper tasks and a few sweep points with criterion.

use std::time::Instant;

use ltl_twin::ltl::{Dfa, TranslateOptions};
use ltl_twin::scene::synthetic;
use ltl_twin::task::{self, PlanOptions, Search};

fn main() {
    let dijkstra = std::env::args().any(|a| a == "--dijkstra");
    let search = if dijkstra { Search::Dijkstra } else { Search::AStar };
    println!("search: {search:?}");
    println!(
        "{:>7} {:>7} {:>10} {:>12} {:>12} {:>10} {:>6}",
        "objects", "regions", "time_ms", "generated", "settled", "memory_MiB", "steps"
    );
    for objects in 2..=6 {
        for regions in [4, 6, 8, 10, 12] {
            if objects >= regions {
                continue;
            }
            let scene = synthetic::scene(objects, regions).expect("valid synthetic scene");
            let task = synthetic::shift_task(&scene);
            let bindings = scene.bind(&task).expect("synthetic bindings");
            let started = Instant::now();
            let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).expect("small formula");
            let result = task::plan(&scene, &bindings, &dfa, &PlanOptions::with(search));
            let ms = started.elapsed().as_secs_f64() * 1e3;
            match result {
                Ok(plan) => println!(
                    "{objects:>7} {regions:>7} {ms:>10.2} {:>12} {:>12} {:>10.1} {:>6}",
                    plan.stats.product_nodes_generated,
                    plan.stats.product_nodes_settled,
                    plan.stats.memory_bytes as f64 / (1 << 20) as f64,
                    plan.actions.len()
                ),
                Err(e) => println!("{objects:>7} {regions:>7} {ms:>10.2} {e}"),
            }
        }
    }
}
