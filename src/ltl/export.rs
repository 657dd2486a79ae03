//! Graphviz DOT and HOA v1 exports of a [`Dfa`], and the Boolean guards they print.
//!
//! A guard is the set of letters of one edge, written as an irredundant sum of products computed by the
//! Minato–Morreale ISOP recursion on its truth table: for the top variable `x` with cofactors `L0, L1` (the guard)
//! and `U0, U1` (what may be covered: the same, for a fully specified function),
//!
//! ```text
//! C0 = isop(L0 & !U1, U0)      cubes that need !x
//! C1 = isop(L1 & !U0, U1)      cubes that need x
//! C* = isop((L0 & !C0) | (L1 & !C1), U0 & U1)   cubes free of x
//! isop(L, U) = !x·C0 + x·C1 + C*
//! ```
//!
//! HOA output is a state-based Büchi automaton: the accepting sink carries `{0}` and a `[t]` self-loop, the
//! rejecting sink is left out (the automaton is then incomplete, which HOA allows), so `autfilt` reads it as the
//! infinite-word automaton of the formula.

use std::fmt::Write;

use super::dfa::{Dfa, Letter, StateId};

/// A product term: the variables in `care` must equal the matching bits of `value`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Cube {
    care: u32,
    value: u32,
}

impl Cube {
    fn matches(self, letter: u32) -> bool {
        letter & self.care == self.value
    }
}

fn isop(lower: &[bool], upper: &[bool], vars: u32) -> Vec<Cube> {
    if !lower.iter().any(|&b| b) {
        return Vec::new();
    }
    if upper.iter().all(|&b| b) {
        return vec![Cube { care: 0, value: 0 }];
    }
    // Here `lower` has a true and `upper` a false entry, so the table has two or more entries: vars ≥ 1.
    let top = vars - 1;
    let bit = 1 << top;
    let half = lower.len() / 2;
    let (l0, l1) = lower.split_at(half);
    let (u0, u1) = upper.split_at(half);
    let and_not = |a: &[bool], b: &[bool]| a.iter().zip(b).map(|(&x, &y)| x && !y).collect::<Vec<_>>();
    let c0 = isop(&and_not(l0, u1), u0, top);
    let c1 = isop(&and_not(l1, u0), u1, top);
    let covered0 = truth_table(&c0, half);
    let covered1 = truth_table(&c1, half);
    let rest: Vec<bool> = (0..half).map(|i| (l0[i] && !covered0[i]) || (l1[i] && !covered1[i])).collect();
    let both: Vec<bool> = u0.iter().zip(u1).map(|(&a, &b)| a && b).collect();
    let c_star = isop(&rest, &both, top);
    let mut cubes: Vec<Cube> = c0.into_iter().map(|c| Cube { care: c.care | bit, value: c.value }).collect();
    cubes.extend(c1.into_iter().map(|c| Cube { care: c.care | bit, value: c.value | bit }));
    cubes.extend(c_star);
    cubes
}

fn truth_table(cubes: &[Cube], size: usize) -> Vec<bool> {
    (0..size as u32).map(|l| cubes.iter().any(|c| c.matches(l))).collect()
}

/// An irredundant sum of products covering exactly `letters` over `vars` variables.
pub(crate) fn guard_cubes(letters: &[Letter], vars: usize) -> Vec<Cube> {
    let mut table = vec![false; 1 << vars];
    for l in letters {
        table[l.0 as usize] = true;
    }
    let mut cubes = isop(&table, &table, vars as u32);
    cubes.sort_by_key(|c| (c.care.count_ones(), c.care, c.value));
    cubes
}

/// Writes a guard with `literal(index, positive)` for each literal, `&` within a cube and ` | ` between cubes.
fn write_guard(
    cubes: &[Cube],
    vars: usize,
    truth: (&str, &str),
    and: &str,
    literal: impl Fn(usize, bool) -> String,
) -> String {
    match cubes {
        [] => return truth.1.to_string(),
        [c] if c.care == 0 => return truth.0.to_string(),
        _ => {}
    }
    let terms: Vec<String> = cubes
        .iter()
        .map(|c| {
            let literals: Vec<String> =
                (0..vars).filter(|&v| c.care >> v & 1 == 1).map(|v| literal(v, c.value >> v & 1 == 1)).collect();
            literals.join(and)
        })
        .collect();
    terms.join(" | ")
}

/// The guard of an edge over the DFA's proposition names (Spot's syntax), e.g. `p_mh & !p_sp | p_ob`.
pub fn guard_expression(dfa: &Dfa, letters: &[Letter]) -> String {
    let vars = dfa.propositions().len();
    let names = dfa.propositions();
    write_guard(&guard_cubes(letters, vars), vars, ("true", "false"), " & ", |v, positive| {
        let name = crate::ltl::Formula::atom(names[v].clone()).to_string();
        if positive { name } else { format!("!{name}") }
    })
}

fn quote(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' | '\\' => {
                out.push('\\');
                out.push(c);
            }
            '\n' => out.push_str("\\n"),
            _ => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The DFA in Graphviz DOT: accepting states double circles, edge labels are guards, tooltips the residuals.
pub fn to_dot(dfa: &Dfa, title: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph {} {{", quote(title));
    out.push_str("  rankdir=LR;\n  node [shape=circle];\n  start [shape=point, label=\"\"];\n  start -> 0;\n");
    for s in dfa.counted_states() {
        let shape = if dfa.is_accepting(s) { "doublecircle" } else { "circle" };
        let tooltip = quote(&dfa.residual(s).to_string());
        let _ = writeln!(out, "  {} [shape={shape}, tooltip={tooltip}];", s.0);
    }
    for e in dfa.edges() {
        let _ = writeln!(out, "  {} -> {} [label={}];", e.from.0, e.to.0, quote(&guard_expression(dfa, &e.letters)));
    }
    out.push_str("}\n");
    out
}

/// The DFA in HOA v1 as a deterministic state-based Büchi automaton (see the module docs).
pub fn to_hoa(dfa: &Dfa, name: &str) -> String {
    let vars = dfa.propositions().len();
    let states: Vec<StateId> = dfa.counted_states().collect();
    let mut out = String::from("HOA: v1\n");
    let _ = writeln!(out, "name: {}", quote(name));
    let _ = writeln!(out, "States: {}", states.len());
    let _ = writeln!(out, "Start: {}", dfa.start().0);
    let aps: Vec<String> = dfa.propositions().iter().map(|p| quote(p)).collect();
    let _ = writeln!(out, "AP: {}{}{}", vars, if vars > 0 { " " } else { "" }, aps.join(" "));
    out.push_str("acc-name: Buchi\nAcceptance: 1 Inf(0)\n");
    out.push_str("properties: trans-labels explicit-labels state-acc deterministic\n--BODY--\n");
    let edges = dfa.edges();
    for s in states {
        let acceptance = if dfa.is_accepting(s) { " {0}" } else { "" };
        let _ = writeln!(out, "State: {} {}{acceptance}", s.0, quote(&dfa.residual(s).to_string()));
        for e in edges.iter().filter(|e| e.from == s) {
            let guard = write_guard(&guard_cubes(&e.letters, vars), vars, ("t", "f"), "&", |v, positive| {
                if positive { v.to_string() } else { format!("!{v}") }
            });
            let _ = writeln!(out, "[{guard}] {}", e.to.0);
        }
    }
    out.push_str("--END--\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cover(letters: &[u32], vars: usize) -> Vec<Cube> {
        guard_cubes(&letters.iter().map(|&l| Letter(l)).collect::<Vec<_>>(), vars)
    }

    #[test]
    fn isop_covers_exactly_the_letters_with_prime_and_irredundant_cubes() {
        for vars in 0..=4usize {
            let size = 1u32 << vars;
            // Every function of up to three variables, and a sample of four.
            let functions: Box<dyn Iterator<Item = u32>> =
                if vars <= 3 { Box::new(0..(1u32 << size)) } else { Box::new((0..65536).step_by(97)) };
            for f in functions {
                let letters: Vec<u32> = (0..size).filter(|l| f >> l & 1 == 1).collect();
                let cubes = cover(&letters, vars);
                for l in 0..size {
                    assert_eq!(cubes.iter().any(|c| c.matches(l)), letters.contains(&l), "f={f:#b} l={l}");
                }
                // Irredundant: each cube covers a letter no other cube does. Prime: a cube with any literal dropped
                // covers a letter outside the guard.
                for (i, &c) in cubes.iter().enumerate() {
                    let alone = (0..size)
                        .any(|l| c.matches(l) && cubes.iter().enumerate().all(|(j, d)| j == i || !d.matches(l)));
                    assert!(alone, "f={f:#b}: {c:?} is redundant in {cubes:?}");
                    for v in (0..vars as u32).filter(|v| c.care >> v & 1 == 1) {
                        let wider = Cube { care: c.care & !(1 << v), value: c.value & !(1 << v) };
                        let outside = (0..size).any(|l| wider.matches(l) && !letters.contains(&l));
                        assert!(outside, "f={f:#b}: {c:?} is not prime (variable {v} can go) in {cubes:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn no_letters_and_every_letter_are_written_as_the_constants() {
        let literal = |v: usize, positive: bool| if positive { v.to_string() } else { format!("!{v}") };
        let written = |letters: &[u32]| write_guard(&cover(letters, 2), 2, ("t", "f"), "&", literal);
        assert_eq!(written(&[]), "f");
        assert_eq!(written(&[0, 1, 2, 3]), "t");
        assert_eq!(written(&[1, 3]), "0");
        assert_eq!(written(&[0, 3]), "!0&!1 | 0&1");
    }

    #[test]
    fn dot_labels_each_edge_with_its_guard_and_quotes_the_title() {
        let formula = crate::ltl::parse_co_safe("a U b").unwrap();
        let dfa = Dfa::translate(&formula, &Default::default()).unwrap();
        let expected = r#"digraph "say \"a U b\"\\n\nnow" {
  rankdir=LR;
  node [shape=circle];
  start [shape=point, label=""];
  start -> 0;
  0 [shape=circle, tooltip="a U b"];
  1 [shape=doublecircle, tooltip="true"];
  0 -> 0 [label="a & !b"];
  0 -> 1 [label="b"];
  1 -> 1 [label="true"];
}
"#;
        assert_eq!(to_dot(&dfa, "say \"a U b\"\\n\nnow"), expected);
    }

    #[test]
    fn isop_merges_adjacent_minterms() {
        // !0 (letters 0b00 and 0b10 over two variables)
        assert_eq!(cover(&[0, 2], 2), vec![Cube { care: 1, value: 0 }]);
        // 0 | 1
        assert_eq!(cover(&[1, 2, 3], 2).len(), 2);
    }
}
