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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::testkit::{BOOK, MEAT, PEN, SALAD, at_rest, paper_scene, region};
    use crate::scene::RegionId;
    use crate::sim::Observation;

    fn observe<'a>(scene: &'a Scene, obs: &Observation, hand: Location) -> ObservedState<'a> {
        observed_state(scene, obs, hand, &RestOptions::default())
    }

    fn place(obs: &mut Observation, o: ObjectId, xy: [f64; 2]) {
        obs.objects[o.index()].position[0] = xy[0];
        obs.objects[o.index()].position[1] = xy[1];
    }

    /// `o`'s location and, at its spot, whether it is graspable there.
    fn location(state: &ObservedState, o: ObjectId) -> (Location, Option<bool>) {
        let l = state.node.object_location(o);
        (l, matches!(l, Location::Spot(_)).then(|| state.abstraction.spot(o).expect("a spot").graspable))
    }

    fn in_region(scene: &Scene, name: &str) -> (Location, Option<bool>) {
        (Location::Region(region(scene, name)), None)
    }

    #[test]
    fn a_world_at_rest_where_it_started_is_the_abstraction_start() {
        let scene = paper_scene();
        let state = observe(&scene, &at_rest(&scene), Location::Transit);
        assert_eq!(state.node, Abstraction::new(&scene).start());
        assert!(state.unreachable.is_empty());
    }

    #[test]
    fn an_object_that_does_not_rest_upright_on_the_table_top_lies_at_a_spot_it_cannot_be_grasped_from() {
        let scene = paper_scene();
        let top = scene.table.top_height;
        type Change = fn(&mut Observation, f64);
        let cases: [(&str, Change); 7] = [
            ("meat fell off the table", |o, _| o.objects[0].position[0] = 0.81),
            ("meat fell off the table", |o, top| o.objects[0].position[2] = top - 1e-9),
            ("meat does not lie on the table top (-20 mm above it)", |o, top| o.objects[0].position[2] = top),
            ("meat lies on its side (tilted 10°)", |o, _| o.object_tilts[0] = 0.17),
            ("meat is still moving", |o, _| o.object_speeds[0] = 0.05),
            ("meat does not lie on the table top (10 mm above it)", |o, _| o.objects[0].position[2] += 0.01),
            ("meat does not lie on the table top (-15 mm above it)", |o, _| o.objects[0].position[2] -= 0.015),
        ];
        for (why, change) in cases {
            let mut obs = at_rest(&scene);
            change(&mut obs, top);
            let state = observe(&scene, &obs, Location::Transit);
            assert_eq!(location(&state, MEAT), (Location::Spot(MEAT), Some(false)), "{why}");
            assert_eq!(state.unreachable, [why]);
            assert_eq!(location(&state, SALAD), in_region(&scene, "wait"));
        }
        // Just inside every limit, it rests in its region.
        let mut obs = at_rest(&scene);
        obs.object_tilts[0] = 0.1699;
        obs.object_speeds[0] = 0.0499;
        obs.objects[0].position[2] += 0.0099;
        assert_eq!(location(&observe(&scene, &obs, Location::Transit), MEAT), in_region(&scene, "prep"));
    }

    #[test]
    fn an_object_resting_outside_every_region_is_graspable_at_its_spot_when_within_reach() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        place(&mut obs, MEAT, [0.2, 0.2]);
        place(&mut obs, PEN, [0.78, 0.3]); // on the table, 0.83 m from the base: beyond its 0.72 m reach
        let state = observe(&scene, &obs, Location::Transit);
        assert_eq!(location(&state, MEAT), (Location::Spot(MEAT), Some(true)));
        assert_eq!(state.abstraction.spot(MEAT).unwrap().centre, [0.2, 0.2]);
        assert_eq!(location(&state, PEN), (Location::Spot(PEN), Some(false)));
        assert_eq!(state.unreachable, ["pen lies out of the arm's reach"]);
        // Tilted inside its region, the salad is not there.
        obs.object_tilts[SALAD.index()] = 1.5;
        let state = observe(&scene, &obs, Location::Transit);
        assert_eq!(location(&state, SALAD), (Location::Spot(SALAD), Some(false)));
        assert_eq!(state.unreachable, ["salad lies on its side (tilted 86°)", "pen lies out of the arm's reach"]);
    }

    #[test]
    fn of_two_objects_resting_in_one_region_the_one_nearer_its_centre_is_there() {
        let scene = paper_scene();
        let prep = scene.region(region(&scene, "prep")).centre;
        for offset in [[-0.03, 0.0], [0.0, 0.03], [0.03, 0.0], [0.0, -0.03]] {
            let mut obs = at_rest(&scene);
            place(&mut obs, SALAD, [prep[0] + offset[0], prep[1] + offset[1]]);
            obs.objects[SALAD.index()].position[2] = scene.resting_height(SALAD);
            let state = observe(&scene, &obs, Location::Transit);
            assert_eq!(location(&state, MEAT), in_region(&scene, "prep"), "salad at {offset:?} from the centre");
            assert_eq!(location(&state, SALAD), (Location::Spot(SALAD), Some(true)));
            // Swapped: the salad at the centre, the meat off it.
            let (m, s) = (obs.objects[MEAT.index()].position, obs.objects[SALAD.index()].position);
            place(&mut obs, MEAT, [s[0], s[1]]);
            place(&mut obs, SALAD, [m[0], m[1]]);
            let state = observe(&scene, &obs, Location::Transit);
            assert_eq!(location(&state, SALAD), in_region(&scene, "prep"), "meat at {offset:?} from the centre");
            assert_eq!(location(&state, MEAT), (Location::Spot(MEAT), Some(true)));
        }
    }

    #[test]
    fn the_held_object_is_in_the_gripper_and_the_hand_stays_at_the_spot_it_took_it_from() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        obs.attached = Some(BOOK);
        place(&mut obs, BOOK, [0.2, -0.1]);
        obs.objects[BOOK.index()].position[2] += 0.05;
        let state = observe(&scene, &obs, Location::Spot(BOOK));
        assert_eq!(
            (state.node.action, state.node.held, state.node.end_effector),
            (ActionKind::Hold, Some(BOOK), Location::Spot(BOOK))
        );
        assert_eq!(state.node.object_location(BOOK), Location::Transit);
        assert_eq!(state.abstraction.spot(BOOK).unwrap().centre, [0.2, -0.1]);
        // Held, from a region: the hand is where the caller says.
        let state = observe(&scene, &obs, Location::Region(RegionId(0)));
        assert_eq!(state.node.end_effector, Location::Region(RegionId(0)));
    }

    #[test]
    fn a_hand_at_a_spot_is_still_there_while_its_object_lies_there_and_at_transit_once_it_left() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        place(&mut obs, MEAT, [0.2, 0.2]);
        let state = observe(&scene, &obs, Location::Spot(MEAT));
        assert_eq!((state.node.action, state.node.end_effector), (ActionKind::Move, Location::Spot(MEAT)));
        // A person put it back in its region.
        let state = observe(&scene, &at_rest(&scene), Location::Spot(MEAT));
        assert_eq!(state.node.end_effector, Location::Transit);
        assert_eq!(state.node, Abstraction::new(&scene).start());
    }

    #[test]
    fn differences_name_each_object_the_hand_and_otherwise_the_action() {
        let scene = paper_scene();
        let a = Abstraction::new(&scene);
        let start = a.start();
        assert!(differences(&scene, &start, &start).is_empty());
        let mut locations = start.object_locations().to_vec();
        locations[SALAD.index()] = Location::Region(region(&scene, "cool"));
        let cool = a.node(ActionKind::Move, Location::Transit, None, &locations);
        assert_eq!(differences(&scene, &start, &cool), ["salad: planned at wait, observed at cool"]);
        locations[MEAT.index()] = Location::Transit;
        let held = a.node(ActionKind::Hold, Location::Region(region(&scene, "prep")), Some(MEAT), &locations);
        assert_eq!(
            differences(&scene, &held, &cool),
            ["meat: planned in the gripper, observed at prep", "hand: planned at prep, observed at transit"]
        );
        let grasp = a.node(ActionKind::Grasp, Location::Transit, None, start.object_locations());
        assert_eq!(differences(&scene, &grasp, &start), ["action: planned Grasp, observed Move"]);
        let grasp_elsewhere = a.node(ActionKind::Grasp, Location::Transit, None, &{
            let mut l = start.object_locations().to_vec();
            l[PEN.index()] = Location::Spot(PEN);
            l
        });
        assert_eq!(differences(&scene, &grasp_elsewhere, &start), ["pen: planned at pen's spot, observed at pen"]);
    }
}
