//! Both paper tasks end to end through the physics.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use ltl_twin::control::skills::Phase;
use ltl_twin::control::{QpStatus, Tick};
use ltl_twin::episode::{
    self, ActionNumber, Disturbance, Episode, EpisodeOptions, EpisodeReport, Event, Failure, Frame, Golden,
    Interference, ObjectVariation, Observer, Outcome, ReplanCause, Replanning,
};
use ltl_twin::ltl::{Dfa, TranslateOptions, semantics};
use ltl_twin::scene::{Face, Scene, TaskBindings, TaskSpec};
use ltl_twin::task::{self, Location, Plan, PlanOptions, Search};

use super::control::{Rig, fk_clearance, speed_ratio};

/// Runs a task file on the paper's scene (planned with A*), with options set by `options`.
pub fn run_task(file: &str, options: impl FnOnce(&Scene, &mut EpisodeOptions)) -> EpisodeReport {
    run_task_watched(file, options, |_, _| {})
}

/// An observer calling a closure on every control tick and keeping every event with its time.
struct Watch<'r, F> {
    rig: &'r Rig,
    watch: F,
    events: Vec<(f64, Event)>,
}

impl<F: FnMut(&Rig, &Frame)> Observer for Watch<'_, F> {
    fn on_tick(&mut self, frame: &Frame) {
        (self.watch)(self.rig, frame);
    }
    fn on_event(&mut self, time: f64, event: &Event) {
        self.events.push((time, event.clone()));
    }
}

/// [`run_task`], with `watch` called on every control tick.
pub fn run_task_watched(
    file: &str,
    options: impl FnOnce(&Scene, &mut EpisodeOptions),
    watch: impl FnMut(&Rig, &Frame),
) -> EpisodeReport {
    run_task_logged(file, options, watch).0
}

/// [`run_task_watched`], returning the episode's events with their times too.
fn run_task_logged(
    file: &str,
    options: impl FnOnce(&Scene, &mut EpisodeOptions),
    watch: impl FnMut(&Rig, &Frame),
) -> (EpisodeReport, Vec<(f64, Event)>) {
    let rig = Rig::paper();
    let (_, _, _, plan) = plan_task(&rig.scene, file);
    run_plan_logged(&rig, file, &plan, options, watch)
}

/// [`run_task_logged`], starting from `plan`.
fn run_plan_logged(
    rig: &Rig,
    file: &str,
    plan: &Plan,
    options: impl FnOnce(&Scene, &mut EpisodeOptions),
    watch: impl FnMut(&Rig, &Frame),
) -> (EpisodeReport, Vec<(f64, Event)>) {
    let scene: &Scene = &rig.scene;
    let (task, bindings, dfa) = load_task(scene, file);
    let mut opts = EpisodeOptions::for_scene(scene);
    options(scene, &mut opts);
    let setup = episode::Setup { scene, model: &rig.model, arm: &rig.arm, bindings: &bindings, dfa: &dfa };
    let mut observer = Watch { rig, watch, events: Vec::new() };
    let report = episode::run(&setup, plan, &opts, &mut observer).unwrap();
    // Whatever happened, the monitor's verdict agrees with the reference semantics on the trace it observed.
    let holds = semantics::satisfied_by_some_prefix(task.formula.nnf(), &report.observed_trace);
    assert_eq!(report.accepted, holds, "{file}: the monitor and the oracle agree on {:?}", report.observed_trace);
    (report, observer.events)
}

/// `object@action:region` (action 1-based, as the CLI counts).
fn moved(scene: &Scene, object: &str, action: usize, region: &str) -> Disturbance {
    let interference =
        Interference::Move { object: scene.find_object(object).unwrap(), region: scene.find_region(region).unwrap() };
    Disturbance { action: ActionNumber::from_ordinal(action).unwrap(), interference }
}

fn dropped(action: usize) -> Disturbance {
    Disturbance { action: ActionNumber::from_ordinal(action).unwrap(), interference: Interference::HALFWAY_DROP }
}

fn nudged(scene: &Scene, object: &str, action: usize, delta: [f64; 3]) -> Disturbance {
    Disturbance {
        action: ActionNumber::from_ordinal(action).unwrap(),
        interference: Interference::Nudge { object: scene.find_object(object).unwrap(), delta },
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const PAPER_SCENE: &str = "scenes/assistive_table.toml";

/// The paper's scene alone, for planning (a [`Rig`] loads the robot too).
fn paper_scene() -> Scene {
    Scene::load(&root().join(PAPER_SCENE)).unwrap()
}

/// Final object placements of a run, compared with `tests/golden/<name>.json` within 5 mm, by the same code as
/// `ltl-twin run --expect`. `LTL_TWIN_UPDATE_GOLDENS=1` (exactly) rewrites the goldens instead, as
/// `ltl-twin run --write-golden` does.
pub fn check_golden(name: &str, report: &EpisodeReport) {
    let path = root().join(format!("tests/golden/{name}.json"));
    if std::env::var("LTL_TWIN_UPDATE_GOLDENS").as_deref() == Ok("1") {
        Golden::of(report).save(&path).unwrap();
        return;
    }
    let golden = Golden::load(&path).unwrap();
    assert_eq!(golden.final_objects.len(), report.final_objects.len(), "{name}: every object has a golden");
    for row in golden.compare(report, 0.005) {
        assert!(row.ok, "{name}: {row:?}");
    }
}

/// A task file bound to `scene`, and its DFA.
fn load_task(scene: &Scene, file: &str) -> (TaskSpec, TaskBindings, Dfa) {
    let task = TaskSpec::load(&root().join(file)).unwrap();
    let bindings = scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    (task, bindings, dfa)
}

/// Task `file` on `scene`, planned as the episodes plan it (A*): the task, its bindings, its DFA and the plan.
fn plan_task(scene: &Scene, file: &str) -> (TaskSpec, TaskBindings, Dfa, Plan) {
    let (task, bindings, dfa) = load_task(scene, file);
    let plan = task::plan(scene, &bindings, &dfa, &PlanOptions::with(Search::AStar)).unwrap();
    (task, bindings, dfa, plan)
}

/// A clock that advances one second each time it is read (`EpisodeOptions::clock`).
fn ticking_clock() -> Instant {
    static START: OnceLock<Instant> = OnceLock::new();
    static READS: AtomicU64 = AtomicU64::new(0);
    *START.get_or_init(Instant::now) + Duration::from_secs(READS.fetch_add(1, Ordering::Relaxed))
}

/// Where the plan leaves each object, by name.
fn planned_regions(file: &str) -> Vec<(String, String)> {
    let scene = paper_scene();
    let (_, _, _, plan) = plan_task(&scene, file);
    scene
        .object_ids()
        .map(|o| {
            let region = plan.final_locations()[o.index()].region().expect("plans end with objects in regions");
            (scene.object(o).name.clone(), scene.region(region).name.clone())
        })
        .collect()
}

#[test]
fn both_paper_tasks_succeed_through_the_physics_and_match_their_goldens() {
    for (name, file) in [("task1", "specs/task1.toml"), ("task2", "specs/task2.toml")] {
        // Clearances recomputed from the observed joint positions, and the commands against the speed limits.
        let (mut min_clearance, mut max_speed_ratio) = (f64::INFINITY, 0.0f64);
        let (mut ticks, mut period): (Vec<(f64, Tick)>, f64) = (Vec::new(), 0.0);
        let report = run_task_watched(
            file,
            |_, _| {},
            |rig, frame| {
                min_clearance = min_clearance.min(fk_clearance(rig, frame.kinematics, frame.target));
                max_speed_ratio = max_speed_ratio.max(speed_ratio(rig, &frame.tick.velocities));
                ticks.push((frame.time, frame.tick.clone()));
                period = rig.scene.simulation.control_period;
            },
        );
        assert_qp_stats_tally(name, &report, &ticks, period);
        assert!(report.success && report.accepted, "{name}: {:?}", report.failure);
        println!("{name}: clearance {min_clearance:.4} m, top speed {:.0} % of the limit", 100.0 * max_speed_ratio);
        assert!(min_clearance >= -0.001, "{name}: {min_clearance}");
        assert!(max_speed_ratio <= 1.0 + 1e-6, "{name}: {max_speed_ratio}");
        assert!(report.actions.iter().all(|a| a.completed));
        for (object, region) in planned_regions(file) {
            let o = report.final_objects.iter().find(|o| o.name == object).unwrap();
            assert_eq!(o.region.as_deref(), Some(region.as_str()), "{name}: {object} rests where the plan put it");
        }
        assert!(report.min_constraint_distance_m >= -0.001, "{name}: {}", report.min_constraint_distance_m);
        assert_eq!(report.qp.infeasible + report.qp.failed, 0);
        assert!(report.replans.is_empty(), "{name}: an undisturbed run follows its plan: {:?}", report.replans);
        // The monitor read one letter for the start and one for each plan node an action covered.
        let (_, _, _, plan) = plan_task(&paper_scene(), file);
        assert_eq!(report.observed_trace, plan.label_trace(), "{name}");
        let planned_states: Vec<u32> = plan.nodes.iter().map(|n| n.dfa_state.0).collect();
        assert_eq!(report.dfa_states, planned_states, "{name}");
        // What the solid hand touched: nothing it was not sent for, nothing knocked beyond settling noise, the
        // held cuboids fixed in the hand.
        let c = &report.contacts;
        println!("{name}: {c:?}");
        assert_eq!(c.unplanned_touches, 0, "{name}: {c:?}");
        assert!(c.max_penetration_m <= 0.002, "{name}: {c:?}");
        assert!(c.max_knock_m <= 0.0005, "{name}: {c:?}");
        assert!(c.max_grasp_slip_m <= 0.001, "{name}: {c:?}");
        check_golden(name, &report);
    }
}

/// The report's QP statistics and simulated time are those of the ticks the observer saw (time, tick), `period`
/// apart.
fn assert_qp_stats_tally(name: &str, report: &EpisodeReport, ticks: &[(f64, Tick)], period: f64) {
    let q = &report.qp;
    let n = ticks.len();
    let count = |status: QpStatus| ticks.iter().filter(|(_, t)| t.status == status).count();
    assert_eq!(
        (q.ticks, q.solved, q.infeasible, q.failed),
        (n, count(QpStatus::Solved), count(QpStatus::Infeasible), count(QpStatus::Failed)),
        "{name}"
    );
    let iterations: u64 = ticks.iter().map(|(_, t)| u64::from(t.iterations)).sum();
    assert!(iterations > 0 && (q.mean_iterations - iterations as f64 / n as f64).abs() < 1e-9, "{name}: {q:?}");
    let solver_us: Vec<f64> = ticks.iter().map(|(_, t)| t.solver_time_s * 1e6).collect();
    let mean = solver_us.iter().sum::<f64>() / n as f64;
    assert!(mean > 0.0 && (q.mean_solver_time_us - mean).abs() <= 1e-9 * mean, "{name}: {q:?} against {mean}");
    assert_eq!(q.max_solver_time_us, solver_us.iter().copied().fold(0.0, f64::max), "{name}");
    // Simulated time advances only in control ticks, one control period each; a frame carries the time of the
    // world its tick was computed from, so the last one is a period before the end.
    let last = ticks.last().unwrap().0;
    assert!(
        (report.sim_time_s - (last + period)).abs() < 1e-9,
        "{name}: {} s, last frame at {last} s",
        report.sim_time_s
    );
    assert_eq!(ticks[0].0, 0.0, "{name}: the first frame shows the world at the start");
    assert!((report.sim_time_s - n as f64 * period).abs() < 1e-6, "{name}: {} s over {n} ticks", report.sim_time_s);
    // Each action's duration is its share of that time.
    let durations: f64 = report.actions.iter().map(|a| a.duration_s).sum();
    assert!(report.actions.iter().all(|a| a.duration_s > 0.0), "{name}: {:?}", report.actions);
    assert!(durations <= report.sim_time_s + 1e-9, "{name}: {durations} s of actions in {} s", report.sim_time_s);
}

#[test]
fn a_grasp_needs_a_finger_touching_each_side_so_a_pen_3_cm_off_to_either_side_is_missed_by_the_other() {
    let mut sides = Vec::new();
    for dy in [0.03, -0.03] {
        // The pen lies along x; the fingers close across it, along y. The person shifts it as the grasp starts,
        // with the open hand already around it.
        let report = run_task("tests/data/tasks/pen_to_person.toml", |scene, o| {
            o.replanning = Replanning::Off;
            o.disturbances = vec![nudged(scene, "pen", 2, [0.0, dy, 0.0])];
        });
        let Some(Failure::GraspMissed { action, object, untouched, offset, .. }) = report.failure.clone() else {
            panic!("{dy}: {:?}", report.failure)
        };
        assert_eq!((action.ordinal(), object.as_str()), (2, "pen"));
        assert_eq!(untouched.iter().count(), 1, "{dy}: one side touched, the other not: {untouched:?}");
        // The offset is along the closing axis (the tool's x): the 3 cm the pen was moved, less the few mm the
        // near finger pushed it back before stopping on it.
        assert!((0.02..0.04).contains(&offset[0].abs()) && offset[1].abs() < 0.005, "{dy}: {offset:?}");
        assert_eq!(report.actions[1].outcome, Outcome::GraspMissed);
        let text = report.failure.as_ref().unwrap().to_string();
        assert!(text.contains("no finger on the") && text.contains("closing-axis side touched the pen"), "{text}");
        let pen = report.final_objects.iter().find(|o| o.name == "pen").unwrap();
        assert_eq!(pen.region.as_deref(), Some("pen"), "the missed pen stays in its region");
        sides.push((untouched, offset[0].signum()));
    }
    assert_ne!(sides[0], sides[1], "moving the pen the other way leaves the other side untouched: {sides:?}");
    // Undisturbed, the same grasp holds.
    let report = run_task("tests/data/tasks/pen_to_person.toml", |_, o| o.replanning = Replanning::Off);
    assert!(report.success, "{:?}", report.failure);
}

#[test]
fn a_cuboid_shoved_against_the_open_hand_is_an_unplanned_touch_and_one_shoved_into_another_is_refused() {
    // As the book's grasp starts the person sets the salad against the open fingers on the book's +y side: the
    // finger closing onto it touches it (an unplanned touch), the salad stays (it is not knocked), and that finger
    // never reaches the book, so the open-loop grasp misses on that side. (Nearer, -0.39, it would be set into the
    // finger, and the nudge is skipped; at -0.48 it would end inside the book, and is refused before the run.)
    let report = run_task("specs/task2.toml", |scene, o| {
        o.replanning = Replanning::Off;
        o.disturbances = vec![nudged(scene, "salad", 2, [0.23, -0.385, 0.0])];
    });
    let Some(Failure::GraspMissed { action, object, untouched, .. }) = report.failure.clone() else {
        panic!("{:?}", report.failure)
    };
    assert_eq!((action.ordinal(), object.as_str(), untouched.describe()), (2, "book", "the +closing-axis side".into()));
    let c = &report.contacts;
    assert!(c.unplanned_touches >= 1 && c.max_knock_m < 0.001, "{c:?}");
    assert!(c.max_penetration_m < 0.002, "against the fingers, not into them: {c:?}");
    let rig = Rig::paper();
    let (_, _, _, plan) = plan_task(&rig.scene, "specs/task2.toml");
    let (_, bindings, dfa) = load_task(&rig.scene, "specs/task2.toml");
    let mut options = EpisodeOptions::for_scene(&rig.scene);
    options.disturbances = vec![nudged(&rig.scene, "salad", 2, [0.23, -0.48, 0.0])];
    let setup = episode::Setup { scene: &rig.scene, model: &rig.model, arm: &rig.arm, bindings: &bindings, dfa: &dfa };
    let refused = episode::run(&setup, &plan, &options, &mut TickCount(0)).unwrap_err();
    assert!(refused.to_string().contains("salad would be pushed into book"), "{refused}");
}

/// Counts control ticks.
struct TickCount(usize);

impl Observer for TickCount {
    fn on_tick(&mut self, _: &Frame) {
        self.0 += 1;
    }
    fn on_event(&mut self, _: f64, _: &Event) {}
}

#[test]
fn settling_returns_at_once_in_a_still_world_and_gives_up_after_its_timeout_in_a_moving_one() {
    let rig = Rig::paper();
    let scene = &rig.scene;
    let (_, bindings, dfa, _) = plan_task(scene, "specs/task1.toml");
    let mut options = EpisodeOptions::for_scene(scene);
    options.settle_timeout = 0.1;
    // Lifted 30 cm as the first action starts, the meat falls for about 0.25 s.
    options.disturbances = vec![nudged(scene, "meat", 1, [0.0, 0.0, 0.3])];
    let setup = episode::Setup { scene, model: &rig.model, arm: &rig.arm, bindings: &bindings, dfa: &dfa };
    let mut ticks = TickCount(0);
    let mut episode = Episode::new(setup, &options, &mut ticks).unwrap();
    episode.settle(ActionNumber::from_index(0));
    assert!(episode.interfere(), "the nudge applies");
    let meat = scene.find_object("meat").unwrap();
    let falling = |episode: &Episode<TickCount>| episode.observed_state().0.node.object_location(meat);
    assert_eq!(falling(&episode), Location::Spot(meat), "the meat is in the air");
    episode.settle(ActionNumber::from_index(0));
    assert_eq!(falling(&episode), Location::Spot(meat), "still falling after the 0.1 s timeout");
    drop(episode);
    // None in the still world; after the nudge, the 0.1 s timeout in periods of 8 ms: 13 ticks.
    let period = scene.simulation.control_period;
    assert_eq!(ticks.0, (0.1 / period).ceil() as usize, "{} ticks of {period} s", ticks.0);
}

/// Sets its flag as action `after` (from 0) finishes, as a signal handler would.
struct StopAfter {
    after: usize,
    flag: Arc<AtomicBool>,
}

impl Observer for StopAfter {
    fn on_tick(&mut self, _: &Frame) {}
    fn on_event(&mut self, _: f64, event: &Event) {
        if matches!(event, Event::ActionFinished { index, .. } if index.index() == self.after) {
            self.flag.store(true, Ordering::Relaxed);
        }
    }
}

#[test]
fn a_stop_between_two_actions_ends_the_run_before_the_next_one_starts() {
    let rig = Rig::paper();
    let scene = &rig.scene;
    let (_, bindings, dfa, plan) = plan_task(scene, "specs/task1.toml");
    let flag = Arc::new(AtomicBool::new(false));
    let mut options = EpisodeOptions::for_scene(scene);
    options.stop = Some(flag.clone());
    let setup = episode::Setup { scene, model: &rig.model, arm: &rig.arm, bindings: &bindings, dfa: &dfa };
    let report = episode::run(&setup, &plan, &options, &mut StopAfter { after: 1, flag }).unwrap();
    assert_eq!(report.failure, Some(Failure::Interrupted { action: ActionNumber::from_ordinal(3).unwrap() }));
    assert_eq!(report.actions.len(), 2, "{:?}", report.actions);
    assert!(report.actions.iter().all(|a| a.completed), "{:?}", report.actions);
}

#[test]
fn a_plan_made_for_another_start_is_replanned_before_its_first_action() {
    // Task 1 planned as if the salad lay at cool, run where it lies: in the waiting area.
    let rig = Rig::paper();
    let text = std::fs::read_to_string(root().join(PAPER_SCENE)).unwrap();
    let elsewhere = text.replace("start = \"wait\"", "start = \"cool\"");
    let elsewhere = Scene::parse(&elsewhere, &root().join(PAPER_SCENE)).unwrap();
    let (_, _, _, plan) = plan_task(&elsewhere, "specs/task1.toml");
    assert!(plan.actions.iter().any(|a| a.action.describe(&elsewhere) == "grasp salad at cool"));
    let (report, _) = run_plan_logged(&rig, "specs/task1.toml", &plan, |_, _| {}, |_, _| {});
    assert!(report.success, "{:?}", report.failure);
    let causes: Vec<(ReplanCause, usize)> = report.replans.iter().map(|r| (r.cause, r.after_action)).collect();
    assert_eq!(causes, [(ReplanCause::Deviation, 0)], "{:?}", report.replans);
    assert_eq!(report.replans[0].differences, ["salad: planned at cool, observed at wait"]);
}

#[test]
fn the_same_run_twice_in_one_process_ends_in_identical_poses() {
    let first = run_task("specs/task1.toml", |_, _| {});
    let second = run_task("specs/task1.toml", |_, _| {});
    let poses = |r: &EpisodeReport| r.final_objects.iter().map(|o| (o.position, o.yaw)).collect::<Vec<_>>();
    assert_eq!(poses(&first), poses(&second));
    assert_eq!(first.sim_time_s, second.sim_time_s);
}

#[test]
fn a_cuboid_nudged_inside_its_region_before_its_approach_is_followed_without_replanning() {
    // Task 2's fifth action moves to the waiting area for the salad; just before, the salad is lifted 5 cm and
    // moved 3 cm: it falls back into its region (neither a knock nor a deviation) and the grasp follows it.
    let report = run_task("specs/task2.toml", |s, o| o.disturbances.push(nudged(s, "salad", 5, [0.03, 0.0, 0.05])));
    assert!(report.success, "{:?}", report.failure);
    assert_eq!(report.interferences.len(), 1, "the nudge happened: {:?}", report.interferences);
    assert_eq!(report.interferences[0].skipped, None);
    assert!(report.replans.is_empty(), "the salad stays in its region: the plan still holds");
    let salad = report.final_objects.iter().find(|o| o.name == "salad").unwrap();
    assert_eq!(salad.region.as_deref(), Some("pers_left"), "the grasp followed the salad and served it");
}

/// Checks a repaired run: success, the monitor accepts, the interferences happened and the replans are listed
/// with their causes.
fn assert_repaired(what: &str, report: &EpisodeReport, causes: &[ReplanCause]) {
    assert!(report.success && report.accepted, "{what}: {:?}", report.failure);
    assert!(report.interferences.iter().all(|i| i.skipped.is_none()), "{what}: {:?}", report.interferences);
    let got: Vec<ReplanCause> = report.replans.iter().map(|r| r.cause).collect();
    assert_eq!(got, causes, "{what}: {:?}", report.replans);
    for (i, r) in report.replans.iter().enumerate() {
        assert!(!r.plan.is_empty() && r.new_cost > 0.0 && r.product_nodes > 0, "{what}: {r:?}");
        assert!(r.after_action >= 1 && r.time_s > 0.0, "{what}: {r:?}");
        assert_eq!(r.number, i + 1, "{what}: {r:?}");
        // The new plan's cost is the sum of its actions' costs; the old one still had work left.
        assert_eq!(r.action_costs.len(), r.plan.len(), "{what}: {r:?}");
        assert!((r.action_costs.iter().sum::<f64>() - r.new_cost).abs() < 1e-9, "{what}: {r:?}");
        assert!(r.action_costs.iter().all(|&c| c > 0.0) && r.old_remaining_cost > 0.0, "{what}: {r:?}");
    }
    let times: Vec<f64> = report.replans.iter().map(|r| r.time_s).collect();
    assert!(
        times.windows(2).all(|w| w[0] <= w[1]) && times.iter().all(|&t| t <= report.sim_time_s),
        "{what}: {times:?}"
    );
}

#[test]
fn a_cuboid_moved_by_a_person_is_replanned_around_on_both_paper_tasks() {
    // Task 1: the salad leaves the waiting area just as the hand, there, is about to close on it; Task 2: it is
    // moved to cool as the book is being placed.
    let t1 = run_task("specs/task1.toml", |s, o| {
        o.disturbances.push(moved(s, "salad", 2, "cool"));
        o.clock = Some(ticking_clock);
    });
    assert_repaired("task1 move", &t1, &[ReplanCause::Deviation]);
    // The clock is read as the replan starts and as it ends; the old plan had left what it costs from the node
    // before the grasp.
    assert_eq!(t1.replans[0].planning_ms, Some(1000.0));
    let (_, _, _, plan) = plan_task(&paper_scene(), "specs/task1.toml");
    let left = plan.cost - plan.costs[plan.actions[1].from];
    assert!((t1.replans[0].old_remaining_cost - left).abs() < 1e-12, "{:?} against {left}", t1.replans[0]);
    assert_eq!((t1.interferences.len(), t1.interferences[0].action.ordinal()), (1, 2), "{:?}", t1.interferences);
    assert_eq!(t1.interferences[0].text, "salad moved to cool");
    assert_eq!(t1.replans[0].after_action, 1, "seen before the grasp, not after it missed");
    assert_eq!(t1.actions[1].text, "move to cool");
    assert!(t1.actions.iter().all(|a| a.outcome == Outcome::Finished), "{:?}", t1.actions);
    let t2 = run_task("specs/task2.toml", |s, o| o.disturbances.push(moved(s, "salad", 4, "cool")));
    assert_repaired("task2 move", &t2, &[ReplanCause::Deviation]);
    assert_eq!(t2.replans[0].differences, ["salad: planned at wait, observed at cool"]);
    assert!(t2.actions.iter().any(|a| a.text == "grasp salad at cool"), "the new plan fetches it from cool");
}

fn dropped_at(action: usize, fraction: f64) -> Disturbance {
    Disturbance { action: ActionNumber::from_ordinal(action).unwrap(), interference: Interference::Drop { fraction } }
}

/// Runs `file` with the carry `action` dropped at `fraction` of its way; the report, and how far (m) the tool had
/// travelled in that action when the cuboid slipped.
fn drop_run(file: &str, action: usize, fraction: f64) -> (EpisodeReport, f64) {
    let mut path: Vec<(f64, [f64; 3])> = Vec::new();
    let (report, events) = run_task_logged(
        file,
        |_, o| o.disturbances.push(dropped_at(action, fraction)),
        |rig, frame| {
            if frame.action.ordinal() == action {
                let tool = frame.kinematics.world_from_link(rig.arm.tool).translation.vector;
                path.push((frame.time, [tool.x, tool.y, tool.z]));
            }
        },
    );
    let slipped = events
        .iter()
        .find_map(|(t, e)| matches!(e, Event::Interfered { index, .. } if index.ordinal() == action).then_some(*t));
    let Some(slipped) = slipped else { panic!("{file}: no slip in action {action}: {events:?}") };
    let travelled: f64 = path
        .windows(2)
        .filter(|w| w[1].0 <= slipped)
        .map(|w| {
            ((w[1].1[0] - w[0].1[0]).powi(2) + (w[1].1[1] - w[0].1[1]).powi(2) + (w[1].1[2] - w[0].1[2]).powi(2)).sqrt()
        })
        .sum();
    (report, travelled)
}

#[test]
fn a_cuboid_slipping_from_the_gripper_is_picked_up_again_on_both_paper_tasks() {
    for (file, action, object) in [("specs/task1.toml", 11, "meat"), ("specs/task2.toml", 7, "salad")] {
        let (report, _) = drop_run(file, action, 0.5);
        assert_repaired(file, &report, &[ReplanCause::ObjectLost]);
        assert_eq!(report.actions[action - 1].outcome, Outcome::ObjectLost, "{file}");
        assert!(report.replans[0].differences.iter().any(|d| d.starts_with(object)), "{:?}", report.replans[0]);
        let regrasp = format!("grasp {object} at ");
        assert!(report.actions[action..].iter().any(|a| a.text.starts_with(&regrasp)), "{file}: {:?}", report.actions);
    }
}

#[test]
fn a_drop_happens_at_its_fraction_of_the_carry_s_way() {
    // Up to the slip the two runs are the same carry: the tool's path to the slip at 0.75 of the way is three
    // times its path to the slip at 0.25 (measured 2.86: the episode counts the way from the carry's first tick).
    let (early, to_early) = drop_run("specs/task1.toml", 11, 0.25);
    let (late, to_late) = drop_run("specs/task1.toml", 11, 0.75);
    assert!(to_early > 0.1, "the carry's way is longer than 40 cm: {to_early}");
    assert!((to_late / to_early - 3.0).abs() < 0.2, "{to_early} m, then {to_late} m");
    for report in [early, late] {
        assert!(report.success, "{:?}", report.failure);
        assert!(report.interferences[0].text.contains("of the carry"), "{:?}", report.interferences);
    }
}

#[test]
fn a_book_dropped_in_task_2_that_lands_on_its_side_is_picked_up_again_as_it_lies() {
    // Dropped at 0.65 of carry 3 (pers_right to book) the book lands on a long side, 6 cm tall, 0.23 m from the
    // base; it is grasped across its 2.5 cm and carried on.
    let mut boxes = Vec::new();
    let (report, _) = run_task_logged(
        "specs/task2.toml",
        |_, o| o.disturbances.push(dropped_at(3, 0.65)),
        |_, frame| {
            if frame.action.ordinal() == 5 && boxes.is_empty() {
                boxes.push(frame.observation.object_boxes[2]);
            }
        },
    );
    assert!(report.success, "{:?}", report.failure);
    let lying = boxes[0];
    assert_ne!(lying.face_down, Face::Bottom, "{lying:?}");
    assert!((lying.height - 0.06).abs() < 1e-9, "{lying:?}");
    assert!(report.actions.iter().any(|a| a.text.starts_with("grasp book at")), "{:?}", report.actions);
}

#[test]
fn a_book_dropped_halfway_in_task_2_lands_by_the_base_and_is_grasped_with_the_hand_tilted() {
    // `ltl-twin run specs/task2.toml --drop 3`: the book lands on a long side 0.15 m from the base, at the near
    // edge of the reach band, where the JACO folds its elbow to joint 3's limit and cannot bring the hand down
    // upright. The descent ends where the arm stops against that limit (the hand tilted about 8°, the tool 4 mm
    // from the grasp height: `skills::phase_done`), the fingers close on the book, and the task goes on.
    let mut at_close = Vec::new();
    let (report, _) = run_task_logged(
        "specs/task2.toml",
        |_, o| o.disturbances.push(dropped_at(3, 0.5)),
        |_, frame| {
            if frame.action.ordinal() == 5 && frame.phase == Phase::CloseGripper && at_close.is_empty() {
                let book = frame.observation.objects[2].position;
                at_close.push((book[0].hypot(book[1]), frame.tick.tilt.to_degrees(), frame.tick.joint_limit_margin));
            }
        },
    );
    assert!(report.success, "{:?}", report.failure);
    assert!(report.actions[4].text.starts_with("grasp book at") && !report.actions[4].retried, "{:?}", report.actions);
    let (from_base, tilt, margin) = at_close[0];
    assert!(from_base < 0.17, "the book lies {from_base} m from the base");
    assert!(tilt > 3.0 && margin < 0.01, "the hand tilted {tilt}°, a joint {margin} rad from its limit");
    let book = report.final_objects.iter().find(|o| o.name == "book").unwrap();
    assert_eq!(book.region.as_deref(), Some("book"));
}

#[test]
fn a_phase_that_times_out_says_where_the_arm_stopped() {
    // The book slid to 0.152 m from the base, 30° to the right: the arm comes to rest 3 cm above it with the hand
    // tilted 7°, no joint at a limit, and the descent times out after the action's 40 s.
    let to = [0.152 * (-30f64).to_radians().cos(), 0.152 * (-30f64).to_radians().sin()];
    let report = run_task_watched(
        "specs/task2.toml",
        |s, o| o.disturbances.push(nudged(s, "book", 1, [to[0] - 0.58, to[1] + 0.12, 0.0])),
        |_, _| {},
    );
    let text = report.failure.expect("a timeout").to_string();
    let want = "action 1 (move to book's spot) timed out in its descend phase: the arm came to rest with the tool";
    assert!(text.starts_with(want) && text.contains("mm above its target height"), "{text}");
}

#[test]
fn a_cuboid_laid_on_its_side_at_the_start_is_grasped_across_its_narrow_side() {
    // Task 1 carries the book (9 × 6 × 2.5 cm) from pers_right to wait (action 7). Laid on its +y side with its
    // long side along world y, it stands 6 cm tall and is 2.5 cm across along world x: the fingers close along x.
    let upright =
        ObjectVariation { offset: [0.0; 2], yaw: 0.0, mass_scale: 1.0, friction_scale: 1.0, face_down: Face::Bottom };
    let mut closing = Vec::new();
    let report = run_task_watched(
        "specs/task1.toml",
        |_, o| {
            o.variation = vec![upright; 3];
            o.variation[2] = ObjectVariation { yaw: std::f64::consts::FRAC_PI_2, face_down: Face::PlusY, ..upright };
        },
        |_, frame| {
            if frame.action.ordinal() == 5 && frame.phase == Phase::Descend {
                closing.push((frame.target.closing_direction, frame.observation.object_boxes[2]));
            }
        },
    );
    assert!(report.success, "{:?}", report.failure);
    let (direction, lying) = closing.last().copied().expect("a descent onto the book");
    assert_eq!((lying.face_down, lying.height), (Face::PlusY, 0.06), "{lying:?}");
    assert!(direction.is_some_and(|d| d.x.abs() > 0.99), "{direction:?}");
    let book = report.final_objects.iter().find(|o| o.name == "book").unwrap();
    assert_eq!(book.region.as_deref(), Some("wait"));
}

#[test]
fn a_cuboid_whose_every_face_is_too_wide_for_the_gripper_fails_naming_that() {
    // The meat made 19 × 19 × 18.5 cm (prep, heat and the person areas widened to 20 cm to hold it, heat moved
    // off the pen region): no face is narrower than the 17.8 cm the gripper opens, and Task 1 must heat it.
    let text = std::fs::read_to_string(root().join(PAPER_SCENE)).unwrap();
    let wide = "size = [0.20, 0.20]";
    let big = text
        .replace("centre = [0.35, -0.40]\nsize = [0.12, 0.12]", &format!("centre = [0.35, -0.40]\n{wide}"))
        .replace("centre = [0.05, -0.50]\nsize = [0.12, 0.12]", &format!("centre = [0.08, -0.50]\n{wide}"))
        .replace("size = [0.14, 0.14]", wide)
        .replace("size = [0.06, 0.06, 0.04]", "size = [0.19, 0.19, 0.185]");
    let scene = Scene::parse(&big, &root().join(PAPER_SCENE)).unwrap();
    assert_eq!(scene.object(scene.find_object("meat").unwrap()).size, [0.19, 0.19, 0.185]);
    let rig = Rig { scene, ..Rig::paper() };
    let (_, bindings, dfa, plan) = plan_task(&rig.scene, "specs/task1.toml");
    // Cuboids start upright, so the plan's first grasp of the meat cannot be made as it lies: the run is refused
    // before it starts, naming the cuboid and both widths (the episode's check of the plan's grasps).
    let setup = episode::Setup { scene: &rig.scene, model: &rig.model, arm: &rig.arm, bindings: &bindings, dfa: &dfa };
    let options = EpisodeOptions::for_scene(&rig.scene);
    let refused = episode::run(&setup, &plan, &options, &mut episode::NoObserver).unwrap_err().to_string();
    let why = "the plan grasps `meat`, but its narrower side (0.190 m) is wider than the gripper's opening (0.178 m)";
    assert_eq!(refused, why);
    // Once running, a cuboid that comes to lie with no side that fits is named by the observation
    // (`observe::tests`: "meat lies on its bottom, 6 × 6 cm: no side of it fits the gripper (it opens 5 cm)").
}

#[test]
fn a_grasp_that_misses_is_retried_once_from_a_fresh_approach_on_both_paper_tasks() {
    // The cuboid slides 4 or 5 cm (still in its region) as the grasp starts: the closing hand misses it. (5 cm
    // along the closing axis of Task 1's grasp would push it into a finger of the open hand, and is skipped.)
    let cases =
        [("specs/task1.toml", "salad", 2, [0.04, 0.0, 0.0]), ("specs/task2.toml", "salad", 6, [0.0, 0.05, 0.0])];
    for (file, object, action, delta) in cases {
        let (report, events) =
            run_task_logged(file, |s, o| o.disturbances.push(nudged(s, object, action, delta)), |_, _| {});
        assert_repaired(file, &report, &[]);
        let grasp = &report.actions[action - 1];
        assert!(grasp.retried && grasp.completed && grasp.outcome == Outcome::Finished, "{file}: {grasp:?}");
        assert!(events.iter().any(|(_, e)| matches!(e, Event::GraspRetried { .. })), "{file}: {events:?}");
        assert_durations_timed(file, &report, &events);
    }
}

/// Each finished action lasted from its start to its finish, as the events are timed; a retried grasp too, its
/// retry included. A place lets its cuboid go and holds still for the settling time before it finishes.
fn assert_durations_timed(what: &str, report: &EpisodeReport, events: &[(f64, Event)]) {
    let scene = paper_scene();
    let (settle_time, period) = (EpisodeOptions::for_scene(&scene).settle_time, scene.simulation.control_period);
    let time_of = |wanted: &dyn Fn(&Event) -> bool| events.iter().find(|(_, e)| wanted(e)).map(|&(t, _)| t);
    for (index, a) in report.actions.iter().enumerate().filter(|(_, a)| a.completed) {
        let started = time_of(&|e| matches!(e, Event::ActionStarted { index: i, .. } if i.index() == index));
        let finished = time_of(&|e| matches!(e, Event::ActionFinished { index: i, .. } if i.index() == index));
        let (Some(started), Some(finished)) = (started, finished) else { panic!("{what}: action {index}: {events:?}") };
        assert!((a.duration_s - (finished - started)).abs() < 1e-9, "{what}: {a:?} from {started} s to {finished} s");
        if let Some(placed) = a.text.strip_prefix("place ").and_then(|t| t.split(' ').next()) {
            let released = events.iter().find_map(|(t, e)| match e {
                Event::Released { object } if (started..finished).contains(t) => Some((object.as_str(), *t)),
                _ => None,
            });
            let Some((object, released)) = released else { panic!("{what}: {a:?} released nothing: {events:?}") };
            assert_eq!(object, placed, "{what}: {a:?}");
            // Whole control periods until the settling time has passed.
            let held = finished - released;
            assert!(
                (settle_time..settle_time + period).contains(&held),
                "{what}: {a:?} held {held} s after letting go"
            );
        }
    }
}

#[test]
fn a_slip_due_on_an_action_that_no_longer_carries_or_on_a_carry_stopped_before_halfway_is_skipped_saying_why() {
    // Task 1's third action carries the salad from the waiting area. Moved to cool as the grasp (the second)
    // starts, it is fetched from there: the episode's third action is now the grasp at cool.
    let replanned =
        run_task("specs/task1.toml", |s, o| o.disturbances.extend([moved(s, "salad", 2, "cool"), dropped(3)]));
    assert!(replanned.success, "{:?}", replanned.failure);
    assert_eq!(replanned.actions[2].text, "grasp salad at cool");
    let slip = replanned.interferences.iter().find(|i| i.action.ordinal() == 3);
    let reason = slip.and_then(|i| i.skipped.as_deref());
    assert_eq!(reason, Some("the action carries nothing (the plan changed)"), "{:?}", replanned.interferences);
    // Stopped as the carry rises, before its lateral travel.
    let stop = Arc::new(AtomicBool::new(false));
    let stopped = run_task_watched(
        "specs/task1.toml",
        |_, o| {
            o.disturbances.push(dropped(3));
            o.stop = Some(stop.clone());
        },
        |_, frame| {
            if (frame.action.index(), frame.phase) == (2, Phase::Rise) {
                stop.store(true, Ordering::Relaxed);
            }
        },
    );
    assert_eq!(stopped.failure, Some(Failure::Interrupted { action: ActionNumber::from_ordinal(3).unwrap() }));
    assert_eq!(stopped.actions.len(), 3, "{:?}", stopped.actions);
    let reason = stopped.interferences.iter().find(|i| i.action.ordinal() == 3).and_then(|i| i.skipped.as_deref());
    assert_eq!(reason, Some("the carry ended before the cuboid was to slip"), "{:?}", stopped.interferences);
}

#[test]
fn a_nudge_of_the_held_cuboid_or_a_cuboid_set_into_the_hand_is_skipped_saying_why() {
    // After the pen's move, only what holds in any world is checked before the run. As action 3 starts, the salad
    // is in the gripper and the hand is down in the waiting area: the salad was nudged with the hand (183 mm of
    // slip), the book set (25 mm deep) or pushed into the fingers, and each run reported success. How deep a
    // cuboid would reach into the hand is measured against the hand's colliders as they are then.
    let report = run_task("specs/task1.toml", |s, o| {
        o.disturbances.extend([
            moved(s, "pen", 2, "cool"),
            moved(s, "book", 3, "wait"),
            nudged(s, "salad", 3, [0.3, 0.0, 0.0]),
            nudged(s, "book", 3, [-0.23, 0.52, 0.0]),
        ])
    });
    assert!(report.success, "{:?}", report.failure);
    let reason = |text: &str| {
        let i = report.interferences.iter().find(|i| i.text.starts_with(text));
        i.and_then(|i| i.skipped.clone()).unwrap_or_else(|| panic!("{text}: {:?}", report.interferences))
    };
    let (moved, pushed) = (reason("move book to wait"), reason("slide book by"));
    assert!(moved.starts_with("it would be set ") && moved.ends_with(" mm into the hand, in wait then"), "{moved}");
    assert_eq!(reason("slide salad by"), "salad is in the gripper then");
    assert!(report.interferences.iter().all(|i| i.skipped.is_some() != i.text.contains(" moved to ")));
    assert!(pushed.starts_with("book would be pushed ") && pushed.ends_with(" mm into the hand"), "{pushed}");
    assert!(report.contacts.max_penetration_m < 0.002, "{:?}", report.contacts);
    assert!(report.contacts.max_grasp_slip_m < 0.001, "{:?}", report.contacts);
}

#[test]
fn a_nudge_into_another_cuboid_is_skipped_at_run_time_saying_so() {
    // After the pen's move to cool (action 2) the world is not known before the run: the meat's nudge from prep
    // onto the pen's new place, as action 3 starts, is checked then, against the cuboids as they lie.
    let report = run_task("specs/task1.toml", |s, o| {
        o.disturbances.extend([moved(s, "pen", 2, "cool"), nudged(s, "meat", 3, [-0.3, 0.9, 0.0])])
    });
    assert!(report.success, "{:?}", report.failure);
    let nudge = report.interferences.iter().find(|i| i.action.ordinal() == 3).expect("the nudge's record");
    assert_eq!(nudge.text, "slide meat by (-0.300, 0.900, 0.000) m");
    assert_eq!(nudge.skipped.as_deref(), Some("meat would be pushed into pen"));
}

#[test]
fn moving_the_unbound_pen_is_replanned_around_without_counting_against_the_replan_limit() {
    // No proposition of Task 2 is about the pen: its move changes nothing the task can tell, so even with no replan
    // allowed the episode replans around it (cool is taken) and succeeds; the salad's move is a deviation that counts.
    let no_replans = |o: &mut EpisodeOptions| o.replanning = Replanning::On { limit: 0 };
    let pen = run_task("specs/task2.toml", |s, o| {
        no_replans(o);
        o.disturbances.push(moved(s, "pen", 2, "cool"))
    });
    assert!(pen.success, "{:?}", pen.failure);
    assert_eq!(pen.replans.len(), 1, "{:?}", pen.replans);
    let salad = run_task("specs/task2.toml", |s, o| {
        no_replans(o);
        o.disturbances.push(moved(s, "salad", 4, "cool"))
    });
    assert_eq!(salad.failure, Some(Failure::ReplanLimit { limit: 0 }));
}

#[test]
fn a_person_undoing_finished_work_has_it_done_again() {
    // Task 2 serves the salad in its eighth action; as the ninth starts, the salad goes back to the waiting area.
    let report = run_task("specs/task2.toml", |s, o| o.disturbances.push(moved(s, "salad", 9, "wait")));
    assert_repaired("undo", &report, &[ReplanCause::Deviation]);
    let served = report.actions[8..].iter().filter(|a| a.text.starts_with("place salad at pers")).count();
    assert_eq!(served, 1, "the salad is served again: {:?}", report.actions);
    let salad = report.final_objects.iter().find(|o| o.name == "salad").unwrap();
    assert!(salad.region.as_deref().is_some_and(|r| r.starts_with("pers")), "{salad:?}");
}

#[test]
fn without_replanning_the_same_interferences_fail() {
    let no_replan = |o: &mut EpisodeOptions| o.replanning = Replanning::Off;
    let moved_away = run_task("specs/task2.toml", |s, o| {
        o.disturbances.push(moved(s, "salad", 4, "cool"));
        no_replan(o);
    });
    assert!(matches!(moved_away.failure, Some(Failure::GraspMissed { .. })), "{:?}", moved_away.failure);
    let slipped = run_task("specs/task2.toml", |_, o| {
        o.disturbances.push(dropped(7));
        no_replan(o);
    });
    assert!(matches!(slipped.failure, Some(Failure::ObjectLost { .. })), "{:?}", slipped.failure);
    assert!(slipped.replans.is_empty() && !slipped.success);
}

#[test]
fn the_replan_limit_ends_an_episode_that_keeps_leaving_its_plan() {
    let report = run_task("specs/task2.toml", |s, o| {
        o.disturbances.push(moved(s, "salad", 4, "cool"));
        o.replanning = Replanning::On { limit: 0 };
    });
    assert_eq!(report.failure, Some(Failure::ReplanLimit { limit: 0 }));
    assert!(!report.success);
}

#[test]
fn an_interference_that_makes_the_task_unsatisfiable_ends_the_run_saying_so() {
    // `!p_sp U (p_mh & F p_sp)`: serving the salad before the meat is heated drives the DFA into its sink.
    let report = run_task("tests/data/tasks/salad_after_meat.toml", |s, o| {
        o.disturbances.push(moved(s, "salad", 1, "pers_left"))
    });
    let Some(Failure::TaskUnsatisfiable { reason }) = &report.failure else { panic!("{:?}", report.failure) };
    assert!(reason.contains("rejecting sink"), "{reason}");
    assert!(!report.success && !report.accepted);
    assert!(report.actions.is_empty(), "the serving is seen as it happens; nothing runs after: {:?}", report.actions);
}

#[test]
fn a_person_filling_the_region_an_action_is_heading_for_is_seen_before_the_action_runs() {
    // Task 2's seventh action carries the salad to pers_left; the meat is set down there as it starts.
    let report = run_task("specs/task2.toml", |s, o| o.disturbances.push(moved(s, "meat", 7, "pers_left")));
    assert_repaired("blocked", &report, &[ReplanCause::Deviation]);
    assert_eq!(report.replans[0].after_action, 6, "replanned before the carry started");
    assert!(report.actions[6].text != "carry salad to pers_left", "{:?}", report.actions);
}

#[test]
fn an_interference_the_episode_never_reaches_is_reported_as_skipped() {
    let report = run_task("specs/task2.toml", |s, o| {
        o.disturbances.extend([moved(s, "salad", 4, "cool"), dropped(40)]);
    });
    assert!(report.success, "{:?}", report.failure);
    let skipped: Vec<_> = report.interferences.iter().filter(|i| i.skipped.is_some()).collect();
    assert_eq!(skipped.len(), 1, "{:?}", report.interferences);
    assert_eq!(skipped[0].action.ordinal(), 40);
    assert!(skipped[0].skipped.as_deref().unwrap().contains("ended after"), "{skipped:?}");
}

#[test]
fn the_same_interference_twice_ends_in_identical_poses() {
    let disturb = |s: &Scene, o: &mut EpisodeOptions| {
        o.disturbances.extend([moved(s, "salad", 4, "cool"), dropped(7)]);
    };
    let first = run_task("specs/task2.toml", disturb);
    let second = run_task("specs/task2.toml", disturb);
    assert_repaired("twice", &first, &[ReplanCause::Deviation, ReplanCause::ObjectLost]);
    let poses = |r: &EpisodeReport| r.final_objects.iter().map(|o| (o.position, o.yaw)).collect::<Vec<_>>();
    assert_eq!(poses(&first), poses(&second));
    assert_eq!(first.sim_time_s, second.sim_time_s);
}

fn ltl_twin(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin")).args(args).current_dir(root()).output().unwrap()
}

/// A fresh folder of the test's own, removed with everything in it when the test ends (passed or failed), so that
/// the tests leave nothing in the system's temporary folder.
fn temp_dir(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("ltl-twin-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// `rerun rrd verify` (from tests/requirements.txt; run as `python -m rerun` with the tests' interpreter,
/// `crate::python`, whatever the PATH) reads the file and accepts it. Its exit status alone proves nothing: it is 0
/// when it reads no file at all.
fn rerun_verifies(path: &std::path::Path) {
    let args = ["-m".as_ref(), "rerun".as_ref(), "rrd".as_ref(), "verify".as_ref(), path.as_os_str()];
    let out = crate::run_python(&crate::python(), &args).unwrap_or_else(|e| panic!("{e}"));
    let said = String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && said.contains("1 file verified without error"), "rerun rrd verify: {said}");
}

/// What Rerun's own reader finds in a recording (tests/read_rrd.py): the last logged object positions and the
/// text log.
fn read_back(path: &std::path::Path) -> serde_json::Value {
    let script = root().join("tests/read_rrd.py");
    let out =
        crate::run_python(&crate::python(), &[script.as_os_str(), path.as_os_str()]).unwrap_or_else(|e| panic!("{e}"));
    assert!(out.status.success(), "read_rrd.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The text-log entries of a recording whose text contains `needle`.
fn log_entries(recording: &serde_json::Value, needle: &str) -> Vec<String> {
    let log = recording["log"].as_array().unwrap();
    log.iter()
        .map(|e| format!("{} {}", e[0].as_str().unwrap(), e[1].as_str().unwrap()))
        .filter(|e| e.contains(needle))
        .collect()
}

#[cfg(unix)]
#[test]
fn a_viewer_that_exits_at_once_is_reported_not_said_to_have_opened() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp_dir("viewer");
    let viewer = dir.join("rerun");
    std::fs::write(&viewer, "#!/bin/sh\necho 'no display' >&2\nexit 1\n").unwrap();
    std::fs::set_permissions(&viewer, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.join("v.rrd");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
        .args(["run", "tests/data/tasks/pen_to_person.toml", "--out", out.to_str().unwrap(), "--view"])
        .env("PATH", &dir)
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("--view: the Rerun viewer exited at once (exit status: 1)"), "{stderr}");
    assert!(!stderr.contains("opened"), "{stderr}");
}

#[test]
fn the_recording_reads_back_in_rerun_with_the_reported_final_positions() {
    let dir = temp_dir("record");
    let out = dir.join("task2.rrd");
    // With no viewer on PATH, --view says how to get one and the run is unaffected.
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
        .args(["run", "specs/task2.toml", "--out", out.to_str().unwrap(), "--json", "--view"])
        .env("PATH", "")
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stderr).contains("pip install rerun-sdk"), "--view without a viewer");
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["success"], true);
    assert_eq!(crate::partial_files(&dir), Vec::<PathBuf>::new(), "no partial file is left behind");
    rerun_verifies(&out);
    let recorded = read_back(&out);
    // The recording says what ran and how it ended.
    assert_eq!(recorded["application_id"], "ltl-twin-task2-assistive_table");
    assert_eq!(recorded["blueprints"], 1);
    let properties = &recorded["properties"];
    assert_eq!(properties["RecordingInfo:name"], "task2 on assistive_table");
    assert_eq!(properties["run:task_file"], "specs/task2.toml");
    assert!(properties["run:scene_file"].as_str().unwrap().ends_with("assistive_table.toml"), "{properties}");
    assert_eq!(properties["run:outcome"], "success");
    // The plan panel shows the task and the plan, the last action marked; the DFA series ends accepting.
    let plan = recorded["plan"].as_str().unwrap();
    assert!(plan.contains("DFA: 8 states, 20 edges") && plan.contains("Plan (cost 6.207)"), "{plan}");
    assert!(plan.contains("**▶ 15** | **place meat at heat**"), "{plan}");
    let states: Vec<f64> = recorded["dfa_states"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(states.len() > report["actions"].as_array().unwrap().len() / 2, "a point per monitor read: {states:?}");
    assert!(states.windows(2).any(|w| w[0] != w[1]), "the DFA moves: {states:?}");
    assert_eq!(states.last().copied(), report["dfa_states"].as_array().unwrap().last().unwrap().as_f64());
    assert_eq!(recorded["accepting"], 1.0);
    // The contact plots (sampled at the display rate) never exceed the report's maxima, and the grasps show.
    let contacts = &report["contacts"];
    for (plot, key) in
        [("penetration_mm", "max_penetration_m"), ("knock_mm", "max_knock_m"), ("grasp_slip_mm", "max_grasp_slip_m")]
    {
        let plotted = recorded["contacts"][plot].as_f64().unwrap_or_else(|| panic!("{plot} is recorded"));
        let reported = contacts[key].as_f64().unwrap() * 1e3;
        assert!(plotted <= reported + 1e-6, "{plot}: {plotted} mm plotted, {reported} mm reported");
    }
    assert!(recorded["contacts"]["penetration_mm"].as_f64().unwrap() > 0.0, "the fingers touch what they grasp");
    // What the README says a recording holds: the regions with their labels, every link of the arm with its
    // shapes, the cuboids, a tool path per finished action, the constraint planes and cylinders, the plots and
    // the log (the blueprint is counted above).
    let entities: Vec<&str> = recorded["entities"].as_array().unwrap().iter().map(|e| e.as_str().unwrap()).collect();
    let rig = Rig::paper();
    for region in rig.scene.regions() {
        let label = rig.scene.label_name(region.label);
        let expected = if region.name == label { region.name.clone() } else { format!("{} ({label})", region.name) };
        assert_eq!(recorded["region_labels"][&region.name], expected);
    }
    assert_eq!(recorded["region_labels"]["prep"], "prep", "a region named as its label shows the name once");
    assert_eq!(recorded["region_labels"]["pers_left"], "pers_left (pers)");
    for link in rig.model.links().iter().filter(|l| !l.visuals.is_empty()) {
        for path in [format!("/world/robot/{}", link.name), format!("/world/robot/{}/shape_0", link.name)] {
            assert!(entities.contains(&path.as_str()), "{path} in {entities:?}");
        }
    }
    let actions = report["actions"].as_array().unwrap().len();
    let mut expected: Vec<String> = (0..actions).map(|i| format!("/world/tool_path/{i}")).collect();
    expected.extend(rig.scene.objects().iter().map(|o| format!("/world/objects/{}/box", o.name)));
    expected.extend(
        [
            "/world/table",
            "/world/walls/back",
            "/world/walls/side",
            "/world/tool",
            "/world/constraints/region",
            "/world/constraints/cylinders",
            "/plots/height_error",
            "/plots/min_clearance",
            "/plots/qp_solver_us",
            "/plots/dfa/state",
            "/plan",
            "/log",
        ]
        .map(String::from),
    );
    expected.extend(rig.arm.joints.iter().map(|j| format!("/plots/joint_velocity/{}", rig.model.joint(*j).name)));
    for path in &expected {
        assert!(entities.contains(&path.as_str()), "{path} in {entities:?}");
    }
    for (name, object) in report["final_objects"].as_object().unwrap() {
        let reported: Vec<f64> = object["position"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let logged: Vec<f64> =
            recorded["positions"][name].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        for i in 0..3 {
            assert!((reported[i] - logged[i]).abs() < 1e-5, "{name}: {reported:?} vs {logged:?}");
        }
    }
    for key in ["accepted", "min_constraint_distance_m", "sim_time_s", "wall_time_s", "real_time_factor", "recording"] {
        assert!(!report[key].is_null(), "{key}");
    }
    assert_eq!(report["failure"], serde_json::Value::Null);
    assert_eq!(report["replans"], serde_json::json!([]));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_issue_command_moves_and_drops_the_salad_and_the_run_replans_to_success() {
    let dir = temp_dir("replan");
    let out = dir.join("replan.rrd");
    let run = ltl_twin(&[
        "run",
        "specs/task2.toml",
        "--move",
        "salad@4:cool",
        "--drop",
        "7",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["success"], true, "{}", report["failure"]);
    let replans = report["replans"].as_array().unwrap();
    let causes: Vec<&str> = replans.iter().map(|r| r["cause"].as_str().unwrap()).collect();
    assert_eq!(causes, ["deviation", "object_lost"]);
    for r in replans {
        for key in ["time_s", "old_remaining_cost", "new_cost", "planning_ms"] {
            assert!(r[key].as_f64().is_some(), "{key}: {r}");
        }
        assert!(r["planning_ms"].as_f64().unwrap() >= 0.0, "a measured wall time: {r}");
    }
    let interferences = report["interferences"].as_array().unwrap();
    assert_eq!(interferences.len(), 2, "{interferences:?}");
    assert!(interferences.iter().all(|i| i["skipped"].is_null()), "{interferences:?}");
    let recording = read_back(&out);
    assert_eq!(log_entries(&recording, "REPLANNED").len(), 2, "{:?}", recording["log"]);
    assert!(log_entries(&recording, "REPLANNED").iter().all(|e| e.starts_with("WARN") && e.contains("planned in")));
    assert!(recording["plan"].as_str().unwrap().contains("Plan after replan 2"), "the panel shows the new plan");
    assert!(log_entries(&recording, "salad slipped").iter().all(|e| e.starts_with("ERROR")));
    assert_eq!(log_entries(&recording, "salad slipped").len(), 1);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_task_made_unsatisfiable_fails_with_exit_1_its_kind_and_a_whole_recording() {
    let dir = temp_dir("unsat");
    let out = dir.join("unsat.rrd");
    let run = ltl_twin(&[
        "run",
        "tests/data/tasks/salad_after_meat.toml",
        "--move",
        "salad@1:pers_left",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["failure"]["kind"], "task_unsatisfiable");
    assert!(report["failure"]["text"].as_str().unwrap().contains("can no longer be met"));
    assert!(out.exists() && crate::partial_files(&dir).is_empty());
    rerun_verifies(&out);
    let recording = read_back(&out);
    let failed = log_entries(&recording, "FAILED (task_unsatisfiable)");
    assert!(failed.len() == 1 && failed[0].starts_with("ERROR"), "{:?}", recording["log"]);
    assert_eq!(recording["properties"]["run:outcome"], "task_unsatisfiable");
    assert_eq!(recording["properties"]["run:task"], "salad_after_meat");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missed_grasp_without_replanning_fails_the_run_with_exit_1_and_a_readable_recording() {
    let dir = temp_dir("fail");
    let out = dir.join("failed.rrd");
    // The salad is pushed 5 cm aside just as the hand closes on it; open loop, nothing repairs it.
    let run = ltl_twin(&[
        "run",
        "specs/task2.toml",
        "--nudge",
        "salad@6:0,0.05,0",
        "--no-replan",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["success"], false);
    assert_eq!(report["failure"]["kind"], "grasp_missed", "{}", report["failure"]);
    assert!(report["failure"]["text"].as_str().unwrap().contains("grasp missed"), "{}", report["failure"]);
    assert!(out.exists() && crate::partial_files(&dir).is_empty());
    rerun_verifies(&out);
    let recording = read_back(&out);
    assert_eq!(log_entries(&recording, "grasp failed").len(), 1, "{:?}", recording["log"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_run_that_fails_holding_a_cuboid_says_the_cuboid_is_in_the_gripper() {
    // No replan allowed: the run ends as the salad's move is seen, with the book still in the hand.
    let args = ["run", "specs/task2.toml", "--no-record", "--max-replans", "0", "--move", "salad@4:cool"];
    let run = ltl_twin(&[&args[..], &["--json"]].concat());
    assert_eq!(run.status.code(), Some(1), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["failure"]["kind"], "replan_limit", "{}", report["failure"]);
    let book = &report["final_objects"]["book"];
    assert_eq!((&book["held"], &book["region"]), (&serde_json::json!(true), &serde_json::Value::Null), "{book}");
    assert_eq!(report["final_objects"]["meat"]["held"], false);
    let text = String::from_utf8_lossy(&ltl_twin(&args).stdout).into_owned();
    assert!(text.contains("  book   gripper "), "{text}");
}

#[test]
fn interference_flags_that_cannot_apply_are_refused_before_anything_runs() {
    let dir = temp_dir("badflags");
    let out = dir.join("never.rrd");
    for (flags, message) in [
        (&["--move", "salad@1:pers_right"][..], "occupied by book"),
        (&["--move", "book@3:cool"][..], "book is in the gripper then"),
        (&["--move", "book@1:kitchen"][..], "no region `kitchen`"),
        (&["--drop", "2"][..], "not a carry"),
        (&["--drop", "0"][..], "count from 1"),
        (&["--drop", "99"][..], "actions 1 to 15"),
        (&["--nudge", "salad@5:nan,0,0"][..], "finite"),
        (&["--nudge", "salad@5:0,0,-0.5"][..], "down into the table"),
        (&["--nudge", "salad@5:1e39,0,0"][..], "larger than the table"),
        (&["--nudge", "salad@5:0.5,0,0"][..], "leave the table"),
        (&["--nudge", "book@3:0.01,0,0"][..], "book is in the gripper then"),
        (&["--move", "salad@4:cool", "--move", "meat@4:cool"][..], "occupied by salad"),
        (&["--no-replan", "--max-replans", "3"][..], "cannot be used with"),
        (&["--move", "soup@1:cool"][..], "no object `soup`"),
    ] {
        let mut args = vec!["run", "specs/task2.toml", "--search", "astar", "--out", out.to_str().unwrap()];
        args.extend_from_slice(flags);
        let run = ltl_twin(&args);
        assert_eq!(run.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains(message), "{flags:?}: {err}");
        assert!(run.stdout.is_empty(), "{flags:?}: nothing ran");
        assert!(!out.exists() && crate::partial_files(&dir).is_empty(), "{flags:?}: no file is created");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_recording_that_cannot_be_written_whole_is_an_error_after_the_report_and_leaves_nothing() {
    // A file-size limit of 32 KB (64 blocks of 512 bytes) stands in for a full disk: the recording (about 350 KB
    // for an episode knocked at once) cannot be written, and with SIGXFSZ ignored the write fails with EFBIG.
    let dir = temp_dir("file-size-limit");
    // In a folder the run makes: it is removed with the partial file.
    let out = dir.join("new").join("x.rrd");
    let command = format!(
        "trap '' XFSZ; ulimit -f 64; exec \"$0\" run specs/task1.toml --knock-limit 1e-9 --json --out {:?}",
        out.to_str().unwrap()
    );
    let run = std::process::Command::new("sh")
        .args(["-c", &command, env!("CARGO_BIN_EXE_ltl-twin")])
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("x.rrd: cannot write this file"), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).expect("the report comes first");
    assert_eq!(report["success"], false);
    assert_eq!(report["recording"], serde_json::Value::Null);
    assert!(!dir.join("new").exists() && crate::partial_files(&dir).is_empty(), "nothing is left");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unwritable_recording_path_is_refused_before_the_run() {
    let run = ltl_twin(&["run", "specs/task1.toml", "--out", "/proc/no-such-dir/x.rrd"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("cannot write this file"));
    assert!(run.stdout.is_empty(), "nothing ran");
    // Before planning, too: with a task no plan satisfies, the recording path is still what is refused (the
    // recorder's own check comes after planning and would report the missing plan instead).
    let dir = temp_dir("unwritable");
    let task = dir.join("unsat.toml");
    let text = "formula = \"F(a & b)\"\nscene = \"SCENE\"\n[propositions]\na = { object = \"meat\", label = \"heat\" }\n\
                b = { object = \"salad\", label = \"heat\" }\n";
    std::fs::write(&task, text.replace("SCENE", root().join(PAPER_SCENE).to_str().unwrap())).unwrap();
    let run = ltl_twin(&["run", task.to_str().unwrap(), "--out", "/proc/no-such-dir/x.rrd"]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write this file") && !err.contains("no plan"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `ltl-twin run specs/task2.toml --out OUT`, started and left running, its output discarded.
fn run_in_background(out: &std::path::Path) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin"))
        .args(["run", "specs/task2.toml", "--out", out.to_str().unwrap()])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn sigterm_stops_a_run_with_exit_143_and_a_whole_recording_that_says_so() {
    let dir = temp_dir("sigterm");
    let out = dir.join("stopped.rrd");
    let child = run_in_background(&out);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let killed = std::process::Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let status = child.wait_with_output().unwrap().status;
    assert_eq!(status.code(), Some(143));
    assert!(out.exists() && crate::partial_files(&dir).is_empty());
    rerun_verifies(&out);
    let recording = read_back(&out);
    assert_eq!(recording["properties"]["run:outcome"], "interrupted");
    assert_eq!(log_entries(&recording, "FAILED (interrupted)").len(), 1, "{:?}", recording["log"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_second_signal_ends_a_run_at_once_and_leaves_no_partial_file() {
    let dir = temp_dir("signalled-twice");
    let out = dir.join("twice.rrd");
    let mut child = run_in_background(&out);
    // The recording streams to its partial file from the start of the run.
    let started = Instant::now();
    while crate::partial_files(&dir).is_empty() {
        assert!(started.elapsed().as_secs() < 60 && child.try_wait().unwrap().is_none(), "the run records");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Two different signals, so that the second is not merged into the first while it is pending.
    let pid = child.id().to_string();
    let sent = std::process::Command::new("sh").args(["-c", "kill -INT $0 && kill -TERM $0", &pid]).status().unwrap();
    assert!(sent.success());
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert_eq!(crate::partial_files(&dir), Vec::<PathBuf>::new(), "the partial recording is removed");
    // Had the first signal's stop finished first, the recording would be whole.
    if out.exists() {
        rerun_verifies(&out);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_bare_ltl_twin_runs_the_papers_task_2_from_any_folder_and_writes_recordings_task2_rrd() {
    let dir = temp_dir("bare");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_ltl-twin")).current_dir(&dir).output().unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(text.contains("task:      task2") && text.contains("success:"), "{text}");
    rerun_verifies(&dir.join("recordings/task2.rrd"));
    std::fs::remove_dir_all(&dir).ok();
}
