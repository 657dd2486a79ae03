//! The paper's scene mid-carry, as `benches/physics.rs` and `examples/throughput.rs` measure it: Task 1's first two
//! actions run ("move to wait", "grasp salad at wait"), so the salad is held and the other cuboids rest; then the
//! arm carries it toward two regions in turn, so that it keeps moving however many ticks are measured. Included by
//! path (`#[path = ...] mod mid_carry;`): it is no example of its own.

use std::path::Path;

use ltl_twin::api::{self, NoObserver, Problem};
use ltl_twin::control::skills::Phase;
use ltl_twin::episode::{ActionOutcome, Episode, EpisodeOptions, Setup};
use ltl_twin::task::{Action, Location};

/// What a measurement of the carry drives.
pub struct MidCarry<'e, 'a> {
    pub episode: &'e mut Episode<'a, NoObserver>,
    ticks: usize,
    steps: usize,
    carries: [Action; 2],
    joints: usize,
}

impl MidCarry<'_, '_> {
    /// One whole control tick (observe, kinematics, QP, physics steps) of the carry.
    pub fn tick(&mut self) {
        self.ticks += 1;
        self.episode.tick_toward(Phase::Enter, &self.carries[(self.ticks / 250) % 2]);
    }

    /// One physics step with every joint commanded at 0.2 rad/s, the sign flipping every 0.8 s simulated.
    pub fn step(&mut self) -> f64 {
        self.steps += 1;
        let sign = if (self.steps / 100).is_multiple_of(2) { 1.0 } else { -1.0 };
        let world = self.episode.world();
        world.command(&vec![0.2 * sign; self.joints]);
        world.step();
        world.time()
    }
}

/// Runs `measure` on the paper's scene mid-carry; `root` is the repository.
pub fn with_mid_carry<R>(root: &Path, measure: impl FnOnce(&mut MidCarry) -> R) -> R {
    let problem = Problem::load(&root.join("specs/task1.toml"), None).expect("the paper's Task 1 loads");
    let robot = problem.robot().expect("the paper's robot loads");
    let planned = api::plan(&problem, &api::PlanRequest::default()).expect("Task 1 plans");
    let (scene, plan) = (&problem.scene, &planned.plan);
    let setup = Setup { scene, model: &robot.model, arm: &robot.arm, bindings: &problem.bindings, dfa: &planned.dfa };
    let options = EpisodeOptions::for_scene(scene);
    let mut observer = NoObserver;
    let mut episode = Episode::new(setup, &options, &mut observer).expect("the episode starts");
    for planned in &plan.actions[..2] {
        assert_eq!(episode.execute(&planned.action), ActionOutcome::Finished, "{:?}", planned.action);
    }
    let salad = scene.find_object("salad").expect("the paper's salad");
    assert_eq!(episode.world().observe().attached, Some(salad), "the salad is held");
    let carries = ["cool", "pers_left"]
        .map(|r| Action::Carry { object: salad, to: Location::Region(scene.find_region(r).expect("a paper region")) });
    let joints = robot.arm.joints.len();
    measure(&mut MidCarry { episode: &mut episode, ticks: 0, steps: 0, carries, joints })
}
