//! The reference semantics: LTL over finite, nonempty traces with a *strong* next (LTLf), written for obvious
//! correctness rather than speed. It is the oracle of the tests and of the planner's verifier.
//!
//! For a trace `w = w_0 … w_{n-1}` and a position `i < n`:
//!
//! | formula | holds at `i` when |
//! |---|---|
//! | `a` | `a ∈ w_i` |
//! | `X f` | `i + 1 < n` and `f` holds at `i + 1` |
//! | `F f` | `f` holds at some `j ∈ [i, n)` |
//! | `G f` | `f` holds at every `j ∈ [i, n)` |
//! | `f U g` | `g` holds at some `j ∈ [i, n)` and `f` at every `k ∈ [i, j)` |
//! | `f W g` | `f U g` or `G f` |
//! | `f R g` | at every `j ∈ [i, n)`, `g` holds or `f` held at some `k ∈ [i, j)` |
//! | `f M g` | `f` and `g` hold at some `j ∈ [i, n)` and `g` at every `k ∈ [i, j)` |
//!
//! A task is met by a trace when some nonempty prefix of it satisfies the task's co-safe NNF at position 0
//! ([`satisfied_by_some_prefix`]): that is the language the DFA of [`super::Dfa`] accepts.

use std::collections::BTreeSet;

use super::formula::{BinaryOp, Formula, UnaryOp};

/// One letter of a trace: the set of atomic propositions that hold.
pub trait Valuation {
    fn holds(&self, atom: &str) -> bool;
}

impl Valuation for BTreeSet<String> {
    fn holds(&self, atom: &str) -> bool {
        self.contains(atom)
    }
}

impl Valuation for [&str] {
    fn holds(&self, atom: &str) -> bool {
        self.contains(&atom)
    }
}

impl Valuation for Vec<String> {
    fn holds(&self, atom: &str) -> bool {
        self.iter().any(|a| a == atom)
    }
}

impl<T: Valuation + ?Sized> Valuation for &T {
    fn holds(&self, atom: &str) -> bool {
        (**self).holds(atom)
    }
}

/// Does `f` hold on the whole `trace` (at position 0)? False on the empty trace.
pub fn holds<V: Valuation>(f: &Formula, trace: &[V]) -> bool {
    !trace.is_empty() && holds_at(f, trace, 0)
}

/// Does some nonempty prefix of `trace` satisfy `f`?
pub fn satisfied_by_some_prefix<V: Valuation>(f: &Formula, trace: &[V]) -> bool {
    (1..=trace.len()).any(|k| holds(f, &trace[..k]))
}

fn holds_at<V: Valuation>(f: &Formula, w: &[V], i: usize) -> bool {
    let n = w.len();
    match f {
        Formula::Bool(b) => *b,
        Formula::Atom(a) => w[i].holds(a),
        Formula::Unary(op, g) => match op {
            UnaryOp::Not => !holds_at(g, w, i),
            UnaryOp::Next => i + 1 < n && holds_at(g, w, i + 1),
            UnaryOp::Finally => (i..n).any(|j| holds_at(g, w, j)),
            UnaryOp::Globally => (i..n).all(|j| holds_at(g, w, j)),
        },
        Formula::Binary(op, l, r) => {
            let l_at = |j| holds_at(l, w, j);
            let r_at = |j| holds_at(r, w, j);
            let until = || (i..n).any(|j| r_at(j) && (i..j).all(l_at));
            match op {
                BinaryOp::And => l_at(i) && r_at(i),
                BinaryOp::Or => l_at(i) || r_at(i),
                BinaryOp::Implies => !l_at(i) || r_at(i),
                BinaryOp::Equiv => l_at(i) == r_at(i),
                BinaryOp::Xor => l_at(i) != r_at(i),
                BinaryOp::Until => until(),
                BinaryOp::WeakUntil => until() || (i..n).all(l_at),
                BinaryOp::Release => (i..n).all(|j| r_at(j) || (i..j).any(l_at)),
                BinaryOp::StrongRelease => (i..n).any(|j| l_at(j) && r_at(j) && (i..j).all(r_at)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ltl::parse;

    fn check(formula: &str, trace: &[&[&str]]) -> bool {
        holds(&parse(formula).unwrap(), trace)
    }

    #[test]
    fn next_is_strong_on_the_last_letter() {
        assert!(!check("X true", &[&[]]));
        assert!(check("X true", &[&[], &[]]));
        assert!(check("!X a", &[&["a"]]));
    }

    #[test]
    fn until_needs_its_right_side_to_happen() {
        assert!(!check("a U b", &[&["a"], &["a"]]));
        assert!(check("a U b", &[&["a"], &["b"]]));
        assert!(check("a W b", &[&["a"], &["a"]]));
        assert!(check("a M b", &[&["b"], &["a", "b"]]));
        assert!(!check("a M b", &[&["b"], &["a"]]));
        assert!(check("a R b", &[&["b"], &["b"]]));
        assert!(check("a R b", &[&["b"], &["a", "b"], &[]]));
    }
}
