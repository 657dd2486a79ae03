//! From an observation of the physics to the abstract state the planner understands.
//!
//! Each object is classified from its observed pose and the box it lies as ([`LyingBox`]: the face nearest to
//! facing down, its footprint and height on that face):
//!
//! * attached to the hand: at `Transit` (in the gripper);
//! * **resting** (slower than [`RestOptions::speed`], flat on *any* face within [`RestOptions::tilt`], its centre
//!   at the resting height of that face on the table top within [`RestOptions::height_tolerance`]) with its centre
//!   inside a region's footprint: at that region, whichever face is down (labels are about location only). When
//!   two resting objects share a region, the one nearer its centre is there and the other lies at its own spot;
//! * anywhere else: at its own spot ([`crate::task::Spot`]), graspable when it rests on the table within the arm's
//!   reach, not graspable when it leans (on another cuboid, a wall, the hand), lies on another cuboid, off the
//!   table or still moves.
//!
//! A resting cuboid is graspable only if the narrower side of its footprint fits between the open fingers
//! (`opening`): one that does not is not graspable where it lies, in a region too, and the reason says so.
//!
//! The end effector is where the caller says (the location the last action reached, or `Transit` after an
//! interrupted one). At a spot whose object it has just grasped, the spot stays (at the object's position) so the
//! hand can leave it; a spot its object has left otherwise is `Transit`.

use crate::scene::{LyingBox, ObjectId, Scene};
use crate::sim::{Observation, Support};
use crate::task::{AbstractNode, Abstraction, ActionKind, Location, Spot};

/// When an observed object counts as resting. Defaults are stated per field.
#[derive(Clone, Copy, Debug)]
pub struct RestOptions {
    /// Largest linear speed of a resting object (m/s). Default 0.05.
    pub speed: f64,
    /// Largest distance of a resting object's centre from its resting height on the face it lies on (m). Default
    /// 0.01.
    pub height_tolerance: f64,
    /// Largest angle between the normal of the face a resting object lies on and the vertical (rad). Default 0.17
    /// (about 10°).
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
    /// Why each object that cannot be grasped where it lies cannot be ("book leans on salad (tilted 31° off its
    /// bottom)").
    pub unreachable: Vec<String>,
}

/// "salad", "salad and a wall", "the hand": what `o` touches besides the table.
fn leaning_on(scene: &Scene, contacts: &[Support]) -> Option<String> {
    let names: Vec<String> = contacts
        .iter()
        .filter_map(|s| match s {
            Support::Table => None,
            Support::Wall => Some("a wall".to_string()),
            Support::Object(other) => Some(scene.object(*other).name.clone()),
            Support::Hand => Some("the hand".to_string()),
            Support::Arm => Some("the arm".to_string()),
        })
        .collect();
    match names.as_slice() {
        [] => None,
        [one] => Some(one.clone()),
        [init @ .., last] => Some(format!("{} and {last}", init.join(", "))),
    }
}

/// Centimetres for a message: `9`, `2.5`.
fn cm(metres: f64) -> String {
    let c = (metres * 1e3).round() / 10.0;
    if c.fract() == 0.0 { format!("{c:.0}") } else { format!("{c:.1}") }
}

/// Why object `o` does not rest flat on a face on the table top (module docs), if it does not.
fn not_resting(scene: &Scene, obs: &Observation, o: ObjectId, rest: &RestOptions) -> Option<String> {
    let name = &scene.object(o).name;
    let p = obs.objects[o.index()].position;
    let lying = obs.object_boxes[o.index()];
    let contacts = obs.object_contacts.get(o.index()).map_or(&[][..], Vec::as_slice);
    let height = above_resting_height(scene, obs, o);
    if !scene.on_table([p[0], p[1]]) || p[2] < scene.table.top_height {
        Some(format!("{name} fell off the table"))
    } else if lying.tilt >= rest.tilt {
        let tilted = format!("tilted {:.0}° off its {}", lying.tilt.to_degrees(), lying.face_down.name());
        Some(match leaning_on(scene, contacts) {
            Some(on) => format!("{name} leans on {on} ({tilted})"),
            None => format!("{name} is still tipping over, on an edge of it ({tilted})"),
        })
    } else if obs.object_speeds[o.index()] >= rest.speed {
        Some(format!("{name} is still moving"))
    } else if height.abs() >= rest.height_tolerance {
        let mm = height * 1e3;
        Some(match leaning_on(scene, contacts) {
            Some(on) if height > 0.0 => format!("{name} lies on {on} ({mm:.0} mm above the table top)"),
            _ => format!("{name} does not lie on the table top ({mm:.0} mm above it)"),
        })
    } else {
        None
    }
}

/// How far object `o`'s centre is above where it would rest on the table top on the face it lies on (m).
fn above_resting_height(scene: &Scene, obs: &Observation, o: ObjectId) -> f64 {
    obs.objects[o.index()].position[2] - (scene.table.top_height + obs.object_boxes[o.index()].height / 2.0)
}

/// Is object `o` still coming to rest: moving at [`RestOptions::speed`] or faster, in the air (touching nothing,
/// above its resting height: at the top of its flight a cuboid released as the hand rose is slower than that), or
/// tilted off every face while touching nothing but the table (a cuboid on an edge with nothing to lean on is
/// tipping one way or the other)?
pub fn settling(scene: &Scene, obs: &Observation, o: ObjectId, rest: &RestOptions) -> bool {
    let contacts = obs.object_contacts.get(o.index());
    let in_the_air =
        contacts.is_some_and(Vec::is_empty) && above_resting_height(scene, obs, o) >= rest.height_tolerance;
    let leans_on_nothing = contacts.is_some_and(|c| c.iter().all(|s| *s == Support::Table));
    obs.object_speeds[o.index()] >= rest.speed
        || in_the_air
        || (obs.object_boxes[o.index()].tilt >= rest.tilt && leans_on_nothing)
}

/// Does object `o` rest flat on the table top, out of the gripper (module docs)?
fn rests_flat(scene: &Scene, obs: &Observation, o: ObjectId, rest: &RestOptions) -> bool {
    obs.attached != Some(o) && not_resting(scene, obs, o, rest).is_none()
}

/// Why the hand cannot take a resting cuboid lying as `lying`: its footprint's narrower side does not fit
/// between the fingers open by `opening` (m).
fn too_wide(name: &str, lying: &LyingBox, opening: f64) -> Option<String> {
    let (narrow, _) = lying.narrow_side();
    (narrow > opening).then(|| {
        format!(
            "{name} lies on its {}, {} × {} cm: no side of it fits the gripper (it opens {} cm)",
            lying.face_down.name(),
            cm(lying.extents[0]),
            cm(lying.extents[1]),
            cm(opening)
        )
    })
}

/// Why the hand cannot grasp object `o` where it lies, if it cannot: it does not rest flat, lies out of reach, or
/// is too wide for the gripper.
fn why_not_graspable(
    scene: &Scene,
    obs: &Observation,
    o: ObjectId,
    rest: &RestOptions,
    opening: f64,
) -> Option<String> {
    let p = obs.objects[o.index()].position;
    let name = &scene.object(o).name;
    not_resting(scene, obs, o, rest)
        .or_else(|| (!scene.within_reach([p[0], p[1]])).then(|| format!("{name} lies out of the arm's reach")))
        .or_else(|| too_wide(name, &obs.object_boxes[o.index()], opening))
}

/// Classifies `obs` (module docs); `end_effector` is where the hand is in the abstraction's terms, `opening` how
/// wide the open gripper takes a cuboid (m).
pub fn observed_state<'a>(
    scene: &'a Scene,
    obs: &Observation,
    end_effector: Location,
    rest: &RestOptions,
    opening: f64,
) -> ObservedState<'a> {
    let count = scene.objects().len();
    let mut locations = vec![Location::Transit; count];
    let mut spots: Vec<Option<Spot>> = vec![None; count];
    let mut ungraspable = vec![false; count];
    // Resting objects inside a region, nearest its centre first.
    let mut in_regions = Vec::new();
    let mut unreachable = Vec::new();
    for o in scene.object_ids() {
        if obs.attached == Some(o) {
            continue;
        }
        let p = obs.objects[o.index()].position;
        let xy = [p[0], p[1]];
        match scene.region_at(xy).filter(|_| rests_flat(scene, obs, o, rest)) {
            Some(r) => {
                let c = scene.region(r).centre;
                in_regions.push(((xy[0] - c[0]).hypot(xy[1] - c[1]), o, r));
            }
            None => {
                let why = why_not_graspable(scene, obs, o, rest, opening);
                locations[o.index()] = Location::Spot(o);
                spots[o.index()] = Some(Spot { centre: xy, graspable: why.is_none() });
                unreachable.extend(why);
            }
        }
    }
    in_regions.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (_, o, r) in in_regions {
        let why = why_not_graspable(scene, obs, o, rest, opening);
        if locations.contains(&Location::Region(r)) {
            let p = obs.objects[o.index()].position;
            locations[o.index()] = Location::Spot(o);
            spots[o.index()] = Some(Spot { centre: [p[0], p[1]], graspable: why.is_none() });
        } else {
            locations[o.index()] = Location::Region(r);
            ungraspable[o.index()] = why.is_some();
        }
        unreachable.extend(why);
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
    let abstraction = Abstraction::with_spots(scene, &spots).with_ungraspable(&ungraspable);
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
    use crate::scene::{Face, LyingBox, RegionId};
    use crate::sim::Observation;

    /// The JACO's opening ([`crate::robot::Gripper::opening`]: 0.178 m).
    const OPENING: f64 = 0.178;

    fn observe<'a>(scene: &'a Scene, obs: &Observation, hand: Location) -> ObservedState<'a> {
        observed_state(scene, obs, hand, &RestOptions::default(), OPENING)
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
        let cases: [(&str, Change); 8] = [
            ("meat fell off the table", |o, _| o.objects[0].position[0] = 0.81),
            ("meat fell off the table", |o, top| o.objects[0].position[2] = top - 1e-9),
            ("meat does not lie on the table top (-20 mm above it)", |o, top| o.objects[0].position[2] = top),
            ("meat is still tipping over, on an edge of it (tilted 10° off its bottom)", |o, _| {
                o.object_boxes[0].tilt = 0.17
            }),
            ("meat is still moving", |o, _| o.object_speeds[0] = 0.05),
            ("meat does not lie on the table top (10 mm above it)", |o, _| o.objects[0].position[2] += 0.01),
            ("meat lies on the hand (40 mm above the table top)", |o, _| {
                o.objects[0].position[2] += 0.04;
                o.object_contacts[0] = vec![Support::Hand];
            }),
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
        obs.object_boxes[0].tilt = 0.1699;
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
        // Leaning inside its region, the salad is not there.
        obs.object_boxes[SALAD.index()].tilt = 0.6;
        obs.object_contacts[SALAD.index()] = vec![Support::Table, Support::Wall, Support::Object(BOOK)];
        let state = observe(&scene, &obs, Location::Transit);
        assert_eq!(location(&state, SALAD), (Location::Spot(SALAD), Some(false)));
        let leans = "salad leans on a wall and book (tilted 34° off its bottom)";
        assert_eq!(state.unreachable, [leans, "pen lies out of the arm's reach"]);
    }

    #[test]
    fn a_cuboid_lying_flat_on_any_face_in_a_region_is_there_and_graspable_across_its_narrow_side() {
        let scene = paper_scene();
        let size = scene.object(BOOK).size; // 9 × 6 × 2.5 cm
        for face in Face::ALL {
            let mut obs = at_rest(&scene);
            let rotation = LyingBox::rotation(face, 0.3);
            let lying = LyingBox::of(size, &rotation);
            assert_eq!(lying.face_down, face);
            obs.object_boxes[BOOK.index()] = lying;
            obs.objects[BOOK.index()].position[2] = scene.table.top_height + lying.height / 2.0;
            let state = observe(&scene, &obs, Location::Transit);
            assert_eq!(location(&state, BOOK), in_region(&scene, "pers_right"), "{face:?}");
            assert!(state.unreachable.is_empty(), "{face:?}: {:?}", state.unreachable);
            // Resting at the height of another face, it does not lie on the table top.
            obs.objects[BOOK.index()].position[2] = scene.resting_height(BOOK) + 0.06;
            obs.object_contacts[BOOK.index()] = vec![Support::Object(MEAT)];
            let state = observe(&scene, &obs, Location::Transit);
            assert_eq!(location(&state, BOOK), (Location::Spot(BOOK), Some(false)), "{face:?}");
            assert!(state.unreachable[0].starts_with("book lies on meat ("), "{:?}", state.unreachable);
        }
    }

    #[test]
    fn a_cuboid_too_wide_for_the_gripper_or_out_of_reach_is_not_graspable_and_says_why() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        // The gripper opening 5 cm: the meat (6 × 6) and the salad (7 × 7) fit no way; the book (9 × 6) neither.
        let state = observed_state(&scene, &obs, Location::Transit, &RestOptions::default(), 0.05);
        assert_eq!(location(&state, MEAT), in_region(&scene, "prep"), "labels are about location only");
        assert!(state.abstraction.ungraspable_in_region(MEAT));
        assert!(!state.abstraction.ungraspable_in_region(PEN), "the pen is 2 cm wide");
        assert_eq!(
            state.unreachable[0],
            "meat lies on its bottom, 6 × 6 cm: no side of it fits the gripper (it opens 5 cm)"
        );
        let mut successors = Vec::new();
        let prep = Location::Region(region(&scene, "prep"));
        let at_prep = state.abstraction.node(ActionKind::Move, prep, None, state.node.object_locations());
        state.abstraction.successors(&at_prep, &mut successors);
        assert!(successors.iter().all(|(n, _)| n.action != ActionKind::Grasp), "no grasp of the meat");
        // Lying on its side the book is 2.5 cm across: it fits.
        obs.object_boxes[BOOK.index()] = LyingBox::of(scene.object(BOOK).size, &LyingBox::rotation(Face::PlusY, 0.0));
        obs.objects[BOOK.index()].position[2] = scene.table.top_height + 0.03;
        let state = observed_state(&scene, &obs, Location::Transit, &RestOptions::default(), 0.05);
        assert!(!state.abstraction.ungraspable_in_region(BOOK));
        // 0.15 m from the base (0, 0), at the near edge of the scene's reach band, it is graspable (near the base the
        // arm grasps with the hand tilted: `skills::phase_done`); 0.14 m from it, it is out of reach.
        let mut obs = at_rest(&scene);
        place(&mut obs, MEAT, [0.09, 0.12]);
        let state = observe(&scene, &obs, Location::Transit);
        assert_eq!(location(&state, MEAT), (Location::Spot(MEAT), Some(true)));
        assert!(state.unreachable.is_empty(), "{:?}", state.unreachable);
        place(&mut obs, MEAT, [0.084, 0.112]);
        let state = observe(&scene, &obs, Location::Transit);
        assert_eq!(location(&state, MEAT), (Location::Spot(MEAT), Some(false)));
        assert_eq!(state.unreachable, ["meat lies out of the arm's reach"]);
    }

    #[test]
    fn a_tilted_cuboid_touching_only_the_table_is_still_settling_and_one_leaning_is_not() {
        let scene = paper_scene();
        let mut obs = at_rest(&scene);
        let rest = RestOptions::default();
        assert!(!settling(&scene, &obs, MEAT, &rest));
        obs.object_boxes[MEAT.index()].tilt = 0.3;
        assert!(settling(&scene, &obs, MEAT, &rest));
        obs.object_contacts[MEAT.index()].push(Support::Object(SALAD));
        assert!(!settling(&scene, &obs, MEAT, &rest));
        obs.object_speeds[MEAT.index()] = 0.05;
        assert!(settling(&scene, &obs, MEAT, &rest));
        // Touching nothing above its resting height it is in the air, however slow (at the top of its flight after
        // a drop as the hand rose); at its resting height (a world no physics step has run in yet) it is not.
        let mut obs = at_rest(&scene);
        obs.object_contacts[MEAT.index()].clear();
        assert!(!settling(&scene, &obs, MEAT, &rest));
        obs.objects[MEAT.index()].position[2] += 0.128;
        assert!(settling(&scene, &obs, MEAT, &rest));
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
