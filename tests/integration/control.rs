//! The controller without physics: joint velocities integrated as `q += q̇ T`, on the paper's scene.

use std::path::PathBuf;

use ltl_twin::control::skills::{self, Held, ObjectPose, Phase, SkillOptions, WorldView};
use ltl_twin::control::{Clearance, Controller, Obstacle, QpStatus, Target, Tick, qp};
use ltl_twin::robot::{self, Arm, KinematicsData, RobotModel};
use ltl_twin::scene::{LyingBox, ObjectId, RegionId, Scene};
use ltl_twin::task::{Action, Location};

pub struct Rig {
    pub scene: Scene,
    pub model: RobotModel,
    pub arm: Arm,
}

impl Rig {
    pub fn paper() -> Rig {
        Rig::load("scenes/assistive_table.toml")
    }

    /// The scene `file` (relative to the repository) and its robot.
    pub fn load(file: &str) -> Rig {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::load(&root.join(file)).unwrap();
        let (model, arm) = ltl_twin::episode::load_robot(&scene).unwrap();
        Rig { scene, model, arm }
    }

    /// The full configuration for the arm joints' values `arm`, and the robot's kinematics there on its mount.
    pub fn kinematics(&self, arm: &[f64]) -> (Vec<f64>, KinematicsData) {
        let mut data = KinematicsData::new(&self.model);
        data.world_from_root = robot::mount_pose(self.scene.robot.base, self.scene.robot.yaw);
        let q = self.arm.configuration(&self.model, arm);
        robot::forward_kinematics(&self.model, &mut data, &q);
        (q, data)
    }
}

/// The tightest distance of the robot's control points to what the controller must keep them from, beyond the
/// scene's margins, from forward kinematics alone (not the controller's own figure): the tool point, each fingertip
/// and each link from the third joint on, as spheres of the scene's radii, against the table top, the walls' boxes
/// and, for the tool and fingertips, the target's obstacle cylinders below their tops (m; negative when violated).
pub fn fk_clearance(rig: &Rig, data: &KinematicsData, target: &Target) -> f64 {
    let (scene, arm) = (&rig.scene, &rig.arm);
    let margins = &scene.controller;
    let mut points = vec![(arm.tool, 0.0, true)];
    points.extend(arm.fingertips().map(|link| (link, scene.robot.fingertip_radius, true)));
    points.extend(arm.joints[2..].iter().map(|&j| (rig.model.joint(j).child, scene.robot.link_radius, false)));
    let mut clearance = f64::INFINITY;
    for (link, radius, near_objects) in points {
        let p = data.world_from_link(link).translation.vector;
        clearance = clearance.min(p.z - scene.table.top_height - margins.table_clearance - radius);
        for wall in &scene.walls {
            let outside = |i: usize| ((p[i] - wall.centre[i]).abs() - wall.size[i] / 2.0).max(0.0);
            let to_box = (0..3).map(|i| outside(i).powi(2)).sum::<f64>().sqrt();
            clearance = clearance.min(to_box - margins.safe_distance - radius);
        }
        let own = if link == arm.tool { target.held_radius } else { radius };
        for o in target.obstacles.iter().filter(|o| near_objects && p.z < o.top) {
            let to_axis = (p.x - o.centre[0]).hypot(p.y - o.centre[1]);
            clearance = clearance.min(to_axis - o.radius - margins.safe_distance - own);
        }
    }
    clearance
}

/// The largest commanded joint speed as a fraction of its URDF velocity limit.
pub fn speed_ratio(rig: &Rig, velocities: &[f64]) -> f64 {
    let limits = rig.arm.joints.iter().map(|&j| rig.model.joint(j).max_velocity);
    velocities.iter().zip(limits).map(|(v, limit)| v.abs() / limit).fold(0.0, f64::max)
}

/// Integrates the controller's commands and records what matters.
pub struct Run<'a> {
    rig: &'a Rig,
    controller: Controller<'a>,
    data: KinematicsData,
    q: Vec<f64>,
    pub objects: Vec<ObjectPose>,
    pub held: Option<Held>,
    /// The controller's own smallest clearance ([`Tick::min_clearance`]).
    pub min_clearance: f64,
    /// The smallest [`fk_clearance`] over the configurations the commands led to.
    pub min_fk_clearance: f64,
    /// The largest [`speed_ratio`] of a command.
    pub max_speed_ratio: f64,
    /// The smallest distance of an arm joint to its URDF limits over the configurations reached (rad).
    pub min_limit_margin: f64,
    pub ticks: usize,
    pub failures: usize,
    pub tool_path: Vec<[f64; 3]>,
    /// Solve every tick's QP again, with a new solver and with a new one to 1e-10 (see [`Run::tick`]).
    pub check_fresh: bool,
    /// Per tick checked, the largest distance of a joint velocity from the 1e-10 solution: the controller's
    /// command (its kept solver), then a new solver's at the controller's tolerance (rad/s).
    pub errors: Vec<(f64, f64)>,
}

impl<'a> Run<'a> {
    pub fn new(rig: &'a Rig) -> Run<'a> {
        let (q, data) = rig.kinematics(&rig.scene.robot.home);
        let objects = skills::start_poses(&rig.scene);
        Run {
            rig,
            controller: Controller::new(&rig.model, &rig.arm, &rig.scene).unwrap(),
            data,
            q,
            objects,
            held: None,
            min_clearance: f64::INFINITY,
            min_fk_clearance: f64::INFINITY,
            max_speed_ratio: 0.0,
            min_limit_margin: f64::INFINITY,
            ticks: 0,
            failures: 0,
            tool_path: Vec::new(),
            check_fresh: false,
            errors: Vec::new(),
        }
    }

    pub fn tool(&self) -> [f64; 3] {
        let t = self.data.world_from_link(self.rig.arm.tool).translation.vector;
        [t.x, t.y, t.z]
    }

    /// The smallest distance of a limited arm joint to its URDF limits at the current configuration (rad).
    fn limit_margin(&self) -> f64 {
        let mut margin = f64::INFINITY;
        for &j in &self.rig.arm.joints {
            let joint = self.rig.model.joint(j);
            if let (Some((lower, upper)), Some(c)) = (joint.limits(), joint.coordinate) {
                margin = margin.min(self.q[c] - lower).min(upper - self.q[c]);
            }
        }
        margin
    }

    /// One control period: command, integrate, recompute kinematics.
    pub fn tick(&mut self, target: &Target) -> Tick {
        let before = fk_clearance(self.rig, &self.data, target);
        let fresh = self.check_fresh.then(|| {
            let (problem, _) = self.controller.problem(&self.data, target);
            let options = self.controller.qp_options();
            let exact = qp::QpOptions { tolerance: 1e-10, max_iterations: 200 };
            let solve = |options| qp::solve(&problem.p, &problem.c, &problem.a, &problem.b, &options);
            (solve(options), solve(exact))
        });
        let tick = self.controller.step(&self.data, target);
        if let Some((fresh, exact)) = fresh {
            assert_eq!(tick.status, fresh.status, "the kept solver and a new one end alike");
            assert_eq!(exact.status, QpStatus::Solved);
            let (fresh, exact) = (fresh.x.unwrap(), exact.x.unwrap());
            let error = |x: &[f64]| x.iter().zip(exact.iter()).map(|(v, w)| (v - w).abs()).fold(0.0, f64::max);
            self.errors.push((error(&tick.velocities), error(&fresh.as_slice()[..tick.velocities.len()])));
        }
        assert!(tick.velocities.iter().all(|v| v.is_finite()), "no NaN leaves the controller");
        // The controller measures walls to their planes, which lie no farther than their boxes; the table and the
        // cylinders it measures as the test does.
        let reported = tick.min_clearance;
        assert!(reported <= before + 1e-9, "the controller reports {reported} where there is {before}");
        if !matches!(tick.tightest, Some(Clearance::Wall { .. })) {
            assert!((reported - before).abs() < 1e-9, "{:?}: reported {reported}, there is {before}", tick.tightest);
        }
        let approach =
            self.data.world_from_link(self.rig.arm.tool).rotation * self.rig.arm.gripper.approach.into_inner();
        let tilt = approach.angle(&-nalgebra::Vector3::z());
        assert!((tick.tilt - tilt).abs() < 1e-6, "reported tilt {}, there is {tilt}", tick.tilt);
        assert!((tick.joint_limit_margin - self.limit_margin()).abs() < 1e-12, "{}", tick.joint_limit_margin);
        if tick.status != QpStatus::Solved {
            self.failures += 1;
        }
        let period = self.rig.scene.simulation.control_period;
        for (c, v) in self.rig.arm.coordinates(&self.rig.model).zip(&tick.velocities) {
            self.q[c] += v * period;
        }
        robot::forward_kinematics(&self.rig.model, &mut self.data, &self.q);
        self.min_clearance = self.min_clearance.min(tick.min_clearance);
        self.min_fk_clearance = self.min_fk_clearance.min(fk_clearance(self.rig, &self.data, target));
        self.max_speed_ratio = self.max_speed_ratio.max(speed_ratio(self.rig, &tick.velocities));
        self.min_limit_margin = self.min_limit_margin.min(self.limit_margin());
        self.ticks += 1;
        let tool = self.tool();
        if let Some(h) = self.held {
            let size = self.rig.scene.object(h.object).size;
            self.objects[h.object.index()].position = [tool[0], tool[1], tool[2] - h.tool_above_bottom + size[2] / 2.0];
        }
        self.tool_path.push(tool);
        tick
    }

    /// Runs the phases of `action` to their ends; returns the last tick of each phase.
    pub fn act(&mut self, action: &Action, options: &SkillOptions) -> Vec<(Phase, Tick)> {
        let mut ends = Vec::new();
        for &phase in skills::phases(action) {
            let limit = (20.0 / self.rig.scene.simulation.control_period) as usize;
            let mut last = None;
            for _ in 0..limit {
                let boxes = skills::upright_boxes(&self.rig.scene, &self.objects);
                let view = WorldView {
                    scene: &self.rig.scene,
                    objects: &self.objects,
                    boxes: &boxes,
                    held: self.held,
                    hand_depth: self.controller.hand_depth(&self.data),
                };
                let target = skills::target(phase, action, &view, self.tool(), options);
                let tick = self.tick(&target);
                let done = skills::phase_done(phase, &tick, &self.rig.scene, options, true);
                last = Some(tick);
                if done {
                    break;
                }
            }
            let last = last.expect("at least one tick");
            assert!(
                skills::phase_done(phase, &last, &self.rig.scene, options, true),
                "{action:?} {phase:?} did not finish in 20 s: {last:?} at {:?}",
                self.q
            );
            ends.push((phase, last));
        }
        ends
    }
}

fn region(rig: &Rig, name: &str) -> RegionId {
    rig.scene.find_region(name).unwrap()
}

#[test]
fn the_arm_visits_every_region_empty_and_carrying_within_tolerance_and_constraints() {
    visits_every_region_empty_and_carrying(&Rig::paper());
}

/// The kinematic validation of an arm on its scene (the JACO's here, the Panda's in `panda`): every region visited
/// with the gripper empty and carrying the meat, each within tolerance, constraints, speed and joint limits.
pub fn visits_every_region_empty_and_carrying(rig: &Rig) {
    let options = SkillOptions::default();
    let mut run = Run::new(rig);
    let scene = &rig.scene;
    // Empty gripper: descend onto the object in a region, or hover over an empty one.
    for r in scene.region_ids() {
        let ends = run.act(&Action::Move { to: Location::Region(r) }, &options);
        let (_, last) = ends.last().unwrap();
        let tool = run.tool();
        assert!(scene.region(r).contains_xy([tool[0], tool[1]]), "inside {}", scene.region(r).name);
        assert!(last.height_error.abs() < 0.002 && last.tilt < 3f64.to_radians(), "{}: {last:?}", scene.region(r).name);
    }
    run.act(&Action::Move { to: Location::Transit }, &options);
    // Carrying the meat, lifted from its region: down into every free region, hovering over the occupied ones.
    let meat = scene.find_object("meat").unwrap();
    run.held = Some(Held::across_narrow_side(
        meat,
        &LyingBox::upright(scene.object(meat).size, 0.0),
        scene.object(meat).size[2] / 2.0,
    ));
    for r in scene.region_ids() {
        let occupant = scene.object_ids().find(|&o| o != meat && scene.object(o).start == r);
        if let Some(o) = occupant {
            // An occupied region is hovered over: the held meat's bottom 2 cm above the occupant's cylinder top.
            let carry = Action::Carry { object: meat, to: Location::Region(r) };
            run.act(&Action::Carry { object: meat, to: Location::Transit }, &options);
            let boxes = skills::upright_boxes(scene, &run.objects);
            let view =
                WorldView { scene, objects: &run.objects.clone(), boxes: &boxes, held: run.held, hand_depth: 0.0 };
            let mut target = skills::target(Phase::Enter, &carry, &view, run.tool(), &options);
            let cylinder_top = target.obstacles.iter().map(|c| c.top).fold(f64::MIN, f64::max);
            let occupant_top = run.objects[o.index()].position[2] + scene.object(o).size[2] / 2.0;
            assert!(cylinder_top >= occupant_top);
            target.height = cylinder_top + 0.02;
            target.floor = None;
            let mut last = run.tick(&target);
            for _ in 0..2500 {
                last = run.tick(&target);
                if last.height_error.abs() < 0.002
                    && last.region_excess <= 0.0
                    && last.velocities.iter().all(|v| v.abs() < 0.02)
                {
                    break;
                }
            }
            let tool = run.tool();
            assert!(scene.region(r).contains_xy([tool[0], tool[1]]), "over {}", scene.region(r).name);
            assert!(
                last.height_error.abs() < 0.002 && last.tilt < 3f64.to_radians(),
                "{}: {last:?}",
                scene.region(r).name
            );
            continue;
        }
        let ends = run.act(&Action::Carry { object: meat, to: Location::Region(r) }, &options);
        let (_, last) = ends.last().unwrap();
        let tool = run.tool();
        assert!(scene.region(r).contains_xy([tool[0], tool[1]]), "inside {}", scene.region(r).name);
        assert!(last.height_error.abs() < 0.002 && last.tilt < 3f64.to_radians(), "{}: {last:?}", scene.region(r).name);
    }
    run.act(&Action::Carry { object: meat, to: Location::Transit }, &options);
    println!(
        "ticks {} min clearance {:.4} m (controller {:.4} m), top speed {:.0} % of the limit, min limit margin {:.3} \
         rad, failures {}",
        run.ticks,
        run.min_fk_clearance,
        run.min_clearance,
        100.0 * run.max_speed_ratio,
        run.min_limit_margin,
        run.failures
    );
    assert!(run.min_fk_clearance >= -0.001, "min clearance {}", run.min_fk_clearance);
    assert!(run.max_speed_ratio <= 1.0 + 1e-6, "{}", run.max_speed_ratio);
    assert!(run.min_limit_margin >= 0.0);
    assert_eq!(run.failures, 0);
    let _ = (ObjectId(0), region(rig, "prep"));
}

/// The controller keeps its QP solver across ticks (rebuilt when the QP changes shape). On every tick of moves
/// through every region, empty and then carrying, its command is as close to the exact solution of the tick's QP
/// (solved to 1e-10) as a new solver's at the same tolerance is: both are interior-point solutions stopped at 1e-6,
/// up to ~4e-3 rad/s from the optimum here on the flattest QPs (damping 0.01), ~2e-5 rad/s on half the ticks.
/// It builds a solver on only a small share of the ticks.
#[test]
fn the_kept_qp_solver_commands_as_close_to_each_ticks_optimum_as_a_new_solver() {
    let rig = Rig::paper();
    let options = SkillOptions::default();
    let mut run = Run::new(&rig);
    run.check_fresh = true;
    let scene = &rig.scene;
    for r in scene.region_ids() {
        run.act(&Action::Move { to: Location::Region(r) }, &options);
    }
    let meat = scene.find_object("meat").unwrap();
    run.act(&Action::Move { to: Location::Transit }, &options);
    run.held = Some(Held::across_narrow_side(
        meat,
        &LyingBox::upright(scene.object(meat).size, 0.0),
        scene.object(meat).size[2] / 2.0,
    ));
    for name in ["pers_left", "heat", "cool"] {
        run.act(&Action::Carry { object: meat, to: Location::Region(region(&rig, name)) }, &options);
    }
    let builds = run.controller.qp_builds();
    let n = run.errors.len() as f64;
    let largest = |pick: fn(&(f64, f64)) -> f64| run.errors.iter().map(pick).fold(0.0, f64::max);
    let mean = |pick: fn(&(f64, f64)) -> f64| run.errors.iter().map(pick).sum::<f64>() / n;
    let (kept, fresh) = ((largest(|e| e.0), mean(|e| e.0)), (largest(|e| e.1), mean(|e| e.1)));
    println!(
        "{} ticks, {builds} solver builds; distance from the optimum, largest and mean: kept {:.1e}, {:.1e}; new \
         {:.1e}, {:.1e} rad/s",
        run.ticks, kept.0, kept.1, fresh.0, fresh.1
    );
    assert_eq!(run.failures, 0);
    assert!(kept.0 <= 1.5 * fresh.0 + 1e-6 && kept.1 <= 1.5 * fresh.1 + 1e-7, "kept {kept:?}, new {fresh:?}");
    assert!(run.ticks > 1000 && builds * 10 < run.ticks as u64, "{builds} builds over {} ticks", run.ticks);
}

/// Keep-out distance of the tool from a vertical axis, below a height (the obstacle's cylinder).
fn inside_cylinder(tool: [f64; 3], centre: [f64; 2], radius: f64, top: f64) -> bool {
    tool[2] < top && (tool[0] - centre[0]).hypot(tool[1] - centre[1]) < radius
}

#[test]
fn an_obstacle_between_two_regions_is_passed_over_by_the_skills_and_never_entered_by_the_controller() {
    let rig = Rig::paper();
    let scene = &rig.scene;
    let options = SkillOptions::default();
    let (wait, book) = (region(&rig, "wait"), region(&rig, "book"));
    let (salad, pen) = (scene.find_object("salad").unwrap(), scene.find_object("pen").unwrap());
    let (a, b) = (scene.region(wait).centre, scene.region(book).centre);
    let midpoint = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let pen_size = scene.object(pen).size;
    let pen_top = scene.table.top_height + pen_size[2];
    let pen_radius = (pen_size[0].hypot(pen_size[1])) / 2.0;

    // The skills: grasp height at the salad, then carry it over the pen to the book region.
    let mut run = Run::new(&rig);
    run.objects[pen.index()].position = [midpoint[0], midpoint[1], pen_top - pen_size[2] / 2.0];
    run.act(&Action::Move { to: Location::Region(wait) }, &options);
    run.held = Some(Held::across_narrow_side(
        salad,
        &LyingBox::upright(scene.object(salad).size, 0.0),
        scene.object(salad).size[2] / 2.0,
    ));
    let start = run.tool_path.len();
    run.act(&Action::Carry { object: salad, to: Location::Region(book) }, &options);
    let path = &run.tool_path[start..];
    assert!(
        path.iter().all(|&t| !inside_cylinder(t, midpoint, pen_radius, pen_top)),
        "the tool never enters the pen's cylinder"
    );
    let highest = path.iter().map(|t| t[2]).fold(f64::MIN, f64::max);
    assert!(highest > pen_top + 0.1, "it went over: highest {highest}");
    assert!(run.min_fk_clearance >= -0.001, "{}", run.min_fk_clearance);
    assert!(run.max_speed_ratio <= 1.0 + 1e-6, "{}", run.max_speed_ratio);

    // The bare controller, told to slide straight across at grasp height: it goes around or stops, never in.
    let mut run = Run::new(&rig);
    run.objects[pen.index()].position = [midpoint[0], midpoint[1], pen_top - pen_size[2] / 2.0];
    run.act(&Action::Move { to: Location::Region(wait) }, &options);
    let low = run.tool()[2];
    let r = scene.region(book);
    let target = Target {
        height: low,
        region: Some([r.centre[0] - 0.02, r.centre[1] - 0.02, r.centre[0] + 0.02, r.centre[1] + 0.02]),
        closing_direction: None,
        obstacles: vec![ltl_twin::control::Obstacle {
            centre: midpoint,
            radius: pen_radius,
            top: pen_top + 0.05,
            object: None,
        }],
        held_radius: 0.0,
        floor: None,
    };
    let start = run.tool_path.len();
    for _ in 0..2500 {
        run.tick(&target);
    }
    let path = &run.tool_path[start..];
    assert!(path.iter().all(|&t| !inside_cylinder(t, midpoint, pen_radius, pen_top)), "never inside");
    assert!(run.min_fk_clearance >= -0.001, "{}", run.min_fk_clearance);
    assert!(run.max_speed_ratio <= 1.0 + 1e-6, "{}", run.max_speed_ratio);
    let last = run.tick(&target);
    assert!(last.region_excess < 0.001, "it went around the pen into the book region: {last:?}");
}

#[test]
fn a_target_that_makes_no_sense_stops_the_arm_instead_of_sending_nan() {
    let rig = Rig::paper();
    let mut run = Run::new(&rig);
    let target = Target {
        height: f64::NAN,
        region: None,
        closing_direction: None,
        obstacles: vec![],
        held_radius: 0.0,
        floor: None,
    };
    let tick = run.tick(&target);
    assert_eq!(tick.status, QpStatus::Failed);
    assert!(tick.velocities.iter().all(|&v| v == 0.0));
}

/// The QP's cost, `½ xᵀ P x + cᵀ x` over `x = [q̇; s]`, is what the module docs say it is:
/// `Σ wᵢ² (ėᵢ² + 2 η eᵢ ėᵢ) + λ |q̇|² + ρ s²`, with each task error `eᵢ` (tool height, gripper tilt, yaw) and its rate
/// `ėᵢ` under `q̇` taken from forward kinematics alone (central differences), not from the controller's Jacobians.
#[test]
fn the_qp_cost_is_the_weighted_task_error_rate_plus_damping_and_slack() {
    use nalgebra::{DVector, Vector3};
    let rig = Rig::paper();
    let (model, arm, g) = (&rig.model, &rig.arm, &rig.scene.controller);
    let home: Vec<f64> =
        rig.scene.robot.home.iter().zip([0.3, -0.2, 0.25, 0.4, -0.3, 0.5]).map(|(q, d)| q + d).collect();
    let (q0, data) = rig.kinematics(&home);
    let tool_height = data.world_from_link(arm.tool).translation.vector.z;
    let wanted = Vector3::new(1.0, 2.0, 0.0).normalize();
    let target = Target {
        height: tool_height - 0.07,
        region: None,
        closing_direction: Some(wanted),
        obstacles: vec![],
        held_radius: 0.0,
        floor: None,
    };
    let (problem, _) = Controller::new(model, arm, &rig.scene).unwrap().problem(&data, &target);

    // (weight, error) of each task row at configuration `q`.
    let errors = |q: &[f64]| -> Vec<(f64, f64)> {
        let mut data = data.clone();
        robot::forward_kinematics(model, &mut data, q);
        let pose = data.world_from_link(arm.tool);
        let approach = pose.rotation * arm.gripper.approach.into_inner();
        let closing = pose.rotation * arm.gripper.closing.into_inner();
        let tilt = approach + Vector3::z();
        let perpendicular = Vector3::z().cross(&wanted).normalize();
        let mut rows = vec![(1.0, pose.translation.vector.z - target.height)];
        rows.extend((0..3).map(|i| (g.orientation_weight, tilt[i])));
        rows.push((g.yaw_weight, closing.dot(&perpendicular)));
        rows
    };
    let n = arm.joints.len();
    let at_start = errors(&q0);
    for trial in 0..6 {
        let rates: Vec<f64> = (0..n).map(|i| ((trial * n + i) as f64 * 1.7).sin() * 0.4).collect();
        let slack = 0.1 * trial as f64;
        let h = 1e-6;
        let shifted = |sign: f64| {
            let mut q = q0.clone();
            for (c, v) in arm.coordinates(model).zip(&rates) {
                q[c] += sign * h * v;
            }
            errors(&q)
        };
        let (ahead, behind) = (shifted(1.0), shifted(-1.0));
        let mut expected = g.damping * rates.iter().map(|v| v * v).sum::<f64>() + g.slack_weight * slack * slack;
        for (k, &(w, e)) in at_start.iter().enumerate() {
            let rate = (ahead[k].1 - behind[k].1) / (2.0 * h);
            expected += w * w * (rate * rate + 2.0 * g.task_gain * e * rate);
        }
        let x = DVector::from_iterator(n + 1, rates.iter().copied().chain([slack]));
        let cost = 0.5 * x.dot(&(&problem.p * &x)) + problem.c.dot(&x);
        assert!((cost - expected).abs() <= 1e-6 * expected.abs().max(1.0), "trial {trial}: {cost} vs {expected}");
    }
}

/// The QP's one-joint rows bound each arm joint's speed by its URDF speed limit and, for a limited joint, by
/// `joint_limit_gain` times its distance to the limit it moves toward; near a limit the latter binds.
#[test]
fn the_joint_rows_bound_each_speed_by_its_limit_and_its_distance_to_the_position_limits() {
    let rig = Rig::paper();
    let (model, arm, g) = (&rig.model, &rig.arm, &rig.scene.controller);
    let mut home = rig.scene.robot.home.clone();
    let mut near_a_limit = 0;
    for (i, &j) in arm.joints.iter().enumerate() {
        if let Some((lower, upper)) = model.joint(j).limits() {
            // Alternately 0.05 rad inside the upper and 0.08 rad inside the lower limit.
            home[i] = if near_a_limit % 2 == 0 { upper - 0.05 } else { lower + 0.08 };
            near_a_limit += 1;
        }
    }
    assert!(near_a_limit >= 2, "the JACO has limited joints");
    let (q, data) = rig.kinematics(&home);
    let tool_height = data.world_from_link(arm.tool).translation.vector.z;
    let target = Target {
        height: tool_height,
        region: None,
        closing_direction: None,
        obstacles: vec![],
        held_radius: 0.0,
        floor: None,
    };
    let (problem, tick) = Controller::new(model, arm, &rig.scene).unwrap().problem(&data, &target);
    let n = arm.joints.len();
    let mut margin = f64::INFINITY;
    for (i, (&j, c)) in arm.joints.iter().zip(arm.coordinates(model)).enumerate() {
        let joint = model.joint(j);
        // The largest speed each way that the rows on joint `i` alone allow.
        let mut allowed = [f64::INFINITY; 2];
        for (row, &b) in problem.a.row_iter().zip(problem.b.iter()) {
            if (0..=n).all(|k| k == i || row[k] == 0.0) && row[i] != 0.0 {
                let side = usize::from(row[i] < 0.0);
                allowed[side] = allowed[side].min(b / row[i].abs());
            }
        }
        let (up, down) = match joint.limits() {
            Some((lower, upper)) => {
                margin = margin.min(upper - q[c]).min(q[c] - lower);
                (g.joint_limit_gain * (upper - q[c]), g.joint_limit_gain * (q[c] - lower))
            }
            None => (f64::INFINITY, f64::INFINITY),
        };
        let expected = [joint.max_velocity.min(up), joint.max_velocity.min(down)];
        for side in 0..2 {
            assert!((allowed[side] - expected[side]).abs() < 1e-12, "joint {i}: {allowed:?}, expected {expected:?}");
        }
    }
    assert!(margin <= 0.05 + 1e-12 && (tick.joint_limit_margin - margin).abs() < 1e-12, "{}", tick.joint_limit_margin);
}

/// A cylinder standing between the tool and its region holds the tool at its boundary: the cylinder becomes the
/// tightest constraint, and [`Run::tick`] checks the controller's figure for it against the test's own.
#[test]
fn a_cylinder_in_the_way_is_the_tightest_constraint_and_reported_as_the_test_measures_it() {
    let rig = Rig::paper();
    let mut run = Run::new(&rig);
    let [x, y, z] = run.tool();
    let (towards, radius) = (0.2, 0.03);
    let target = Target {
        height: z,
        region: Some([x + 2.0 * towards - 0.02, y - 0.02, x + 2.0 * towards + 0.02, y + 0.02]),
        closing_direction: None,
        obstacles: vec![Obstacle { centre: [x + towards, y], radius, top: z + 1.0, object: None }],
        held_radius: 0.0,
        floor: None,
    };
    let mut tight = 0;
    for _ in 0..400 {
        let tick = run.tick(&target);
        tight += usize::from(matches!(tick.tightest, Some(Clearance::Obstacle { .. })) && tick.min_clearance < 0.005);
    }
    assert!(tight >= 5, "the cylinder was the tightest constraint, within 5 mm, on only {tight} of 400 ticks");
    assert!(run.min_fk_clearance >= -0.001, "{}", run.min_fk_clearance);
}
