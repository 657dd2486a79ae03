//! Task planning: the manipulation abstraction, its product with the task's DFA, the shortest plan, and a verifier
//! (Pereira & Adorno §III; He, Lahijanian, Kavraki & Vardi 2015).
//!
//! * [`abstraction`]: nodes `(action, end-effector location, held object, object locations)`, generated on demand;
//!   edge costs are end-effector travel plus a constant per grasp and place.
//! * [`search`]: the product with the DFA searched lazily by Dijkstra or A* ([`plan`]).
//! * [`plan`](mod@plan): the path, its actions ("grasp meat at prep") and label trace.
//! * [`verify`](mod@verify): an independent check against the rules and the reference semantics.

pub mod abstraction;
mod diagnose;
mod heuristic;
pub mod plan;
pub mod search;
pub mod verify;

pub use abstraction::{AbstractNode, Abstraction, ActionKind, Location, Spot};
pub use plan::{Action, Plan, PlanNode, PlannedAction};
pub(crate) use search::Labeller;
pub use search::{HeuristicCache, PlanOptions, Search, SearchStats, Start, plan, plan_from, plan_from_with};
pub use verify::{VerifyError, verify, verify_from};

fn no_plan(explored: usize, reason: &Option<String>) -> String {
    if let Some(reason) = reason {
        format!("no plan: {reason} (explored {explored} product nodes)")
    } else if explored == 0 {
        "no plan: the start already rules the task out (reading it leaves the DFA no way to accept: the formula \
         is unsatisfiable, or asks of the start what does not hold there)"
            .to_string()
    } else {
        format!("no plan: no reachable state of the scene satisfies the task (explored {explored} product nodes)")
    }
}

/// Errors of planning. "No plan" is an error that says how much was explored.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// `explored` is 0 when the start itself leaves the DFA no way to accept; `reason` is the likely cause, when
    /// the analysis of [`diagnose`] finds one (more objects wanted at a label than it has regions, …).
    #[error("{}", no_plan(*explored, reason))]
    NoPlan { explored: usize, settled: usize, reason: Option<String> },
    #[error("proposition `{name}` of the DFA has no binding")]
    UnboundProposition { name: String },
    #[error("cannot plan from this start: {reason}")]
    InvalidStart { reason: String },
    #[error(
        "the search explored {explored} product nodes, its budget (--max-nodes {max}), without finding a plan: try {}a scene with fewer objects or regions, or a larger --max-nodes",
        if *.search == Search::Dijkstra { "--search astar, " } else { "" }
    )]
    Budget { explored: usize, max: usize, search: Search },
    #[error("the task's DFA has {states} states; the product search packs at most {max}")]
    DfaTooLarge { states: usize, max: usize },
}
