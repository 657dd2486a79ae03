//! A plan: the product path found by the search, the actions it stands for, and its label trace.

use super::abstraction::{AbstractNode, ActionKind, Location};
use super::search::{Labeller, SearchStats};
use crate::ltl::{Dfa, StateId};
use crate::scene::{ObjectId, RegionId, Scene};

/// One node of the plan's path.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanNode {
    pub node: AbstractNode,
    /// The DFA state after reading this node's label.
    pub dfa_state: StateId,
    /// The propositions that hold at this node (`L(v)`), by name.
    pub label: Vec<String>,
}

/// What the robot does between plan nodes. A move to `Transit` followed by a move to a region is one action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Move the empty gripper.
    Move { to: Location },
    /// Close the gripper on `object`, lying `at` a region or at its own spot.
    Grasp { object: ObjectId, at: Location },
    /// Move while holding `object`.
    Carry { object: ObjectId, to: Location },
    /// Open the gripper over `region`, leaving `object` there.
    Place { object: ObjectId, region: RegionId },
}

impl Action {
    /// "move to prep", "grasp meat at prep", "carry meat to heat", "place meat at heat".
    pub fn describe(&self, scene: &Scene) -> String {
        match self {
            Action::Move { to } => format!("move to {}", to.describe(scene)),
            Action::Grasp { object, at } => format!("grasp {} at {}", scene.object(*object).name, at.describe(scene)),
            Action::Carry { object, to } => format!("carry {} to {}", scene.object(*object).name, to.describe(scene)),
            Action::Place { object, region } => {
                format!("place {} at {}", scene.object(*object).name, scene.region(*region).name)
            }
        }
    }
}

/// An action and the plan nodes it covers: it starts at `nodes[from]` and ends at `nodes[to]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlannedAction {
    pub action: Action,
    pub from: usize,
    pub to: usize,
}

/// A plan found by [`super::plan`] or [`super::plan_from`].
#[derive(Clone, Debug)]
pub struct Plan {
    /// The path; `nodes[0]` is the start the plan was made from.
    pub nodes: Vec<PlanNode>,
    /// Sum of edge costs: end-effector travel (m) plus the grasp and place constants.
    pub cost: f64,
    pub actions: Vec<PlannedAction>,
    pub stats: SearchStats,
    /// `costs[i]`: the cost of the path up to `nodes[i]`.
    pub costs: Vec<f64>,
}

impl Plan {
    pub(crate) fn new(
        labeller: &Labeller,
        dfa: &Dfa,
        path: Vec<(AbstractNode, StateId, f64)>,
        stats: SearchStats,
    ) -> Plan {
        let costs: Vec<f64> = path.iter().map(|(_, _, c)| *c).collect();
        let cost = *costs.last().expect("a path has its start node");
        let nodes = path
            .into_iter()
            .map(|(node, dfa_state, _)| {
                let label = dfa.names(labeller.letter(&node));
                PlanNode { node, dfa_state, label }
            })
            .collect::<Vec<_>>();
        let actions = derive_actions(&nodes);
        Plan { nodes, cost, actions, stats, costs }
    }

    /// The label trace `L(v0) … L(vn)`.
    pub fn label_trace(&self) -> Vec<Vec<String>> {
        self.nodes.iter().map(|n| n.label.clone()).collect()
    }

    /// Where every object is at the end.
    pub fn final_locations(&self) -> &[Location] {
        self.nodes.last().expect("a plan has its start node").node.object_locations()
    }
}

/// One action per abstraction edge that does something (GRASP→HOLD and PLACE→MOVE only change the action), then a
/// move or carry to `Transit` merged with the move or carry to a region right after it.
fn derive_actions(nodes: &[PlanNode]) -> Vec<PlannedAction> {
    let mut actions: Vec<PlannedAction> = Vec::new();
    for (i, pair) in nodes.windows(2).enumerate() {
        let (a, b) = (&pair[0].node, &pair[1].node);
        let action = match (a.action, b.action) {
            (ActionKind::Move, ActionKind::Move) => Action::Move { to: b.end_effector },
            (ActionKind::Move, ActionKind::Grasp) => {
                Action::Grasp { object: b.held.expect("GRASP holds an object"), at: a.end_effector }
            }
            (ActionKind::Hold, ActionKind::Hold) => {
                Action::Carry { object: a.held.expect("HOLD holds an object"), to: b.end_effector }
            }
            (ActionKind::Hold, ActionKind::Place) => Action::Place {
                object: a.held.expect("HOLD holds an object"),
                region: a.end_effector.region().expect("places happen in regions"),
            },
            _ => {
                if let Some(last) = actions.last_mut() {
                    last.to = i + 1;
                }
                continue;
            }
        };
        let merged = match (actions.last(), action) {
            (Some(last), Action::Move { to }) if last.action == Action::Move { to: Location::Transit } => {
                Some(Action::Move { to })
            }
            (Some(last), Action::Carry { object, to })
                if last.action == (Action::Carry { object, to: Location::Transit }) =>
            {
                Some(Action::Carry { object, to })
            }
            _ => None,
        };
        match (merged, actions.last_mut()) {
            (Some(action), Some(last)) => {
                last.action = action;
                last.to = i + 1;
            }
            _ => actions.push(PlannedAction { action, from: i, to: i + 1 }),
        }
    }
    actions
}
