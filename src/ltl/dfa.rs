//! Co-safe LTL → minimal DFA, by formula progression over canonicalised formulas, then Moore minimisation.
//!
//! **Letters.** The alphabet is `2^AP` with `AP` the formula's own propositions, in order of first appearance; a
//! [`Letter`] is a bit set (bit `i` set ⇔ proposition `i` holds). Guards are sets of letters, so at most
//! [`MAX_PROPOSITIONS`] propositions are accepted.
//!
//! **States** are residual formulas: what the rest of the trace must still satisfy, *starting at its next letter*,
//! plus one absorbing accepting state `⊤` ("already satisfied"). Reading letter `σ` in residual `ψ`:
//!
//! * if `ψ` holds on the one-letter trace `σ` (`now(ψ, σ)` below), go to `⊤`;
//! * else go to `prog(ψ, σ)`, the progression of `ψ` through `σ`:
//!
//! ```text
//! prog(true) = true   prog(false) = false   prog(a) = [a ∈ σ]   prog(!a) = [a ∉ σ]
//! prog(f & g) = prog f & prog g            prog(f | g) = prog f | prog g
//! prog(X f)   = f
//! prog(F f)   = prog f | F f
//! prog(f U g) = prog g | (prog f & f U g)
//! prog(f M g) = prog g & (prog f | f M g)
//!
//! now(X f) = false   now(F f) = now f   now(f U g) = now g   now(f M g) = now f & now g   (and the obvious rest)
//! ```
//!
//! So a nonempty word `w` is accepted iff some nonempty prefix of `w` satisfies the formula under the strong-next
//! finite semantics of [`super::semantics`], exactly (the test suite checks it against that oracle). Keeping `⊤`
//! apart from the residual `true` is what makes `X true` ask for a second letter; for formulas with no tautology
//! under an `X` the automaton is the one Spot builds for the good prefixes.
//!
//! **Canonical form.** A residual is a Boolean combination of the formula's elementary subformulas (its atoms and
//! its `X`, `F`, `U`, `M` subformulas), kept as a reduced ordered BDD over them: one node per Boolean function, so
//! the finitely many functions over a finite set of subformulas bound the state count and the construction
//! terminates. (Flattening and sorting `&`/`|` is not enough: `F d M !b M !b U F a` then progresses forever.)
//! Progressing a residual replaces each variable by its progression (`ite(prog v, prog high, prog low)`).
//! Moore's partition refinement then merges the states with equal futures, giving the minimal complete DFA,
//! whose rejecting sink (if any) is kept as a state but left out of
//! [`Dfa::stats`], as Spot counts.

use std::collections::{HashMap, VecDeque};

use super::Error;
use super::bdd::{Bdd, BddId, TRUE};
use super::formula::{BinaryOp, CoSafe, Formula, UnaryOp};
use super::semantics::Valuation;

/// The most propositions one formula may use (guards are explicit sets of letters over `2^AP`).
pub const MAX_PROPOSITIONS: usize = 16;

/// A DFA state. States are numbered in breadth-first order from the start state (`0`); a rejecting sink is last.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct StateId(pub u32);

impl StateId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A letter of `2^AP`: bit `i` is set when proposition `i` of [`Dfa::propositions`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Letter(pub u32);

impl Letter {
    pub fn contains(self, proposition: usize) -> bool {
        self.0 >> proposition & 1 == 1
    }
}

/// Whether [`Dfa::translate`] minimises the progression automaton.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Minimisation {
    /// Moore's partition refinement: the minimal DFA (default).
    #[default]
    Minimal,
    /// The progression automaton as built, one state per canonical residual formula (for testing).
    Raw,
}

/// Options of [`Dfa::translate`].
#[derive(Clone, Copy, Debug)]
pub struct TranslateOptions {
    /// Default: [`Minimisation::Minimal`].
    pub minimisation: Minimisation,
    /// The translation stops with [`Error::TooLarge`] past this many states of the progression automaton, or past
    /// this many entries of its transition table (states × 2^propositions). Defaults 1 000 000 states and
    /// 20 000 000 entries (about 160 MB; `F q0 & … & F q11`, 4 096 states × 4 096 letters, fits).
    pub max_states: usize,
    pub max_table: usize,
}

impl Default for TranslateOptions {
    fn default() -> Self {
        TranslateOptions { minimisation: Minimisation::Minimal, max_states: 1_000_000, max_table: 20_000_000 }
    }
}

/// Sizes counted as Spot counts them (`%s`, `%e`): the rejecting sink left out, one edge per (source, destination).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct DfaStats {
    pub states: usize,
    pub edges: usize,
    pub propositions: usize,
    pub accepting_states: usize,
}

/// One edge of the DFA: every letter that leads from `from` to `to`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    pub from: StateId,
    pub to: StateId,
    pub letters: Vec<Letter>,
}

/// A complete deterministic automaton over `2^AP` accepting the good prefixes of a co-safe formula.
#[derive(Clone, Debug)]
pub struct Dfa {
    propositions: Vec<String>,
    letter_count: usize,
    /// `next[state * letter_count + letter]`
    next: Vec<StateId>,
    accepting: Vec<bool>,
    sink: Option<StateId>,
    distance: Vec<Option<u32>>,
    residuals: Vec<Formula>,
}

impl Dfa {
    /// Translates a co-safe formula (see the module docs).
    pub fn translate(formula: &CoSafe, options: &TranslateOptions) -> Result<Dfa, Error> {
        let propositions: Vec<String> = formula.formula().atoms().into_iter().map(str::to_owned).collect();
        if propositions.len() > MAX_PROPOSITIONS {
            return Err(Error::TooManyPropositions { count: propositions.len(), max: MAX_PROPOSITIONS });
        }
        let mut closure = Closure::new(&propositions);
        let root = closure.intern_formula(formula.nnf());
        let root = closure.boolean(root);
        let raw = build_progression_automaton(&mut closure, root, 1 << propositions.len(), options)?;
        let raw = match options.minimisation {
            Minimisation::Minimal => minimise(&raw),
            Minimisation::Raw => raw,
        };
        Ok(Dfa::from_raw(raw, &closure))
    }

    fn from_raw(raw: RawDfa, closure: &Closure) -> Dfa {
        let propositions = closure.propositions.to_vec();
        let order = breadth_first_order(&raw);
        let mut new_id = vec![StateId(0); raw.states.len()];
        for (i, &old) in order.iter().enumerate() {
            new_id[old] = StateId(i as u32);
        }
        let n = raw.letter_count;
        let mut next = Vec::with_capacity(order.len() * n);
        for &old in &order {
            next.extend(raw.next[old * n..(old + 1) * n].iter().map(|&t| new_id[t]));
        }
        let accepting: Vec<bool> = order.iter().map(|&old| raw.states[old] == RawState::Accept).collect();
        let residuals = order
            .iter()
            .map(|&old| match raw.states[old] {
                RawState::Accept => Formula::Bool(true),
                RawState::Residual(node) => closure.to_formula(node),
            })
            .collect();
        let sink = (0..order.len())
            .find(|&s| !accepting[s] && next[s * n..(s + 1) * n].iter().all(|t| t.index() == s))
            .map(|s| StateId(s as u32));
        let mut dfa = Dfa { propositions, letter_count: n, next, accepting, sink, distance: Vec::new(), residuals };
        dfa.distance = dfa.compute_distances();
        dfa
    }

    /// Fewest letters from each state to an accepting one, by a backward breadth-first search.
    fn compute_distances(&self) -> Vec<Option<u32>> {
        let count = self.state_count();
        let mut predecessors = vec![Vec::new(); count];
        for s in 0..count {
            for &t in &self.next[s * self.letter_count..(s + 1) * self.letter_count] {
                if predecessors[t.index()].last() != Some(&s) {
                    predecessors[t.index()].push(s);
                }
            }
        }
        let mut distance = vec![None; count];
        let mut queue: VecDeque<usize> = (0..count).filter(|&s| self.accepting[s]).collect();
        for &s in &queue {
            distance[s] = Some(0);
        }
        while let Some(s) = queue.pop_front() {
            let d = distance[s].map(|d: u32| d + 1);
            for &p in &predecessors[s] {
                if distance[p].is_none() {
                    distance[p] = d;
                    queue.push_back(p);
                }
            }
        }
        distance
    }

    pub fn start(&self) -> StateId {
        StateId(0)
    }

    pub fn step(&self, state: StateId, letter: Letter) -> StateId {
        self.next[state.index() * self.letter_count + letter.0 as usize]
    }

    pub fn is_accepting(&self, state: StateId) -> bool {
        self.accepting[state.index()]
    }

    /// The state from which nothing is accepted any more, if the formula can fail.
    pub fn rejecting_sink(&self) -> Option<StateId> {
        self.sink
    }

    /// Fewest letters still to read from `state` to acceptance; `None` when acceptance is out of reach.
    pub fn distance_to_accepting(&self, state: StateId) -> Option<u32> {
        self.distance[state.index()]
    }

    /// Does the DFA accept `trace` (a nonempty word; the empty word is never accepted)?
    pub fn accepts(&self, trace: &[Letter]) -> bool {
        let end = trace.iter().fold(self.start(), |s, &l| self.step(s, l));
        self.is_accepting(end)
    }

    /// The alphabet's propositions; bit `i` of a [`Letter`] is `propositions()[i]`.
    pub fn propositions(&self) -> &[String] {
        &self.propositions
    }

    /// The letter of a valuation (the propositions it makes true).
    pub fn letter<V: Valuation + ?Sized>(&self, valuation: &V) -> Letter {
        let bits = self.propositions.iter().enumerate().filter(|(_, p)| valuation.holds(p)).map(|(i, _)| 1 << i);
        Letter(bits.sum())
    }

    /// Every state, including a rejecting sink.
    pub fn state_count(&self) -> usize {
        self.accepting.len()
    }

    pub fn letter_count(&self) -> usize {
        self.letter_count
    }

    /// What a state still asks of the rest of the trace, from its next letter on (`true` for the accepting state).
    pub fn residual(&self, state: StateId) -> &Formula {
        &self.residuals[state.index()]
    }

    /// The states counted by [`Dfa::stats`]: all but the rejecting sink, unless the sink is the start.
    pub fn counted_states(&self) -> impl Iterator<Item = StateId> + '_ {
        (0..self.state_count() as u32).map(StateId).filter(|&s| Some(s) != self.sink || s == self.start())
    }

    /// The edges between counted states, one per (source, destination), in state then destination order.
    pub fn edges(&self) -> Vec<Edge> {
        let mut edges = Vec::new();
        for from in self.counted_states() {
            let mut by_target: Vec<(StateId, Vec<Letter>)> = Vec::new();
            for l in 0..self.letter_count as u32 {
                let to = self.step(from, Letter(l));
                if Some(to) == self.sink {
                    continue;
                }
                match by_target.iter_mut().find(|(t, _)| *t == to) {
                    Some((_, letters)) => letters.push(Letter(l)),
                    None => by_target.push((to, vec![Letter(l)])),
                }
            }
            by_target.sort_by_key(|(t, _)| *t);
            edges.extend(by_target.into_iter().map(|(to, letters)| Edge { from, to, letters }));
        }
        edges
    }

    pub fn stats(&self) -> DfaStats {
        DfaStats {
            states: self.counted_states().count(),
            edges: self.edges().len(),
            propositions: self.propositions.len(),
            accepting_states: self.accepting.iter().filter(|&&a| a).count(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct SubId(u32);

/// A subformula of the co-safe NNF, hash-consed. Junctions stay as written: the BDD is the canonical form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Sub {
    Bool(bool),
    Literal { proposition: u32, positive: bool },
    And(SubId, SubId),
    Or(SubId, SubId),
    Next(SubId),
    Finally(SubId),
    Until(SubId, SubId),
    StrongRelease(SubId, SubId),
}

/// The formula's subformulas, the BDD variables they stand for, and memoised progression.
///
/// BDD variables `0..P` are the propositions (`!a` is the negation of variable `a`); variable `P + i` is the `i`-th
/// temporal subformula (`X`, `F`, `U`, `M`) met while interning. A residual is a BDD over these variables, i.e. a
/// Boolean combination of literals and temporal subformulas to be read from the next letter on.
struct Closure<'a> {
    propositions: &'a [String],
    subs: Vec<Sub>,
    ids: HashMap<Sub, SubId>,
    /// The Boolean structure of each subformula as a BDD.
    boolean: Vec<BddId>,
    /// `temporal[i]` is variable `P + i`.
    temporal: Vec<SubId>,
    bdd: Bdd,
    progressed_var: HashMap<(u32, Letter), BddId>,
    progressed_sub: HashMap<(SubId, Letter), BddId>,
    progressed: HashMap<(BddId, Letter), BddId>,
}

impl<'a> Closure<'a> {
    fn new(propositions: &'a [String]) -> Closure<'a> {
        Closure {
            propositions,
            subs: Vec::new(),
            ids: HashMap::new(),
            boolean: Vec::new(),
            temporal: Vec::new(),
            bdd: Bdd::new(),
            progressed_var: HashMap::new(),
            progressed_sub: HashMap::new(),
            progressed: HashMap::new(),
        }
    }

    fn proposition_count(&self) -> u32 {
        self.propositions.len() as u32
    }

    fn intern(&mut self, sub: Sub) -> SubId {
        if let Some(&id) = self.ids.get(&sub) {
            return id;
        }
        let id = SubId(self.subs.len() as u32);
        let boolean = match sub {
            Sub::Bool(b) => Bdd::constant(b),
            Sub::Literal { proposition, positive } => {
                let v = self.bdd.variable(proposition);
                if positive { v } else { self.bdd.not(v) }
            }
            Sub::And(l, r) => self.bdd.and(self.boolean(l), self.boolean(r)),
            Sub::Or(l, r) => self.bdd.or(self.boolean(l), self.boolean(r)),
            Sub::Next(_) | Sub::Finally(_) | Sub::Until(..) | Sub::StrongRelease(..) => {
                let var = self.proposition_count() + self.temporal.len() as u32;
                self.temporal.push(id);
                self.bdd.variable(var)
            }
        };
        self.subs.push(sub);
        self.boolean.push(boolean);
        self.ids.insert(sub, id);
        id
    }

    fn boolean(&self, id: SubId) -> BddId {
        self.boolean[id.0 as usize]
    }

    fn sub(&self, id: SubId) -> Sub {
        self.subs[id.0 as usize]
    }

    /// Interns a formula of the co-safe NNF fragment (as [`CoSafe::nnf`] guarantees).
    fn intern_formula(&mut self, f: &Formula) -> SubId {
        let sub = match f {
            Formula::Bool(b) => Sub::Bool(*b),
            Formula::Atom(a) => Sub::Literal { proposition: self.proposition(a), positive: true },
            Formula::Unary(UnaryOp::Not, g) => match &**g {
                Formula::Atom(a) => Sub::Literal { proposition: self.proposition(a), positive: false },
                _ => unreachable!("NNF negates atoms only"),
            },
            Formula::Unary(UnaryOp::Next, g) => Sub::Next(self.intern_formula(g)),
            Formula::Unary(UnaryOp::Finally, g) => Sub::Finally(self.intern_formula(g)),
            Formula::Unary(UnaryOp::Globally, _) => unreachable!("co-safe NNF has no G"),
            Formula::Binary(op, l, r) => {
                let (l, r) = (self.intern_formula(l), self.intern_formula(r));
                match op {
                    BinaryOp::And => Sub::And(l, r),
                    BinaryOp::Or => Sub::Or(l, r),
                    BinaryOp::Until => Sub::Until(l, r),
                    BinaryOp::StrongRelease => Sub::StrongRelease(l, r),
                    _ => unreachable!("co-safe NNF has no {op:?}"),
                }
            }
        };
        self.intern(sub)
    }

    fn proposition(&self, name: &str) -> u32 {
        self.propositions.iter().position(|p| p == name).expect("atoms were collected from this formula") as u32
    }

    /// Does subformula `id` hold on the one-letter trace `letter`?
    fn sub_holds_now(&self, id: SubId, letter: Letter) -> bool {
        match self.sub(id) {
            Sub::Bool(b) => b,
            Sub::Literal { proposition, positive } => letter.contains(proposition as usize) == positive,
            Sub::And(l, r) => self.sub_holds_now(l, letter) && self.sub_holds_now(r, letter),
            Sub::Or(l, r) => self.sub_holds_now(l, letter) || self.sub_holds_now(r, letter),
            Sub::Next(_) => false,
            Sub::Finally(g) | Sub::Until(_, g) => self.sub_holds_now(g, letter),
            Sub::StrongRelease(f, g) => self.sub_holds_now(f, letter) && self.sub_holds_now(g, letter),
        }
    }

    fn var_holds_now(&self, var: u32, letter: Letter) -> bool {
        match var.checked_sub(self.proposition_count()) {
            None => letter.contains(var as usize),
            Some(t) => self.sub_holds_now(self.temporal[t as usize], letter),
        }
    }

    /// Does residual `id` hold on the one-letter trace `letter`?
    fn holds_now(&self, id: BddId, letter: Letter) -> bool {
        self.bdd.eval(id, |var| self.var_holds_now(var, letter))
    }

    /// Progression of a subformula through `letter` (the rules of the module docs).
    fn progress_sub(&mut self, id: SubId, letter: Letter) -> BddId {
        if let Some(&done) = self.progressed_sub.get(&(id, letter)) {
            return done;
        }
        let result = match self.sub(id) {
            Sub::Bool(b) => Bdd::constant(b),
            Sub::Literal { proposition, positive } => Bdd::constant(letter.contains(proposition as usize) == positive),
            Sub::And(l, r) => {
                let (l, r) = (self.progress_sub(l, letter), self.progress_sub(r, letter));
                self.bdd.and(l, r)
            }
            Sub::Or(l, r) => {
                let (l, r) = (self.progress_sub(l, letter), self.progress_sub(r, letter));
                self.bdd.or(l, r)
            }
            Sub::Next(g) => self.boolean(g),
            Sub::Finally(g) => {
                let now = self.progress_sub(g, letter);
                self.bdd.or(now, self.boolean(id))
            }
            Sub::Until(f, g) => {
                let (pf, pg) = (self.progress_sub(f, letter), self.progress_sub(g, letter));
                let stay = self.bdd.and(pf, self.boolean(id));
                self.bdd.or(pg, stay)
            }
            Sub::StrongRelease(f, g) => {
                let (pf, pg) = (self.progress_sub(f, letter), self.progress_sub(g, letter));
                let stay = self.bdd.or(pf, self.boolean(id));
                self.bdd.and(pg, stay)
            }
        };
        self.progressed_sub.insert((id, letter), result);
        result
    }

    fn progress_var(&mut self, var: u32, letter: Letter) -> BddId {
        match var.checked_sub(self.proposition_count()) {
            None => Bdd::constant(letter.contains(var as usize)),
            Some(t) => {
                if let Some(&done) = self.progressed_var.get(&(var, letter)) {
                    return done;
                }
                let result = self.progress_sub(self.temporal[t as usize], letter);
                self.progressed_var.insert((var, letter), result);
                result
            }
        }
    }

    /// Progression of a residual: each variable replaced by its progression.
    fn progress(&mut self, id: BddId, letter: Letter) -> BddId {
        let Some(var) = self.bdd.var(id) else {
            return id;
        };
        if let Some(&done) = self.progressed.get(&(id, letter)) {
            return done;
        }
        let (low, high) = (self.bdd.low(id), self.bdd.high(id));
        let pv = self.progress_var(var, letter);
        let (pl, ph) = (self.progress(low, letter), self.progress(high, letter));
        let result = self.bdd.ite(pv, ph, pl);
        self.progressed.insert((id, letter), result);
        result
    }

    fn sub_formula(&self, id: SubId) -> Formula {
        let f = |s| self.sub_formula(s);
        match self.sub(id) {
            Sub::Bool(b) => Formula::Bool(b),
            Sub::Literal { proposition, positive } => {
                let atom = Formula::atom(self.propositions[proposition as usize].clone());
                if positive { atom } else { Formula::negation(atom) }
            }
            Sub::And(l, r) => Formula::binary(BinaryOp::And, f(l), f(r)),
            Sub::Or(l, r) => Formula::binary(BinaryOp::Or, f(l), f(r)),
            Sub::Next(g) => Formula::unary(UnaryOp::Next, f(g)),
            Sub::Finally(g) => Formula::unary(UnaryOp::Finally, f(g)),
            Sub::Until(l, r) => Formula::binary(BinaryOp::Until, f(l), f(r)),
            Sub::StrongRelease(l, r) => Formula::binary(BinaryOp::StrongRelease, f(l), f(r)),
        }
    }

    /// A residual as a formula. Residuals are monotone in the temporal variables, so `ite(v, H, L)` is written
    /// `(v & H) | L` for them.
    fn to_formula(&self, id: BddId) -> Formula {
        let Some(var) = self.bdd.var(id) else {
            return Formula::Bool(id == TRUE);
        };
        let (low, high) = (self.bdd.low(id), self.bdd.high(id));
        let and = |a: Formula, b: Formula| match (&a, &b) {
            (_, Formula::Bool(true)) => a,
            (Formula::Bool(true), _) => b,
            _ => Formula::binary(BinaryOp::And, a, b),
        };
        let or = |a: Formula, b: Formula| match (&a, &b) {
            (_, Formula::Bool(false)) => a,
            (Formula::Bool(false), _) => b,
            _ => Formula::binary(BinaryOp::Or, a, b),
        };
        let (h, l) = (self.to_formula(high), self.to_formula(low));
        match var.checked_sub(self.proposition_count()) {
            Some(t) => or(and(self.sub_formula(self.temporal[t as usize]), h), l),
            None => {
                let atom = Formula::atom(self.propositions[var as usize].clone());
                or(and(atom.clone(), h), and(Formula::negation(atom), l))
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum RawState {
    Accept,
    Residual(BddId),
}

/// A complete DFA with arbitrary state numbering; state 0 is the start.
#[derive(Clone, Debug)]
struct RawDfa {
    states: Vec<RawState>,
    letter_count: usize,
    next: Vec<usize>,
}

fn build_progression_automaton(
    closure: &mut Closure,
    root: BddId,
    letter_count: usize,
    options: &TranslateOptions,
) -> Result<RawDfa, Error> {
    let mut states = vec![RawState::Residual(root)];
    let mut index: HashMap<RawState, usize> = HashMap::from([(RawState::Residual(root), 0)]);
    let mut next = Vec::new();
    let mut current = 0;
    while current < states.len() {
        if states.len() > options.max_states || (current + 1) * letter_count > options.max_table {
            return Err(Error::TooLarge {
                states: states.len(),
                letters: letter_count,
                max_states: options.max_states,
                max_table: options.max_table,
            });
        }
        for l in 0..letter_count as u32 {
            let letter = Letter(l);
            let target = match states[current] {
                RawState::Accept => RawState::Accept,
                RawState::Residual(psi) if closure.holds_now(psi, letter) => RawState::Accept,
                RawState::Residual(psi) => RawState::Residual(closure.progress(psi, letter)),
            };
            let id = *index.entry(target).or_insert_with(|| {
                states.push(target);
                states.len() - 1
            });
            next.push(id);
        }
        current += 1;
    }
    Ok(RawDfa { states, letter_count, next })
}

/// Moore's partition refinement: split classes by the classes of their successors until nothing splits.
fn minimise(raw: &RawDfa) -> RawDfa {
    let n = raw.letter_count;
    let count = raw.states.len();
    let mut class: Vec<usize> = raw.states.iter().map(|s| usize::from(*s == RawState::Accept)).collect();
    let mut class_count = class.iter().copied().max().map_or(0, |m| m + 1);
    loop {
        let mut signatures: HashMap<Vec<usize>, usize> = HashMap::new();
        let mut refined = Vec::with_capacity(count);
        for s in 0..count {
            let mut signature = Vec::with_capacity(n + 1);
            signature.push(class[s]);
            signature.extend(raw.next[s * n..(s + 1) * n].iter().map(|&t| class[t]));
            let fresh = signatures.len();
            refined.push(*signatures.entry(signature).or_insert(fresh));
        }
        let refined_count = signatures.len();
        class = refined;
        if refined_count == class_count {
            break;
        }
        class_count = refined_count;
    }
    // Quotient: each class takes its first member as representative.
    let mut representative = vec![usize::MAX; class_count];
    for s in 0..count {
        if representative[class[s]] == usize::MAX {
            representative[class[s]] = s;
        }
    }
    // Renumber classes so that the start's class is 0.
    let mut order: Vec<usize> = (0..class_count).collect();
    order.sort_by_key(|&c| (c != class[0], representative[c]));
    let mut renumber = vec![0; class_count];
    for (new, &old) in order.iter().enumerate() {
        renumber[old] = new;
    }
    let states = order.iter().map(|&c| raw.states[representative[c]]).collect();
    let next = order
        .iter()
        .flat_map(|&c| {
            let r = representative[c];
            raw.next[r * n..(r + 1) * n].iter().map(|&t| renumber[class[t]])
        })
        .collect();
    RawDfa { states, letter_count: n, next }
}

/// Breadth-first from state 0, letters in increasing order, with a rejecting sink (a non-accepting state that only
/// loops) moved to the end.
fn breadth_first_order(raw: &RawDfa) -> Vec<usize> {
    let n = raw.letter_count;
    let is_sink = |s: usize| raw.states[s] != RawState::Accept && raw.next[s * n..(s + 1) * n].iter().all(|&t| t == s);
    let mut seen = vec![false; raw.states.len()];
    let mut order = vec![0];
    seen[0] = true;
    let mut sinks = Vec::new();
    let mut i = 0;
    while i < order.len() {
        let s = order[i];
        for &t in &raw.next[s * n..(s + 1) * n] {
            if !seen[t] {
                seen[t] = true;
                if is_sink(t) { sinks.push(t) } else { order.push(t) }
            }
        }
        i += 1;
    }
    if is_sink(0) {
        return order;
    }
    order.extend(sinks);
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ltl::parse_co_safe;

    fn dfa(s: &str) -> Dfa {
        Dfa::translate(&parse_co_safe(s).unwrap(), &TranslateOptions::default()).unwrap()
    }

    #[test]
    fn eventually_a_has_two_states_and_three_edges() {
        let d = dfa("F a");
        assert_eq!(d.stats(), DfaStats { states: 2, edges: 3, propositions: 1, accepting_states: 1 });
        assert_eq!(d.distance_to_accepting(d.start()), Some(1));
        assert_eq!(d.rejecting_sink(), None);
    }

    #[test]
    fn a_formula_that_can_fail_has_a_rejecting_sink_left_out_of_the_stats() {
        let d = dfa("a U b");
        let sink = d.rejecting_sink().expect("!a & !b fails a U b");
        assert_eq!(sink.index(), d.state_count() - 1);
        assert_eq!(d.distance_to_accepting(sink), None);
        assert_eq!(d.stats().states, 2);
    }

    #[test]
    fn strong_next_of_true_needs_a_second_letter() {
        let d = dfa("X true");
        assert!(!d.accepts(&[Letter(0)]));
        assert!(d.accepts(&[Letter(0), Letter(0)]));
    }

    #[test]
    fn false_is_a_single_state_with_no_edges() {
        let d = dfa("false");
        assert_eq!(d.stats(), DfaStats { states: 1, edges: 0, propositions: 0, accepting_states: 0 });
    }
}
