//! An independent check of a plan: every step obeys the abstraction's rules (restated here, not taken from the
//! successor function), each node's label is recomputed from the scene, and the label trace satisfies the formula
//! under the reference semantics of [`crate::ltl::semantics`] (the DFA is not consulted).

use super::abstraction::{AbstractNode, Abstraction, ActionKind, Location};
use super::plan::Plan;
use crate::ltl::{CoSafe, semantics};
use crate::scene::{ObjectId, Scene, TaskBindings};

/// Why a plan is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VerifyError {
    #[error("the plan has no nodes")]
    Empty,
    #[error("node 0 is not the start node (MOVE at transit, empty gripper, objects in their start regions)")]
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

/// Checks `plan` against the scene, the bindings and the formula (module docs).
pub fn verify(scene: &Scene, bindings: &TaskBindings, formula: &CoSafe, plan: &Plan) -> Result<(), VerifyError> {
    let abstraction = Abstraction::new(scene);
    let first = plan.nodes.first().ok_or(VerifyError::Empty)?;
    if first.node != abstraction.start() {
        return Err(VerifyError::WrongStart);
    }
    for (index, n) in plan.nodes.iter().enumerate() {
        check_node(scene, &n.node).map_err(|reason| VerifyError::BadNode { index, reason })?;
        let actual = label(scene, bindings, formula, &n.node);
        if actual != n.label {
            return Err(VerifyError::WrongLabel { index, claimed: n.label.clone(), actual });
        }
    }
    let mut cost = 0.0;
    for (index, pair) in plan.nodes.windows(2).enumerate() {
        cost += check_step(scene, &abstraction, &pair[0].node, &pair[1].node)
            .map_err(|reason| VerifyError::BadStep { index, reason })?;
    }
    if (cost - plan.cost).abs() > 1e-9 * cost.max(1.0) {
        return Err(VerifyError::CostMismatch { claimed: plan.cost, actual: cost });
    }
    if !semantics::satisfied_by_some_prefix(formula.nnf(), &plan.label_trace()) {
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

fn check_node(scene: &Scene, node: &AbstractNode) -> Result<(), String> {
    let locations = node.object_locations();
    for (i, a) in locations.iter().enumerate() {
        if let Some(b) = locations[i + 1..].iter().position(|b| b == a) {
            let (first, second) = (&scene.objects()[i].name, &scene.objects()[i + 1 + b].name);
            return Err(format!("{first} and {second} share a location"));
        }
    }
    let at_transit: Vec<usize> = (0..locations.len()).filter(|&i| locations[i] == Location::Transit).collect();
    if at_transit.len() > 1 {
        return Err("two objects are at transit (in the gripper)".into());
    }
    if at_transit.first().map(|&i| scene.objects()[i].name.as_str()) != node.held.map(|o| scene.object(o).name.as_str())
    {
        return Err("the object at transit must be the one held".into());
    }
    let holds = matches!(node.action, ActionKind::Grasp | ActionKind::Hold);
    if holds != node.held.is_some() {
        return Err(format!("a {:?} node must {} an object", node.action, if holds { "hold" } else { "not hold" }));
    }
    Ok(())
}

/// Does every object but `object` keep its location from `a` to `b`?
fn others_stay(scene: &Scene, a: &AbstractNode, b: &AbstractNode, object: ObjectId) -> bool {
    scene.object_ids().filter(|&o| o != object).all(|o| a.object_location(o) == b.object_location(o))
}

/// The cost of a legal step, or why it is illegal.
fn check_step(scene: &Scene, abstraction: &Abstraction, a: &AbstractNode, b: &AbstractNode) -> Result<f64, String> {
    use ActionKind::*;
    let same_objects = a.object_locations() == b.object_locations();
    let star_move = (a.end_effector == Location::Transit) != (b.end_effector == Location::Transit);
    let stays = a.end_effector == b.end_effector;
    match (a.action, b.action) {
        (Move, Move) | (Hold, Hold) => {
            if !star_move {
                return Err("a move must go between a region and transit".into());
            }
            if !same_objects || a.held != b.held {
                return Err("a move must not change the objects".into());
            }
            Ok(abstraction.travel(a.end_effector, b.end_effector))
        }
        (Move, Grasp) => {
            let region = a.end_effector.region().ok_or("a grasp must happen in a region")?;
            let object = a.object_at(region).ok_or("there is no object to grasp here")?;
            if !stays || b.held != Some(object) || b.object_location(object) != Location::Transit {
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
