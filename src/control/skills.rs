//! Skills: a plan action becomes a short sequence of phases, each a controller [`Target`] recomputed every tick
//! from the *observed* world, so an object that moves is followed (the reactivity of Pereira & Adorno §V).
//!
//! | action | phases |
//! |---|---|
//! | move / carry to a region | rise to transit height → (via the transit point, only when the straight way would pass over the robot's base) → enter the region's planes at transit height (a floor plane 2 cm below keeps the tool up) → descend |
//! | move to an object's spot (off every region) | the same, into a small square around the object |
//! | move / carry to transit | rise to transit height |
//! | grasp | close the gripper, holding still |
//! | place | open the gripper, holding still |
//!
//! A move between two regions thus passes through `loc_inter` as the paper's location graph says: out of the first
//! region's planes up to transit height, then into the second's. The descent ends at the grasp height (the
//! object's observed centre, the tool inside a small square around it, the closing axis along the narrower
//! horizontal side of the cuboid *as it lies*, on whichever face: [`WorldView::boxes`]) or the place height (the
//! held cuboid just above the table, the tool inside the region shrunk by the footprint it has in the hand,
//! [`place_footprint`], the cuboid aligned with the region's axes), never so low that the fingertips would break
//! the table clearance. Near the arm's base, where the hand cannot come down upright, a descent ends where the
//! arm comes to rest against a joint limit close enough to its goal ([`phase_done`]). Every other object is an
//! obstacle cylinder around its footprint as it lies, as tall as it stands then.

use nalgebra::Vector3;

use super::QpStatus;
use super::controller::{Obstacle, Target, Tick};
pub use crate::scene::ObjectPose;
use crate::scene::{LyingBox, ObjectId, Scene};
use crate::task::{Action, Location};

/// The object in the gripper and how it hangs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Held {
    pub object: ObjectId,
    /// Height of the tool point above the cuboid's lowest point with the hand upright (m).
    pub tool_above_bottom: f64,
    /// The cuboid's horizontal extents as it hangs (m): across the fingers (along the closing axis), then along
    /// them. Its footprint when placed.
    pub footprint: [f64; 2],
}

impl Held {
    /// Held across the narrower horizontal side of `lying`, as [`target`]'s grasp closes (tool `tool_above_bottom`
    /// above its lowest face).
    pub fn across_narrow_side(object: ObjectId, lying: &LyingBox, tool_above_bottom: f64) -> Held {
        Held { object, tool_above_bottom, footprint: [lying.narrow_side().0, lying.wide_side()] }
    }
}

/// What the skills see of the world this tick.
#[derive(Clone, Copy, Debug)]
pub struct WorldView<'a> {
    pub scene: &'a Scene,
    /// Observed pose of every object, by id.
    pub objects: &'a [ObjectPose],
    /// Every object as it lies (the face down, its footprint and height then), by id.
    pub boxes: &'a [LyingBox],
    pub held: Option<Held>,
    /// How far below the tool point the hand reaches now ([`super::Controller::hand_depth`]) (m).
    pub hand_depth: f64,
}

/// One step of a skill.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Rise,
    /// Pass over the transit point (`loc_inter`) at transit height.
    Via,
    Enter,
    Descend,
    CloseGripper,
    OpenGripper,
    /// Hold the tool still between actions while the world comes to rest (no action's phase: [`hold_still`]).
    Settle,
}

impl std::fmt::Display for Phase {
    /// The phase as the JSON writes it (`close_gripper`), in every text a user reads.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Phase::Rise => "rise",
            Phase::Via => "via",
            Phase::Enter => "enter",
            Phase::Descend => "descend",
            Phase::CloseGripper => "close_gripper",
            Phase::OpenGripper => "open_gripper",
            Phase::Settle => "settle",
        })
    }
}

/// Tunables of the skills.
#[derive(Clone, Copy, Debug)]
pub struct SkillOptions {
    /// Half width of the square the tool must enter around an object to grasp it (m). Default 0.004.
    pub grasp_window: f64,
    /// Height of the tool above the object's centre when grasping (m). Default 0.
    pub grasp_offset: f64,
    /// Gap between a placed cuboid's bottom and the table when released (m). Default 0.003.
    pub release_gap: f64,
    /// Extra margin inside a region's footprint for a placed cuboid (m). Default 0.005.
    pub place_margin: f64,
    /// Margin added to obstacle cylinder radii and tops (m). Default 0.01.
    pub obstacle_margin: f64,
    /// Height error that ends a rise or an entry (m). Default 0.01.
    pub transit_tolerance: f64,
    /// A move goes via the transit point when its straight way would pass closer than the arm's `min_reach` plus
    /// this to the base's axis (over the base the arm stalls) (m). Default 0.05.
    pub via_margin: f64,
    /// Half width of the square around the transit point a via passes through (m). Default 0.05.
    pub via_window: f64,
    /// While travelling at transit height (entering a region, passing the transit point) a floor plane this far
    /// below keeps the tool up (m). Default 0.02.
    pub transit_floor: f64,
    /// A descent or an entry also ends where the arm comes to rest with a joint this near its limit (rad), as
    /// near its goal as it gets ([`phase_done`]; a via does not). Default 0.01.
    pub stall_limit_margin: f64,
    /// ... with the tool within this of the descent's height (m; an entry: from its floor plane to this above
    /// transit height). Default 0.006.
    pub stall_height: f64,
    /// ... at most this far outside the area's planes (m). Default 0.003.
    pub stall_excess: f64,
    /// ... and the hand tilted at most this (rad). Default 0.17 (about 10°).
    pub stall_tilt: f64,
}

impl Default for SkillOptions {
    fn default() -> Self {
        SkillOptions {
            grasp_window: 0.004,
            grasp_offset: 0.0,
            release_gap: 0.003,
            place_margin: 0.005,
            obstacle_margin: 0.01,
            transit_tolerance: 0.01,
            via_margin: 0.05,
            via_window: 0.05,
            transit_floor: 0.02,
            stall_limit_margin: 0.01,
            stall_height: 0.006,
            stall_excess: 0.003,
            stall_tilt: 0.17,
        }
    }
}

/// Every object resting at the centre of its start region, axis aligned (the scene as it starts).
pub fn start_poses(scene: &Scene) -> Vec<ObjectPose> {
    scene
        .object_ids()
        .map(|o| {
            let r = scene.region(scene.object(o).start);
            ObjectPose { position: [r.centre[0], r.centre[1], scene.resting_height(o)], yaw: 0.0 }
        })
        .collect()
}

/// Every object upright (on its bottom face) at the yaw of its pose in `poses`: the boxes of a world where nothing
/// has fallen over (the scene as it starts, or a test's).
pub fn upright_boxes(scene: &Scene, poses: &[ObjectPose]) -> Vec<LyingBox> {
    scene.objects().iter().zip(poses).map(|(o, pose)| LyingBox::upright(o.size, pose.yaw)).collect()
}

/// The phases of an action.
pub fn phases(action: &Action) -> &'static [Phase] {
    match action {
        Action::Move { to: Location::Region(_) | Location::Spot(_) }
        | Action::Carry { to: Location::Region(_) | Location::Spot(_), .. } => {
            &[Phase::Rise, Phase::Via, Phase::Enter, Phase::Descend]
        }
        Action::Move { to: Location::Transit } | Action::Carry { to: Location::Transit, .. } => &[Phase::Rise],
        Action::Grasp { .. } => &[Phase::CloseGripper],
        Action::Place { .. } => &[Phase::OpenGripper],
    }
}

/// The world height of the transit point.
pub fn transit_height(scene: &Scene) -> f64 {
    scene.table.top_height + scene.planner.transit[2]
}

/// The horizontal unit vector along an object's narrower side as it lies.
fn short_axis(lying: &LyingBox) -> Vector3<f64> {
    let (_, [x, y]) = lying.narrow_side();
    Vector3::new(x, y, 0.0)
}

/// Every object but `except` (and the held one) as a keep-out cylinder; while holding, the tops rise by the held
/// cuboid's hanging depth so that it clears them too (its width is [`held_radius`]).
fn obstacles(view: &WorldView, except: Option<ObjectId>, options: &SkillOptions) -> Vec<Obstacle> {
    let extra_top = view.held.map_or(0.0, |h| h.tool_above_bottom);
    view.scene
        .object_ids()
        .filter(|&o| Some(o) != except && Some(o) != view.held.map(|h| h.object))
        .map(|o| {
            let lying = view.boxes[o.index()];
            let p = view.objects[o.index()].position;
            Obstacle {
                centre: [p[0], p[1]],
                radius: lying.half_diagonal() + options.obstacle_margin,
                top: p[2] + lying.height / 2.0 + extra_top + options.obstacle_margin,
                object: Some(o),
            }
        })
        .collect()
}

/// Half diagonal of the held cuboid, 0 with an empty gripper.
fn held_radius(view: &WorldView) -> f64 {
    view.held.map_or(0.0, |h| h.footprint[0].hypot(h.footprint[1]) / 2.0)
}

/// How a held cuboid whose footprint is `[across, along]` the fingers is set down in a region of `region` size: the
/// closing direction (world) and its footprint along the world's x and y. Axis aligned, its narrower side along y
/// (along x when the two are equal), as the cuboids start; turned a quarter when only that fits the region.
pub fn place_footprint(held: [f64; 2], region: [f64; 2]) -> (Vector3<f64>, [f64; 2]) {
    let [across, along] = held;
    let across_y = (Vector3::y(), [along, across]);
    let across_x = (Vector3::x(), [across, along]);
    let (preferred, other) = if across < along { (across_y, across_x) } else { (across_x, across_y) };
    let fits = |f: [f64; 2]| f[0] <= region[0] && f[1] <= region[1];
    if !fits(preferred.1) && fits(other.1) { other } else { preferred }
}

/// Where a move or carry to `to` (a region or a spot) ends: the area planes, the final height, the closing
/// direction and the object to grasp.
fn destination(
    view: &WorldView,
    to: Location,
    options: &SkillOptions,
) -> ([f64; 4], f64, Option<Vector3<f64>>, Option<ObjectId>) {
    let scene = view.scene;
    let top = scene.table.top_height;
    // The lowest the tool may go: fingertips at the table clearance, plus 4 mm for their swing while closing.
    let lowest = top + scene.controller.table_clearance + view.hand_depth + 0.004;
    let grasp = |o: ObjectId| {
        let pose = view.objects[o.index()];
        let p = pose.position;
        let w = options.grasp_window;
        let area = [p[0] - w, p[1] - w, p[0] + w, p[1] + w];
        let closing = short_axis(&view.boxes[o.index()]);
        (area, (p[2] + options.grasp_offset).max(lowest), Some(closing), Some(o))
    };
    let region = match to {
        Location::Region(r) => r,
        // A spot is entered only to grasp the object lying there (the abstraction's rule).
        Location::Spot(o) => return grasp(o),
        Location::Transit => unreachable!("moves to transit have no destination phases"),
    };
    let r = scene.region(region);
    match view.held {
        Some(held) => {
            let (closing, footprint) = place_footprint(held.footprint, r.size);
            let half = [footprint[0] / 2.0 + options.place_margin, footprint[1] / 2.0 + options.place_margin];
            let hx = (r.size[0] / 2.0 - half[0]).max(0.0);
            let hy = (r.size[1] / 2.0 - half[1]).max(0.0);
            let area = [r.centre[0] - hx, r.centre[1] - hy, r.centre[0] + hx, r.centre[1] + hy];
            (area, (top + held.tool_above_bottom + options.release_gap).max(lowest), Some(closing), None)
        }
        None => {
            // The object to grasp, wherever it is now within the region; an empty region is only hovered over.
            let here = scene.object_ids().find(|&o| {
                let p = view.objects[o.index()].position;
                r.contains_xy([p[0], p[1]])
            });
            match here {
                Some(o) => grasp(o),
                None => {
                    let (hx, hy) = (r.size[0] / 4.0, r.size[1] / 4.0);
                    let area = [r.centre[0] - hx, r.centre[1] - hy, r.centre[0] + hx, r.centre[1] + hy];
                    (area, (top + 0.08).max(lowest), None, None)
                }
            }
        }
    }
}

/// The controller target of `phase` of `action` in the observed world; `tool` is the tool's current position.
pub fn target(phase: Phase, action: &Action, view: &WorldView, tool: [f64; 3], options: &SkillOptions) -> Target {
    let going_to = match action {
        Action::Move { to } | Action::Carry { to, .. } if *to != Location::Transit => Some(*to),
        _ => None,
    };
    match (phase, going_to) {
        (Phase::Enter | Phase::Descend, Some(to)) => {
            let (area, height, closing, grasped) = destination(view, to, options);
            let transit = transit_height(view.scene);
            let (height, floor) =
                if phase == Phase::Enter { (transit, Some(transit - options.transit_floor)) } else { (height, None) };
            Target {
                height,
                floor,
                region: Some(area),
                closing_direction: closing,
                obstacles: obstacles(view, grasped, options),
                held_radius: held_radius(view),
            }
        }
        (Phase::Via, _) => {
            let t = view.scene.planner.transit;
            let w = options.via_window;
            let height = transit_height(view.scene);
            Target {
                height,
                floor: Some(height - options.transit_floor),
                region: Some([t[0] - w, t[1] - w, t[0] + w, t[1] + w]),
                closing_direction: None,
                obstacles: obstacles(view, None, options),
                held_radius: held_radius(view),
            }
        }
        (Phase::Rise, _) | (Phase::Enter | Phase::Descend, None) => Target {
            height: transit_height(view.scene),
            region: None,
            closing_direction: None,
            obstacles: obstacles_beside(view, tool, options),
            held_radius: held_radius(view),
            floor: None,
        },
        (Phase::CloseGripper | Phase::OpenGripper | Phase::Settle, _) => hold_still(view, tool, options),
    }
}

/// Every obstacle but those the tool is over: rising leaves them straight up, holding still goes nowhere near
/// them (the object being grasped or placed, one that just fell from the gripper).
fn obstacles_beside(view: &WorldView, tool: [f64; 3], options: &SkillOptions) -> Vec<Obstacle> {
    let mut all = obstacles(view, None, options);
    all.retain(|o| (o.centre[0] - tool[0]).hypot(o.centre[1] - tool[1]) > o.radius);
    all
}

/// Keep the tool where it is (`tool`), e.g. while the gripper acts or the world settles.
pub fn hold_still(view: &WorldView, tool: [f64; 3], options: &SkillOptions) -> Target {
    let w = options.grasp_window;
    Target {
        height: tool[2],
        region: Some([tool[0] - w, tool[1] - w, tool[0] + w, tool[1] + w]),
        closing_direction: None,
        obstacles: obstacles_beside(view, tool, options),
        held_radius: held_radius(view),
        floor: None,
    }
}

/// Is `phase` of `action` needed from where the tool is now? Every phase is, but a via only when the straight
/// horizontal way from the tool to the destination passes closer than `min_reach + via_margin` to the base.
pub fn phase_needed(phase: Phase, action: &Action, view: &WorldView, tool: [f64; 3], options: &SkillOptions) -> bool {
    let to = match (phase, action) {
        (Phase::Via, Action::Move { to } | Action::Carry { to, .. }) => *to,
        (Phase::Via, _) => return false,
        _ => return true,
    };
    let scene = view.scene;
    let goal = match to {
        Location::Region(r) => scene.region(r).centre,
        Location::Spot(o) => {
            let p = view.objects[o.index()].position;
            [p[0], p[1]]
        }
        Location::Transit => return false,
    };
    let base = scene.robot.base;
    let (a, d) = ([tool[0] - base[0], tool[1] - base[1]], [goal[0] - tool[0], goal[1] - tool[1]]);
    let length2 = d[0] * d[0] + d[1] * d[1];
    let t = if length2 > 0.0 { (-(a[0] * d[0] + a[1] * d[1]) / length2).clamp(0.0, 1.0) } else { 0.0 };
    let closest = (a[0] + t * d[0]).hypot(a[1] + t * d[1]);
    closest < scene.robot.min_reach + options.via_margin
}

/// Has the arm finished `phase`? Motion phases end within tolerance (and at rest for the descent), or, for an entry
/// or a descent, at rest against a joint limit within the looser stall tolerances ([`stalled`]); gripper phases
/// end when the gripper says so (`gripper_done`).
pub fn phase_done(phase: Phase, tick: &Tick, scene: &Scene, options: &SkillOptions, gripper_done: bool) -> bool {
    let g = &scene.controller;
    let at_rest = at_rest(tick, scene);
    let upright = tick.tilt < g.orientation_tolerance;
    match phase {
        Phase::Rise => tick.height_error.abs() < options.transit_tolerance && upright,
        Phase::Via | Phase::Enter => {
            let reached = tick.region_excess <= 0.0 && tick.height_error.abs() < options.transit_tolerance && upright;
            // An entry held at a joint limit between the floor plane and just above transit height: as near as the
            // arm gets. A via only passes the transit point and never stalls.
            let band = -(options.transit_floor + options.stall_height)..options.stall_height;
            reached || (phase == Phase::Enter && stalled(tick, options) && band.contains(&tick.height_error) && at_rest)
        }
        Phase::Descend => {
            let reached = tick.height_error.abs() < g.position_tolerance && tick.region_excess <= 0.0 && upright;
            let near = tick.height_error.abs() < options.stall_height;
            (reached || (stalled(tick, options) && near)) && tick.yaw_error < g.orientation_tolerance && at_rest
        }
        Phase::CloseGripper | Phase::OpenGripper => gripper_done,
        Phase::Settle => at_rest,
    }
}

/// Are the commanded joint velocities all below the scene's `rest_speed`?
pub fn at_rest(tick: &Tick, scene: &Scene) -> bool {
    tick.velocities.iter().all(|v| v.abs() < scene.controller.rest_speed)
}

/// Is the arm held against a joint limit within the stall tolerances of a motion phase's area and tilt, with a QP
/// that solved (a failed one commands zero velocities, which would read as rest)? The caller checks the height.
/// Near its base an arm may fold a joint to its limit before it gets the hand down upright (the JACO's elbow,
/// joint 3, at 0.15 m): it comes to rest with the hand tilted 8° and the tool a few millimetres from the grasp
/// point, where the grasp holds (contact decides it, [`crate::sim::SimWorld::try_grasp`]).
fn stalled(tick: &Tick, options: &SkillOptions) -> bool {
    tick.status == QpStatus::Solved
        && tick.joint_limit_margin < options.stall_limit_margin
        && tick.region_excess < options.stall_excess
        && tick.tilt < options.stall_tilt
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::JointId;

    fn paper_scene() -> Scene {
        let text = include_str!("../../scenes/assistive_table.toml");
        Scene::parse(text, std::path::Path::new("scenes/assistive_table.toml")).expect("the paper's scene loads")
    }

    /// The arm at rest as it stopped over the book near the JACO's base (`run specs/task2.toml --drop 3`): 4.1 mm
    /// below the grasp height, 1.7 mm outside the grasp square, the hand tilted 7.75°, joint 3 at its limit.
    fn stopped_near_the_base() -> Tick {
        Tick {
            velocities: vec![0.0; 6],
            status: QpStatus::Solved,
            height_error: -0.0041,
            tilt: 7.75f64.to_radians(),
            yaw_error: 0.0,
            region_excess: 0.0017,
            min_clearance: 0.01,
            tightest: None,
            joint_limit_margin: 0.0,
            nearest_limit: Some(JointId(2)),
            rows: 20,
            iterations: 8,
            solver_time_s: 0.0,
        }
    }

    #[test]
    fn a_descent_ends_where_the_arm_stops_against_a_joint_limit_within_the_stall_tolerances_and_not_elsewhere() {
        let scene = paper_scene();
        let options = SkillOptions::default();
        let done = |tick: &Tick| phase_done(Phase::Descend, tick, &scene, &options, false);
        let stopped = stopped_near_the_base();
        assert!(done(&stopped));
        // Stopped as far off, but with no joint at its limit: the arm may still get there (or time out).
        assert!(!done(&Tick { joint_limit_margin: 0.3, ..stopped.clone() }));
        // At the limit but farther off than the tolerances, or still moving, or turned off the closing direction.
        assert!(!done(&Tick { tilt: 12f64.to_radians(), ..stopped.clone() }));
        assert!(!done(&Tick { height_error: -0.007, ..stopped.clone() }));
        assert!(!done(&Tick { region_excess: 0.004, ..stopped.clone() }));
        assert!(!done(&Tick { velocities: vec![0.0, 0.05, 0.0, 0.0, 0.0, 0.0], ..stopped.clone() }));
        assert!(!done(&Tick { yaw_error: 0.1, ..stopped.clone() }));
        // Zero velocities from a QP that failed are no rest.
        assert!(!done(&Tick { status: QpStatus::Infeasible, ..stopped.clone() }));
        // An entry held at a joint limit inside the region, on the floor plane 2 cm below transit height.
        let entry = Tick { height_error: -0.02, tilt: 3f64.to_radians(), region_excess: 0.0001, ..stopped.clone() };
        assert!(phase_done(Phase::Enter, &entry, &scene, &options, false));
        assert!(!phase_done(Phase::Enter, &Tick { joint_limit_margin: 0.3, ..entry.clone() }, &scene, &options, false));
        // Not above the band (2 cm over transit height), and a via never stalls: it only passes the transit point.
        assert!(!phase_done(Phase::Enter, &Tick { height_error: 0.02, ..entry.clone() }, &scene, &options, false));
        assert!(!phase_done(Phase::Via, &entry, &scene, &options, false));
    }
}
