//! The A* heuristic: exact costs-to-go in a relaxed problem that keeps the DFA and the letters but forgets geometry.
//!
//! A relaxed state is `(z, ℓ, mode)`: the DFA state, the letter just read, and either `Free(last)` (empty gripper;
//! `last` the bound object placed most recently) or `Held(o, b)` (object `o` in the gripper, `b` its letter bits
//! before the grasp). Only objects that some proposition names ("bound" objects) exist here. Transitions, each a
//! lower bound on what the real abstraction pays for the same change of letters:
//!
//! | relaxed step | real steps it stands for | cost |
//! |---|---|---|
//! | stay: read `ℓ` again | any edge that keeps the label (moves, `GRASP→HOLD`, `PLACE→MOVE`, unbound objects) | 0 |
//! | grasp `o`: read `ℓ − bits(o)` | approach `o`'s region (unless `o = last`, the ee is elsewhere) and `GRASP` | `grasp + (o ≠ last) · t` |
//! | place `o` with bits `b'`: read `ℓ | b'` | carry to a region whose label gives `b'` and `PLACE`; a different label means a different region, so a trip through transit | `place + (b' ≠ b) · 2t` |
//!
//! `t` is the shortest location–transit leg (regions' and spots'); `b'` ranges over the bits of every region `o` fits (occupancy is
//! ignored). Every real path maps to a relaxed path no dearer, so `h(v, z) = H(z, L(v), mode(v))` is admissible
//! (a held object's `b` is unknown at a real node: the minimum over `b` is taken). It is not always consistent, so
//! the search reopens a settled node that gets cheaper. `H` comes from one Dijkstra on the reversed relaxed graph,
//! from every accepting state; tasks whose relaxed graph would be too large fall back to `⌈d/2⌉ · c`
//! ([`super::search`]).

use std::collections::BinaryHeap;

use super::abstraction::{AbstractNode, ActionKind, Location};
use super::search::MinFirst;
use crate::ltl::{Dfa, Letter, StateId};
use crate::scene::{ObjectId, Scene};

/// Relaxed graphs with more states than this are not built.
const MAX_RELAXED_STATES: usize = 1 << 20;

/// The weaker estimate for tasks whose relaxed graph is too large: `c` (`cheapest`, the cheapest positive edge
/// cost) times the positive edges among the `d = distance_to_accepting(z)` edges the DFA still needs (the argument
/// is in [`super::search`]'s docs).
pub(crate) fn edge_count_estimate(dfa: &Dfa, cheapest: f64, node: &AbstractNode, z: StateId) -> f64 {
    let d = dfa.distance_to_accepting(z).unwrap_or(0);
    let positive_edges = match node.action {
        ActionKind::Move | ActionKind::Hold => d.div_ceil(2),
        ActionKind::Grasp | ActionKind::Place => d / 2,
    };
    cheapest * positive_edges as f64
}

/// Costs-to-go of the relaxed problem, for lookups at real nodes.
pub(crate) struct RelaxedCosts {
    letters: usize,
    modes: usize,
    /// Bound objects, in order; mode `Free(last = bound[i])` is `1 + i`, `Free(None)` is 0.
    bound: Vec<ObjectId>,
    /// `cost[(z * letters + ℓ) * modes + mode]`
    cost: Vec<f64>,
    /// `held_min[(z * letters + ℓ) * bound.len() + i]`: minimum over `b` of `Held(bound[i], b)`.
    held_min: Vec<f64>,
}

struct Model<'a> {
    dfa: &'a Dfa,
    letters: usize,
    modes: usize,
    bound: Vec<ObjectId>,
    /// Letter bits of each bound object's propositions.
    mask: Vec<u32>,
    /// The subsets of `mask[i]`, in the order their modes are numbered.
    subsets: Vec<Vec<u32>>,
    /// Letter bits `o` can have once placed (one entry per distinct value).
    placeable: Vec<Vec<u32>>,
    held_offset: Vec<usize>,
    grasp: f64,
    place: f64,
    leg: f64,
}

impl Model<'_> {
    fn index(&self, z: StateId, letter: u32, mode: usize) -> usize {
        (z.index() * self.letters + letter as usize) * self.modes + mode
    }

    fn held_mode(&self, i: usize, before: u32) -> usize {
        self.held_offset[i] + self.subsets[i].iter().position(|&s| s == before).expect("a subset of the mask")
    }

    /// Forward transitions from `(z, ℓ, mode)`, reported as `(target, cost)`.
    fn transitions(&self, z: StateId, letter: u32, mode: usize, mut edge: impl FnMut(usize, f64)) {
        let read = |l: u32| self.dfa.step(z, Letter(l));
        edge(self.index(read(letter), letter, mode), 0.0);
        if mode < 1 + self.bound.len() {
            for i in 0..self.bound.len() {
                let before = letter & self.mask[i];
                let next = letter & !self.mask[i];
                let approach = if mode == 1 + i { 0.0 } else { self.leg };
                edge(self.index(read(next), next, self.held_mode(i, before)), self.grasp + approach);
            }
        } else {
            let i = self.held_offset.iter().rposition(|&o| o <= mode).expect("held modes follow free ones");
            let before = self.subsets[i][mode - self.held_offset[i]];
            for &bits in &self.placeable[i] {
                let next = letter | bits;
                let carry = if bits == before { 0.0 } else { 2.0 * self.leg };
                edge(self.index(read(next), next, 1 + i), self.place + carry);
            }
        }
    }
}

impl RelaxedCosts {
    /// `bits[o][r]`: the letter bits object `o` sets when lying in region `r`. `None` when too large to build.
    pub(crate) fn build(scene: &Scene, dfa: &Dfa, bits: &[Vec<u32>], leg: f64) -> Option<RelaxedCosts> {
        let bound: Vec<ObjectId> = scene.object_ids().filter(|o| bits[o.index()].iter().any(|&b| b != 0)).collect();
        let mask: Vec<u32> = bound.iter().map(|o| bits[o.index()].iter().fold(0, |m, b| m | b)).collect();
        let subsets: Vec<Vec<u32>> = mask
            .iter()
            .map(|&m| {
                // Every subset of `m`, by the usual `(s - m) & m` enumeration.
                let mut all = vec![0];
                let mut s = 0u32;
                loop {
                    s = s.wrapping_sub(m) & m;
                    if s == 0 {
                        break;
                    }
                    all.push(s);
                }
                all
            })
            .collect();
        let placeable: Vec<Vec<u32>> = bound
            .iter()
            .map(|&o| {
                let mut values: Vec<u32> = scene
                    .region_ids()
                    .filter(|&r| scene.object(o).fits(scene.region(r)))
                    .map(|r| bits[o.index()][r.index()])
                    .collect();
                values.sort_unstable();
                values.dedup();
                values
            })
            .collect();
        let mut held_offset = Vec::with_capacity(bound.len());
        let mut modes = 1 + bound.len();
        for s in &subsets {
            held_offset.push(modes);
            modes += s.len();
        }
        let letters = dfa.letter_count();
        let total = dfa.state_count().checked_mul(letters)?.checked_mul(modes)?;
        if total > MAX_RELAXED_STATES {
            return None;
        }
        let model = Model {
            dfa,
            letters,
            modes,
            bound,
            mask,
            subsets,
            placeable,
            held_offset,
            grasp: scene.planner.grasp_cost,
            place: scene.planner.place_cost,
            leg,
        };

        let mut reverse: Vec<Vec<(u32, f64)>> = vec![Vec::new(); total];
        let mut cost = vec![f64::INFINITY; total];
        let mut queue = BinaryHeap::new();
        for z in 0..dfa.state_count() as u32 {
            let z = StateId(z);
            for letter in 0..letters as u32 {
                for mode in 0..modes {
                    let from = model.index(z, letter, mode);
                    if dfa.is_accepting(z) {
                        cost[from] = 0.0;
                        queue.push(MinFirst { priority: 0.0, item: from });
                    }
                    model.transitions(z, letter, mode, |to, c| reverse[to].push((from as u32, c)));
                }
            }
        }
        while let Some(MinFirst { priority: c, item: state }) = queue.pop() {
            if c > cost[state] {
                continue;
            }
            for &(from, step) in &reverse[state] {
                let candidate = c + step;
                if candidate < cost[from as usize] {
                    cost[from as usize] = candidate;
                    queue.push(MinFirst { priority: candidate, item: from as usize });
                }
            }
        }
        let held_min = (0..dfa.state_count() * letters)
            .flat_map(|zl| {
                let cost = &cost;
                let model = &model;
                (0..model.bound.len()).map(move |i| {
                    let base = zl * model.modes + model.held_offset[i];
                    cost[base..base + model.subsets[i].len()].iter().copied().fold(f64::INFINITY, f64::min)
                })
            })
            .collect();
        Some(RelaxedCosts { letters, modes, bound: model.bound, cost, held_min })
    }

    /// `h(v, z)` for a real node with letter `letter`.
    pub(crate) fn estimate(&self, node: &AbstractNode, z: StateId, letter: Letter) -> f64 {
        let zl = z.index() * self.letters + letter.0 as usize;
        let bound_index = |o: ObjectId| self.bound.iter().position(|&b| b == o);
        match node.held {
            Some(o) => match bound_index(o) {
                Some(i) => self.held_min[zl * self.bound.len() + i],
                // An unbound object is put down by "stay" steps; after that every grasp needs an approach.
                None => self.free(zl, None),
            },
            None => {
                let last = match node.end_effector {
                    Location::Region(r) => node.object_at(r).and_then(bound_index),
                    Location::Spot(o) if node.object_location(o) == Location::Spot(o) => bound_index(o),
                    Location::Spot(_) | Location::Transit => None,
                };
                self.free(zl, last)
            }
        }
    }

    fn free(&self, zl: usize, last: Option<usize>) -> f64 {
        self.cost[zl * self.modes + last.map_or(0, |i| 1 + i)]
    }
}

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, HashMap};

    use proptest::prelude::*;

    use super::*;
    use crate::ltl::{self, TranslateOptions};
    use crate::scene::{Binding, TaskSpec, synthetic};
    use crate::task::abstraction::Abstraction;
    use crate::task::search::Labeller;

    type ProductNode = (AbstractNode, StateId);

    /// Exact cost-to-go of every product node, by Dijkstra on the reversed, fully built product.
    fn exact_costs(abstraction: &Abstraction, labeller: &Labeller, dfa: &Dfa) -> HashMap<ProductNode, f64> {
        let mut nodes = vec![abstraction.start()];
        let mut seen = std::collections::HashSet::from([abstraction.start()]);
        let mut reverse: HashMap<ProductNode, Vec<(ProductNode, f64)>> = HashMap::new();
        let mut out = Vec::new();
        while let Some(u) = nodes.pop() {
            out.clear();
            abstraction.successors(&u, &mut out);
            for &(v, c) in &out {
                for z in 0..dfa.state_count() as u32 {
                    let next = dfa.step(StateId(z), labeller.letter(&v));
                    reverse.entry((v, next)).or_default().push(((u, StateId(z)), c));
                }
                if seen.insert(v) {
                    nodes.push(v);
                }
            }
        }
        let mut cost: HashMap<ProductNode, f64> = HashMap::new();
        let mut queue: Vec<(ProductNode, f64)> = Vec::new();
        for &v in &seen {
            for z in 0..dfa.state_count() as u32 {
                if dfa.is_accepting(StateId(z)) {
                    cost.insert((v, StateId(z)), 0.0);
                    queue.push(((v, StateId(z)), 0.0));
                }
            }
        }
        // A simple label-correcting pass: the graphs here are small.
        while let Some((node, c)) = queue.pop() {
            if c > cost[&node] {
                continue;
            }
            for &(from, step) in reverse.get(&node).map(Vec::as_slice).unwrap_or(&[]) {
                let candidate = c + step;
                if cost.get(&from).is_none_or(|&old| candidate < old) {
                    cost.insert(from, candidate);
                    queue.push((from, candidate));
                }
            }
        }
        cost
    }

    /// Checks `h ≤` the exact cost-to-go at every product node of a synthetic scene (`objects` cuboids, `regions`
    /// regions labelled `l0…`) for `formula` over `p0…`, `binds[i]` binding `p{i}` as (object, label); returns how
    /// many nodes the heuristic informs (more than half the true cost) and how many there are.
    fn check_admissible(objects: usize, regions: usize, formula: &str, binds: &[(usize, usize)]) -> (usize, usize) {
        let scene = synthetic::scene(objects, regions).unwrap();
        let bindings: BTreeMap<String, Binding> = binds
            .iter()
            .enumerate()
            .map(|(i, &(o, r))| (format!("p{i}"), Binding { object: format!("o{o}"), label: format!("l{r}") }))
            .collect();
        let task = TaskSpec::in_memory("t", ltl::parse_co_safe(formula).unwrap(), bindings);
        let bound = scene.bind(&task).unwrap();
        let dfa = Dfa::translate(&task.formula, &TranslateOptions::default()).unwrap();
        let abstraction = Abstraction::new(&scene);
        let labeller = Labeller::new(&scene, &bound, &dfa).unwrap();
        let relaxed = RelaxedCosts::build(&scene, &dfa, &labeller.bits, abstraction.shortest_leg()).unwrap();
        let exact = exact_costs(&abstraction, &labeller, &dfa);
        let cheapest = abstraction.cheapest_positive_cost();
        let mut informative = 0;
        let mut fallback_informative = 0;
        for (&(node, z), &c) in &exact {
            let h = relaxed.estimate(&node, z, labeller.letter(&node));
            assert!(h <= c + 1e-9, "{formula}: h = {h} > {c} at {node:?}, {z:?}");
            informative += usize::from(h > 0.5 * c && c > 0.0);
            let fallback = edge_count_estimate(&dfa, cheapest, &node, z);
            assert!((0.0..=c + 1e-9).contains(&fallback), "{formula}: fallback h = {fallback}, cost {c} at {node:?}");
            fallback_informative += usize::from(fallback > 0.0);
        }
        let needs_steps = exact.values().filter(|&&c| c > 0.0).count();
        assert!(needs_steps == 0 || fallback_informative > 0, "{formula}: the fallback estimate is always 0");
        (informative, exact.len())
    }

    #[test]
    fn the_relaxed_costs_never_exceed_the_true_cost_to_go_and_inform_most_nodes() {
        let cases = [
            (2, 4, "F(p0 & p1)", [(0, 1), (1, 2), (0, 3)]),
            (2, 4, "F(p0 & X F !p1) & F p2", [(0, 1), (1, 1), (1, 3)]),
            (3, 5, "(!p1 U p0) & F(p2 & X p1)", [(0, 3), (1, 0), (2, 4)]),
        ];
        for (objects, regions, formula, binds) in cases {
            let (informative, nodes) = check_admissible(objects, regions, formula, &binds);
            assert!(informative * 4 > nodes, "{formula}: the heuristic is mostly uninformative");
        }
    }

    /// Co-safe formulas over `p0`, `p1`, `p2` as text: literals, `& | U M X F`.
    fn co_safe_text() -> impl Strategy<Value = String> {
        let leaf =
            (0..3usize, any::<bool>()).prop_map(|(i, negated)| format!("{}p{i}", if negated { "!" } else { "" }));
        leaf.prop_recursive(4, 12, 2, |inner| {
            let binary =
                |op: &'static str| (inner.clone(), inner.clone()).prop_map(move |(l, r)| format!("({l} {op} {r})"));
            prop_oneof![
                binary("&"),
                binary("|"),
                binary("U"),
                binary("M"),
                inner.clone().prop_map(|f| format!("X {f}")),
                inner.clone().prop_map(|f| format!("F {f}")),
            ]
        })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 256, ..Default::default() })]

        #[test]
        fn the_relaxed_costs_never_exceed_the_true_cost_to_go_on_random_tasks(
            (objects, regions) in (1..=3usize, 2..=5usize).prop_filter("fewer objects than regions", |(o, r)| o < r),
            formula in co_safe_text(),
            binds in proptest::collection::vec((0..3usize, 0..5usize), 3),
        ) {
            let binds: Vec<(usize, usize)> = binds.iter().map(|&(o, l)| (o % objects, l % regions)).collect();
            check_admissible(objects, regions, &formula, &binds);
        }
    }
}
