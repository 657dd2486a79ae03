//! An independent check of a plan: it starts where it was asked to, every step obeys the abstraction's rules
//! (restated here, not taken from the successor function; travel is recomputed from the scene's coordinates), each
//! node's label is recomputed from the scene, and the label trace (after the trace observed before the plan's
//! start, for a plan made mid-task) satisfies the formula under the reference semantics of
//! [`crate::ltl::semantics`] (the DFA is not consulted).

use super::abstraction::{AbstractNode, Abstraction, ActionKind, Location};
use super::plan::Plan;
use crate::ltl::{CoSafe, semantics};
use crate::scene::{ObjectId, Scene, TaskBindings};

/// Why a plan is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VerifyError {
    #[error("the plan has no nodes")]
    Empty,
    #[error("node 0 is not the start the plan was asked to begin at")]
    WrongStart,
    #[error("node {index}: {reason}")]
    BadNode { index: usize, reason: String },
    #[error("step {index} → {}: {reason}", index + 1)]
    BadStep { index: usize, reason: String },
    #[error("node {index}: the plan says {claimed:?} hold, the scene says {actual:?}")]
    WrongLabel { index: usize, claimed: Vec<String>, actual: Vec<String> },
    #[error("the label trace does not satisfy the formula")]
    NotSatisfied,
    #[error("the plan claims cost {claimed}, its steps add up to {actual}")]
    CostMismatch { claimed: f64, actual: f64 },
}

/// Checks `plan`, made from the scene's start, against the scene, the bindings and the formula (module docs).
pub fn verify(scene: &Scene, bindings: &TaskBindings, formula: &CoSafe, plan: &Plan) -> Result<(), VerifyError> {
    let abstraction = Abstraction::new(scene);
    verify_from(&abstraction, bindings, formula, &abstraction.start(), &[], plan)
}

/// Checks `plan`, made from `start` in `abstraction` (its spots included), after the label trace `history` was
/// observed before `start` (its own label excluded): the plan's label trace must complete `history` to a trace
/// that satisfies the formula.
pub fn verify_from(
    abstraction: &Abstraction,
    bindings: &TaskBindings,
    formula: &CoSafe,
    start: &AbstractNode,
    history: &[Vec<String>],
    plan: &Plan,
) -> Result<(), VerifyError> {
    let scene = abstraction.scene();
    let first = plan.nodes.first().ok_or(VerifyError::Empty)?;
    if first.node != *start {
        return Err(VerifyError::WrongStart);
    }
    for (index, n) in plan.nodes.iter().enumerate() {
        check_node(abstraction, &n.node).map_err(|reason| VerifyError::BadNode { index, reason })?;
        let actual = label(scene, bindings, formula, &n.node);
        if actual != n.label {
            return Err(VerifyError::WrongLabel { index, claimed: n.label.clone(), actual });
        }
    }
    let mut cost = 0.0;
    for (index, pair) in plan.nodes.windows(2).enumerate() {
        cost += check_step(abstraction, &pair[0].node, &pair[1].node)
            .map_err(|reason| VerifyError::BadStep { index, reason })?;
    }
    if (cost - plan.cost).abs() > 1e-9 * cost.max(1.0) {
        return Err(VerifyError::CostMismatch { claimed: plan.cost, actual: cost });
    }
    let trace: Vec<Vec<String>> = history.iter().cloned().chain(plan.label_trace()).collect();
    if !semantics::satisfied_by_some_prefix(formula.nnf(), &trace) {
        return Err(VerifyError::NotSatisfied);
    }
    Ok(())
}

/// The formula's propositions that hold at `node`, in the formula's order.
fn label(scene: &Scene, bindings: &TaskBindings, formula: &CoSafe, node: &AbstractNode) -> Vec<String> {
    formula
        .formula()
        .atoms()
        .into_iter()
        .filter(|name| {
            bindings.get(name).is_some_and(|p| {
                node.object_location(p.object).region().is_some_and(|r| scene.region(r).label == p.label)
            })
        })
        .map(str::to_owned)
        .collect()
}

/// Why `node` cannot be a node of `abstraction`, if it cannot: two objects sharing a location (two at transit
/// among them), a held object not at transit, an object at a spot that is not its own or that the abstraction
/// does not have, or an action that does not match the gripper. [`super::plan_from`] checks its start with it.
pub(crate) fn check_node(abstraction: &Abstraction, node: &AbstractNode) -> Result<(), String> {
    let scene = abstraction.scene();
    let locations = node.object_locations();
    if locations.len() != scene.objects().len() {
        return Err(format!("the node has {} objects, the scene {}", locations.len(), scene.objects().len()));
    }
    for (i, a) in locations.iter().enumerate() {
        let name = &scene.objects()[i].name;
        if let Some(b) = locations[i + 1..].iter().position(|b| b == a) {
            return Err(format!("{name} and {} share a location", scene.objects()[i + 1 + b].name));
        }
        match *a {
            Location::Spot(o) if o.index() != i || abstraction.spot(o).is_none() => {
                return Err(format!("{name} lies at a spot that is not its own"));
            }
            Location::Region(r) if r.index() >= scene.regions().len() => {
                return Err(format!("{name} lies in a region the scene does not have"));
            }
            _ => {}
        }
    }
    // At most one object is at transit: two would share it.
    if locations.iter().position(|&l| l == Location::Transit) != node.held.map(ObjectId::index) {
        return Err("the object at transit must be the one held".into());
    }
    let holds = matches!(node.action, ActionKind::Grasp | ActionKind::Hold);
    if holds != node.held.is_some() {
        return Err(format!("a {:?} node must {} an object", node.action, if holds { "hold" } else { "not hold" }));
    }
    match node.end_effector {
        Location::Region(r) if r.index() >= scene.regions().len() => {
            Err("the end effector is at a region the scene does not have".into())
        }
        Location::Spot(o) if abstraction.spot(o).is_none() => {
            Err("the end effector is at a spot that is not there".into())
        }
        _ => Ok(()),
    }
}

/// End-effector travel between a location and the transit point, from the scene's coordinates.
fn leg(abstraction: &Abstraction, a: Location, b: Location) -> Result<f64, String> {
    let scene = abstraction.scene();
    let point = match (a, b) {
        (Location::Transit, other) | (other, Location::Transit) => match other {
            Location::Region(r) => scene.region(r).centre,
            Location::Spot(o) => abstraction.spot(o).ok_or("a move to a spot that is not there")?.centre,
            Location::Transit => return Err("a move must go between a location and transit".into()),
        },
        _ => return Err("a move must go between a location and transit".into()),
    };
    let t = scene.planner.transit;
    Ok(((point[0] - t[0]).powi(2) + (point[1] - t[1]).powi(2) + t[2].powi(2)).sqrt())
}

/// Does every object but `object` keep its location from `a` to `b`?
fn others_stay(scene: &Scene, a: &AbstractNode, b: &AbstractNode, object: ObjectId) -> bool {
    scene.object_ids().filter(|&o| o != object).all(|o| a.object_location(o) == b.object_location(o))
}

/// The cost of a legal step between two nodes that passed [`check_node`], or why it is illegal.
fn check_step(abstraction: &Abstraction, a: &AbstractNode, b: &AbstractNode) -> Result<f64, String> {
    use ActionKind::*;
    let scene = abstraction.scene();
    let same_objects = a.object_locations() == b.object_locations();
    let stays = a.end_effector == b.end_effector;
    match (a.action, b.action) {
        (Move, Move) | (Hold, Hold) => {
            if !same_objects || a.held != b.held {
                return Err("a move must not change the objects".into());
            }
            if let Location::Spot(o) = b.end_effector {
                let graspable = abstraction.spot(o).is_some_and(|s| s.graspable);
                if a.action == Hold || b.object_location(o) != Location::Spot(o) || !graspable {
                    return Err("a spot is entered only with an empty gripper, to grasp what lies there".into());
                }
            }
            leg(abstraction, a.end_effector, b.end_effector)
        }
        (Move, Grasp) => {
            let object = match a.end_effector {
                Location::Region(r) => a.object_at(r).ok_or("there is no object to grasp here")?,
                Location::Spot(o) if a.object_location(o) == Location::Spot(o) => {
                    if !abstraction.spot(o).is_some_and(|s| s.graspable) {
                        return Err("the object at this spot cannot be grasped".into());
                    }
                    o
                }
                _ => return Err("a grasp must happen where an object lies".into()),
            };
            // Both nodes passed `check_node`, so the object `b` holds is the one at transit.
            if !stays || b.held != Some(object) {
                return Err("a grasp must take the object lying here into the gripper".into());
            }
            if !others_stay(scene, a, b, object) {
                return Err("a grasp must not move other objects".into());
            }
            Ok(scene.planner.grasp_cost)
        }
        (Hold, Place) => {
            let region = a.end_effector.region().ok_or("a place must happen in a region")?;
            let object = a.held.ok_or("nothing is held")?;
            if a.object_at(region).is_some() {
                return Err("the region is occupied".into());
            }
            if !scene.object(object).fits(scene.region(region)) {
                return Err("the object does not fit the region".into());
            }
            if !stays || b.held.is_some() || b.object_location(object) != a.end_effector {
                return Err("a place must leave the held object here".into());
            }
            if !others_stay(scene, a, b, object) {
                return Err("a place must not move other objects".into());
            }
            Ok(scene.planner.place_cost)
        }
        (Grasp, Hold) | (Place, Move) => {
            if !stays || !same_objects {
                return Err("this step only changes the action".into());
            }
            Ok(0.0)
        }
        (from, to) => Err(format!("{from:?} → {to:?} is not an edge of the motion graph")),
    }
}
