//! Translation of the paper's task formulas to minimal DFAs (goal: φ2 in ≤ 200 µs).

use criterion::{Criterion, criterion_group, criterion_main};
use ltl_twin::ltl::{self, Dfa, TranslateOptions};
use std::hint::black_box;

const PHI1: &str = "F(p_mh & p_sp & X F p_mp)";
const PHI2: &str = "F(p_ob & !p_sp & !p_mh & X F(p_ob & F p_sp & F p_mh & X F(p_ob & p_sp & X F(p_sp & p_mp))))";

fn translation(c: &mut Criterion) {
    for (name, text) in [("phi1", PHI1), ("phi2", PHI2)] {
        let formula = ltl::parse_co_safe(text).unwrap();
        c.bench_function(&format!("translate/{name}"), |b| {
            b.iter(|| Dfa::translate(black_box(&formula), &TranslateOptions::default()).unwrap())
        });
        c.bench_function(&format!("parse_and_check/{name}"), |b| b.iter(|| ltl::parse_co_safe(black_box(text))));
    }
}

criterion_group!(benches, translation);
criterion_main!(benches);
