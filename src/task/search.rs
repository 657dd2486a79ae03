//! The product `P = R × A_φ`, built lazily and searched by Dijkstra or A* (Pereira & Adorno §III-C).
//!
//! A product node is `(v, z)`; `(v, z) → (v', z')` is an edge iff `v → v'` is an abstraction edge and
//! `z' = δ(z, L(v'))`. [`plan`] starts at `(v0, δ(z0, L(v0)))`, so the plan's label trace includes its first
//! node; [`plan_from`] starts at any `(v, z)` given (an observed node and the runtime monitor's DFA state, which
//! has read `L(v)` already). The search stops when it settles a node whose `z` accepts. Nodes whose `z` is the rejecting sink are never
//! generated. Only nodes the search touches exist: each is a packed key in a hash map and a record in a vector.
//!
//! **A\* heuristic.** The costs-to-go of a relaxed problem over DFA states and letters ([`super::heuristic`]).
//! When that problem is too large to build, a weaker one: from `z` the DFA needs at least `d = distance_to_accepting(z)` more letters, one per edge.
//! Edges out of `GRASP` and `PLACE` nodes cost 0 and lead to `HOLD`/`MOVE` nodes, whose every out-edge costs at least
//! `c`, the cheapest positive edge cost; so among the next `d` edges at least `⌈d/2⌉` cost `≥ c` from a
//! `MOVE`/`HOLD` node and `⌊d/2⌋` from a `GRASP`/`PLACE` node. `h = c · that count` is admissible and consistent
//! (it drops by at most `c` along a positive edge and not at all along a zero one). A node that gets cheaper after
//! it was settled is reopened, so A* returns a plan as cheap as Dijkstra's with either heuristic.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::collections::hash_map::Entry as MapEntry;

use rustc_hash::FxHashMap;

use super::Error;
use super::abstraction::{AbstractNode, Abstraction, NODE_KEY_BITS, NodeKey};
use super::heuristic::{RelaxedCosts, edge_count_estimate};
use super::plan::Plan;
use crate::ltl::{Dfa, Letter, StateId};
use crate::scene::{Scene, TaskBindings};

/// The search algorithm of [`plan`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Search {
    /// Uniform-cost search, as in the paper.
    Dijkstra,
    /// A* with the heuristic of the module docs (default): the same cost, a fraction of the nodes.
    #[default]
    AStar,
}

impl Search {
    /// As the CLI and the JSON spell it: `dijkstra`, `astar`.
    pub fn name(self) -> &'static str {
        match self {
            Search::Dijkstra => "dijkstra",
            Search::AStar => "astar",
        }
    }
}

/// Options of [`plan`].
#[derive(Clone, Copy, Debug)]
pub struct PlanOptions {
    /// Default: [`Search::AStar`].
    pub search: Search,
    /// The search stops with [`Error::Budget`] once it has generated this many product nodes (at most
    /// 2^32 - 1 count: node ids are 32-bit). Default 50 000 000 (about 3 GB of tables).
    pub max_nodes: usize,
    /// Called with the search's figures so far every [`PROGRESS_EVERY`] settled nodes (a long search shows it is
    /// alive). Default none.
    pub progress: Option<fn(&SearchStats)>,
}

/// How many settled product nodes pass between two [`PlanOptions::progress`] calls.
pub const PROGRESS_EVERY: usize = 1 << 18;

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions { search: Search::AStar, max_nodes: 50_000_000, progress: None }
    }
}

impl PlanOptions {
    /// The defaults with `search`.
    pub fn with(search: Search) -> PlanOptions {
        PlanOptions { search, ..PlanOptions::default() }
    }
}

/// What the search did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SearchStats {
    /// Product nodes created (reached at least once).
    pub product_nodes_generated: usize,
    /// Product nodes expanded with their final cost.
    pub product_nodes_settled: usize,
    /// Bytes held by the search's tables at the end (records, index, queue), from their capacities.
    pub memory_bytes: usize,
}

/// Each proposition's letter bit for an object lying in a region: `bits[object][region]`.
#[derive(Clone, Debug)]
pub(crate) struct Labeller {
    pub(crate) bits: Vec<Vec<u32>>,
}

impl Labeller {
    pub(crate) fn new(scene: &Scene, bindings: &TaskBindings, dfa: &Dfa) -> Result<Labeller, Error> {
        let mut bits = vec![vec![0u32; scene.regions().len()]; scene.objects().len()];
        for (i, name) in dfa.propositions().iter().enumerate() {
            let p = bindings.get(name).ok_or_else(|| Error::UnboundProposition { name: name.clone() })?;
            for r in scene.region_ids() {
                if scene.region(r).label == p.label {
                    bits[p.object.index()][r.index()] |= 1 << i;
                }
            }
        }
        Ok(Labeller { bits })
    }

    /// `L(v)`: the propositions `(o, l)` with object `o` in a region labelled `l`.
    pub(crate) fn letter(&self, node: &AbstractNode) -> Letter {
        let mut bits = 0;
        for (o, location) in node.object_locations().iter().enumerate() {
            if let Some(r) = location.region() {
                bits |= self.bits[o][r.index()];
            }
        }
        Letter(bits)
    }
}

struct Record {
    key: u128,
    cost: f64,
    parent: u32,
    settled: bool,
}

const NO_PARENT: u32 = u32::MAX;

/// An entry of a `BinaryHeap` (a max-heap) that pops the lowest priority first, the lowest item among ties (the
/// oldest record, in the search).
#[derive(PartialEq)]
pub(crate) struct MinFirst<T> {
    pub(crate) priority: f64,
    pub(crate) item: T,
}

impl<T: Ord> Eq for MinFirst<T> {}

impl<T: Ord> Ord for MinFirst<T> {
    fn cmp(&self, other: &Self) -> Ordering {
        other.priority.total_cmp(&self.priority).then_with(|| other.item.cmp(&self.item))
    }
}

impl<T: Ord> PartialOrd for MinFirst<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The search's queue entry: a record's priority (cost, plus the heuristic under A*).
type Entry = MinFirst<u32>;

const NODE_MASK: u128 = (1 << NODE_KEY_BITS) - 1;

fn product_key(node: NodeKey, z: StateId) -> u128 {
    node.0 | (z.0 as u128) << NODE_KEY_BITS
}

/// Where a plan starts: a node of the abstraction and the DFA state after reading that node's label.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    pub node: AbstractNode,
    pub dfa_state: StateId,
}

/// The shortest plan from the scene's start to a node whose DFA state accepts (module docs).
pub fn plan(scene: &Scene, bindings: &TaskBindings, dfa: &Dfa, options: &PlanOptions) -> Result<Plan, Error> {
    let abstraction = Abstraction::new(scene);
    let labeller = Labeller::new(scene, bindings, dfa)?;
    let node = abstraction.start();
    let start = Start { node, dfa_state: dfa.step(dfa.start(), labeller.letter(&node)) };
    search(&abstraction, &labeller, dfa, start, options, &mut HeuristicCache::default())
}

/// The shortest plan from `start` (any valid node of `abstraction`, e.g. an observed one, with spots) to a node
/// whose DFA state accepts. A start whose DFA state accepts gives a plan of no actions.
pub fn plan_from(
    abstraction: &Abstraction,
    bindings: &TaskBindings,
    dfa: &Dfa,
    start: Start,
    options: &PlanOptions,
) -> Result<Plan, Error> {
    plan_from_with(abstraction, bindings, dfa, start, options, &mut HeuristicCache::default())
}

/// The A* heuristic's relaxed costs ([`super::heuristic`]), kept across the plans of one task (bindings and DFA)
/// on one scene, as an episode's replans are: they depend on the abstraction only through its shortest
/// location–transit leg, so they are built again only when that changes (a spot nearer transit than every
/// region). Replans from observed states would otherwise rebuild the same table each time.
#[derive(Default)]
pub struct HeuristicCache {
    /// The leg the costs were built for, and the costs (`None`: too large to build, the weaker estimate serves).
    built: Option<(f64, Option<RelaxedCosts>)>,
}

impl HeuristicCache {
    /// The relaxed costs for an abstraction whose shortest leg is `leg`.
    fn costs(&mut self, scene: &Scene, dfa: &Dfa, bits: &[Vec<u32>], leg: f64) -> Option<&RelaxedCosts> {
        if !matches!(self.built, Some((built, _)) if built == leg) {
            self.built = Some((leg, RelaxedCosts::build(scene, dfa, bits, leg)));
        }
        self.built.as_ref().and_then(|(_, costs)| costs.as_ref())
    }
}

/// [`plan_from`] with the heuristic's costs kept in `cache` (which must serve only this scene, bindings and DFA).
pub fn plan_from_with(
    abstraction: &Abstraction,
    bindings: &TaskBindings,
    dfa: &Dfa,
    start: Start,
    options: &PlanOptions,
    cache: &mut HeuristicCache,
) -> Result<Plan, Error> {
    super::verify::check_node(abstraction, &start.node).map_err(|reason| Error::InvalidStart { reason })?;
    if start.dfa_state.index() >= dfa.state_count() {
        return Err(Error::InvalidStart { reason: format!("the DFA has no state {}", start.dfa_state.0) });
    }
    let labeller = Labeller::new(abstraction.scene(), bindings, dfa)?;
    search(abstraction, &labeller, dfa, start, options, cache)
}

fn search(
    abstraction: &Abstraction,
    labeller: &Labeller,
    dfa: &Dfa,
    start: Start,
    options: &PlanOptions,
    cache: &mut HeuristicCache,
) -> Result<Plan, Error> {
    if dfa.state_count() as u128 >= 1u128 << (128 - NODE_KEY_BITS) {
        return Err(Error::DfaTooLarge { states: dfa.state_count(), max: 1usize << (128 - NODE_KEY_BITS) });
    }
    let heuristic = heuristic(abstraction, labeller, dfa, options, cache);
    let Start { node: start, dfa_state: z0 } = start;
    let mut frontier = Frontier::new(options);
    if dfa.distance_to_accepting(z0).is_some() {
        let key = product_key(abstraction.encode(&start), z0);
        frontier.records.push(Record { key, cost: 0.0, parent: NO_PARENT, settled: false });
        frontier.index.insert(key, 0);
        frontier.queue.push(Entry { priority: heuristic(&start, z0, labeller.letter(&start)), item: 0 });
    }
    let mut successors = Vec::new();
    while let Some(Entry { item: record, .. }) = frontier.queue.pop() {
        let Some((key, cost)) = frontier.settle(record) else { continue };
        if let Some(progress) = options.progress
            && frontier.settled.is_multiple_of(PROGRESS_EVERY)
        {
            progress(&frontier.stats());
        }
        let z = StateId((key >> NODE_KEY_BITS) as u32);
        if dfa.is_accepting(z) {
            return Ok(found_plan(abstraction, labeller, dfa, &frontier, record, cost));
        }
        let node = abstraction.decode(NodeKey(key & NODE_MASK));
        successors.clear();
        abstraction.successors(&node, &mut successors);
        for (next, edge_cost) in &successors {
            let letter = labeller.letter(next);
            let z_next = dfa.step(z, letter);
            if dfa.distance_to_accepting(z_next).is_none() {
                continue;
            }
            let next_key = product_key(abstraction.encode(next), z_next);
            let next_cost = cost + edge_cost;
            frontier.relax(next_key, next_cost, record, || heuristic(next, z_next, letter))?;
        }
    }
    let stats = frontier.stats();
    let reason = super::diagnose::no_plan_reason(abstraction.scene(), &labeller.bits, dfa, z0);
    Err(Error::NoPlan { explored: stats.product_nodes_generated, settled: stats.product_nodes_settled, reason })
}

/// The A* heuristic `h(v, z, L(v))` of the module docs, 0 under Dijkstra: the relaxed problem's costs-to-go, or the
/// DFA edge-count bound when the relaxed problem is too large to build.
fn heuristic<'a>(
    abstraction: &Abstraction,
    labeller: &Labeller,
    dfa: &'a Dfa,
    options: &PlanOptions,
    cache: &'a mut HeuristicCache,
) -> impl Fn(&AbstractNode, StateId, Letter) -> f64 + 'a {
    let scene = abstraction.scene();
    let cheapest = abstraction.cheapest_positive_cost();
    let relaxed = match options.search {
        Search::AStar => cache.costs(scene, dfa, &labeller.bits, abstraction.shortest_leg()),
        Search::Dijkstra => None,
    };
    let search = options.search;
    move |node: &AbstractNode, z: StateId, letter: Letter| -> f64 {
        match (search, relaxed) {
            (Search::Dijkstra, _) => 0.0,
            (Search::AStar, Some(relaxed)) => relaxed.estimate(node, z, letter),
            (Search::AStar, None) => edge_count_estimate(dfa, cheapest, node, z),
        }
    }
}

/// The search's tables: a record per product node generated, the index from product keys to records, the queue,
/// and how many records are settled; with the budget and the search they serve.
struct Frontier {
    records: Vec<Record>,
    index: FxHashMap<u128, u32>,
    queue: BinaryHeap<Entry>,
    settled: usize,
    max_nodes: usize,
    search: Search,
}

impl Frontier {
    /// Empty tables for a search with `options`.
    fn new(options: &PlanOptions) -> Frontier {
        // Record ids are 32-bit, `NO_PARENT` excepted.
        let max_nodes = options.max_nodes.min(NO_PARENT as usize);
        Frontier {
            records: Vec::new(),
            index: FxHashMap::default(),
            queue: BinaryHeap::new(),
            settled: 0,
            max_nodes,
            search: options.search,
        }
    }

    /// The search's figures so far (memory from the tables' capacities).
    fn stats(&self) -> SearchStats {
        SearchStats {
            product_nodes_generated: self.records.len(),
            product_nodes_settled: self.settled,
            memory_bytes: self.records.capacity() * size_of::<Record>()
                + self.index.capacity() * (size_of::<(u128, u32)>() + 1)
                + self.queue.capacity() * size_of::<Entry>(),
        }
    }

    /// Settles a popped record and returns its key and cost; `None` if it was settled already (a stale entry).
    fn settle(&mut self, record: u32) -> Option<(u128, f64)> {
        let current = &mut self.records[record as usize];
        if current.settled {
            return None;
        }
        current.settled = true;
        self.settled += 1;
        Some((current.key, current.cost))
    }

    /// The product node `key` reached at `cost` along an edge from record `parent`: recorded if new (refused past
    /// the budget), and queued at `cost` plus `heuristic()` with `parent` if that is cheaper than its record's cost.
    fn relax(&mut self, key: u128, cost: f64, parent: u32, heuristic: impl FnOnce() -> f64) -> Result<(), Error> {
        let id = match self.index.entry(key) {
            MapEntry::Occupied(e) => *e.get(),
            // Only a new node counts against the budget (a cheaper path to a known one costs no memory).
            MapEntry::Vacant(_) if self.records.len() >= self.max_nodes => {
                return Err(Error::Budget { explored: self.records.len(), max: self.max_nodes, search: self.search });
            }
            MapEntry::Vacant(e) => {
                self.records.push(Record { key, cost: f64::INFINITY, parent: NO_PARENT, settled: false });
                *e.insert((self.records.len() - 1) as u32)
            }
        };
        let target = &mut self.records[id as usize];
        // A settled node that gets cheaper is reopened: the relaxed heuristic is admissible, not consistent.
        if cost < target.cost {
            if target.settled {
                target.settled = false;
                self.settled -= 1;
            }
            target.cost = cost;
            target.parent = parent;
            self.queue.push(Entry { priority: cost + heuristic(), item: id });
        }
        Ok(())
    }
}

/// The plan that ends at the accepting `record` (of path cost `cost`): its records back to the start, decoded.
fn found_plan(
    abstraction: &Abstraction,
    labeller: &Labeller,
    dfa: &Dfa,
    frontier: &Frontier,
    record: u32,
    cost: f64,
) -> Plan {
    let records = &frontier.records;
    let path = trace_back(records, record);
    let nodes: Vec<(AbstractNode, StateId, f64)> = path
        .iter()
        .map(|&r| {
            let Record { key, cost, .. } = records[r as usize];
            (abstraction.decode(NodeKey(key & NODE_MASK)), StateId((key >> NODE_KEY_BITS) as u32), cost)
        })
        .collect();
    debug_assert_eq!(nodes.last().map(|n| n.2), Some(cost));
    Plan::new(labeller, dfa, nodes, frontier.stats())
}

fn trace_back(records: &[Record], mut record: u32) -> Vec<u32> {
    let mut path = vec![record];
    while records[record as usize].parent != NO_PARENT {
        record = records[record as usize].parent;
        path.push(record);
    }
    path.reverse();
    path
}
