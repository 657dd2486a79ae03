//! The Panda model (assets/panda/panda.urdf): its forward kinematics against Franka's published poses, its limits,
//! its prismatic fingers, and the physics loader's view of it.

use std::f64::consts::PI;
use std::path::PathBuf;

use ltl_twin::robot::{self, JointKind, KinematicsData, RobotModel};
use nalgebra::{Matrix3, Point3, Vector3};

use ltl_twin::episode::{
    self as ep, ActionNumber, Disturbance, EpisodeOptions, EpisodeReport, Failure, Frame, Interference, Observer,
    ReplanCause, Replanning,
};
use ltl_twin::ltl::{Dfa, TranslateOptions};
use ltl_twin::scene::{Scene, TaskSpec};
use ltl_twin::task::{self, Plan, PlanOptions, Search};

use super::control::{Rig, fk_clearance, speed_ratio, visits_every_region_empty_and_carrying};
use super::episode::check_golden;

fn urdf_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/panda/panda.urdf")
}

fn panda_model() -> RobotModel {
    RobotModel::from_urdf(&urdf_path()).unwrap()
}

/// Franka's "ready" pose (REFERENCE §7).
const READY: [f64; 7] = [0.0, -PI / 4.0, 0.0, -3.0 * PI / 4.0, 0.0, PI / 2.0, PI / 4.0];

/// A full configuration: the seven arm joints, then both fingers at `finger` (m).
fn configuration(model: &RobotModel, arm: &[f64; 7], finger: f64) -> Vec<f64> {
    let mut q = vec![0.0; model.coordinate_count()];
    for (i, v) in arm.iter().enumerate() {
        q[model.joint(model.joint_id(&format!("panda_joint{}", i + 1)).unwrap()).coordinate.unwrap()] = *v;
    }
    for name in ["panda_finger_joint1", "panda_finger_joint2"] {
        q[model.joint(model.joint_id(name).unwrap()).coordinate.unwrap()] = finger;
    }
    q
}

fn frame(model: &RobotModel, data: &KinematicsData, name: &str) -> nalgebra::Isometry3<f64> {
    *data.world_from_link(model.link_id(name).unwrap())
}

#[test]
fn the_panda_urdf_puts_the_flange_and_the_tcp_where_franka_publishes_them() {
    let model = panda_model();
    let mut data = KinematicsData::new(&model);
    robot::forward_kinematics(&model, &mut data, &configuration(&model, &READY, 0.04));
    let flange = frame(&model, &data, "panda_link8");
    let tcp = frame(&model, &data, "panda_hand_tcp");
    let within = |a: Vector3<f64>, b: [f64; 3], what: &str| {
        let d = (a - Vector3::from(b)).norm();
        assert!(d < 1e-4, "{what}: {:.4} mm from Franka's figure ({a:?})", d * 1e3);
    };
    within(flange.translation.vector, [0.30689, 0.0, 0.59028], "flange at ready");
    within(tcp.translation.vector, [0.30689, 0.0, 0.48688], "TCP at ready");
    let down = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let rotation = tcp.rotation.to_rotation_matrix().into_inner();
    assert!((rotation - down).norm() < 1e-6, "gripper straight down at ready: {rotation}");
    robot::forward_kinematics(&model, &mut data, &configuration(&model, &[0.0; 7], 0.0));
    within(frame(&model, &data, "panda_link8").translation.vector, [0.088, 0.0, 0.926], "flange at q = 0");
}

#[test]
fn the_panda_urdf_has_frankas_limits_speeds_and_two_mirrored_prismatic_fingers() {
    let model = panda_model();
    let limits = [
        (-2.8973, 2.8973),
        (-1.7628, 1.7628),
        (-2.8973, 2.8973),
        (-3.0718, -0.0698),
        (-2.8973, 2.8973),
        (-0.0175, 3.7525),
        (-2.8973, 2.8973),
    ];
    for (i, &(lower, upper)) in limits.iter().enumerate() {
        let joint = model.joint(model.joint_id(&format!("panda_joint{}", i + 1)).unwrap());
        assert_eq!(joint.kind, JointKind::Revolute { lower, upper }, "{}", joint.name);
        assert_eq!(joint.max_velocity, if i < 4 { 2.175 } else { 2.61 }, "{}", joint.name);
        assert_eq!(joint.max_effort, if i < 4 { 87.0 } else { 12.0 }, "{}", joint.name);
    }
    assert_eq!(model.coordinate_count(), 9, "seven arm joints and two fingers");
    let mut data = KinematicsData::new(&model);
    for name in ["panda_finger_joint1", "panda_finger_joint2"] {
        let joint = model.joint(model.joint_id(name).unwrap());
        assert_eq!(joint.kind, JointKind::Prismatic { lower: 0.0, upper: 0.04 }, "{name}");
        assert_eq!((joint.max_velocity, joint.max_effort), (0.2, 100.0), "{name}");
    }
    // The fingers move apart along the hand's y: opening = 2q, the pads' inner faces touching at 0.
    for q in [0.0, 0.013, 0.04] {
        robot::forward_kinematics(&model, &mut data, &configuration(&model, &READY, q));
        let hand_from_world = frame(&model, &data, "panda_hand").inverse();
        let left =
            hand_from_world.transform_point(&Point3::from(frame(&model, &data, "panda_leftfinger").translation.vector));
        let right = hand_from_world
            .transform_point(&Point3::from(frame(&model, &data, "panda_rightfinger").translation.vector));
        assert!((left.coords - Vector3::new(0.0, q, 0.0584)).norm() < 1e-12, "{left:?}");
        assert!((right.coords - Vector3::new(0.0, -q, 0.0584)).norm() < 1e-12, "{right:?}");
    }
    let mass: f64 = model.links().iter().map(|l| l.mass).sum();
    assert!((mass - 17.45).abs() < 0.05, "about 17.45 kg in all: {mass}");
}

#[test]
fn prismatic_finger_jacobians_match_central_finite_differences() {
    let model = panda_model();
    let mut data = KinematicsData::new(&model);
    let tip = model.link_id("panda_leftfinger_tip").unwrap();
    let mut columns: Vec<_> = (1..=7).map(|i| model.joint_id(&format!("panda_joint{i}")).unwrap()).collect();
    columns.push(model.joint_id("panda_finger_joint1").unwrap());
    let q = configuration(&model, &[0.3, -0.5, 0.2, -2.0, 0.4, 1.6, 0.1], 0.02);
    robot::forward_kinematics(&model, &mut data, &q);
    let point = Point3::from(data.world_from_link(tip).translation.vector);
    let analytic = robot::jacobian(&model, &data, tip, &point, &columns);
    let h = 1e-6;
    for (k, &j) in columns.iter().enumerate() {
        let c = model.joint(j).coordinate.unwrap();
        let mut at = |delta: f64| {
            let mut q2 = q.clone();
            q2[c] += delta;
            robot::forward_kinematics(&model, &mut data, &q2);
            *data.world_from_link(tip)
        };
        let (plus, minus) = (at(h), at(-h));
        let linear = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
        let angular = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
        assert!((analytic.column(k).fixed_rows::<3>(0) - linear).norm() < 1e-6, "column {k} translation");
        assert!((analytic.column(k).fixed_rows::<3>(3) - angular).norm() < 1e-6, "column {k} rotation");
    }
}

#[test]
fn the_panda_urdf_loads_in_rapier_with_nine_dofs_and_the_same_hand_pose() {
    use rapier3d::prelude::*;
    use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};
    let options = UrdfLoaderOptions { make_roots_fixed: true, ..Default::default() };
    let (robot, urdf) = UrdfRobot::from_file(urdf_path(), options, None).unwrap();
    // The empty frames (flange, TCP, pad centres) are squeezed out; link0-7, the hand and two fingers remain.
    assert_eq!(urdf.links.len(), 15);
    assert_eq!(robot.links.len(), 11);
    let hand_index = robot.links.iter().position(|l| urdf.links[l.urdf_link_index].name == "panda_hand").unwrap();
    let (mut bodies, mut multibodies, handles, joint) = super::robot::insert_as_multibody(robot);
    assert_eq!(multibodies.get(joint).unwrap().0.ndofs(), 9, "seven arm joints and two finger joints");
    // Each arm joint to the ready pose (the joint order of the URDF), then the hand's pose against our FK.
    for (i, q) in READY.iter().enumerate() {
        let body = handles.joints[i].link2;
        let link = multibodies.rigid_body_link(body).unwrap().id;
        let (multibody, _) = multibodies.get_mut(joint).unwrap();
        multibody.link_mut(link).unwrap().joint.apply_displacement(&[*q as Real]);
    }
    let (multibody, _) = multibodies.get_mut(joint).unwrap();
    multibody.forward_kinematics(&bodies, true);
    multibody.update_rigid_bodies(&mut bodies, true);
    let hand = bodies[handles.links[hand_index].body].position().translation;
    let model = panda_model();
    let mut data = KinematicsData::new(&model);
    robot::forward_kinematics(&model, &mut data, &configuration(&model, &READY, 0.0));
    let ours = frame(&model, &data, "panda_hand").translation.vector;
    let theirs = [hand.x as f64, hand.y as f64, hand.z as f64];
    let apart = (0..3).map(|i| (ours[i] - theirs[i]).powi(2)).sum::<f64>().sqrt();
    assert!(apart < 1e-4, "rapier's hand {theirs:?}, ours {ours:?}");
}

// ---- The Panda on the paper's scene (scenes/assistive_table_panda.toml). ----

const PANDA_SCENE: &str = "scenes/assistive_table_panda.toml";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Task `file` bound to the Panda's scene, its DFA and its A* plan.
fn plan_on(rig: &Rig, file: &str) -> (ltl_twin::scene::TaskBindings, Dfa, Plan) {
    let task = TaskSpec::load(&root().join(file)).unwrap();
    let bindings = rig.scene.bind(&task).unwrap();
    let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
    let plan = task::plan(&rig.scene, &bindings, &dfa, &PlanOptions::with(Search::AStar)).unwrap();
    (bindings, dfa, plan)
}

/// Calls a closure on every control tick.
struct Watch<F>(F);

impl<F: FnMut(&Frame)> Observer for Watch<F> {
    fn on_tick(&mut self, frame: &Frame) {
        (self.0)(frame);
    }
    fn on_event(&mut self, _: f64, _: &ep::Event) {}
}

/// Task `file` on the Panda, with options set by `options` and `watch` called on every tick.
fn run_on_panda(
    rig: &Rig,
    file: &str,
    options: impl FnOnce(&Scene, &mut EpisodeOptions),
    watch: impl FnMut(&Frame),
) -> EpisodeReport {
    let (bindings, dfa, plan) = plan_on(rig, file);
    let mut opts = EpisodeOptions::for_scene(&rig.scene);
    options(&rig.scene, &mut opts);
    let setup = ep::Setup { scene: &rig.scene, model: &rig.model, arm: &rig.arm, bindings: &bindings, dfa: &dfa };
    ep::run(&setup, &plan, &opts, &mut Watch(watch)).unwrap()
}

#[test]
fn both_paper_tasks_succeed_on_the_panda_within_the_contact_goals_and_match_their_goldens() {
    let rig = Rig::load(PANDA_SCENE);
    for (name, file) in [("panda_task1", "specs/task1.toml"), ("panda_task2", "specs/task2.toml")] {
        let (mut min_clearance, mut max_speed_ratio, mut min_q4_margin) = (f64::INFINITY, 0.0f64, f64::INFINITY);
        let q4 = rig.model.joint(rig.arm.joints[3]);
        let (q4_lower, q4_upper) = q4.limits().unwrap();
        let report = run_on_panda(
            &rig,
            file,
            |_, _| {},
            |frame| {
                min_clearance = min_clearance.min(fk_clearance(&rig, frame.kinematics, frame.target));
                max_speed_ratio = max_speed_ratio.max(speed_ratio(&rig, &frame.tick.velocities));
                let q = frame.observation.q[q4.coordinate.unwrap()];
                min_q4_margin = min_q4_margin.min(q - q4_lower).min(q4_upper - q);
            },
        );
        assert!(report.success && report.accepted, "{name}: {:?}", report.failure);
        let c = &report.contacts;
        println!(
            "{name}: {:.1} s simulated, clearance {min_clearance:.4} m, top speed {:.0} % of the limit, q4 {:.2} rad \
             from its limits, {c:?}",
            report.sim_time_s,
            100.0 * max_speed_ratio,
            min_q4_margin
        );
        assert!(min_clearance >= -0.001, "{name}: {min_clearance}");
        assert!(max_speed_ratio <= 1.0 + 1e-6, "{name}: {max_speed_ratio}");
        // q4 (the elbow) stays inside its range: the tool near the base (book, pen) folds it most, to about
        // 0.26 rad from its lower limit; the arm is never stretched straight (its upper limit).
        assert!(min_q4_margin > 0.2, "{name}: q4 came within {min_q4_margin} rad of a limit");
        assert!(report.replans.is_empty(), "{name}: an undisturbed run follows its plan: {:?}", report.replans);
        assert_eq!(report.qp.infeasible + report.qp.failed, 0, "{name}");
        // The contact goals: nothing pressed into, nothing knocked beyond settling noise, the held cuboids fixed.
        assert!(c.max_penetration_m <= 0.002, "{name}: {c:?}");
        assert!(c.max_knock_m <= 0.0005, "{name}: {c:?}");
        assert!(c.max_grasp_slip_m <= 0.001, "{name}: {c:?}");
        // The pads open 5 mm wider than the salad: rising from a cuboid just placed, a pad may brush it (within the
        // 1 mm touch distance, no depth) once.
        assert!(c.unplanned_touches <= 1, "{name}: {c:?}");
        check_golden(name, &report);
    }
}

#[test]
fn the_panda_visits_every_region_empty_and_carrying_within_tolerance_and_constraints() {
    visits_every_region_empty_and_carrying(&Rig::load(PANDA_SCENE));
}

#[test]
fn on_the_panda_a_cuboid_moved_by_a_person_or_dropped_is_replanned_around() {
    let rig = Rig::load(PANDA_SCENE);
    // Task 1: the meat leaves the preparation area for cool as the hand heads for it.
    let moved = run_on_panda(
        &rig,
        "specs/task1.toml",
        |scene, o| {
            let interference = Interference::Move {
                object: scene.find_object("meat").unwrap(),
                region: scene.find_region("cool").unwrap(),
            };
            o.disturbances.push(Disturbance { action: ActionNumber::from_ordinal(2).unwrap(), interference });
        },
        |_| {},
    );
    assert!(moved.success && moved.accepted, "{:?}", moved.failure);
    let causes: Vec<ReplanCause> = moved.replans.iter().map(|r| r.cause).collect();
    assert_eq!(causes, [ReplanCause::Deviation], "{:?}", moved.replans);
    assert!(moved.actions.iter().any(|a| a.text == "grasp meat at cool"), "the new plan fetches the meat from cool");
    // Task 2: the salad slips from the gripper halfway through action 7 (a carry) and is picked up again.
    let dropped = run_on_panda(
        &rig,
        "specs/task2.toml",
        |_, o| {
            let action = ActionNumber::from_ordinal(7).unwrap();
            o.disturbances.push(Disturbance { action, interference: Interference::HALFWAY_DROP });
        },
        |_| {},
    );
    assert!(dropped.success && dropped.accepted, "{:?}", dropped.failure);
    let causes: Vec<ReplanCause> = dropped.replans.iter().map(|r| r.cause).collect();
    assert_eq!(causes, [ReplanCause::ObjectLost], "{:?}", dropped.replans);
    for report in [&moved, &dropped] {
        assert!(report.contacts.max_knock_m <= 0.002, "{:?}", report.contacts);
    }
}

#[test]
fn the_parallel_grippers_grasp_needs_a_pad_touching_each_side_so_a_pen_off_to_either_side_is_missed() {
    let rig = Rig::load(PANDA_SCENE);
    let mut sides = Vec::new();
    for dy in [0.025, -0.025] {
        // The pen lies along x; the pads close across it, along y, from 4 cm either side of the tool. Shifted
        // 2.5 cm as the grasp starts, it stops one pad and the other closes on nothing.
        let report = run_on_panda(
            &rig,
            "tests/data/tasks/pen_to_person.toml",
            |scene, o| {
                o.replanning = Replanning::Off;
                let interference =
                    Interference::Nudge { object: scene.find_object("pen").unwrap(), delta: [0.0, dy, 0.0] };
                o.disturbances = vec![Disturbance { action: ActionNumber::from_ordinal(2).unwrap(), interference }];
            },
            |_| {},
        );
        let Some(Failure::GraspMissed { object, untouched, offset, .. }) = report.failure.clone() else {
            panic!("{dy}: {:?}", report.failure)
        };
        assert_eq!(object, "pen");
        assert_eq!(untouched.iter().count(), 1, "{dy}: one side touched, the other not: {untouched:?}");
        // Along the closing axis (the tool's y); the world's y is the tool's −y at the grasp.
        assert!((0.015..0.035).contains(&offset[1].abs()) && offset[0].abs() < 0.005, "{dy}: {offset:?}");
        sides.push((untouched, offset[1].signum()));
    }
    assert_ne!(sides[0], sides[1], "moving the pen the other way leaves the other side untouched: {sides:?}");
    let report =
        run_on_panda(&rig, "tests/data/tasks/pen_to_person.toml", |_, o| o.replanning = Replanning::Off, |_| {});
    assert!(report.success, "undisturbed, the same grasp holds: {:?}", report.failure);
}

#[test]
fn a_cuboid_wider_than_the_grippers_opening_is_refused_before_the_run_saying_so() {
    let rig = Rig::load(PANDA_SCENE);
    // The pads 0.08 m apart when open (fingertip spheres at the pad centres, 7.6 mm radius: half a pad).
    assert!((rig.arm.gripper.opening - 0.08).abs() < 1e-6, "{}", rig.arm.gripper.opening);
    let (_, _, plan) = plan_on(&rig, "specs/task1.toml");
    ep::check_grasps(&rig.scene, &rig.arm, &plan).unwrap();
    // A hand 6.5 cm wide cannot take the 7 cm salad that Task 1 serves.
    let mut narrow = rig.arm.clone();
    narrow.gripper.opening = 0.065;
    let err = ep::check_grasps(&rig.scene, &narrow, &plan).unwrap_err().to_string();
    assert_eq!(
        err,
        "the plan grasps `salad`, but its narrower side (0.070 m) is wider than the gripper's opening (0.065 m)"
    );
    let (bindings, dfa, _) = plan_on(&rig, "specs/task1.toml");
    let setup = ep::Setup { scene: &rig.scene, model: &rig.model, arm: &narrow, bindings: &bindings, dfa: &dfa };
    let refused = ep::run(&setup, &plan, &EpisodeOptions::for_scene(&rig.scene), &mut ep::NoObserver);
    assert!(refused.unwrap_err().to_string().contains("wider than the gripper's opening"));
}

#[test]
fn the_posture_term_moves_the_elbow_toward_its_preferred_pose_without_moving_the_tool_and_is_absent_when_off() {
    use ltl_twin::control::{Controller, QpStatus, skills};
    let rig = Rig::load(PANDA_SCENE);
    // Home with the elbow turned: q1 and q3 (and q5, q7) swing about the tool's pose; q3 +0.4 rad off preferred.
    let mut home = rig.scene.robot.home.clone();
    home[2] += 0.4;
    let (mut q, mut data) = rig.kinematics(&home);
    let tool_at_home = *data.world_from_link(rig.arm.tool);
    let objects = skills::start_poses(&rig.scene);
    let boxes = skills::upright_boxes(&rig.scene, &objects);
    let view = skills::WorldView { scene: &rig.scene, objects: &objects, boxes: &boxes, held: None, hand_depth: 0.0 };
    let t = tool_at_home.translation.vector;
    let mut target = skills::hold_still(&view, [t.x, t.y, t.z], &skills::SkillOptions::default());
    // The hand's yaw held too (as while grasping, carrying and placing): only the elbow's self-motion is free.
    let closing = tool_at_home.rotation * rig.arm.gripper.closing.into_inner();
    target.closing_direction = Some(Vector3::new(closing.x, closing.y, 0.0).normalize());
    let distance = |q: &[f64]| {
        rig.arm.coordinates(&rig.model).zip(&rig.scene.robot.preferred).map(|(c, p)| (q[c] - p).powi(2)).sum::<f64>()
    };
    let mut controller = Controller::new(&rig.model, &rig.arm, &rig.scene).unwrap();
    let period = rig.scene.simulation.control_period;
    let mut step = |q: &mut Vec<f64>, data: &mut KinematicsData, seconds: f64| {
        for _ in 0..(seconds / period) as usize {
            let tick = controller.step(data, &target);
            assert_eq!(tick.status, QpStatus::Solved);
            for (c, v) in rig.arm.coordinates(&rig.model).zip(&tick.velocities) {
                q[c] += v * period;
            }
            robot::forward_kinematics(&rig.model, data, q);
        }
    };
    // The turned elbow tilted the hand a little: one second to point it straight down again, then four to watch.
    step(&mut q, &mut data, 1.0);
    let tool_at_start = *data.world_from_link(rig.arm.tool);
    let before = distance(&q);
    step(&mut q, &mut data, 4.0);
    let after = distance(&q);
    let tool = data.world_from_link(rig.arm.tool);
    let moved = (tool.translation.vector - tool_at_start.translation.vector).norm();
    println!("posture: |q - q_pref|² {before:.4} -> {after:.4} rad² in 4 s; the tool moved {:.2} mm", moved * 1e3);
    // What remains of the distance lies outside the null space: the other joints hold the tool where q3 put it.
    assert!(after < 0.8 * before, "the elbow returns toward its preferred pose: {before} -> {after}");
    // The projection holds the tool to first order; the rest (second order) stays about inside the hold's square,
    // 4 mm either way (5.7 mm to its corners).
    let turned = tool.rotation.angle_to(&tool_at_start.rotation);
    println!("posture: the tool turned {:.2}°", turned.to_degrees());
    assert!(moved < 0.006 && turned < 3f64.to_radians(), "the tool stays: {moved} m, {turned} rad");
    // Off (μ = 0, the JACO's scenes and the default): the QP is exactly the one without the term.
    let mut off = rig.scene.clone();
    off.controller.posture_gain = 0.0;
    let (_, data0) = rig.kinematics(&home);
    let (with_term, _) = Controller::new(&rig.model, &rig.arm, &rig.scene).unwrap().problem(&data0, &target);
    let (without, _) = Controller::new(&rig.model, &rig.arm, &off).unwrap().problem(&data0, &target);
    let n = rig.arm.joints.len();
    for i in 0..n {
        let mu = rig.scene.controller.posture_gain;
        assert!((with_term.p[(i, i)] - without.p[(i, i)] - 2.0 * mu).abs() < 1e-12, "P += 2 mu I");
    }
    // And without the term nothing pulls the elbow: from the same start it stays where it was.
    let (mut q, mut data) = rig.kinematics(&home);
    let mut controller = Controller::new(&rig.model, &rig.arm, &off).unwrap();
    let mut distances = Vec::new();
    for seconds in [1.0, 4.0] {
        for _ in 0..(seconds / period) as usize {
            let tick = controller.step(&data, &target);
            for (c, v) in rig.arm.coordinates(&rig.model).zip(&tick.velocities) {
                q[c] += v * period;
            }
            robot::forward_kinematics(&rig.model, &mut data, &q);
        }
        distances.push(distance(&q));
    }
    println!("posture off: |q - q_pref|² {:.4} -> {:.4} rad² in 4 s", distances[0], distances[1]);
    assert!(distances[1] > 0.95 * distances[0], "without the term the elbow does not return: {distances:?}");
}
