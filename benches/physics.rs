//! One physics step and one whole control tick of the paper's scene, mid-carry: the arm moving with the salad held
//! (grasped by Task 1's first two actions, as an episode does), the other cuboids resting.
//!
//! `cargo bench -p ltl-twin-benches --bench physics`. The anchor: MuJoCo steps this scene in 23–28 µs (one
//! thread, 8 ms; `benches/mujoco_anchor.py`).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use ltl_twin::api::{self, NoObserver, Problem};
use ltl_twin::control::skills::Phase;
use ltl_twin::episode::{ActionOutcome, Episode, EpisodeOptions, Setup};
use ltl_twin::task::{Action, Location};

fn bench(c: &mut Criterion) {
    let problem =
        Problem::load(&Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("specs/task1.toml"), None).unwrap();
    let robot = problem.robot().unwrap();
    let planned = api::plan(&problem, &api::PlanRequest::default()).unwrap();
    let (scene, plan) = (&problem.scene, &planned.plan);
    let setup = Setup { scene, model: &robot.model, arm: &robot.arm, bindings: &problem.bindings, dfa: &planned.dfa };
    let options = EpisodeOptions::for_scene(scene);
    let mut observer = NoObserver;
    let mut episode = Episode::new(setup, &options, &mut observer).unwrap();
    // Task 1 starts with "move to wait", "grasp salad at wait".
    for planned in &plan.actions[..2] {
        assert_eq!(episode.execute(&planned.action), ActionOutcome::Finished, "{:?}", planned.action);
    }
    let salad = scene.find_object("salad").unwrap();
    assert_eq!(episode.world().observe().attached, Some(salad), "the salad is held");
    // Carries toward two regions in turn, so that the arm keeps moving however many ticks are measured.
    let carries = ["cool", "pers_left"]
        .map(|r| Action::Carry { object: salad, to: Location::Region(scene.find_region(r).unwrap()) });
    let mut ticks = 0usize;
    c.bench_function("tick/carrying the salad (observe, kinematics, QP, physics)", |b| {
        b.iter(|| {
            ticks += 1;
            episode.tick_toward(Phase::Enter, &carries[(ticks / 250) % 2]);
        })
    });
    let joints = robot.arm.joints.len();
    let mut steps = 0usize;
    c.bench_function("physics/one step, arm moving, salad held", |b| {
        b.iter(|| {
            steps += 1;
            // Every joint at 0.2 rad/s, the sign flipping every 0.8 s of simulated time.
            let sign = if (steps / 100).is_multiple_of(2) { 1.0 } else { -1.0 };
            let world = episode.world();
            world.command(&vec![0.2 * sign; joints]);
            world.step();
            black_box(world.time());
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
