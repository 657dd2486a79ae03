//! The plan verifier rule by rule: each rule of a valid node and of a legal step broken on its own, in plans of one
//! or two nodes for the formula `true` (so labels and the trace pass and only the rule under test can fail), on
//! the paper's scene with the heat region shrunk to 5 cm (too small for the meat), the transit point 5 cm off the
//! x axis and, where spots matter, the salad and the book lying at spots of their own (the salad's graspable, the
//! book's not).

use std::path::Path;

use ltl_twin::ltl::{self, StateId};
use ltl_twin::scene::{ObjectId, RegionId, Scene, TaskBindings, TaskSpec};
use ltl_twin::task::{
    AbstractNode, Abstraction, ActionKind, Location, Plan, PlanNode, SearchStats, Spot, VerifyError, verify_from,
};

fn scene() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assistive_table.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let (heat, transit) = ("centre = [0.05, -0.50]\nsize = [0.12, 0.12]", "transit = [0.30, 0.0, 0.20]");
    assert!(text.contains(heat) && text.contains(transit), "the paper scene's heat region and transit point");
    // The transit point moved off y = 0, so that travel's y term counts.
    let text = text.replace(heat, "centre = [0.05, -0.50]\nsize = [0.05, 0.05]");
    Scene::parse(&text.replace(transit, "transit = [0.30, 0.05, 0.20]"), &path).unwrap()
}

struct World<'a> {
    scene: &'a Scene,
    plain: Abstraction<'a>,
    spots: Abstraction<'a>,
    formula: ltl::CoSafe,
    bindings: TaskBindings,
    meat: ObjectId,
    salad: ObjectId,
    book: ObjectId,
}

impl<'a> World<'a> {
    fn new(scene: &'a Scene) -> World<'a> {
        let formula = ltl::parse_co_safe("true").unwrap();
        let task = TaskSpec::in_memory("true", formula.clone(), Default::default());
        let bindings = scene.bind(&task).unwrap();
        let (meat, salad, book) = ["meat", "salad", "book"].map(|n| scene.find_object(n).unwrap()).into();
        let mut spots = vec![None; scene.objects().len()];
        spots[salad.index()] = Some(Spot { centre: [0.3, 0.1], graspable: true });
        spots[book.index()] = Some(Spot { centre: [0.3, -0.1], graspable: false });
        let (plain, spots) = (Abstraction::new(scene), Abstraction::with_spots(scene, &spots));
        World { scene, plain, spots, formula, bindings, meat, salad, book }
    }

    fn region(&self, name: &str) -> Location {
        Location::Region(self.scene.find_region(name).unwrap())
    }

    /// Every object where the scene starts it, with `changes` applied.
    fn objects(&self, changes: &[(ObjectId, Location)]) -> Vec<Location> {
        let mut locations: Vec<Location> = self.scene.objects().iter().map(|o| Location::Region(o.start)).collect();
        for &(o, l) in changes {
            locations[o.index()] = l;
        }
        locations
    }

    fn node(&self, action: ActionKind, at: Location, held: Option<ObjectId>, objects: &[Location]) -> AbstractNode {
        self.spots.node(action, at, held, objects)
    }

    /// The salad and the book at their spots.
    fn spotted(&self, changes: &[(ObjectId, Location)]) -> Vec<Location> {
        let mut all = vec![(self.salad, Location::Spot(self.salad)), (self.book, Location::Spot(self.book))];
        all.extend_from_slice(changes);
        self.objects(&all)
    }

    /// The verifier's verdict on the plan `nodes` claiming `cost`, started at its first node.
    fn verify(&self, abstraction: &Abstraction, nodes: &[AbstractNode], cost: f64) -> Result<(), VerifyError> {
        let nodes: Vec<PlanNode> =
            nodes.iter().map(|&node| PlanNode { node, dfa_state: StateId(0), label: Vec::new() }).collect();
        let costs = (0..nodes.len()).map(|i| if i == 0 { 0.0 } else { cost }).collect();
        let plan = Plan { nodes, cost, actions: Vec::new(), stats: SearchStats::default(), costs };
        verify_from(abstraction, &self.bindings, &self.formula, &plan.nodes[0].node, &[], &plan)
    }

    fn travel(&self, centre: [f64; 2]) -> f64 {
        let t = self.scene.planner.transit;
        ((centre[0] - t[0]).powi(2) + (centre[1] - t[1]).powi(2) + t[2].powi(2)).sqrt()
    }
}

/// The node or step was refused, for `reason`.
#[track_caller]
fn refused(result: Result<(), VerifyError>, reason: &str) {
    match result {
        Err(VerifyError::BadNode { index: 0, reason: why } | VerifyError::BadStep { index: 0, reason: why }) => {
            assert!(why.contains(reason), "refused for `{why}`, expected `{reason}`")
        }
        other => panic!("{other:?}, expected a refusal for `{reason}`"),
    }
}

#[test]
fn every_invalid_node_is_refused_with_its_reason() {
    use ActionKind::*;
    let scene = scene();
    let w = World::new(&scene);
    let (meat, salad) = (w.meat, w.salad);
    let start = w.objects(&[]);
    let ok = |ab: &Abstraction, n: AbstractNode| assert_eq!(w.verify(ab, &[n], 0.0), Ok(()), "{n:?}");
    ok(&w.plain, w.plain.start());
    ok(&w.plain, w.node(Hold, Location::Transit, Some(meat), &w.objects(&[(meat, Location::Transit)])));
    ok(&w.spots, w.node(Move, Location::Spot(salad), None, &w.spotted(&[])));
    let check = |ab: &Abstraction, n: AbstractNode| w.verify(ab, &[n], 0.0);
    let shared = w.objects(&[(meat, start[salad.index()])]);
    refused(check(&w.plain, w.node(Move, Location::Transit, None, &shared)), "meat and salad share a location");
    let elsewhere = w.spotted(&[(meat, Location::Spot(salad)), (salad, w.region("heat"))]);
    refused(check(&w.spots, w.node(Move, Location::Transit, None, &elsewhere)), "meat lies at a spot that is not");
    let own = w.objects(&[(meat, Location::Spot(meat))]);
    refused(check(&w.plain, w.node(Move, Location::Transit, None, &own)), "meat lies at a spot that is not");
    let beyond = Location::Region(RegionId(scene.regions().len() as u8));
    let off = w.objects(&[(meat, beyond)]);
    refused(check(&w.plain, w.node(Move, Location::Transit, None, &off)), "a region the scene does not have");
    let carried = w.objects(&[(meat, Location::Transit)]);
    refused(check(&w.plain, w.node(Hold, Location::Transit, None, &carried)), "must be the one held");
    refused(check(&w.plain, w.node(Hold, Location::Transit, Some(salad), &carried)), "must be the one held");
    refused(check(&w.plain, w.node(Hold, Location::Transit, Some(meat), &start)), "must be the one held");
    refused(check(&w.plain, w.node(Grasp, w.region("cool"), None, &start)), "a Grasp node must hold");
    refused(check(&w.plain, w.node(Move, Location::Transit, Some(meat), &carried)), "a Move node must not hold");
    refused(check(&w.plain, w.node(Place, Location::Transit, Some(meat), &carried)), "a Place node must not hold");
    refused(check(&w.plain, w.node(Move, beyond, None, &start)), "the end effector is at a region");
    refused(check(&w.plain, w.node(Move, Location::Spot(meat), None, &start)), "a spot that is not there");
}

#[test]
fn every_illegal_step_is_refused_with_its_reason_and_legal_ones_cost_what_the_scene_says() {
    use ActionKind::*;
    let scene = scene();
    let w = World::new(&scene);
    let (meat, salad, book) = (w.meat, w.salad, w.book);
    let (prep, heat, cool, wait) = (w.region("prep"), w.region("heat"), w.region("cool"), w.region("wait"));
    let p = &scene.planner;
    // A refused step is refused whatever its claimed cost; a legal one is accepted at exactly its cost.
    let step = |a: AbstractNode, b: AbstractNode| w.verify(&w.spots, &[a, b], 0.0);
    let legal = |a: AbstractNode, b: AbstractNode, cost: f64| {
        assert_eq!(w.verify(&w.spots, &[a, b], cost), Ok(()), "{a:?} → {b:?} at {cost}");
        let off = w.verify(&w.spots, &[a, b], cost + 1e-6);
        assert!(matches!(off, Err(VerifyError::CostMismatch { .. })), "{a:?} → {b:?}: {off:?}");
    };
    let start = w.objects(&[]);
    let carried = w.objects(&[(meat, Location::Transit)]);
    let spotted = w.spotted(&[]);
    let centre = |r: Location| scene.region(r.region().unwrap()).centre;
    let node = |action, at, held, objects: &[Location]| w.node(action, at, held, objects);

    // MOVE: travel between a location and transit, objects untouched; spots only to grasp what lies there.
    let idle = node(Move, Location::Transit, None, &start);
    let over_prep = node(Move, prep, None, &start);
    legal(idle, over_prep, w.travel(centre(prep)));
    legal(over_prep, idle, w.travel(centre(prep)));
    let holding = node(Hold, Location::Transit, Some(meat), &carried);
    legal(holding, node(Hold, cool, Some(meat), &carried), w.travel(centre(cool)));
    refused(step(idle, node(Move, prep, None, &w.objects(&[(meat, heat)]))), "must not change the objects");
    refused(step(over_prep, node(Move, heat, None, &start)), "between a location and transit");
    refused(step(idle, idle), "between a location and transit");
    let idle_spotted = node(Move, Location::Transit, None, &spotted);
    let at_salad = node(Move, Location::Spot(salad), None, &spotted);
    legal(idle_spotted, at_salad, w.travel([0.3, 0.1]));
    let spotted_carried = w.spotted(&[(meat, Location::Transit)]);
    let holding_spotted = node(Hold, Location::Transit, Some(meat), &spotted_carried);
    refused(step(holding_spotted, node(Hold, Location::Spot(salad), Some(meat), &spotted_carried)), "a spot is");
    refused(step(idle_spotted, node(Move, Location::Spot(book), None, &spotted)), "a spot is entered only");
    let salad_back = w.spotted(&[(salad, wait)]);
    refused(
        step(node(Move, Location::Transit, None, &salad_back), node(Move, Location::Spot(salad), None, &salad_back)),
        "a spot is entered only",
    );

    // GRASP: the object lying here, into the gripper, nothing else moved.
    let grasped = node(Grasp, prep, Some(meat), &carried);
    legal(over_prep, grasped, p.grasp_cost);
    refused(step(node(Move, heat, None, &start), node(Grasp, heat, Some(meat), &carried)), "no object to grasp");
    refused(step(idle, node(Grasp, Location::Transit, Some(meat), &carried)), "where an object lies");
    let salad_taken = w.spotted(&[(salad, Location::Transit)]);
    legal(at_salad, node(Grasp, Location::Spot(salad), Some(salad), &salad_taken), p.grasp_cost);
    let book_taken = w.spotted(&[(book, Location::Transit)]);
    refused(
        step(
            node(Move, Location::Spot(book), None, &spotted),
            node(Grasp, Location::Spot(book), Some(book), &book_taken),
        ),
        "cannot be grasped",
    );
    refused(
        step(
            node(Move, Location::Spot(salad), None, &salad_back),
            node(Grasp, Location::Spot(salad), Some(salad), &salad_taken),
        ),
        "where an object lies",
    );
    refused(step(over_prep, node(Grasp, heat, Some(meat), &carried)), "take the object lying here");
    let salad_carried = w.objects(&[(salad, Location::Transit)]);
    refused(step(over_prep, node(Grasp, prep, Some(salad), &salad_carried)), "take the object lying here");
    let both = w.objects(&[(meat, Location::Transit), (salad, heat)]);
    refused(step(over_prep, node(Grasp, prep, Some(meat), &both)), "must not move other objects");

    // PLACE: the held object, into a free region it fits, nothing else moved.
    let over_cool = node(Hold, cool, Some(meat), &carried);
    let placed = w.objects(&[(meat, cool)]);
    legal(over_cool, node(Place, cool, None, &placed), p.place_cost);
    refused(step(holding, node(Place, Location::Transit, None, &start)), "a place must happen in a region");
    let meat_in_cool = w.objects(&[(meat, cool)]);
    refused(step(node(Hold, wait, Some(meat), &carried), node(Place, wait, None, &meat_in_cool)), "occupied");
    let in_heat = w.objects(&[(meat, heat)]);
    refused(step(node(Hold, heat, Some(meat), &carried), node(Place, heat, None, &in_heat)), "does not fit");
    refused(step(over_cool, node(Place, prep, None, &placed)), "leave the held object here");
    refused(step(over_cool, node(Place, cool, None, &w.objects(&[(meat, prep)]))), "leave the held object here");
    let moved_too = w.objects(&[(meat, cool), (salad, heat)]);
    refused(step(over_cool, node(Place, cool, None, &moved_too)), "must not move other objects");

    // GRASP → HOLD and PLACE → MOVE change only the action, for free.
    legal(grasped, node(Hold, prep, Some(meat), &carried), 0.0);
    refused(step(grasped, node(Hold, heat, Some(meat), &carried)), "only changes the action");
    refused(
        step(grasped, node(Hold, prep, Some(meat), &w.objects(&[(meat, Location::Transit), (salad, heat)]))),
        "only changes",
    );
    let put = node(Place, cool, None, &placed);
    legal(put, node(Move, cool, None, &placed), 0.0);
    refused(step(put, node(Move, prep, None, &placed)), "only changes the action");
    refused(step(over_prep, node(Place, prep, None, &start)), "Move → Place is not an edge");
}
