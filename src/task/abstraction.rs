//! The manipulation abstraction `R = (V, E, L)` (He, Lahijanian, Kavraki & Vardi 2015, as used by Pereira &
//! Adorno §III-B), generated on demand from the start node so that invalid nodes never appear.
//!
//! A node is `(action, end-effector location, held object, object locations)`. Locations are the scene's regions
//! and `Transit` (`loc_inter`, the point between any two regions; a held object is there). Edges:
//!
//! | from | to | condition | cost |
//! |---|---|---|---|
//! | `MOVE` at `l` | `MOVE` at `l'` | `l ↔ l'` on the star (one of them is `Transit`) | travel `‖p(l) − p(l')‖` |
//! | `MOVE` at region `r` | `GRASP` at `r` holding `o` | `o` lies at `r`; `o` moves to `Transit` | `grasp_cost` |
//! | `GRASP` at `r` | `HOLD` at `r` | — | 0 |
//! | `HOLD` at `l` | `HOLD` at `l'` | `l ↔ l'` on the star | travel |
//! | `HOLD` at region `r` | `PLACE` at `r` | `r` free and the held cuboid fits it; it moves to `r` | `place_cost` |
//! | `PLACE` at `r` | `MOVE` at `r` | the gripper is empty again | 0 |
//!
//! `p(region)` is the region's centre on the table top; `p(Transit)` is the scene's transit point. So a plan's cost
//! is the end-effector travel along region → transit → region legs plus a constant per grasp and place.
//!
//! **Spots.** Planning from an observed state (replanning) meets objects that rest outside every region: one fell
//! from the gripper, or a person put it down between regions. Such an object `o` lies at `Spot(o)`, a location of
//! its own at its observed footprint ([`Spot`]): the star reaches it (`MOVE` only, while `o` lies there), `o` can be
//! grasped there if the spot is graspable (upright on the table), nothing can be placed there, and it carries no
//! label. The scene's start has no spots; [`Abstraction::with_spots`] adds them. An object observed in a region
//! that the hand cannot take from there (too wide for the gripper as it lies) has no `GRASP` edge
//! ([`Abstraction::with_ungraspable`]).
//!
//! Nodes pack into one `u128` ([`NodeKey`]): 2 bits of action, 6 of end-effector location, 4 of held object and
//! 6 per object location (regions `0..30`, spots `32 + o`, 63 for `Transit`), which bounds scenes to 15 objects and
//! 30 regions and leaves 26 bits for the product search's DFA state.

use crate::scene::{MAX_OBJECTS, MAX_REGIONS, ObjectId, RegionId, Scene};

/// The four manipulation actions of the motion graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum ActionKind {
    Move,
    Grasp,
    Hold,
    Place,
}

impl ActionKind {
    const ALL: [ActionKind; 4] = [ActionKind::Move, ActionKind::Grasp, ActionKind::Hold, ActionKind::Place];
}

/// Where the end effector or an object is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Location {
    Region(RegionId),
    /// Where this object was observed resting outside every region (module docs); only it can lie there.
    Spot(ObjectId),
    /// `loc_inter`: between regions, above the table. An object here is in the gripper.
    Transit,
}

const SPOT_CODE: u8 = 32;
const TRANSIT_CODE: u8 = 63;
const LOCATION_BITS: u32 = 6;

impl Location {
    fn code(self) -> u8 {
        match self {
            Location::Region(r) => r.0,
            Location::Spot(o) => SPOT_CODE + o.0,
            Location::Transit => TRANSIT_CODE,
        }
    }

    fn from_code(code: u8) -> Location {
        match code {
            TRANSIT_CODE => Location::Transit,
            SPOT_CODE.. => Location::Spot(ObjectId(code - SPOT_CODE)),
            _ => Location::Region(RegionId(code)),
        }
    }

    pub fn region(self) -> Option<RegionId> {
        match self {
            Location::Region(r) => Some(r),
            Location::Spot(_) | Location::Transit => None,
        }
    }

    /// "prep", "where the meat lies", "transit".
    pub fn describe(self, scene: &Scene) -> String {
        match self {
            Location::Region(r) => scene.region(r).name.clone(),
            Location::Spot(o) => format!("{}'s spot", scene.object(o).name),
            Location::Transit => "transit".to_string(),
        }
    }
}

/// An observed resting place outside every region (module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spot {
    /// The footprint's centre on the table (world x, y).
    pub centre: [f64; 2],
    /// The object lies upright on the table within reach, so the hand can grasp it.
    pub graspable: bool,
}

/// A node of the abstraction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AbstractNode {
    pub action: ActionKind,
    pub end_effector: Location,
    pub held: Option<ObjectId>,
    object_count: u8,
    objects: [Location; MAX_OBJECTS],
}

impl AbstractNode {
    pub fn object_location(&self, o: ObjectId) -> Location {
        self.objects[o.index()]
    }

    /// Every object's location, by object id.
    pub fn object_locations(&self) -> &[Location] {
        &self.objects[..self.object_count as usize]
    }

    /// The object lying in `region`, if any.
    pub fn object_at(&self, region: RegionId) -> Option<ObjectId> {
        self.object_locations().iter().position(|&l| l == Location::Region(region)).map(|i| ObjectId(i as u8))
    }

    fn with(&self, action: ActionKind, end_effector: Location) -> AbstractNode {
        AbstractNode { action, end_effector, ..*self }
    }
}

/// A packed [`AbstractNode`] (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeKey(pub u128);

/// Bits a [`NodeKey`] may use; the product search packs the DFA state above them.
pub const NODE_KEY_BITS: u32 = 2 + LOCATION_BITS + 4 + LOCATION_BITS * MAX_OBJECTS as u32;

/// The abstraction of one scene: its start node, successors with costs, and node packing.
#[derive(Clone, Debug)]
pub struct Abstraction<'a> {
    scene: &'a Scene,
    /// End-effector travel between each region and the transit point.
    transit_distance: Vec<f64>,
    /// Per object: the spot it was observed at, if any, and the travel between it and the transit point.
    spots: Vec<Option<(Spot, f64)>>,
    /// `fits[object][region]`: the cuboid fits the region's footprint.
    fits: Vec<Vec<bool>>,
    /// Per object: observed lying in a region the hand cannot take it from (none by default).
    ungraspable: Vec<bool>,
}

impl<'a> Abstraction<'a> {
    /// The abstraction of the scene as it starts: no spots.
    pub fn new(scene: &'a Scene) -> Abstraction<'a> {
        Abstraction::with_spots(scene, &[])
    }

    /// The abstraction with `spots[o]` the spot of object `o` where one was observed (module docs).
    pub fn with_spots(scene: &'a Scene, spots: &[Option<Spot>]) -> Abstraction<'a> {
        debug_assert!(scene.objects().len() <= MAX_OBJECTS && scene.regions().len() <= MAX_REGIONS);
        let t = scene.planner.transit;
        let leg = |c: [f64; 2]| ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + t[2].powi(2)).sqrt();
        let transit_distance = scene.regions().iter().map(|r| leg(r.centre)).collect();
        let spots =
            scene.object_ids().map(|o| spots.get(o.index()).copied().flatten().map(|s| (s, leg(s.centre)))).collect();
        let fits = scene.objects().iter().map(|o| scene.regions().iter().map(|r| o.fits(r)).collect()).collect();
        let ungraspable = vec![false; scene.objects().len()];
        Abstraction { scene, transit_distance, spots, fits, ungraspable }
    }

    /// The abstraction with `ungraspable[o]` set for each object `o` observed in a region that the hand cannot
    /// grasp there (a cuboid too wide for the gripper on the face it lies on): no `GRASP` takes it.
    pub fn with_ungraspable(mut self, ungraspable: &[bool]) -> Abstraction<'a> {
        for (slot, &u) in self.ungraspable.iter_mut().zip(ungraspable) {
            *slot = u;
        }
        self
    }

    /// Was object `o` observed in a region the hand cannot grasp it from ([`Abstraction::with_ungraspable`])?
    pub fn ungraspable_in_region(&self, o: ObjectId) -> bool {
        self.ungraspable.get(o.index()).copied().unwrap_or(false)
    }

    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// The spot of object `o`, if it has one (`None` too for an object the scene does not have).
    pub fn spot(&self, o: ObjectId) -> Option<Spot> {
        self.spots.get(o.index()).copied().flatten().map(|(s, _)| s)
    }

    /// `MOVE` at `Transit` with an empty gripper, every object in its start region.
    pub fn start(&self) -> AbstractNode {
        let starts: Vec<Location> = self.scene.objects().iter().map(|o| Location::Region(o.start)).collect();
        self.node(ActionKind::Move, Location::Transit, None, &starts)
    }

    /// A node from its parts; `objects[o]` is object `o`'s location. Whether it is a valid node of this
    /// abstraction is the verifier's to say ([`super::verify::check_node`]).
    pub fn node(
        &self,
        action: ActionKind,
        end_effector: Location,
        held: Option<ObjectId>,
        objects: &[Location],
    ) -> AbstractNode {
        let mut slots = [Location::Transit; MAX_OBJECTS];
        slots[..objects.len()].copy_from_slice(objects);
        AbstractNode { action, end_effector, held, object_count: self.scene.objects().len() as u8, objects: slots }
    }

    /// Travel of the end effector between two locations adjacent on the star (one of them `Transit`).
    pub fn travel(&self, a: Location, b: Location) -> f64 {
        match (a, b) {
            (Location::Region(r), Location::Transit) | (Location::Transit, Location::Region(r)) => {
                self.transit_distance[r.index()]
            }
            (Location::Spot(o), Location::Transit) | (Location::Transit, Location::Spot(o)) => {
                self.spots[o.index()].map_or(f64::NAN, |(_, d)| d)
            }
            _ => f64::NAN,
        }
    }

    /// Every location–transit leg: regions', then spots'.
    fn legs(&self) -> impl Iterator<Item = f64> + '_ {
        self.transit_distance.iter().copied().chain(self.spots.iter().flatten().map(|(_, d)| *d))
    }

    /// The shortest location–transit leg.
    pub fn shortest_leg(&self) -> f64 {
        self.legs().fold(f64::INFINITY, f64::min)
    }

    /// The cheapest positive edge cost: a lower bound on every `MOVE`, `HOLD`-move, `GRASP` and `PLACE` edge.
    pub fn cheapest_positive_cost(&self) -> f64 {
        let p = &self.scene.planner;
        self.legs().fold(p.grasp_cost.min(p.place_cost), f64::min)
    }

    /// Appends the successors of `node` with their edge costs to `out` (the table of the module docs).
    pub fn successors(&self, node: &AbstractNode, out: &mut Vec<(AbstractNode, f64)>) {
        let p = &self.scene.planner;
        let star = |out: &mut Vec<(AbstractNode, f64)>, action| match node.end_effector {
            Location::Transit => {
                for r in self.scene.region_ids() {
                    out.push((node.with(action, Location::Region(r)), self.transit_distance[r.index()]));
                }
                // A spot is worth reaching only to grasp what lies there.
                if action == ActionKind::Move {
                    for (i, spot) in self.spots.iter().enumerate() {
                        let o = ObjectId(i as u8);
                        if let Some((s, d)) = spot
                            && s.graspable
                            && node.object_location(o) == Location::Spot(o)
                        {
                            out.push((node.with(action, Location::Spot(o)), *d));
                        }
                    }
                }
            }
            from => out.push((node.with(action, Location::Transit), self.travel(from, Location::Transit))),
        };
        match node.action {
            ActionKind::Move => {
                star(out, ActionKind::Move);
                let lying_here = match node.end_effector {
                    Location::Region(r) => node.object_at(r).filter(|o| !self.ungraspable[o.index()]),
                    Location::Spot(o) => (node.object_location(o) == Location::Spot(o)
                        && self.spot(o).is_some_and(|s| s.graspable))
                    .then_some(o),
                    Location::Transit => None,
                };
                if let Some(o) = lying_here {
                    let mut grasped = node.with(ActionKind::Grasp, node.end_effector);
                    grasped.held = Some(o);
                    grasped.objects[o.index()] = Location::Transit;
                    out.push((grasped, p.grasp_cost));
                }
            }
            ActionKind::Grasp => out.push((node.with(ActionKind::Hold, node.end_effector), 0.0)),
            ActionKind::Hold => {
                star(out, ActionKind::Hold);
                let o = node.held.expect("HOLD nodes hold an object");
                if let Location::Region(r) = node.end_effector
                    && node.object_at(r).is_none()
                    && self.fits[o.index()][r.index()]
                {
                    let mut placed = node.with(ActionKind::Place, node.end_effector);
                    placed.held = None;
                    placed.objects[o.index()] = node.end_effector;
                    out.push((placed, p.place_cost));
                }
            }
            ActionKind::Place => out.push((node.with(ActionKind::Move, node.end_effector), 0.0)),
        }
    }

    pub fn encode(&self, node: &AbstractNode) -> NodeKey {
        let action = ActionKind::ALL.iter().position(|&a| a == node.action).expect("one of ALL") as u128;
        let mut key = action | (node.end_effector.code() as u128) << 2;
        key |= (node.held.map_or(0, |o| o.0 + 1) as u128) << (2 + LOCATION_BITS);
        let mut shift = 2 + LOCATION_BITS + 4;
        for l in node.object_locations() {
            key |= (l.code() as u128) << shift;
            shift += LOCATION_BITS;
        }
        NodeKey(key)
    }

    pub fn decode(&self, key: NodeKey) -> AbstractNode {
        let k = key.0;
        let mask = (1u128 << LOCATION_BITS) - 1;
        let mut node = AbstractNode {
            action: ActionKind::Move,
            end_effector: Location::Transit,
            held: None,
            object_count: self.scene.objects().len() as u8,
            objects: [Location::Transit; MAX_OBJECTS],
        };
        node.action = ActionKind::ALL[(k & 3) as usize];
        node.end_effector = Location::from_code((k >> 2 & mask) as u8);
        let held = (k >> (2 + LOCATION_BITS) & 0xf) as u8;
        node.held = held.checked_sub(1).map(ObjectId);
        let mut shift = 2 + LOCATION_BITS + 4;
        for slot in node.objects[..node.object_count as usize].iter_mut() {
            *slot = Location::from_code((k >> shift & mask) as u8);
            shift += LOCATION_BITS;
        }
        node
    }

    /// Size of the whole reachable abstraction (a search from the start node); `None` once it passes `max`
    /// nodes (each held as 16 bytes and more, like the product search's).
    pub fn reachable_node_count(&self, max: usize) -> Option<usize> {
        let start = self.start();
        let mut seen = std::collections::HashSet::from([self.encode(&start)]);
        let mut queue = vec![start];
        let mut successors = Vec::new();
        while let Some(node) = queue.pop() {
            successors.clear();
            self.successors(&node, &mut successors);
            for (next, _) in &successors {
                if seen.insert(self.encode(next)) {
                    if seen.len() > max {
                        return None;
                    }
                    queue.push(*next);
                }
            }
        }
        Some(seen.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::synthetic;

    #[test]
    fn nodes_survive_packing() {
        let scene = synthetic::scene(3, 5).unwrap();
        let a = Abstraction::new(&scene);
        let mut frontier = vec![a.start()];
        let mut out = Vec::new();
        for _ in 0..6 {
            let mut next = Vec::new();
            for n in &frontier {
                assert_eq!(a.decode(a.encode(n)), *n);
                out.clear();
                a.successors(n, &mut out);
                next.extend(out.iter().map(|(m, _)| *m));
            }
            frontier = next;
        }
        assert!(frontier.len() > 100);
    }

    #[test]
    fn the_largest_key_fills_exactly_node_key_bits() {
        // Every field at its largest code: PLACE, everything at transit, the last of fifteen objects held.
        let scene = synthetic::scene(MAX_OBJECTS, 16).unwrap();
        let a = Abstraction::new(&scene);
        let last = ObjectId(MAX_OBJECTS as u8 - 1);
        let node = a.node(ActionKind::Place, Location::Transit, Some(last), &[Location::Transit; MAX_OBJECTS]);
        assert_eq!(a.encode(&node).0, (1 << NODE_KEY_BITS) - 1);
        assert_eq!(a.decode(a.encode(&node)), node);
    }

    #[test]
    fn travel_is_the_straight_line_from_a_centre_on_the_table_to_the_transit_point() {
        let mut scene = synthetic::scene(2, 4).unwrap();
        scene.planner.transit = [0.1, -0.05, 0.3];
        let spot = Spot { centre: [0.4, 0.2], graspable: true };
        let a = Abstraction::with_spots(&scene, &[None, Some(spot)]);
        let [tx, ty, tz] = scene.planner.transit;
        let line = |[x, y]: [f64; 2]| ((x - tx).powi(2) + (y - ty).powi(2) + tz * tz).sqrt();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        for (i, region) in scene.regions().iter().enumerate() {
            let r = Location::Region(RegionId(i as u8));
            assert!(close(a.travel(r, Location::Transit), line(region.centre)), "{}", region.name);
            assert!(close(a.travel(Location::Transit, r), line(region.centre)), "{}", region.name);
        }
        let s = Location::Spot(ObjectId(1));
        assert!(close(a.travel(s, Location::Transit), line(spot.centre)));
        assert!(close(a.travel(Location::Transit, s), line(spot.centre)));
        assert!(a.travel(Location::Spot(ObjectId(0)), Location::Transit).is_nan(), "object 0 has no spot");
        assert!(a.travel(Location::Region(RegionId(0)), Location::Region(RegionId(1))).is_nan(), "not adjacent");

        let legs: Vec<f64> = scene.regions().iter().map(|r| line(r.centre)).chain([line(spot.centre)]).collect();
        let shortest = legs.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(close(a.shortest_leg(), shortest));
        for (grasp, place) in [(0.05, 0.07), (0.9, 0.08), (0.9, 0.9)] {
            scene.planner.grasp_cost = grasp;
            scene.planner.place_cost = place;
            let a = Abstraction::with_spots(&scene, &[None, Some(spot)]);
            assert!(close(a.cheapest_positive_cost(), shortest.min(grasp).min(place)), "grasp {grasp}, place {place}");
        }
    }

    #[test]
    fn a_spot_is_entered_only_with_an_empty_gripper_to_grasp_a_graspable_object_lying_there() {
        use ActionKind::{Grasp, Hold, Move};
        let scene = synthetic::scene(2, 4).unwrap();
        let spot = Spot { centre: [0.4, 0.2], graspable: true };
        let a = Abstraction::with_spots(&scene, &[None, Some(spot)]);
        let ungraspable = Abstraction::with_spots(&scene, &[None, Some(Spot { graspable: false, ..spot })]);
        let s = Location::Spot(ObjectId(1));
        let lying = [Location::Region(RegionId(0)), s];
        let successors = |a: &Abstraction, node: AbstractNode| {
            let mut out = Vec::new();
            a.successors(&node, &mut out);
            out
        };
        let enters_spot = |a: &Abstraction, node| successors(a, node).iter().any(|(n, _)| n.end_effector == s);

        let at_transit = a.node(Move, Location::Transit, None, &lying);
        let to_spot: Vec<_> = successors(&a, at_transit).into_iter().filter(|(n, _)| n.end_effector == s).collect();
        assert_eq!(to_spot, vec![(a.node(Move, s, None, &lying), a.travel(s, Location::Transit))]);
        let holding = a.node(Hold, Location::Transit, Some(ObjectId(0)), &[Location::Transit, s]);
        assert!(!enters_spot(&a, holding), "carrying");
        let elsewhere = [Location::Region(RegionId(0)), Location::Region(RegionId(2))];
        assert!(!enters_spot(&a, a.node(Move, Location::Transit, None, &elsewhere)), "the object left its spot");
        assert!(!enters_spot(&ungraspable, at_transit), "ungraspable");

        let at_spot = a.node(Move, s, None, &lying);
        let grasped = a.node(Grasp, s, Some(ObjectId(1)), &[Location::Region(RegionId(0)), Location::Transit]);
        let back = (a.node(Move, Location::Transit, None, &lying), a.travel(s, Location::Transit));
        assert_eq!(successors(&a, at_spot), vec![back, (grasped, scene.planner.grasp_cost)]);
        assert_eq!(successors(&ungraspable, at_spot), vec![back], "ungraspable");
        let back = (a.node(Move, Location::Transit, None, &elsewhere), a.travel(s, Location::Transit));
        assert_eq!(successors(&a, a.node(Move, s, None, &elsewhere)), vec![back], "nothing lies at the spot");
    }

    #[test]
    fn a_move_between_two_regions_passes_through_transit() {
        let scene = synthetic::scene(2, 4).unwrap();
        let a = Abstraction::new(&scene);
        let mut out = Vec::new();
        a.successors(&a.start(), &mut out);
        let (at_r0, _) = *out.iter().find(|(n, _)| n.end_effector == Location::Region(RegionId(0))).unwrap();
        out.clear();
        a.successors(&at_r0, &mut out);
        let kinds: Vec<(ActionKind, Location)> = out.iter().map(|(n, _)| (n.action, n.end_effector)).collect();
        assert_eq!(
            kinds,
            vec![(ActionKind::Move, Location::Transit), (ActionKind::Grasp, Location::Region(RegionId(0)))]
        );
    }
}
