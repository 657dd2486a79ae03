//! The controller without physics: joint velocities integrated as `q += q̇ T`, on the paper's scene.

use std::path::PathBuf;

use ltl_twin::control::skills::{self, Held, ObjectPose, Phase, SkillOptions, WorldView};
use ltl_twin::control::{Controller, QpStatus, Target, Tick};
use ltl_twin::robot::{self, Arm, KinematicsData, RobotModel};
use ltl_twin::scene::{ObjectId, RegionId, Scene};
use ltl_twin::task::{Action, Location};

pub struct Rig {
    pub scene: Scene,
    pub model: RobotModel,
    pub arm: Arm,
}

impl Rig {
    pub fn paper() -> Rig {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let scene = Scene::load(&root.join("scenes/assistive_table.toml")).unwrap();
        let (model, arm) = ltl_twin::episode::load_robot(&scene).unwrap();
        Rig { scene, model, arm }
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
}

impl<'a> Run<'a> {
    pub fn new(rig: &'a Rig) -> Run<'a> {
        let mut data = KinematicsData::new(&rig.model);
        data.world_from_root = robot::mount_pose(rig.scene.robot.base, rig.scene.robot.yaw);
        let q = rig.arm.configuration(&rig.model, &rig.scene.robot.home);
        robot::forward_kinematics(&rig.model, &mut data, &q);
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
        }
    }

    pub fn tool(&self) -> [f64; 3] {
        let t = self.data.world_from_link(self.rig.arm.tool).translation.vector;
        [t.x, t.y, t.z]
    }

    /// One control period: command, integrate, recompute kinematics.
    pub fn tick(&mut self, target: &Target) -> Tick {
        let tick = self.controller.step(&self.data, target);
        assert!(tick.velocities.iter().all(|v| v.is_finite()), "no NaN leaves the controller");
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
        for &j in &self.rig.arm.joints {
            let joint = self.rig.model.joint(j);
            if let (Some((lower, upper)), Some(c)) = (joint.limits(), joint.coordinate) {
                self.min_limit_margin = self.min_limit_margin.min(self.q[c] - lower).min(upper - self.q[c]);
            }
        }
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
                let view = WorldView {
                    scene: &self.rig.scene,
                    objects: &self.objects,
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
                "{action:?} {phase:?} did not finish in 20 s: {last:?}"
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
    let rig = Rig::paper();
    let options = SkillOptions::default();
    let mut run = Run::new(&rig);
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
    run.held = Some(Held { object: meat, tool_above_bottom: scene.object(meat).size[2] / 2.0 });
    for r in scene.region_ids() {
        let occupant = scene.object_ids().find(|&o| o != meat && scene.object(o).start == r);
        if let Some(o) = occupant {
            // An occupied region is hovered over: the held meat's bottom 2 cm above the occupant's cylinder top.
            let carry = Action::Carry { object: meat, to: Location::Region(r) };
            run.act(&Action::Carry { object: meat, to: Location::Transit }, &options);
            let view = WorldView { scene, objects: &run.objects.clone(), held: run.held, hand_depth: 0.0 };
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
    let _ = (ObjectId(0), region(&rig, "prep"));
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
    run.held = Some(Held { object: salad, tool_above_bottom: scene.object(salad).size[2] / 2.0 });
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
        obstacles: vec![ltl_twin::control::Obstacle { centre: midpoint, radius: pen_radius, top: pen_top + 0.05 }],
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
