//! Planning (DFA translation + product search) for the paper's tasks, and a few points of the generated-scene sweep
//! (`examples/scale_sweep.rs` prints the whole table with node counts and memory).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use ltl_twin::ltl::{Dfa, TranslateOptions};
use ltl_twin::scene::{Scene, TaskBindings, TaskSpec, synthetic};
use ltl_twin::task::{self, PlanOptions, Search};

fn plan_once(scene: &Scene, task: &TaskSpec, bindings: &TaskBindings, search: Search) -> task::Plan {
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    task::plan(scene, bindings, &dfa, &PlanOptions::with(search)).unwrap()
}

fn paper_tasks(c: &mut Criterion) {
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    for name in ["task1", "task2"] {
        let task = TaskSpec::load(&root.join(format!("specs/{name}.toml"))).unwrap();
        let scene = Scene::load(task.scene.as_ref().unwrap()).unwrap();
        let bindings = scene.bind(&task).unwrap();
        for (label, search) in [("dijkstra", Search::Dijkstra), ("astar", Search::AStar)] {
            c.bench_function(&format!("plan/{name}/{label}"), |b| {
                b.iter(|| plan_once(black_box(&scene), &task, &bindings, search))
            });
        }
    }
}

fn sweep(c: &mut Criterion) {
    let mut group = c.benchmark_group("sweep_astar");
    group.sample_size(20);
    for (objects, regions) in [(4, 8), (6, 12)] {
        let scene = synthetic::scene(objects, regions).unwrap();
        let task = synthetic::shift_task(&scene);
        let bindings = scene.bind(&task).unwrap();
        group.bench_function(format!("{objects}x{regions}"), |b| {
            b.iter(|| plan_once(black_box(&scene), &task, &bindings, Search::AStar))
        });
    }
    group.finish();
}

criterion_group!(benches, paper_tasks, sweep);
criterion_main!(benches);
