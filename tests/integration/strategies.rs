//! Proptest strategies shared by the test modules.

use std::collections::BTreeSet;

use ltl_twin::ltl::{BinaryOp, Formula, UnaryOp};
use proptest::prelude::*;

pub const ATOMS: [&str; 4] = ["a", "b", "c", "d"];

pub fn atom() -> impl Strategy<Value = Formula> {
    (0..ATOMS.len()).prop_map(|i| Formula::atom(ATOMS[i]))
}

/// Co-safe formulas in NNF: literals, constants, `& | X F U M`.
pub fn co_safe_formula() -> impl Strategy<Value = Formula> {
    let leaf = prop_oneof![
        4 => atom(),
        2 => atom().prop_map(Formula::negation),
        1 => any::<bool>().prop_map(Formula::Bool),
    ];
    leaf.prop_recursive(5, 15, 2, |inner| {
        let binary = |op| (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::binary(op, l, r));
        prop_oneof![
            binary(BinaryOp::And),
            binary(BinaryOp::Or),
            binary(BinaryOp::Until),
            binary(BinaryOp::StrongRelease),
            inner.clone().prop_map(|f| Formula::unary(UnaryOp::Next, f)),
            inner.clone().prop_map(|f| Formula::unary(UnaryOp::Finally, f)),
        ]
    })
    .prop_filter("size at most 15", |f| f.size() <= 15)
}

/// Any formula: every operator, quoted atoms included.
pub fn any_formula() -> impl Strategy<Value = Formula> {
    let leaf = prop_oneof![
        4 => atom(),
        1 => any::<bool>().prop_map(Formula::Bool),
        1 => prop_oneof![Just("hot meat"), Just("X1"), Just("a\"b"), Just("F"), Just("true_")].prop_map(Formula::atom),
    ];
    let unary = [UnaryOp::Not, UnaryOp::Next, UnaryOp::Finally, UnaryOp::Globally];
    let binary = [
        BinaryOp::And,
        BinaryOp::Or,
        BinaryOp::Implies,
        BinaryOp::Equiv,
        BinaryOp::Xor,
        BinaryOp::Until,
        BinaryOp::WeakUntil,
        BinaryOp::Release,
        BinaryOp::StrongRelease,
    ];
    leaf.prop_recursive(5, 15, 2, move |inner| {
        prop_oneof![
            (0..unary.len(), inner.clone()).prop_map(move |(i, f)| Formula::unary(unary[i], f)),
            (0..binary.len(), inner.clone(), inner).prop_map(move |(i, l, r)| Formula::binary(binary[i], l, r)),
        ]
    })
}

pub fn trace(max_len: usize) -> impl Strategy<Value = Vec<BTreeSet<String>>> {
    let letter = proptest::collection::btree_set(0..ATOMS.len(), 0..=ATOMS.len())
        .prop_map(|s| s.into_iter().map(|i| ATOMS[i].to_string()).collect::<BTreeSet<String>>());
    proptest::collection::vec(letter, 1..=max_len)
}
