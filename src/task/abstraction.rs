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
//! Nodes pack into one `u128` ([`NodeKey`]): 2 bits of action, 5 of end-effector location, 4 of held object and
//! 5 per object location (regions `0..30`, 31 for `Transit`), which bounds scenes to 15 objects and 30 regions.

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
    /// `loc_inter`: between regions, above the table. An object here is in the gripper.
    Transit,
}

const TRANSIT_CODE: u8 = 31;
const LOCATION_BITS: u32 = 5;

impl Location {
    fn code(self) -> u8 {
        match self {
            Location::Region(r) => r.0,
            Location::Transit => TRANSIT_CODE,
        }
    }

    fn from_code(code: u8) -> Location {
        if code == TRANSIT_CODE { Location::Transit } else { Location::Region(RegionId(code)) }
    }

    pub fn region(self) -> Option<RegionId> {
        match self {
            Location::Region(r) => Some(r),
            Location::Transit => None,
        }
    }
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
    /// `fits[object][region]`: the cuboid fits the region's footprint.
    fits: Vec<Vec<bool>>,
}

impl<'a> Abstraction<'a> {
    pub fn new(scene: &'a Scene) -> Abstraction<'a> {
        debug_assert!(scene.objects().len() <= MAX_OBJECTS && scene.regions().len() <= MAX_REGIONS);
        let t = scene.planner.transit;
        let transit_distance = scene
            .regions()
            .iter()
            .map(|r| ((r.centre[0] - t[0]).powi(2) + (r.centre[1] - t[1]).powi(2) + t[2].powi(2)).sqrt())
            .collect();
        let fits = scene.objects().iter().map(|o| scene.regions().iter().map(|r| o.fits(r)).collect()).collect();
        Abstraction { scene, transit_distance, fits }
    }

    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// `MOVE` at `Transit` with an empty gripper, every object in its start region.
    pub fn start(&self) -> AbstractNode {
        let mut objects = [Location::Transit; MAX_OBJECTS];
        for (slot, o) in objects.iter_mut().zip(self.scene.objects()) {
            *slot = Location::Region(o.start);
        }
        AbstractNode {
            action: ActionKind::Move,
            end_effector: Location::Transit,
            held: None,
            object_count: self.scene.objects().len() as u8,
            objects,
        }
    }

    /// Travel of the end effector between two locations adjacent on the star (one of them `Transit`).
    pub fn travel(&self, a: Location, b: Location) -> f64 {
        match (a, b) {
            (Location::Region(r), Location::Transit) | (Location::Transit, Location::Region(r)) => {
                self.transit_distance[r.index()]
            }
            _ => f64::NAN,
        }
    }

    /// The shortest region–transit leg.
    pub fn shortest_leg(&self) -> f64 {
        self.transit_distance.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The cheapest positive edge cost: a lower bound on every `MOVE`, `HOLD`-move, `GRASP` and `PLACE` edge.
    pub fn cheapest_positive_cost(&self) -> f64 {
        let p = &self.scene.planner;
        self.transit_distance.iter().copied().fold(p.grasp_cost.min(p.place_cost), f64::min)
    }

    /// Appends the successors of `node` with their edge costs to `out` (the table of the module docs).
    pub fn successors(&self, node: &AbstractNode, out: &mut Vec<(AbstractNode, f64)>) {
        let p = &self.scene.planner;
        let star = |out: &mut Vec<(AbstractNode, f64)>, action| match node.end_effector {
            Location::Transit => {
                for r in self.scene.region_ids() {
                    out.push((node.with(action, Location::Region(r)), self.transit_distance[r.index()]));
                }
            }
            Location::Region(r) => out.push((node.with(action, Location::Transit), self.transit_distance[r.index()])),
        };
        match node.action {
            ActionKind::Move => {
                star(out, ActionKind::Move);
                if let Location::Region(r) = node.end_effector
                    && let Some(o) = node.object_at(r)
                {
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
        let mut node = self.start();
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

    /// Size of the whole reachable abstraction (a breadth-first search from the start node).
    pub fn reachable_node_count(&self) -> usize {
        let start = self.start();
        let mut seen = std::collections::HashSet::from([self.encode(&start)]);
        let mut queue = vec![start];
        let mut successors = Vec::new();
        while let Some(node) = queue.pop() {
            successors.clear();
            self.successors(&node, &mut successors);
            for (next, _) in &successors {
                if seen.insert(self.encode(next)) {
                    queue.push(*next);
                }
            }
        }
        seen.len()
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
