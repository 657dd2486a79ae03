//! A small reduced ordered binary decision diagram package: the canonical form of the DFA construction's residual
//! formulas (a Boolean function over the formula's elementary subformulas has exactly one reduced BDD for a fixed
//! variable order, so equal functions are one state).

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiply-rotate hasher for the small integer keys of the tables below (the FxHash scheme): SipHash, the
/// standard library's default, took a fifth of the translation time.
#[derive(Clone, Copy, Default)]
pub(crate) struct IdHasher(u64);

impl Hasher for IdHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u32(&mut self, value: u32) {
        self.write_u64(u64::from(value));
    }

    fn write_usize(&mut self, value: usize) {
        self.write_u64(value as u64);
    }

    fn write_u64(&mut self, value: u64) {
        self.0 = (self.0.rotate_left(5) ^ value).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// A hash map keyed by node ids and other small integers.
pub(crate) type IdMap<K, V> = HashMap<K, V, BuildHasherDefault<IdHasher>>;

/// A BDD node; [`FALSE`] and [`TRUE`] are the terminals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct BddId(u32);

pub(crate) const FALSE: BddId = BddId(0);
pub(crate) const TRUE: BddId = BddId(1);

/// Variable index of the terminals: below every real variable.
const TERMINAL: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Node {
    var: u32,
    low: BddId,
    high: BddId,
}

/// The computed table of [`Bdd::ite`]: direct-mapped and lossy (a slot is overwritten by a later result, which is then
/// recomputed if asked again, never wrong). The growing exact memo it replaces spent a quarter of a large
/// translation's time inserting and rehashing, and held 42 % of its memory. The table grows with the diagram, one
/// slot per node up to [`IteCache::MAX_SLOTS`], so that small formulas stay small. A diagram kept by
/// [`Bdd::into_nodes`] has no slots: it caches nothing.
#[derive(Clone, Debug, Default)]
struct IteCache {
    /// `(f, g, h, result)`; `f == FALSE` marks an empty slot (`ite` never looks such a call up).
    slots: Vec<[BddId; 4]>,
}

impl IteCache {
    const MIN_SLOTS: usize = 1 << 10;
    /// 64 MiB of slots.
    const MAX_SLOTS: usize = 1 << 22;

    fn slot(&self, f: BddId, g: BddId, h: BddId) -> usize {
        let mixed = u64::from(f.0).wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ u64::from(g.0).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
            ^ u64::from(h.0).wrapping_mul(0x1656_67b1_9e37_79f9);
        (mixed >> (64 - self.slots.len().trailing_zeros())) as usize
    }

    fn get(&self, f: BddId, g: BddId, h: BddId) -> Option<BddId> {
        let [sf, sg, sh, r] = *self.slots.get(self.slot(f, g, h))?;
        (sf == f && sg == g && sh == h).then_some(r)
    }

    fn insert(&mut self, f: BddId, g: BddId, h: BddId, r: BddId) {
        let slot = self.slot(f, g, h);
        if let Some(entry) = self.slots.get_mut(slot) {
            *entry = [f, g, h, r];
        }
    }

    /// Makes room for a diagram of `nodes` nodes, keeping what fits of the entries.
    fn reserve(&mut self, nodes: usize) {
        let wanted = nodes.next_power_of_two().clamp(Self::MIN_SLOTS, Self::MAX_SLOTS);
        if wanted > self.slots.len() {
            let old = std::mem::replace(&mut self.slots, vec![[FALSE; 4]; wanted]);
            for [f, g, h, r] in old.into_iter().filter(|e| e[0] != FALSE) {
                self.insert(f, g, h, r);
            }
        }
    }
}

#[derive(Clone, Debug, Default)]
pub(crate) struct Bdd {
    nodes: Vec<Node>,
    unique: IdMap<Node, BddId>,
    cache: IteCache,
}

impl Bdd {
    pub(crate) fn new() -> Bdd {
        let terminal = |value| Node { var: TERMINAL, low: BddId(value), high: BddId(value) };
        let mut bdd = Bdd { nodes: vec![terminal(0), terminal(1)], ..Bdd::default() };
        bdd.cache.reserve(0);
        bdd
    }

    /// The nodes only: no further operations are memoised (for keeping the diagrams once they are built).
    pub(crate) fn into_nodes(self) -> Bdd {
        Bdd { nodes: self.nodes, ..Bdd::default() }
    }

    /// How many nodes the diagram holds.
    pub(crate) fn node_count(&self) -> usize {
        self.nodes.len()
    }

    fn node(&self, id: BddId) -> Node {
        self.nodes[id.0 as usize]
    }

    /// The top variable of `id`, `None` for a terminal.
    pub(crate) fn var(&self, id: BddId) -> Option<u32> {
        let var = self.node(id).var;
        (var != TERMINAL).then_some(var)
    }

    pub(crate) fn low(&self, id: BddId) -> BddId {
        self.node(id).low
    }

    pub(crate) fn high(&self, id: BddId) -> BddId {
        self.node(id).high
    }

    fn make(&mut self, var: u32, low: BddId, high: BddId) -> BddId {
        if low == high {
            return low;
        }
        let node = Node { var, low, high };
        match self.unique.entry(node) {
            Entry::Occupied(e) => *e.get(),
            Entry::Vacant(e) => {
                let id = BddId(self.nodes.len() as u32);
                self.nodes.push(node);
                e.insert(id);
                if self.nodes.len() > self.cache.slots.len() {
                    self.cache.reserve(self.nodes.len());
                }
                id
            }
        }
    }

    pub(crate) fn variable(&mut self, var: u32) -> BddId {
        self.make(var, FALSE, TRUE)
    }

    pub(crate) fn constant(value: bool) -> BddId {
        if value { TRUE } else { FALSE }
    }

    fn cofactors(&self, id: BddId, var: u32) -> (BddId, BddId) {
        let n = self.node(id);
        if n.var == var { (n.low, n.high) } else { (id, id) }
    }

    /// If-then-else: `(f & g) | (!f & h)`.
    pub(crate) fn ite(&mut self, f: BddId, g: BddId, h: BddId) -> BddId {
        if f == TRUE {
            return g;
        }
        if f == FALSE {
            return h;
        }
        // `ite(f, f, h)` is `ite(f, true, h)` and `ite(f, g, f)` is `ite(f, g, false)`.
        let g = if g == f { TRUE } else { g };
        let h = if h == f { FALSE } else { h };
        if g == h {
            return g;
        }
        if g == TRUE && h == FALSE {
            return f;
        }
        // The operands of `&` and `|` in increasing order, so that `a & b` and `b & a` share a cache slot.
        let (f, g, h) = match (g, h) {
            (_, FALSE) if g < f => (g, f, FALSE),
            (TRUE, _) if h < f => (h, TRUE, f),
            _ => (f, g, h),
        };
        if let Some(r) = self.cache.get(f, g, h) {
            return r;
        }
        // Terminals carry `u32::MAX`, so the minimum is a real variable here.
        let top = self.node(f).var.min(self.node(g).var).min(self.node(h).var);
        let (f0, f1) = self.cofactors(f, top);
        let (g0, g1) = self.cofactors(g, top);
        let (h0, h1) = self.cofactors(h, top);
        let low = self.ite(f0, g0, h0);
        let high = self.ite(f1, g1, h1);
        let r = self.make(top, low, high);
        self.cache.insert(f, g, h, r);
        r
    }

    pub(crate) fn and(&mut self, a: BddId, b: BddId) -> BddId {
        self.ite(a, b, FALSE)
    }

    pub(crate) fn or(&mut self, a: BddId, b: BddId) -> BddId {
        self.ite(a, TRUE, b)
    }

    pub(crate) fn not(&mut self, a: BddId) -> BddId {
        self.ite(a, FALSE, TRUE)
    }

    /// Follows the path that `value(var)` picks at each node to a terminal.
    #[cfg(test)]
    pub(crate) fn eval(&self, mut id: BddId, mut value: impl FnMut(u32) -> bool) -> bool {
        loop {
            match id {
                TRUE => return true,
                FALSE => return false,
                _ => {
                    let n = self.node(id);
                    id = if value(n.var) { n.high } else { n.low };
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_of_one_function_in_other_forms_give_its_node() {
        let mut bdd = Bdd::new();
        let (a, b, c) = (bdd.variable(0), bdd.variable(1), bdd.variable(2));
        let b_or_c = bdd.or(b, c);
        // (call, the function it computes over a, b, c)
        type Function = fn(bool, bool, bool) -> bool;
        let cases: [(BddId, Function); 4] = [
            (bdd.ite(a, a, b_or_c), |a, b, c| a || b || c),
            (bdd.ite(b_or_c, b, b_or_c), |_, b, _| b),
            (bdd.ite(a, a, a), |a, _, _| a),
            (bdd.ite(a, b, a), |a, b, _| a && b),
        ];
        for (node, function) in cases {
            for bits in 0..8u32 {
                let value = |v: u32| bits >> v & 1 == 1;
                assert_eq!(bdd.eval(node, value), function(value(0), value(1), value(2)), "{node:?} at {bits:03b}");
            }
        }
        assert_eq!(bdd.ite(a, a, b_or_c), bdd.or(b_or_c, a));
        assert_eq!(bdd.ite(a, b, a), bdd.and(b, a));
        assert_eq!(bdd.and(a, b_or_c), bdd.and(b_or_c, a));
        assert_eq!(bdd.or(c, a), bdd.or(a, c));
    }

    #[test]
    fn equal_functions_are_one_node() {
        let mut bdd = Bdd::new();
        let (a, b, c) = (bdd.variable(0), bdd.variable(1), bdd.variable(2));
        // a & (b | c) == (a & b) | (a & c)
        let b_or_c = bdd.or(b, c);
        let left = bdd.and(a, b_or_c);
        let ab = bdd.and(a, b);
        let ac = bdd.and(a, c);
        let right = bdd.or(ab, ac);
        assert_eq!(left, right);
        // x & (y | x) == x
        let y_or_a = bdd.or(b, a);
        assert_eq!(bdd.and(a, y_or_a), a);
        let not_a = bdd.not(a);
        assert_eq!(bdd.and(a, not_a), FALSE);
        assert!(bdd.eval(left, |v| v != 1));
        assert!(!bdd.eval(left, |v| v == 1));
    }
}
