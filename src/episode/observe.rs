//! From an observation of the physics to the abstract state the planner understands.
//!
//! Each object is classified from its observed pose:
//!
//! * attached to the hand: at `Transit` (in the gripper);
//! * **resting** (slower than [`RestOptions::speed`], upright within [`RestOptions::tilt`], its centre at its
//!   resting height on the table top within [`RestOptions::height_tolerance`]) with its centre inside a region's
//!   footprint: at that region. When two resting objects share a region, the one nearer its centre is there and
//!   the other lies at its own spot;
//! * anywhere else: at its own spot ([`crate::task::Spot`]), graspable when it rests on the table within the arm's
//!   reach, not graspable when it lies tilted, on another object, off the table or still moves.
//!
//! The end effector is where the caller says (the location the last action reached, or `Transit` after an
//! interrupted one). At a spot whose object it has just grasped, the spot stays (at the object's position) so the
//! hand can leave it; a spot its object has left otherwise is `Transit`.

use crate::scene::{ObjectId, Scene};
use crate::sim::Observation;
use crate::task::{AbstractNode, Abstraction, ActionKind, Location, Spot};

/// When an observed object counts as resting. Defaults are stated per field.
#[derive(Clone, Copy, Debug)]
pub struct RestOptions {
    /// Largest linear speed of a resting object (m/s). Default 0.05.
    pub speed: f64,
    /// Largest distance of a resting object's centre from its upright resting height (m). Default 0.01.
    pub height_tolerance: f64,
    /// Largest angle between a resting object's z axis and the vertical (rad). Default 0.17 (about 10°).
    pub tilt: f64,
}

impl Default for RestOptions {
    fn default() -> Self {
        RestOptions { speed: 0.05, height_tolerance: 0.01, tilt: 0.17 }
    }
}

/// The abstract state of an observed world: the abstraction (with a spot for every object off the regions) and
/// the node in it.
#[derive(Clone, Debug)]
pub struct ObservedState<'a> {
    pub abstraction: Abstraction<'a>,
    pub node: AbstractNode,
    /// Why each object at a spot that cannot be grasped cannot be ("book lies on its side, tilted 89°").
    pub unreachable: Vec<String>,
}

/// Why object `o` does not rest upright on the table top (module docs), if it does not.
fn not_resting(scene: &Scene, obs: &Observation, o: ObjectId, rest: &RestOptions) -> Option<String> {
    let name = &scene.object(o).name;
    let p = obs.objects[o.index()].position;
    let tilt = obs.object_tilts[o.index()];
    if !scene.on_table([p[0], p[1]]) || p[2] < scene.table.top_height {
        Some(format!("{name} fell off the table"))
    } else if tilt >= rest.tilt {
        Some(format!("{name} lies on its side (tilted {:.0}°)", tilt.to_degrees()))
    } else if obs.object_speeds[o.index()] >= rest.speed {
        Some(format!("{name} is still moving"))
    } else if (p[2] - scene.resting_height(o)).abs() >= rest.height_tolerance {
        Some(format!(
            "{name} does not lie on the table top ({:.0} mm above it)",
            (p[2] - scene.resting_height(o)) * 1e3
        ))
    } else {
        None
    }
}

/// Does object `o` rest upright on the table top, out of the gripper (module docs)?
fn rests_upright(scene: &Scene, obs: &Observation, o: ObjectId, rest: &RestOptions) -> bool {
    obs.attached != Some(o) && not_resting(scene, obs, o, rest).is_none()
}

/// Why the hand cannot grasp object `o` where it lies, if it cannot: it does not rest upright, or lies out of reach.
fn why_not_graspable(scene: &Scene, obs: &Observation, o: ObjectId, rest: &RestOptions) -> Option<String> {
    let p = obs.objects[o.index()].position;
    not_resting(scene, obs, o, rest).or_else(|| {
        (!scene.within_reach([p[0], p[1]])).then(|| format!("{} lies out of the arm's reach", scene.object(o).name))
    })
}

/// Classifies `obs` (module docs); `end_effector` is where the hand is in the abstraction's terms.
pub fn observed_state<'a>(
    scene: &'a Scene,
    obs: &Observation,
    end_effector: Location,
    rest: &RestOptions,
) -> ObservedState<'a> {
    let count = scene.objects().len();
    let mut locations = vec![Location::Transit; count];
    let mut spots: Vec<Option<Spot>> = vec![None; count];
    // Resting objects inside a region, nearest its centre first.
    let mut in_regions = Vec::new();
    let mut unreachable = Vec::new();
    for o in scene.object_ids() {
        if obs.attached == Some(o) {
            continue;
        }
        let p = obs.objects[o.index()].position;
        let xy = [p[0], p[1]];
        match scene.region_at(xy).filter(|_| rests_upright(scene, obs, o, rest)) {
            Some(r) => {
                let c = scene.region(r).centre;
                in_regions.push(((xy[0] - c[0]).hypot(xy[1] - c[1]), o, r));
            }
            None => {
                let why = why_not_graspable(scene, obs, o, rest);
                locations[o.index()] = Location::Spot(o);
                spots[o.index()] = Some(Spot { centre: xy, graspable: why.is_none() });
                unreachable.extend(why);
            }
        }
    }
    in_regions.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (_, o, r) in in_regions {
        if locations.contains(&Location::Region(r)) {
            let p = obs.objects[o.index()].position;
            let why = why_not_graspable(scene, obs, o, rest);
            locations[o.index()] = Location::Spot(o);
            spots[o.index()] = Some(Spot { centre: [p[0], p[1]], graspable: why.is_none() });
            unreachable.extend(why);
        } else {
            locations[o.index()] = Location::Region(r);
        }
    }
    let end_effector = match end_effector {
        // The hand that just took `o` from its spot is still there.
        Location::Spot(o) if obs.attached == Some(o) => {
            let p = obs.objects[o.index()].position;
            spots[o.index()] = Some(Spot { centre: [p[0], p[1]], graspable: true });
            end_effector
        }
        Location::Spot(o) if locations[o.index()] != Location::Spot(o) => Location::Transit,
        other => other,
    };
    let abstraction = Abstraction::with_spots(scene, &spots);
    let held = obs.attached;
    let action = if held.is_some() { ActionKind::Hold } else { ActionKind::Move };
    let node = abstraction.node(action, end_effector, held, &locations);
    ObservedState { abstraction, node, unreachable }
}

/// How `observed` differs from `expected`, one sentence per difference ("salad: planned at wait, observed at cool").
pub fn differences(scene: &Scene, expected: &AbstractNode, observed: &AbstractNode) -> Vec<String> {
    let at = |l: Location| match l {
        Location::Transit => "in the gripper".to_string(),
        other => format!("at {}", other.describe(scene)),
    };
    let mut out: Vec<String> = scene
        .object_ids()
        .filter(|&o| expected.object_location(o) != observed.object_location(o))
        .map(|o| {
            let name = &scene.object(o).name;
            format!("{name}: planned {}, observed {}", at(expected.object_location(o)), at(observed.object_location(o)))
        })
        .collect();
    if expected.end_effector != observed.end_effector {
        out.push(format!(
            "hand: planned at {}, observed at {}",
            expected.end_effector.describe(scene),
            observed.end_effector.describe(scene)
        ));
    }
    if expected.action != observed.action && out.is_empty() {
        out.push(format!("action: planned {:?}, observed {:?}", expected.action, observed.action));
    }
    out
}
