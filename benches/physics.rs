//! One physics step and one whole control tick of the paper's scene, mid-carry: the arm moving with the salad held
//! (grasped by Task 1's first two actions, as an episode does), the other cuboids resting.
//!
//! `cargo bench -p ltl-twin-benches --bench physics`. The anchor: MuJoCo steps this scene in 23–28 µs (one
//! thread, 8 ms; `benches/mujoco_anchor.py`).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../examples/common/mid_carry.rs"]
mod mid_carry;

fn bench(c: &mut Criterion) {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    mid_carry::with_mid_carry(root, |carry| {
        c.bench_function("tick/carrying the salad (observe, kinematics, QP, physics)", |b| b.iter(|| carry.tick()));
        c.bench_function("physics/one step, arm moving, salad held", |b| b.iter(|| black_box(carry.step())));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
