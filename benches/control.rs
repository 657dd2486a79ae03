//! One control tick on the paper's scene (forward kinematics + constraint rows + QP), and its parts. Prints the
//! median and 99th percentile of 5 000 ticks of a moving arm measured one by one, then criterion's figures, which
//! repeat one configuration (issue 30's goal: ≤ 30 µs a tick).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use ltl_twin::control::skills::{self, Phase, SkillOptions, WorldView};
use ltl_twin::control::{Controller, Target, qp};
use ltl_twin::robot::{self, Arm, KinematicsData, RobotModel};
use ltl_twin::scene::Scene;
use ltl_twin::task::{Action, Location};

struct Setup {
    model: RobotModel,
    arm: Arm,
    scene: Scene,
    q: Vec<f64>,
}

fn setup() -> Setup {
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let scene = Scene::load(&root.join("scenes/assistive_table.toml")).unwrap();
    let (model, arm) = ltl_twin::episode::load_robot(&scene).unwrap();
    let q = arm.configuration(&model, &scene.robot.home);
    Setup { model, arm, scene, q }
}

fn data(s: &Setup) -> KinematicsData {
    let mut data = KinematicsData::new(&s.model);
    data.world_from_root = robot::mount_pose(s.scene.robot.base, s.scene.robot.yaw);
    robot::forward_kinematics(&s.model, &mut data, &s.q);
    data
}

/// Entering the person area on the right at transit height, three obstacle cylinders present.
fn target(s: &Setup, data: &KinematicsData, controller: &Controller) -> Target {
    let objects = skills::start_poses(&s.scene);
    let boxes = skills::upright_boxes(&s.scene, &objects);
    let hand_depth = controller.hand_depth(data);
    let view = WorldView { scene: &s.scene, objects: &objects, boxes: &boxes, held: None, hand_depth };
    let tool = data.world_from_link(s.arm.tool).translation.vector;
    let action = Action::Move { to: Location::Region(s.scene.find_region("pers_left").unwrap()) };
    skills::target(Phase::Enter, &action, &view, [tool.x, tool.y, tool.z], &SkillOptions::default())
}

fn percentiles(c: &mut Criterion) {
    let s = setup();
    let mut data = data(&s);
    let mut controller = Controller::new(&s.model, &s.arm, &s.scene).unwrap();
    let target = target(&s, &data, &controller);
    let mut q = s.q.clone();
    let mut times = Vec::with_capacity(5000);
    let mut solver = Vec::with_capacity(5000);
    for _ in 0..5000 {
        let started = Instant::now();
        robot::forward_kinematics(&s.model, &mut data, &q);
        let tick = controller.step(&data, &target);
        times.push(started.elapsed().as_secs_f64() * 1e6);
        solver.push(tick.solver_time_s * 1e6);
        for (c, v) in s.arm.coordinates(&s.model).zip(&tick.velocities) {
            q[c] += v * s.scene.simulation.control_period;
        }
    }
    let stat = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() * 99 / 100])
    };
    let (median, p99) = stat(&mut times);
    let (solver_median, _) = stat(&mut solver);
    eprintln!(
        "tick over 5000 ticks of a moving arm: median {median:.1} µs, p99 {p99:.1} µs; of which Clarabel's solve() \
         median {solver_median:.1} µs"
    );
    let _ = c;
}

fn parts(c: &mut Criterion) {
    let s = setup();
    let mut data = data(&s);
    let mut controller = Controller::new(&s.model, &s.arm, &s.scene).unwrap();
    let target = target(&s, &data, &controller);
    c.bench_function("tick/full", |b| {
        b.iter(|| {
            robot::forward_kinematics(&s.model, &mut data, black_box(&s.q));
            controller.step(&data, &target)
        })
    });
    c.bench_function("tick/forward_kinematics", |b| {
        b.iter(|| robot::forward_kinematics(&s.model, &mut data, black_box(&s.q)))
    });
    c.bench_function("tick/rows", |b| b.iter(|| controller.problem(black_box(&data), &target)));
    let (problem, _) = controller.problem(&data, &target);
    let options = controller.qp_options();
    // What a tick does: the kept solver, its values overwritten (here with the same problem each time).
    let mut kept = qp::QpSolver::new(options);
    c.bench_function("tick/qp_solve", |b| b.iter(|| kept.solve(&problem.p, &problem.c, &problem.a, &problem.b)));
    // A new solver for the same problem: what every tick paid before the solver was kept.
    c.bench_function("tick/qp_fresh", |b| {
        b.iter(|| qp::solve(&problem.p, &problem.c, &problem.a, &problem.b, &options))
    });
    // No iterations: CSC compression, Clarabel's setup (KKT assembly, symbolic factorisation) and initial point.
    let setup_only = qp::QpOptions { max_iterations: 0, ..options };
    c.bench_function("tick/qp_setup_only", |b| {
        b.iter(|| qp::solve(&problem.p, &problem.c, &problem.a, &problem.b, &setup_only))
    });
    let solved = qp::solve(&problem.p, &problem.c, &problem.a, &problem.b, &options);
    eprintln!("the benchmarked QP: {} rows, {} interior-point iterations", problem.a.nrows(), solved.iterations);
}

criterion_group!(benches, percentiles, parts);
criterion_main!(benches);
