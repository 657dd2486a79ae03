//! The reference semantics: LTL over finite, nonempty traces with a *strong* next (LTLf). [`holds`] reads the
//! definitions literally, for obvious correctness rather than speed; [`positions`] computes the same by recurrences
//! in polynomial time (a property test keeps them equal), for the oracle of the tests and the planner's verifier.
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

/// Does some nonempty prefix of `trace` satisfy `f`? By [`positions`] per prefix: time `|f| · n²` for `n` letters,
/// where the definitions read literally (as [`holds`] does) take time exponential in the nesting of `F`, `U`, … (a
/// 20-step plan of `F(a & X F(b & X F(…)))` took 14 s to verify).
pub fn satisfied_by_some_prefix<V: Valuation>(f: &Formula, trace: &[V]) -> bool {
    (1..=trace.len()).any(|k| positions(f, &trace[..k])[0])
}

/// For every position `i` of `w`, whether `f` holds at `i` (the trace ending where `w` ends): the definitions of the
/// module docs as recurrences from the end (`F f` holds at `i` when `f` does or `F f` holds at `i + 1`, …), one
/// backward sweep per subformula.
pub fn positions<V: Valuation>(f: &Formula, w: &[V]) -> Vec<bool> {
    let n = w.len();
    // `t[i] = step(i, t[i + 1])`, from `t[n] = end`.
    let sweep = |end: bool, step: &dyn Fn(usize, bool) -> bool| {
        let mut t = vec![false; n];
        let mut later = end;
        for i in (0..n).rev() {
            later = step(i, later);
            t[i] = later;
        }
        t
    };
    match f {
        Formula::Bool(b) => vec![*b; n],
        Formula::Atom(a) => w.iter().map(|letter| letter.holds(a)).collect(),
        Formula::Unary(op, g) => {
            let g = positions(g, w);
            match op {
                UnaryOp::Not => g.iter().map(|v| !v).collect(),
                UnaryOp::Next => (0..n).map(|i| i + 1 < n && g[i + 1]).collect(),
                UnaryOp::Finally => sweep(false, &|i, later| g[i] || later),
                UnaryOp::Globally => sweep(true, &|i, later| g[i] && later),
            }
        }
        Formula::Binary(op, l, r) => {
            let (l, r) = (positions(l, w), positions(r, w));
            let pointwise = |f: fn(bool, bool) -> bool| l.iter().zip(&r).map(|(&a, &b)| f(a, b)).collect();
            match op {
                BinaryOp::And => pointwise(|a, b| a && b),
                BinaryOp::Or => pointwise(|a, b| a || b),
                BinaryOp::Implies => pointwise(|a, b| !a || b),
                BinaryOp::Equiv => pointwise(|a, b| a == b),
                BinaryOp::Xor => pointwise(|a, b| a != b),
                BinaryOp::Until => sweep(false, &|i, later| r[i] || (l[i] && later)),
                BinaryOp::WeakUntil => sweep(true, &|i, later| r[i] || (l[i] && later)),
                BinaryOp::Release => sweep(true, &|i, later| r[i] && (l[i] || later)),
                BinaryOp::StrongRelease => sweep(false, &|i, later| r[i] && (l[i] || later)),
            }
        }
    }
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

    #[test]
    fn a_deeply_nested_sequence_is_checked_on_a_long_trace_in_polynomial_time() {
        // F(a & X F(b & X F(a & …))) 40 steps deep over 200 letters: read literally, the nested F's try every
        // position at every level (about 200^40 steps); the recurrences take 40 · 200² or so.
        let steps: Vec<&str> = (0..40).map(|i| if i % 2 == 0 { "a" } else { "b" }).collect();
        let mut text = steps[steps.len() - 1].to_string();
        for step in steps.iter().rev().skip(1) {
            text = format!("{step} & X F({text})");
        }
        let f = parse(&format!("F({text})")).unwrap();
        let trace: Vec<&[&str]> = (0..200).map(|i| if i % 5 == 0 { &["a"][..] } else { &["b"][..] }).collect();
        assert!(satisfied_by_some_prefix(&f, &trace));
        // The 20th a is at letter 95 (one in five), its b at 96.
        assert!(satisfied_by_some_prefix(&f, &trace[..97]) && !satisfied_by_some_prefix(&f, &trace[..96]));
    }
}
