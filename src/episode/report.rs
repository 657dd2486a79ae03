//! What an episode did: the report, its typed failures and its replans.

use super::contacts::ContactReport;
use crate::control::skills::Phase;
use crate::robot::Sides;
use crate::task::Action;

/// An action's number in an episode: counted over every action the episode starts (a replan's actions continue
/// the count, a retried grasp keeps its number). Held from 0 ([`ActionNumber::index`]); written and serialised
/// from 1, as users count (`action 3`, `--drop 3`, `"action": 3` in the JSON).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ActionNumber(usize);

impl ActionNumber {
    /// The action at `index` (0 for the first).
    pub const fn from_index(index: usize) -> ActionNumber {
        ActionNumber(index)
    }

    /// Action `n` as users count (1 for the first); `None` for 0.
    pub fn from_ordinal(n: usize) -> Option<ActionNumber> {
        n.checked_sub(1).map(ActionNumber)
    }

    /// From 0: the index into the episode's actions.
    pub const fn index(self) -> usize {
        self.0
    }

    /// From 1, as users count.
    pub const fn ordinal(self) -> usize {
        self.0 + 1
    }
}

impl std::fmt::Display for ActionNumber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.ordinal())
    }
}

impl serde::Serialize for ActionNumber {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(self.ordinal() as u64)
    }
}

/// A distance for a message: in mm to 0.1 mm, below that in µm (a knock limit can be set far below a millimetre).
fn small_distance(metres: f64) -> String {
    if metres >= 1e-4 { format!("{:.1} mm", metres * 1e3) } else { format!("{:.2} µm", metres * 1e6) }
}

/// A unit enum's name as its JSON spells it (`descend`, `close_gripper`): one name for a user to read in the text
/// and in the JSON.
fn snake_case<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(name)) => name,
        _ => unreachable!("a unit enum serialises to its name"),
    }
}

/// Why an episode failed. Serialised with a machine-readable `kind` beside the sentence (`text`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, thiserror::Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Failure {
    #[error("action {action} ({text}) timed out in its {phase} phase: {stopped}")]
    TimedOut {
        action: ActionNumber,
        text: String,
        phase: Phase,
        /// Where the arm stopped short of the phase's goal and what held it ("the arm came to rest with the tool
        /// 31 mm above its target height, joint `j2n6s300_joint_3` at its limit").
        stopped: String,
    },
    #[error(
        "action {action} ({text}): the grasp missed, no finger on {} touched the {object} (its centre at {:.3}, {:.3}, {:.3} m in the tool frame)",
        untouched.describe(), offset[0], offset[1], offset[2]
    )]
    GraspMissed { action: ActionNumber, text: String, object: String, untouched: Sides, offset: [f64; 3] },
    #[error(
        "action {action} ({text}): the {object} was knocked {} though no action moved it",
        small_distance(*displacement_m)
    )]
    Knocked { action: ActionNumber, text: String, object: String, displacement_m: f64 },
    #[error("action {action} ({text}): {object} slipped from the gripper")]
    ObjectLost { action: ActionNumber, text: String, object: String },
    #[error("the task can no longer be met: {reason}")]
    TaskUnsatisfiable { reason: String },
    #[error("no plan from the observed state: {reason}")]
    NoPlan { reason: String },
    #[error("the world left the plan once the replan limit ({limit}) was used up")]
    ReplanLimit { limit: usize },
    #[error("every action finished but the monitor does not accept the observed label trace")]
    NotAccepted,
    #[error("interrupted (SIGINT or SIGTERM) during action {action}")]
    Interrupted { action: ActionNumber },
}

impl Failure {
    /// The machine-readable kind (`timed_out`, `grasp_missed`, …), as in the JSON.
    pub fn kind(&self) -> &'static str {
        match self {
            Failure::TimedOut { .. } => "timed_out",
            Failure::GraspMissed { .. } => "grasp_missed",
            Failure::ObjectLost { .. } => "object_lost",
            Failure::Knocked { .. } => "knocked",
            Failure::TaskUnsatisfiable { .. } => "task_unsatisfiable",
            Failure::NoPlan { .. } => "no_plan",
            Failure::ReplanLimit { .. } => "replan_limit",
            Failure::NotAccepted => "not_accepted",
            Failure::Interrupted { .. } => "interrupted",
        }
    }
}

/// Serialises a failure as its tagged fields plus `text`.
fn failure_json<S: serde::Serializer>(failure: &Option<Failure>, s: S) -> Result<S::Ok, S::Error> {
    use serde::Serialize;
    match failure {
        None => s.serialize_none(),
        Some(f) => {
            let mut value = serde_json::to_value(f).map_err(serde::ser::Error::custom)?;
            value["text"] = f.to_string().into();
            value.serialize(s)
        }
    }
}

/// Why the episode replanned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReplanCause {
    /// The observed abstract state is not the one the plan expects.
    Deviation,
    /// A grasp missed (after its retry, or with its object gone).
    GraspMissed,
    /// The held object left the gripper.
    ObjectLost,
}

impl ReplanCause {
    /// As in the JSON: `deviation`, `grasp_missed`, `object_lost`.
    pub fn name(self) -> &'static str {
        match self {
            ReplanCause::Deviation => "deviation",
            ReplanCause::GraspMissed => "grasp_missed",
            ReplanCause::ObjectLost => "object_lost",
        }
    }
}

/// One replan.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Replan {
    pub cause: ReplanCause,
    /// Simulated time (s).
    pub time_s: f64,
    /// The action after which it happened (1-based; 0 before the first).
    pub after_action: usize,
    /// How the observed state differs from the planned one, one sentence each.
    pub differences: Vec<String>,
    /// Cost the old plan had left from where it expected to be.
    pub old_remaining_cost: f64,
    /// Cost of the new plan.
    pub new_cost: f64,
    /// Wall time of the planning (ms), when the episode was given a clock.
    pub planning_ms: Option<f64>,
    pub product_nodes: usize,
    /// The new plan's actions.
    pub plan: Vec<String>,
    /// The cost of each of them.
    pub action_costs: Vec<f64>,
    /// Which replan of the episode this is (1 for the first).
    pub number: usize,
}

/// An interference as it happened, or why it was skipped.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct InterferenceRecord {
    /// The action it was meant for.
    pub action: ActionNumber,
    pub text: String,
    /// Simulated time (s).
    pub time_s: f64,
    /// `None` when it happened; otherwise why it could not.
    pub skipped: Option<String>,
}

/// How an action ended.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Finished,
    TimedOut,
    GraspMissed,
    ObjectLost,
    Interrupted,
    Knocked,
}

impl Outcome {
    /// As in the JSON (`grasp_missed`), and as the failure kinds are named: the one name a user reads.
    pub fn name(self) -> String {
        snake_case(&self)
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct ActionReport {
    /// What ran (not in the JSON, which has `text`).
    #[serde(skip)]
    pub action: Action,
    pub text: String,
    /// The action finished as planned.
    pub completed: bool,
    pub outcome: Outcome,
    /// A missed grasp was retried from a fresh approach.
    pub retried: bool,
    pub duration_s: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct FinalObject {
    pub name: String,
    /// The region it rests in, if any.
    pub region: Option<String>,
    /// In the gripper when the episode ended (a failed episode can end holding a cuboid).
    pub held: bool,
    pub position: [f64; 3],
    pub yaw: f64,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct QpStats {
    pub ticks: usize,
    pub solved: usize,
    pub infeasible: usize,
    pub failed: usize,
    pub mean_iterations: f64,
    /// Clarabel's own timing (setup and solve).
    pub mean_solver_time_us: f64,
    pub max_solver_time_us: f64,
}

/// What an episode did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EpisodeReport {
    /// The monitor accepts and no failure stopped the episode.
    pub success: bool,
    /// The runtime monitor's DFA accepts the observed label trace.
    pub accepted: bool,
    /// Why it failed, when it did.
    #[serde(serialize_with = "failure_json")]
    pub failure: Option<Failure>,
    /// Every action the episode started, in order.
    pub actions: Vec<ActionReport>,
    pub replans: Vec<Replan>,
    pub interferences: Vec<InterferenceRecord>,
    /// The labels observed after each plan node, as the monitor read them.
    pub observed_trace: Vec<Vec<String>>,
    pub dfa_states: Vec<u32>,
    pub final_objects: Vec<FinalObject>,
    /// Smallest safety clearance over the run (m).
    pub min_constraint_distance_m: f64,
    /// What the hand touched ([`super::contacts`]).
    pub contacts: ContactReport,
    pub qp: QpStats,
    pub sim_time_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_failure() -> Vec<Failure> {
        let text = "grasp meat at prep".to_string();
        vec![
            Failure::TimedOut {
                action: ActionNumber::from_ordinal(2).unwrap(),
                text: text.clone(),
                phase: Phase::Descend,
                stopped: "the arm came to rest with the tool 31 mm above its target height".into(),
            },
            Failure::GraspMissed {
                action: ActionNumber::from_ordinal(2).unwrap(),
                text: text.clone(),
                object: "meat".into(),
                untouched: Sides { positive: true, negative: false },
                offset: [0.01, 0.0, 0.02],
            },
            Failure::Knocked {
                action: ActionNumber::from_ordinal(3).unwrap(),
                text: text.clone(),
                object: "pen".into(),
                displacement_m: 0.0123,
            },
            Failure::ObjectLost { action: ActionNumber::from_ordinal(3).unwrap(), text, object: "meat".into() },
            Failure::TaskUnsatisfiable { reason: "salad fell off the table".into() },
            Failure::NoPlan { reason: "book lies on its side".into() },
            Failure::ReplanLimit { limit: 3 },
            Failure::NotAccepted,
            Failure::Interrupted { action: ActionNumber::from_ordinal(4).unwrap() },
        ]
    }

    #[derive(serde::Serialize)]
    struct WithFailure {
        #[serde(serialize_with = "failure_json")]
        failure: Option<Failure>,
    }

    #[test]
    fn every_failure_kind_is_its_json_tag_and_the_json_carries_its_fields_and_sentence() {
        let failures = every_failure();
        let kinds: std::collections::BTreeSet<&str> = failures.iter().map(Failure::kind).collect();
        assert_eq!(kinds.len(), failures.len(), "kinds are distinct");
        for f in failures {
            let json = serde_json::to_value(WithFailure { failure: Some(f.clone()) }).unwrap();
            let failure = &json["failure"];
            assert_eq!(failure["kind"], f.kind(), "{f:?}");
            assert_eq!(failure["text"], f.to_string(), "{f:?}");
        }
        let knocked = serde_json::to_value(WithFailure { failure: Some(every_failure()[2].clone()) }).unwrap();
        assert_eq!(knocked["failure"]["object"], "pen");
        assert_eq!(knocked["failure"]["displacement_m"], 0.0123);
        assert_eq!(
            knocked["failure"]["text"],
            "action 3 (grasp meat at prep): the pen was knocked 12.3 mm though no action moved it"
        );
        // Below a tenth of a millimetre (a --knock-limit of 1e-6), in µm rather than "0.0 mm".
        assert_eq!(small_distance(4.96e-6), "4.96 µm");
        assert_eq!(small_distance(1e-4), "0.1 mm");
        assert_eq!(serde_json::to_string(&WithFailure { failure: None }).unwrap(), r#"{"failure":null}"#);
    }

    #[test]
    fn outcomes_and_phases_read_in_the_text_as_in_the_json() {
        assert_eq!(Outcome::GraspMissed.name(), "grasp_missed");
        assert_eq!(serde_json::to_value(Outcome::TimedOut).unwrap(), Outcome::TimedOut.name());
        let timed_out = &every_failure()[0];
        assert_eq!(
            timed_out.to_string(),
            "action 2 (grasp meat at prep) timed out in its descend phase: the arm came to rest with the tool 31 mm above its target height"
        );
        use Phase::*;
        for phase in [Rise, Via, Enter, Descend, CloseGripper, OpenGripper, Settle] {
            assert_eq!(phase.to_string(), snake_case(&phase), "{phase:?}");
        }
    }

    #[test]
    fn every_replan_cause_is_named_as_in_the_json() {
        for cause in [ReplanCause::Deviation, ReplanCause::GraspMissed, ReplanCause::ObjectLost] {
            assert_eq!(serde_json::to_value(cause).unwrap(), cause.name());
        }
        assert_eq!(ReplanCause::GraspMissed.name(), "grasp_missed");
    }
}
