//! Co-safe LTL → minimal DFA, by formula progression over canonicalised formulas, then Moore minimisation.
//!
//! **Letters.** The alphabet is `2^AP` with `AP` the formula's own propositions, in order of first appearance; a
//! [`Letter`] is a bit set (bit `i` set ⇔ proposition `i` holds). The finished DFA's transition table and its
//! guards are explicit over the letters, so at most [`MAX_PROPOSITIONS`] propositions are accepted.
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
//! its `X`, `F`, `U`, `M` subformulas, as simplified), kept as a reduced ordered BDD over them: one node per Boolean
//! function, so the finitely many functions over a finite set of subformulas bound the state count and the
//! construction terminates. (Flattening and sorting `&`/`|` is not enough: `F d M !b M !b U F a` then progresses
//! forever.)
//! Progressing a residual replaces each variable by its progression (`ite(prog v, prog high, prog low)`). The
//! subformulas are simplified as they are interned, by equivalences of the finite semantics (`Closure::simplified`):
//! fewer subformulas, fewer variables and fewer residuals.
//!
//! **Symbolic letters.** The letter being read is itself a set of BDD variables, ordered before the residuals'
//! (see `Closure`), so one progression per state — not one per letter of `2^AP` — gives a BDD whose sub-diagrams
//! below the letter's variables are the state's distinct successors; together with "holds now" it becomes the
//! state's successor diagram (leaves: states). Moore's partition refinement then merges the states with equal
//! futures on those diagrams (a state's signature: its class and its diagram with leaves replaced by classes),
//! giving the minimal complete DFA, whose rejecting sink (if any) is kept as a state but left out of
//! [`Dfa::stats`], as Spot counts. Only the minimal DFA gets an explicit transition table.

use std::collections::VecDeque;

use super::Error;
use super::bdd::{Bdd, BddId, FALSE, IdMap, TRUE};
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
    /// The translation stops with [`Error::TooLarge`] once it has found more states of the progression automaton
    /// than this, or once the states found × 2^propositions exceed this many transition-table entries (the
    /// minimal DFA's table is explicit, and has at most as many states as were found). Defaults 1 000 000 states
    /// and 20 000 000 entries (about 240 MB while the table is built; `F q0 & … & F q11`, 4 096 states × 4 096
    /// letters, fits).
    pub max_states: usize,
    pub max_table: usize,
    /// The translation stops with [`Error::TooManyBddNodes`] once the residuals' BDDs hold more nodes than this.
    /// Default 4 000 000 (about 320 MB with their tables). Nested `U`/`M` formulas whose automata outgrow the
    /// table budget reach it first (one grew to 30 M nodes over 47 s before the table budget stopped it), while
    /// the formulas of `examples/ltl_fuzz.rs` that translate (1 564 of 1 800 with seeds 1–3) peak at 2.9 M.
    pub max_bdd_nodes: usize,
}

impl Default for TranslateOptions {
    fn default() -> Self {
        TranslateOptions {
            minimisation: Minimisation::Minimal,
            max_states: 1_000_000,
            max_table: 20_000_000,
            max_bdd_nodes: 4_000_000,
        }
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
    residuals: Residuals,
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
        let raw = build_progression_automaton(&mut closure, root, options)?;
        let raw = match options.minimisation {
            Minimisation::Minimal => minimise(&raw),
            Minimisation::Raw => raw,
        };
        Ok(Dfa::from_raw(raw.explicit(closure.proposition_count()), &mut closure))
    }

    fn from_raw(raw: RawDfa, closure: &mut Closure) -> Dfa {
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
        let roots = order
            .iter()
            .map(|&old| match raw.states[old] {
                RawState::Accept => None,
                RawState::Residual(node) => Some(node),
            })
            .collect();
        let residuals = closure.residuals(roots);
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

    /// The propositions `letter` makes true, by name, in the DFA's order.
    pub fn names(&self, letter: Letter) -> Vec<String> {
        self.propositions.iter().enumerate().filter(|(i, _)| letter.contains(*i)).map(|(_, p)| p.clone()).collect()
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
    /// Written out on demand from the state's BDD, whose formula can be far larger than the diagram.
    pub fn residual(&self, state: StateId) -> Formula {
        match self.residuals.roots[state.index()] {
            None => Formula::Bool(true),
            Some(root) => self.residuals.formula(root),
        }
    }

    /// The states counted by [`Dfa::stats`]: all but the rejecting sink, unless the sink is the start.
    pub fn counted_states(&self) -> impl Iterator<Item = StateId> + '_ {
        (0..self.state_count() as u32).map(StateId).filter(|&s| Some(s) != self.sink || s == self.start())
    }

    /// The edges between counted states, one per (source, destination), in state then destination order.
    pub fn edges(&self) -> Vec<Edge> {
        let mut edges = Vec::new();
        // `slot[t]`: where this state's edge to `t` is in `by_target`, valid when `stamp[t]` is this state.
        let (mut slot, mut stamp) = (vec![0; self.state_count()], vec![usize::MAX; self.state_count()]);
        for from in self.counted_states() {
            let mut by_target: Vec<(StateId, Vec<Letter>)> = Vec::new();
            for l in 0..self.letter_count as u32 {
                let to = self.step(from, Letter(l));
                if Some(to) == self.sink {
                    continue;
                }
                if stamp[to.index()] != from.index() {
                    stamp[to.index()] = from.index();
                    slot[to.index()] = by_target.len();
                    by_target.push((to, Vec::new()));
                }
                by_target[slot[to.index()]].1.push(Letter(l));
            }
            by_target.sort_by_key(|(t, _)| *t);
            edges.extend(by_target.into_iter().map(|(to, letters)| Edge { from, to, letters }));
        }
        edges
    }

    /// How many edges [`Dfa::edges`] has, without listing their letters.
    fn edge_count(&self) -> usize {
        let mut stamp = vec![usize::MAX; self.state_count()];
        let mut count = 0;
        for from in self.counted_states() {
            let row = &self.next[from.index() * self.letter_count..(from.index() + 1) * self.letter_count];
            for &to in row {
                if Some(to) != self.sink && stamp[to.index()] != from.index() {
                    stamp[to.index()] = from.index();
                    count += 1;
                }
            }
        }
        count
    }

    pub fn stats(&self) -> DfaStats {
        DfaStats {
            states: self.counted_states().count(),
            edges: self.edge_count(),
            propositions: self.propositions.len(),
            accepting_states: self.accepting.iter().filter(|&&a| a).count(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct SubId(u32);

/// A subformula of the co-safe NNF, hash-consed and simplified (`Closure::simplified`): junctions with one Boolean
/// function are one subformula, as written first; the BDD is the canonical form of the residuals.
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

/// The formula's subformulas, the BDD variables they stand for, and memoised symbolic progression.
///
/// BDD variables, in this order: `0..P` are the propositions *of the letter being read* (the symbolic letter);
/// from `P` on, the residual variables, one per proposition as a residual mentions it (`!a` is its negation) and
/// one per temporal subformula (`X`, `F`, `U`, `M`), numbered as interning meets them (bottom-up), so that a
/// proposition's variable comes shortly before the first temporal subformula over it, not above every temporal
/// variable (why: ARCHITECTURE.md). A residual is a BDD over the residual variables, i.e. a Boolean combination of
/// literals and temporal subformulas to be read from the next letter on. Its progression and its "holds now" are
/// BDDs over the letter's variables too; with those first in the order, the distinct successors of a state are the
/// distinct sub-diagrams where the letter's variables end.
struct Closure<'a> {
    propositions: &'a [String],
    subs: Vec<Sub>,
    ids: IdMap<Sub, SubId>,
    /// The first subformula interned for each Boolean function.
    by_function: IdMap<BddId, SubId>,
    /// The Boolean structure of each subformula as a BDD.
    boolean: Vec<BddId>,
    /// What residual variable `P + i` stands for.
    residual_vars: Vec<ResidualVar>,
    /// The residual variable of each proposition, once a literal has asked for it.
    proposition_vars: Vec<Option<u32>>,
    bdd: Bdd,
    progressed_sub: IdMap<SubId, BddId>,
    now_sub: IdMap<SubId, BddId>,
    progressed: IdMap<BddId, BddId>,
    now: IdMap<BddId, BddId>,
}

/// What a residual variable of the [`Closure`] (one from `P` on) stands for.
#[derive(Clone, Copy)]
enum ResidualVar {
    /// A proposition as a residual mentions it.
    Proposition(u32),
    /// A temporal subformula.
    Temporal(SubId),
}

impl<'a> Closure<'a> {
    fn new(propositions: &'a [String]) -> Closure<'a> {
        Closure {
            propositions,
            subs: Vec::new(),
            ids: IdMap::default(),
            by_function: IdMap::default(),
            boolean: Vec::new(),
            residual_vars: Vec::new(),
            proposition_vars: vec![None; propositions.len()],
            bdd: Bdd::new(),
            progressed_sub: IdMap::default(),
            now_sub: IdMap::default(),
            progressed: IdMap::default(),
            now: IdMap::default(),
        }
    }

    /// What a variable stands for; `None` for the letter's own.
    fn classify(&self, var: u32) -> Option<ResidualVar> {
        let residual = var.checked_sub(self.proposition_count())?;
        Some(self.residual_vars[residual as usize])
    }

    /// A new residual variable, after all those made so far.
    fn new_residual_var(&mut self, meaning: ResidualVar) -> u32 {
        self.residual_vars.push(meaning);
        self.proposition_count() + self.residual_vars.len() as u32 - 1
    }

    /// The residual variable of a proposition, made when a literal first asks for it.
    fn proposition_var(&mut self, proposition: u32) -> u32 {
        match self.proposition_vars[proposition as usize] {
            Some(var) => var,
            None => {
                let var = self.new_residual_var(ResidualVar::Proposition(proposition));
                self.proposition_vars[proposition as usize] = Some(var);
                var
            }
        }
    }

    fn proposition_count(&self) -> u32 {
        self.propositions.len() as u32
    }

    fn intern(&mut self, sub: Sub) -> SubId {
        if let Some(&id) = self.ids.get(&sub) {
            return id;
        }
        let id = match self.simplified(sub) {
            Ok(id) => id,
            Err(sub) => self.intern_new(sub),
        };
        self.ids.insert(sub, id);
        id
    }

    /// An equivalent subformula already interned (or simpler), if a rule below gives one; else `sub` itself.
    ///
    /// Junctions are equal when their Boolean functions are (over literals and temporal subformulas, so a
    /// constant function is a constant formula). The temporal rules are equivalences of the finite semantics
    /// (`X true` stays: it asks for a second letter):
    ///
    /// ```text
    /// X false = F false = f U false = false    false U g = g    F true = f U true = true
    /// f U g = F g where f | g is always true (true U g, !a U a, …)
    /// f M g = false where f & g is never true (false M g, f M false, !a M a, …)
    /// true M g = g    f M true = F f    f U f = f M f = f
    /// F F g = F g    F(f U g) = F g    F(f M g) = F(f & g)    f U F g = F g
    /// ```
    fn simplified(&mut self, sub: Sub) -> Result<SubId, Sub> {
        let rewritten = match sub {
            Sub::And(l, r) | Sub::Or(l, r) => {
                let (l, r) = (self.boolean(l), self.boolean(r));
                let function = if matches!(sub, Sub::And(..)) { self.bdd.and(l, r) } else { self.bdd.or(l, r) };
                match function {
                    TRUE => Sub::Bool(true),
                    FALSE => Sub::Bool(false),
                    _ => return self.by_function.get(&function).copied().ok_or(sub),
                }
            }
            Sub::Next(g) => match self.sub(g) {
                Sub::Bool(false) => Sub::Bool(false),
                _ => return Err(sub),
            },
            Sub::Finally(g) => match self.sub(g) {
                Sub::Bool(_) | Sub::Finally(_) => return Ok(g),
                Sub::Until(_, h) => Sub::Finally(h),
                Sub::StrongRelease(f, h) => {
                    let both = self.intern(Sub::And(f, h));
                    Sub::Finally(both)
                }
                _ => return Err(sub),
            },
            Sub::Until(f, g) => match (self.sub(f), self.sub(g)) {
                (_, Sub::Bool(_) | Sub::Finally(_)) => return Ok(g),
                (Sub::Bool(false), _) => return Ok(g),
                _ if f == g => return Ok(g),
                _ if self.bdd.or(self.boolean(f), self.boolean(g)) == TRUE => Sub::Finally(g),
                _ => return Err(sub),
            },
            Sub::StrongRelease(f, g) => match (self.sub(f), self.sub(g)) {
                (Sub::Bool(true), _) => return Ok(g),
                (_, Sub::Bool(true)) => Sub::Finally(f),
                _ if f == g => return Ok(g),
                _ if self.bdd.and(self.boolean(f), self.boolean(g)) == FALSE => Sub::Bool(false),
                _ => return Err(sub),
            },
            Sub::Bool(_) | Sub::Literal { .. } => return Err(sub),
        };
        Ok(self.intern(rewritten))
    }

    fn intern_new(&mut self, sub: Sub) -> SubId {
        let id = SubId(self.subs.len() as u32);
        let boolean = match sub {
            Sub::Bool(b) => Bdd::constant(b),
            Sub::Literal { proposition, positive } => {
                let var = self.proposition_var(proposition);
                let v = self.bdd.variable(var);
                if positive { v } else { self.bdd.not(v) }
            }
            Sub::And(l, r) => self.bdd.and(self.boolean(l), self.boolean(r)),
            Sub::Or(l, r) => self.bdd.or(self.boolean(l), self.boolean(r)),
            Sub::Next(_) | Sub::Finally(_) | Sub::Until(..) | Sub::StrongRelease(..) => {
                let var = self.new_residual_var(ResidualVar::Temporal(id));
                self.bdd.variable(var)
            }
        };
        self.subs.push(sub);
        self.boolean.push(boolean);
        self.by_function.entry(boolean).or_insert(id);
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

    /// The letter's literal: variable `proposition` of the symbolic letter, or its negation.
    fn letter_literal(&mut self, proposition: u32, positive: bool) -> BddId {
        let v = self.bdd.variable(proposition);
        if positive { v } else { self.bdd.not(v) }
    }

    /// When subformula `id` holds on a one-letter trace: a BDD over the letter's variables.
    fn sub_now(&mut self, id: SubId) -> BddId {
        if let Some(&done) = self.now_sub.get(&id) {
            return done;
        }
        let result = match self.sub(id) {
            Sub::Bool(b) => Bdd::constant(b),
            Sub::Literal { proposition, positive } => self.letter_literal(proposition, positive),
            Sub::And(l, r) => {
                let (l, r) = (self.sub_now(l), self.sub_now(r));
                self.bdd.and(l, r)
            }
            Sub::Or(l, r) => {
                let (l, r) = (self.sub_now(l), self.sub_now(r));
                self.bdd.or(l, r)
            }
            Sub::Next(_) => Bdd::constant(false),
            Sub::Finally(g) | Sub::Until(_, g) => self.sub_now(g),
            Sub::StrongRelease(f, g) => {
                let (f, g) = (self.sub_now(f), self.sub_now(g));
                self.bdd.and(f, g)
            }
        };
        self.now_sub.insert(id, result);
        result
    }

    /// Progression of a subformula through the symbolic letter (the rules of the module docs): a BDD over the
    /// letter's variables and the residual variables.
    fn progress_sub(&mut self, id: SubId) -> BddId {
        if let Some(&done) = self.progressed_sub.get(&id) {
            return done;
        }
        let result = match self.sub(id) {
            Sub::Bool(b) => Bdd::constant(b),
            Sub::Literal { proposition, positive } => self.letter_literal(proposition, positive),
            Sub::And(l, r) => {
                let (l, r) = (self.progress_sub(l), self.progress_sub(r));
                self.bdd.and(l, r)
            }
            Sub::Or(l, r) => {
                let (l, r) = (self.progress_sub(l), self.progress_sub(r));
                self.bdd.or(l, r)
            }
            Sub::Next(g) => self.boolean(g),
            Sub::Finally(g) => {
                let now = self.progress_sub(g);
                self.bdd.or(now, self.boolean(id))
            }
            Sub::Until(f, g) => {
                let (pf, pg) = (self.progress_sub(f), self.progress_sub(g));
                let stay = self.bdd.and(pf, self.boolean(id));
                self.bdd.or(pg, stay)
            }
            Sub::StrongRelease(f, g) => {
                let (pf, pg) = (self.progress_sub(f), self.progress_sub(g));
                let stay = self.bdd.or(pf, self.boolean(id));
                self.bdd.and(pg, stay)
            }
        };
        self.progressed_sub.insert(id, result);
        result
    }

    /// Residual `id` with each variable replaced: its propositions by the letter's, its temporal subformulas by when
    /// they hold now (`now`) or by their progression (otherwise). `substitute(ψ, true)` is `now(ψ, σ)` and
    /// `substitute(ψ, false)` is `prog(ψ, σ)`, both for the symbolic letter `σ`.
    fn substitute(&mut self, id: BddId, now: bool) -> BddId {
        let Some(var) = self.bdd.var(id) else {
            return id;
        };
        let memo = if now { &self.now } else { &self.progressed };
        if let Some(&done) = memo.get(&id) {
            return done;
        }
        let (low, high) = (self.bdd.low(id), self.bdd.high(id));
        let replacement = match self.classify(var) {
            Some(ResidualVar::Proposition(p)) => self.letter_literal(p, true),
            Some(ResidualVar::Temporal(t)) if now => self.sub_now(t),
            Some(ResidualVar::Temporal(t)) => self.progress_sub(t),
            None => unreachable!("residuals do not mention the letter being read"),
        };
        let (l, h) = (self.substitute(low, now), self.substitute(high, now));
        let result = self.bdd.ite(replacement, h, l);
        let memo = if now { &mut self.now } else { &mut self.progressed };
        memo.insert(id, result);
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

    /// The residuals of states `roots` (`None` for `⊤`), kept for writing out.
    fn residuals(&mut self, roots: Vec<Option<BddId>>) -> Residuals {
        Residuals {
            bdd: std::mem::take(&mut self.bdd).into_nodes(),
            roots,
            letter_vars: self.proposition_count(),
            vars: self
                .residual_vars
                .iter()
                .map(|&v| match v {
                    ResidualVar::Proposition(p) => Formula::atom(self.propositions[p as usize].clone()),
                    ResidualVar::Temporal(t) => self.sub_formula(t),
                })
                .collect(),
        }
    }
}

/// The residual formulas of a DFA's states as BDDs (the closure's variables from `P` on), written out as formulas
/// on demand.
#[derive(Clone, Debug)]
struct Residuals {
    bdd: Bdd,
    roots: Vec<Option<BddId>>,
    /// `P`, the number of the letter's variables.
    letter_vars: u32,
    /// The formula of residual variable `P + i`: an atom, or a temporal subformula.
    vars: Vec<Formula>,
}

impl Residuals {
    /// A residual as a formula. Residuals are monotone in the temporal variables, so `ite(v, H, L)` is written
    /// `(v & H) | L` for them (and `(a & H) | (!a & L)` for an atom).
    fn formula(&self, id: BddId) -> Formula {
        let Some(var) = self.bdd.var(id) else {
            return Formula::Bool(id == TRUE);
        };
        let (low, high) = (self.bdd.low(id), self.bdd.high(id));
        let and = |a: Formula, b: Formula| match (&a, &b) {
            (_, Formula::Bool(false)) | (Formula::Bool(false), _) => Formula::Bool(false),
            (_, Formula::Bool(true)) => a,
            (Formula::Bool(true), _) => b,
            _ => Formula::binary(BinaryOp::And, a, b),
        };
        let or = |a: Formula, b: Formula| match (&a, &b) {
            (_, Formula::Bool(true)) | (Formula::Bool(true), _) => Formula::Bool(true),
            (_, Formula::Bool(false)) => a,
            (Formula::Bool(false), _) => b,
            _ => Formula::binary(BinaryOp::Or, a, b),
        };
        let (h, l) = (self.formula(high), self.formula(low));
        let residual = var.checked_sub(self.letter_vars).expect("residuals do not mention the letter being read");
        let formula = self.vars[residual as usize].clone();
        match formula {
            Formula::Atom(_) => or(and(formula.clone(), h), and(Formula::negation(formula), l)),
            _ => or(and(formula, h), l),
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

/// A node of a successor diagram: a reduced decision diagram over the letter's propositions (variable `i` is
/// proposition `i`, tested in increasing order) whose leaves are states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Node {
    Leaf(usize),
    Branch { var: u32, low: u32, high: u32 },
}

/// Hash-consed successor diagrams: equal diagrams are one node.
#[derive(Default)]
struct Diagrams {
    nodes: Vec<Node>,
    unique: IdMap<Node, u32>,
}

impl Diagrams {
    fn make(&mut self, node: Node) -> u32 {
        if let Node::Branch { low, high, .. } = node
            && low == high
        {
            return low;
        }
        if let Some(&id) = self.unique.get(&node) {
            return id;
        }
        let id = self.nodes.len() as u32;
        self.nodes.push(node);
        self.unique.insert(node, id);
        id
    }

    /// Writes the target of every letter under `node` into `row`, `k` propositions decided (the low `k` bits of
    /// `bits`) out of `p`.
    fn fill(&self, node: u32, k: u32, bits: usize, p: u32, row: &mut [usize]) {
        match self.nodes[node as usize] {
            Node::Leaf(target) => {
                for rest in 0..1usize << (p - k) {
                    row[bits | rest << k] = target;
                }
            }
            Node::Branch { var, low, high } if var == k => {
                self.fill(low, k + 1, bits, p, row);
                self.fill(high, k + 1, bits | 1 << k, p, row);
            }
            Node::Branch { .. } => {
                self.fill(node, k + 1, bits, p, row);
                self.fill(node, k + 1, bits | 1 << k, p, row);
            }
        }
    }

    /// A memo for [`Diagrams::relabel`]: one slot per node of these diagrams (they are numbered densely).
    fn relabel_memo(&self) -> Vec<u32> {
        vec![u32::MAX; self.nodes.len()]
    }

    /// The diagram under `node` with every leaf `t` replaced by `leaf(t)`, built in `into` (memoised in `memo`, made
    /// by [`Diagrams::relabel_memo`]; `u32::MAX` is "not yet").
    fn relabel(&self, node: u32, leaf: &impl Fn(usize) -> usize, into: &mut Diagrams, memo: &mut [u32]) -> u32 {
        let done = memo[node as usize];
        if done != u32::MAX {
            return done;
        }
        let result = match self.nodes[node as usize] {
            Node::Leaf(t) => into.make(Node::Leaf(leaf(t))),
            Node::Branch { var, low, high } => {
                let (low, high) = (self.relabel(low, leaf, into, memo), self.relabel(high, leaf, into, memo));
                into.make(Node::Branch { var, low, high })
            }
        };
        memo[node as usize] = result;
        result
    }
}

/// A DFA whose transitions are successor diagrams, one per state; state 0 is the start.
struct SymbolicDfa {
    states: Vec<RawState>,
    successors: Vec<u32>,
    diagrams: Diagrams,
}

impl SymbolicDfa {
    /// The explicit transition table. It fits the table budget: `build_progression_automaton` checked the budget
    /// on every state it found, at least as many as these.
    fn explicit(&self, propositions: u32) -> RawDfa {
        let letter_count = 1usize << propositions;
        let mut next = vec![0; self.states.len() * letter_count];
        for (s, row) in next.chunks_mut(letter_count).enumerate() {
            self.diagrams.fill(self.successors[s], 0, 0, propositions, row);
        }
        RawDfa { states: self.states.clone(), letter_count, next }
    }
}

/// The progression automaton, built with symbolic letters: one progression per state (not per letter), whose
/// distinct sub-diagrams below the letter's variables are the state's distinct successors.
fn build_progression_automaton(
    closure: &mut Closure,
    root: BddId,
    options: &TranslateOptions,
) -> Result<SymbolicDfa, Error> {
    let mut automaton =
        SymbolicDfa { states: vec![RawState::Residual(root)], successors: Vec::new(), diagrams: Diagrams::default() };
    let mut index: IdMap<RawState, usize> = IdMap::from_iter([(RawState::Residual(root), 0)]);
    let mut memo: IdMap<(BddId, BddId), u32> = IdMap::default();
    let mut current = 0;
    while current < automaton.states.len() {
        let letters = 1usize << closure.proposition_count();
        // States found (not only those expanded) count: a formula whose automaton outgrows the budget is refused
        // as soon as its frontier shows it, instead of after every state before it has been progressed.
        let found = automaton.states.len();
        if closure.bdd.node_count() > options.max_bdd_nodes {
            return Err(Error::TooManyBddNodes {
                nodes: closure.bdd.node_count(),
                states: found,
                max: options.max_bdd_nodes,
            });
        }
        if found > options.max_states || found.saturating_mul(letters) > options.max_table {
            return Err(Error::TooLarge {
                states: automaton.states.len(),
                letters,
                max_states: options.max_states,
                max_table: options.max_table,
            });
        }
        let (now, next) = match automaton.states[current] {
            RawState::Accept => (TRUE, TRUE),
            RawState::Residual(psi) => (closure.substitute(psi, true), closure.substitute(psi, false)),
        };
        let diagram = successors(closure, &mut automaton, &mut index, &mut memo, now, next);
        automaton.successors.push(diagram);
        current += 1;
    }
    Ok(automaton)
}

/// The successor diagram of a state whose "holds now" is `now` and whose progression is `next`: `⊤` where `now`
/// holds, else the residual that `next` leaves once the letter's variables are decided.
fn successors(
    closure: &Closure,
    automaton: &mut SymbolicDfa,
    index: &mut IdMap<RawState, usize>,
    memo: &mut IdMap<(BddId, BddId), u32>,
    now: BddId,
    next: BddId,
) -> u32 {
    if let Some(&done) = memo.get(&(now, next)) {
        return done;
    }
    let p = closure.proposition_count();
    let bdd = &closure.bdd;
    let letter_var = |id: BddId| bdd.var(id).filter(|&v| v < p);
    let result = match letter_var(now).into_iter().chain(letter_var(next)).min() {
        None => {
            let state = if now == TRUE { RawState::Accept } else { RawState::Residual(next) };
            let target = *index.entry(state).or_insert_with(|| {
                automaton.states.push(state);
                automaton.states.len() - 1
            });
            automaton.diagrams.make(Node::Leaf(target))
        }
        Some(var) => {
            let split = |id: BddId| if bdd.var(id) == Some(var) { (bdd.low(id), bdd.high(id)) } else { (id, id) };
            let ((now0, now1), (next0, next1)) = (split(now), split(next));
            let low = successors(closure, automaton, index, memo, now0, next0);
            let high = successors(closure, automaton, index, memo, now1, next1);
            automaton.diagrams.make(Node::Branch { var, low, high })
        }
    };
    memo.insert((now, next), result);
    result
}

/// Moore's partition refinement on successor diagrams: a state's signature is its class and its diagram with
/// every leaf replaced by that leaf's class (hash-consed, so equal signatures are equal numbers); classes split
/// until nothing splits.
fn minimise(raw: &SymbolicDfa) -> SymbolicDfa {
    let count = raw.states.len();
    let mut class: Vec<usize> = raw.states.iter().map(|s| usize::from(*s == RawState::Accept)).collect();
    let mut class_count = class.iter().copied().max().map_or(0, |m| m + 1);
    loop {
        let mut arena = Diagrams::default();
        let mut memo = raw.diagrams.relabel_memo();
        let mut signatures: IdMap<(usize, u32), usize> = IdMap::default();
        let mut refined = Vec::with_capacity(count);
        for s in 0..count {
            let diagram = raw.diagrams.relabel(raw.successors[s], &|t| class[t], &mut arena, &mut memo);
            let fresh = signatures.len();
            refined.push(*signatures.entry((class[s], diagram)).or_insert(fresh));
        }
        let refined_count = signatures.len();
        class = refined;
        if refined_count == class_count {
            break;
        }
        class_count = refined_count;
    }
    // Quotient: each class takes its first member as representative; the start's class becomes 0.
    let mut representative = vec![usize::MAX; class_count];
    for s in 0..count {
        if representative[class[s]] == usize::MAX {
            representative[class[s]] = s;
        }
    }
    let mut order: Vec<usize> = (0..class_count).collect();
    order.sort_by_key(|&c| (c != class[0], representative[c]));
    let mut renumber = vec![0; class_count];
    for (new, &old) in order.iter().enumerate() {
        renumber[old] = new;
    }
    let mut diagrams = Diagrams::default();
    let mut memo = raw.diagrams.relabel_memo();
    let leaf = |t: usize| renumber[class[t]];
    let successors = order
        .iter()
        .map(|&c| raw.diagrams.relabel(raw.successors[representative[c]], &leaf, &mut diagrams, &mut memo))
        .collect();
    let states = order.iter().map(|&c| raw.states[representative[c]]).collect();
    SymbolicDfa { states, successors, diagrams }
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
    fn residuals_are_written_without_constant_branches() {
        // `ite(a, true, false)` was written `a | !a & false`.
        let names = |f: &str| {
            let d = dfa(f);
            (0..d.state_count() as u32).map(|s| d.residual(StateId(s)).to_string()).collect::<Vec<_>>()
        };
        assert_eq!(names("a"), ["a", "true", "false"]);
        assert_eq!(names("!a & X a"), ["!a & X a", "a", "true", "false"]);
        assert_eq!(names("X X a"), ["X X a", "X a", "a", "true", "false"]);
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

    /// Each rule of `Closure::simplified`, with `P = a & X b` and `Q = b U !a`: the two sides intern as one
    /// subformula, and the DFA of the left side, alone and under `X` and `U`, agrees with the semantics of the
    /// formula as written on every trace of up to four letters over `a`, `b`. The constants are written `a & !a` and
    /// `b | !b`: the NNF already folds `true` and `false` as written.
    #[test]
    fn each_simplification_fires_and_keeps_the_meaning() {
        let (f, g) = ("(a & X b)", "(b U !a)");
        let rules = [
            ("X (a & !a)", "false"),
            ("F (a & !a)", "false"),
            ("F (b | !b)", "true"),
            ("P U (a & !a)", "false"),
            ("P U (b | !b)", "true"),
            ("(a & !a) U Q", "Q"),
            ("(b | !b) U Q", "F Q"),
            ("P M (a & !a)", "false"),
            ("(a & !a) M Q", "false"),
            ("(b | !b) M Q", "Q"),
            ("P M (b | !b)", "F P"),
            ("Q U Q", "Q"),
            ("Q M Q", "Q"),
            ("F F Q", "F Q"),
            ("F (P U Q)", "F Q"),
            ("F (P M Q)", "F (P & Q)"),
            ("P U F Q", "F Q"),
            ("!a U a", "F a"),
            ("(!a | b) U (a & !b)", "F (a & !b)"),
            ("!a M a", "false"),
            ("P M (!a & Q)", "false"),
            ("(P | b) & (b | P) & P", "P"),
        ];
        let expand = |text: &str| text.replace('P', f).replace('Q', g);
        let letters: Vec<Vec<&str>> = vec![vec![], vec!["a"], vec!["b"], vec!["a", "b"]];
        for (lhs, rhs) in rules {
            let (lhs, rhs) = (parse_co_safe(&expand(lhs)).unwrap(), parse_co_safe(&expand(rhs)).unwrap());
            let propositions = ["a".to_owned(), "b".to_owned()];
            let mut closure = Closure::new(&propositions);
            let (l, r) = (closure.intern_formula(lhs.nnf()), closure.intern_formula(rhs.nnf()));
            assert_eq!(l, r, "{} simplifies to {}, not {}", lhs.formula(), rhs.formula(), closure.sub_formula(l));
            // At the first position and at later ones: the rule applies under `X` and `U` too.
            for context in ["{}", "X({})", "b U ({})"] {
                let formula = parse_co_safe(&context.replace("{}", &lhs.formula().to_string())).unwrap();
                let d = Dfa::translate(&formula, &TranslateOptions::default()).unwrap();
                let mut traces: Vec<Vec<&[&str]>> = vec![vec![]];
                for _ in 0..4 {
                    traces = traces
                        .iter()
                        .flat_map(|t| letters.iter().map(move |l| [t.as_slice(), &[l.as_slice()]].concat()))
                        .collect();
                    for trace in &traces {
                        let word: Vec<Letter> = trace.iter().map(|v| d.letter(*v)).collect();
                        let meaning = crate::ltl::semantics::satisfied_by_some_prefix(formula.formula(), trace);
                        assert_eq!(d.accepts(&word), meaning, "{} on {trace:?}", formula.formula());
                    }
                }
            }
        }
    }

    #[test]
    fn a_propositions_variable_comes_shortly_before_the_first_temporal_subformula_over_it() {
        let propositions = ["a".to_owned(), "b".to_owned(), "c".to_owned()];
        let mut closure = Closure::new(&propositions);
        closure.intern_formula(parse_co_safe("F a & X (b U !a) & F (c & b)").unwrap().nnf());
        let p = closure.proposition_count();
        let names: Vec<String> = (p..p + closure.residual_vars.len() as u32)
            .map(|var| match closure.classify(var) {
                Some(ResidualVar::Proposition(a)) => propositions[a as usize].clone(),
                Some(ResidualVar::Temporal(t)) => closure.sub_formula(t).to_string(),
                None => unreachable!("{var} is a residual variable"),
            })
            .collect();
        // `!a` is the negation of `a`'s variable, not a variable of its own.
        assert_eq!(names, ["a", "F a", "b", "b U !a", "X(b U !a)", "c", "F(c & b)"]);
    }

    #[test]
    fn false_is_a_single_state_with_no_edges() {
        let d = dfa("false");
        assert_eq!(d.stats(), DfaStats { states: 1, edges: 0, propositions: 0, accepting_states: 0 });
    }
}
