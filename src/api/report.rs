//! The JSON objects front ends hand out: `dfa --json` ([`DfaReport`]), `plan --json` ([`PlanReport`]) and
//! `run --json` ([`RunReport`]); a batch's lines and summary are [`crate::batch::EpisodeLine`] and
//! [`crate::batch::Summary`]. Each is defined once here, so the CLI and the Python package give the same objects.
//!
//! The keys of these objects are in alphabetical order at every level (as the CLI has always printed them): the
//! struct fields are declared in that order, and [`RunReport`], which adds keys to the episode's report, is
//! serialised through a `serde_json` map (sorted).

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use super::{Planned, Problem, Translation, micros};
use crate::episode::{EpisodeReport, PlacementCheck};
use crate::ltl::export;
use crate::scene::Scene;
use crate::task::{Action, Location, Plan, Search};

/// What `dfa --json` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DfaReport {
    pub accepting_states: usize,
    /// The DOT text, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dot: Option<String>,
    pub edges: usize,
    pub formula: String,
    /// The HOA v1 text, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hoa: Option<String>,
    pub propositions: Vec<String>,
    pub states: usize,
    pub translate_us: f64,
}

/// An export of a DFA.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DfaFormat {
    Dot,
    Hoa,
}

impl Translation {
    /// The DFA in `format` (DOT or HOA v1), labelled with the formula.
    pub fn export(&self, format: DfaFormat) -> String {
        match format {
            DfaFormat::Dot => export::to_dot(&self.dfa, &self.formula),
            DfaFormat::Hoa => export::to_hoa(&self.dfa, &self.formula),
        }
    }

    /// The report of `dfa --json`, with the export `format` asks for.
    pub fn report(&self, format: Option<DfaFormat>) -> DfaReport {
        let stats = self.dfa.stats();
        let text = |f: DfaFormat| (format == Some(f)).then(|| self.export(f));
        DfaReport {
            accepting_states: stats.accepting_states,
            dot: text(DfaFormat::Dot),
            edges: stats.edges,
            formula: self.formula.clone(),
            hoa: text(DfaFormat::Hoa),
            propositions: self.dfa.propositions().to_vec(),
            states: stats.states,
            translate_us: micros(self.time),
        }
    }
}

/// One action of a plan, as `plan --json` lists it. Locations are region names, or `gripper` for transit.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Step {
    Carry { object: String, text: String, to: String },
    Grasp { object: String, region: String, text: String },
    Move { text: String, to: String },
    Place { object: String, region: String, text: String },
}

impl Step {
    /// The action in words: `grasp meat at prep`.
    pub fn text(&self) -> &str {
        match self {
            Step::Carry { text, .. }
            | Step::Grasp { text, .. }
            | Step::Move { text, .. }
            | Step::Place { text, .. } => text,
        }
    }

    pub fn of(scene: &Scene, action: &Action) -> Step {
        let text = action.describe(scene);
        let object = |o| scene.object(o).name.clone();
        match *action {
            Action::Move { to } => Step::Move { text, to: location_name(scene, to) },
            Action::Grasp { object: o, at } => {
                Step::Grasp { object: object(o), region: location_name(scene, at), text }
            }
            Action::Carry { object: o, to } => Step::Carry { object: object(o), text, to: location_name(scene, to) },
            Action::Place { object: o, region } => {
                Step::Place { object: object(o), region: scene.region(region).name.clone(), text }
            }
        }
    }
}

/// A location's name in reports: its region, an object's spot, or `gripper` for transit.
pub fn location_name(scene: &Scene, location: Location) -> String {
    match location {
        Location::Transit => "gripper".to_string(),
        other => other.describe(scene),
    }
}

/// Where the plan leaves each object, by name.
pub fn final_locations(scene: &Scene, plan: &Plan) -> BTreeMap<String, String> {
    scene
        .object_ids()
        .map(|o| (scene.object(o).name.clone(), location_name(scene, plan.final_locations()[o.index()])))
        .collect()
}

/// What `plan --json` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanReport {
    /// The plan's last node is accepting in the DFA.
    pub accepted: bool,
    pub cost: f64,
    /// The DFA state after each plan node.
    pub dfa_states: Vec<u32>,
    pub final_locations: BTreeMap<String, String>,
    /// The labels true at each plan node.
    pub label_trace: Vec<Vec<String>>,
    /// How many abstraction nodes the plan visits.
    pub nodes: usize,
    pub scene: String,
    pub search: Search,
    pub stats: PlanStats,
    pub steps: Vec<Step>,
    pub task: String,
    /// The plan passed the independent verifier (always true: a plan that does not is an error).
    pub verified: bool,
}

/// The figures of `plan --json`'s `stats`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanStats {
    /// Reachable abstraction nodes, when counted (`--full-abstraction`).
    pub abstraction_nodes: Option<usize>,
    pub dfa_edges: usize,
    pub dfa_states: usize,
    pub dfa_us: f64,
    pub memory_bytes: usize,
    pub plan_us: f64,
    pub product_nodes_generated: usize,
    pub product_nodes_settled: usize,
    pub search_us: f64,
}

impl Planned {
    /// The report of `plan --json`.
    pub fn report(&self, problem: &Problem) -> PlanReport {
        let (scene, plan) = (&problem.scene, &self.plan);
        let dfa_stats = self.dfa.stats();
        PlanReport {
            accepted: plan.nodes.last().is_some_and(|n| self.dfa.is_accepting(n.dfa_state)),
            cost: plan.cost,
            dfa_states: plan.nodes.iter().map(|n| n.dfa_state.0).collect(),
            final_locations: final_locations(scene, plan),
            label_trace: plan.label_trace(),
            nodes: plan.nodes.len(),
            scene: scene.name.clone(),
            search: self.search,
            stats: PlanStats {
                abstraction_nodes: self.abstraction_nodes,
                dfa_edges: dfa_stats.edges,
                dfa_states: dfa_stats.states,
                dfa_us: micros(self.dfa_time),
                memory_bytes: plan.stats.memory_bytes,
                plan_us: micros(self.dfa_time + self.search_time),
                product_nodes_generated: plan.stats.product_nodes_generated,
                product_nodes_settled: plan.stats.product_nodes_settled,
                search_us: micros(self.search_time),
            },
            steps: plan.actions.iter().map(|a| Step::of(scene, &a.action)).collect(),
            task: problem.task.name.clone(),
            verified: true,
        }
    }
}

/// What `run --json` prints: the episode's report (its keys at the top level) with the run's own.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub task: String,
    pub episode: EpisodeReport,
    /// Actions of the first plan.
    pub plan_length: usize,
    /// Translation and search of the first plan (s).
    pub planning_time_s: f64,
    /// The episode, wall clock (s).
    pub wall_time_s: f64,
    /// The recording, when one was written.
    pub recording: Option<PathBuf>,
    pub recording_bytes: Option<u64>,
    /// The comparison with the golden, when one was given.
    pub golden: Option<Vec<PlacementCheck>>,
    /// The batch episode seed replayed (`run --seed`), when one was given.
    pub seed: Option<u64>,
    /// What was drawn from that seed (as a batch line's `randomization`).
    pub randomization: Option<crate::batch::Draw>,
}

impl RunReport {
    /// Simulated seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        self.episode.sim_time_s / self.wall_time_s
    }

    /// Every object lies where the golden says (true without a golden).
    pub fn golden_ok(&self) -> bool {
        self.golden.as_ref().is_none_or(|checks| checks.iter().all(|c| c.ok))
    }

    /// The report as a JSON value: the episode's report, `final_objects` by name, and the run's keys.
    pub fn to_json(&self) -> serde_json::Result<serde_json::Value> {
        let finals: serde_json::Map<String, serde_json::Value> = (self.episode.final_objects.iter())
            .map(|o| {
                let placement =
                    serde_json::json!({"region": o.region, "held": o.held, "position": o.position, "yaw": o.yaw});
                (o.name.clone(), placement)
            })
            .collect();
        let mut value = serde_json::to_value(&self.episode)?;
        value["task"] = self.task.clone().into();
        value["final_objects"] = finals.into();
        value["plan_length"] = self.plan_length.into();
        value["planning_time_s"] = self.planning_time_s.into();
        value["wall_time_s"] = self.wall_time_s.into();
        value["real_time_factor"] = self.real_time_factor().into();
        value["recording"] = self.recording.as_ref().map(|p| p.display().to_string()).into();
        value["recording_bytes"] = self.recording_bytes.into();
        if let Some(checks) = &self.golden {
            value["golden"] = serde_json::to_value(checks)?;
        }
        if let (Some(seed), Some(draw)) = (self.seed, &self.randomization) {
            value["seed"] = seed.into();
            value["randomization"] = serde_json::to_value(draw)?;
        }
        Ok(value)
    }
}

impl Serialize for RunReport {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.to_json().map_err(serde::ser::Error::custom)?.serialize(serializer)
    }
}
