//! The `ltl` module against its oracle: data-driven cases, the paper's DFA sizes, properties over random formulas and
//! traces, bad inputs, and the well-formedness of the HOA export.

use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};

use ltl_twin::ltl::{
    self, CoSafe, Dfa, Error, Formula, Letter, Minimisation, ParseErrorKind, StateId, TranslateOptions, UnaryOp,
    export, semantics,
};
use ltl_twin::scene::{self, TaskSpec};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn translate(formula: &CoSafe, minimisation: Minimisation) -> Dfa {
    Dfa::translate(formula, &TranslateOptions { minimisation, ..TranslateOptions::default() })
        .expect("few propositions")
}

fn letters(dfa: &Dfa, trace: &[BTreeSet<String>]) -> Vec<Letter> {
    trace.iter().map(|l| dfa.letter(l)).collect()
}

#[derive(serde::Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(serde::Deserialize)]
struct Case {
    formula: String,
    trace: Vec<BTreeSet<String>>,
    accepted: bool,
}

#[test]
fn every_data_case_gives_the_same_answer_in_every_engine() {
    let text = std::fs::read_to_string(root().join("tests/data/ltl_cases.toml")).unwrap();
    let cases: Cases = toml::from_str(&text).unwrap();
    assert!(cases.case.len() >= 20);
    for case in &cases.case {
        let formula = ltl::parse_co_safe(&case.formula).unwrap_or_else(|e| panic!("{}: {e}", case.formula));
        let oracle = semantics::satisfied_by_some_prefix(formula.nnf(), &case.trace);
        assert_eq!(oracle, case.accepted, "reference semantics on {}", case.formula);
        for minimisation in [Minimisation::Raw, Minimisation::Minimal] {
            let dfa = translate(&formula, minimisation);
            let accepted = dfa.accepts(&letters(&dfa, &case.trace));
            assert_eq!(accepted, case.accepted, "{minimisation:?} DFA on {}", case.formula);
        }
    }
}

#[test]
fn the_paper_tasks_give_spots_dfa_sizes() {
    for (file, states, edges) in [("specs/task1.toml", 3, 5), ("specs/task2.toml", 8, 20)] {
        let task = TaskSpec::load(&root().join(file)).unwrap();
        let stats = translate(&task.formula, Minimisation::Minimal).stats();
        assert_eq!((stats.states, stats.edges), (states, edges), "{file}");
    }
}

#[test]
fn distance_to_accepting_counts_the_fewest_letters() {
    let task = TaskSpec::load(&root().join("specs/task2.toml")).unwrap();
    let dfa = translate(&task.formula, Minimisation::Minimal);
    // Book placed; salad and meat in one letter; then salad with meat: four letters at the least.
    assert_eq!(dfa.distance_to_accepting(dfa.start()), Some(4));
    let dfa = translate(&ltl::parse_co_safe("a U b | X X c").unwrap(), Minimisation::Minimal);
    assert_eq!(dfa.distance_to_accepting(dfa.start()), Some(1));
}

// ---------------------------------------------------------------------------------------------------------------
// Random formulas and traces.

use super::strategies::{any_formula, co_safe_formula, trace};

/// The two automata accept the same words: every pair of states they reach together on one word agrees on
/// acceptance, explored until no new pair appears (a fixed point, so words of every length are covered).
fn equivalent(a: &Dfa, b: &Dfa) -> Result<(), String> {
    assert_eq!(a.letter_count(), b.letter_count());
    let mut seen = HashSet::from([(a.start(), b.start())]);
    let mut stack = vec![(a.start(), b.start(), 0usize)];
    while let Some((s, t, length)) = stack.pop() {
        if a.is_accepting(s) != b.is_accepting(t) {
            return Err(format!("they disagree on a word of length {length}"));
        }
        for l in 0..a.letter_count() as u32 {
            let pair = (a.step(s, Letter(l)), b.step(t, Letter(l)));
            if seen.insert(pair) {
                stack.push((pair.0, pair.1, length + 1));
            }
        }
    }
    Ok(())
}

/// Why `dfa` is not minimal, if it is not: a state the start does not reach, or two states no word tells apart
/// (the table-filling fixed point: two states are apart when one accepts and the other not, or when some letter
/// leads them to states already apart).
fn not_minimal(dfa: &Dfa) -> Option<String> {
    let n = dfa.state_count();
    let step = |s: usize, l: u32| dfa.step(StateId(s as u32), Letter(l)).index();
    let mut reached = vec![false; n];
    let mut stack = vec![dfa.start().index()];
    reached[dfa.start().index()] = true;
    while let Some(s) = stack.pop() {
        for l in 0..dfa.letter_count() as u32 {
            let t = step(s, l);
            if !std::mem::replace(&mut reached[t], true) {
                stack.push(t);
            }
        }
    }
    if let Some(s) = reached.iter().position(|r| !r) {
        return Some(format!("state {s} is unreachable"));
    }
    let accepting = |s: usize| dfa.is_accepting(StateId(s as u32));
    let mut apart: Vec<Vec<bool>> = (0..n).map(|p| (0..n).map(|q| accepting(p) != accepting(q)).collect()).collect();
    let mut changed = true;
    while changed {
        changed = false;
        for p in 0..n {
            for q in p + 1..n {
                if !apart[p][q] && (0..dfa.letter_count() as u32).any(|l| apart[step(p, l)][step(q, l)]) {
                    apart[p][q] = true;
                    apart[q][p] = true;
                    changed = true;
                }
            }
        }
    }
    (0..n)
        .flat_map(|p| (p + 1..n).map(move |q| (p, q)))
        .find(|&(p, q)| !apart[p][q])
        .map(|(p, q)| format!("states {p} and {q} accept the same words"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn the_dfa_accepts_exactly_the_traces_with_a_prefix_that_satisfies_the_formula(
        f in co_safe_formula(),
        w in trace(8),
    ) {
        let formula = CoSafe::new(f.clone()).expect("the generator makes co-safe formulas");
        let dfa = translate(&formula, Minimisation::Minimal);
        prop_assert_eq!(dfa.accepts(&letters(&dfa, &w)), semantics::satisfied_by_some_prefix(&f, &w));
    }

    #[test]
    fn the_minimal_automaton_accepts_what_the_raw_one_does_and_no_two_of_its_states_are_equivalent(
        f in co_safe_formula(),
    ) {
        let formula = CoSafe::new(f).unwrap();
        let raw = translate(&formula, Minimisation::Raw);
        let minimal = translate(&formula, Minimisation::Minimal);
        prop_assert_eq!(equivalent(&raw, &minimal), Ok(()));
        prop_assert_eq!(not_minimal(&minimal), None);
    }

    #[test]
    fn display_reads_back_as_the_same_formula(f in any_formula()) {
        let text = f.to_string();
        prop_assert_eq!(ltl::parse(&text), Ok(f), "{}", text);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn formulas_that_are_co_safe_once_in_nnf_translate_to_their_nnf_language(
        f in any_formula().prop_filter_map("co-safe", |f| CoSafe::new(f).ok()),
        w in trace(6),
    ) {
        let dfa = translate(&f, Minimisation::Minimal);
        prop_assert_eq!(dfa.accepts(&letters(&dfa, &w)), semantics::satisfied_by_some_prefix(f.nnf(), &w));
    }

    /// The dualities are those of infinite words; without `X` they hold on finite traces as well.
    #[test]
    fn nnf_keeps_the_finite_trace_meaning_of_next_free_formulas(f in any_formula(), w in trace(5)) {
        prop_assume!(!has_next(&f));
        prop_assert_eq!(semantics::holds(&f.nnf(), &w), semantics::holds(&f, &w));
    }

    /// The recurrences of `positions` (the verifier's and the oracle's) say what the literal definitions say, at every
    /// position of every prefix, for every operator (not only the co-safe ones).
    #[test]
    fn the_recurrences_agree_with_the_definitions_read_literally(f in any_formula(), w in trace(6)) {
        for k in 1..=w.len() {
            let prefix = &w[..k];
            // Only future operators: what holds at position i is what holds on the suffix from i.
            let literal: Vec<bool> = (0..k).map(|i| semantics::holds(&f, &prefix[i..])).collect();
            prop_assert_eq!(semantics::positions(&f, prefix), literal);
        }
        prop_assert_eq!(
            semantics::satisfied_by_some_prefix(&f, &w),
            (1..=w.len()).any(|k| semantics::holds(&f, &w[..k]))
        );
    }

    #[test]
    fn the_parser_never_panics_on_arbitrary_text(text in "\\PC{0,40}") {
        let _ = ltl::parse(&text);
    }

    #[test]
    fn the_parser_never_panics_on_operator_soup(text in "[abFGXUWRM!&|()<>\\[\\]\"\\\\ 01-]{0,30}") {
        let _ = ltl::parse_co_safe(&text);
    }
}

fn has_next(f: &Formula) -> bool {
    match f {
        Formula::Bool(_) | Formula::Atom(_) => false,
        Formula::Unary(op, g) => *op == UnaryOp::Next || has_next(g),
        Formula::Binary(_, l, r) => has_next(l) || has_next(r),
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Bad input.

#[test]
fn each_bad_formula_gets_its_own_clear_error() {
    let parse_error = |input: &str| match ltl::parse_co_safe(input) {
        Err(Error::Parse(e)) => e.kind,
        other => panic!("{input}: {other:?}"),
    };
    assert_eq!(parse_error("F (a & b"), ParseErrorKind::UnclosedParenthesis);
    assert_eq!(parse_error("a & b)"), ParseErrorKind::UnmatchedParenthesis);
    assert_eq!(parse_error(""), ParseErrorKind::Empty);
    assert_eq!(parse_error("   "), ParseErrorKind::Empty);
    assert!(matches!(parse_error("a $ b"), ParseErrorKind::UnexpectedCharacter { found } if found == "$"));
    assert!(matches!(parse_error("a b"), ParseErrorKind::TrailingInput { .. }));
    assert!(matches!(parse_error("a & "), ParseErrorKind::UnexpectedEnd { .. }));
    assert!(matches!(parse_error("a & & b"), ParseErrorKind::UnexpectedToken { .. }));
    assert_eq!(parse_error("\"open"), ParseErrorKind::UnterminatedString);

    for (input, subformula, operator) in [
        ("G a", "G a", "`G`"),
        ("a W b", "a W b", "weak until"),
        ("a R b", "a R b", "release"),
        ("!F a", "G !a", "`G`"),
        ("F a -> b", "G !a", "`G`"),
    ] {
        match ltl::parse_co_safe(input) {
            Err(e @ Error::NotCoSafe { .. }) => {
                let message = e.to_string();
                assert!(message.contains(subformula) && message.contains(operator), "{input}: {message}");
                assert!(e.span().is_some(), "{input}: the error points into the input");
            }
            other => panic!("{input}: {other:?}"),
        }
    }
}

#[test]
fn too_many_propositions_are_refused_with_the_limit() {
    let many: Vec<String> = (0..=ltl::MAX_PROPOSITIONS).map(|i| format!("p{i}")).collect();
    let formula = ltl::parse_co_safe(&format!("F({})", many.join(" & "))).unwrap();
    let err = Dfa::translate(&formula, &TranslateOptions::default()).unwrap_err();
    assert_eq!(err, Error::TooManyPropositions { count: ltl::MAX_PROPOSITIONS + 1, max: ltl::MAX_PROPOSITIONS });
}

/// The slowest formula of `examples/ltl_fuzz.rs` (seed 1) before the subformula simplifications, refused at 4 M BDD
/// nodes after 2.3 s: `(F(a1 | a4) U (a3 & !a3))` is `false`, and with it a whole `M` below the root. It agrees with
/// the semantics of the formula as written on 3 000 pseudo-random traces of up to six letters.
#[test]
fn a_formula_with_a_false_until_in_it_translates_small() {
    let text = "((((X(((a7 M !a4) U (!a5 M a6))) U ((a3 U a4) U ((a3 M !a4) M (a3 U !a3)))) U (((X(a2) | F(!a3)) M ((a7 U a7) & (!a6 M !a7))) M (((a1 | !a4) M X(a6)) M ((a2 U a3) M F(a1))))) U ((((X(!a7) U a0) U ((a0 U a4) U X(!a1))) & (F((a1 | a4)) U (a3 & !a3))) M (F(X((a3 M !a0))) U (((a2 M a7) & (a7 U !a6)) U X((a2 | a5)))))) U ((((a6 U ((!a1 & a1) U (a0 | a7))) U (!a3 U ((!a4 M a5) M (!a1 M !a7)))) U F(((X(a3) & (a2 | !a2)) M ((a1 M a4) M (a6 M a1))))) & (!a7 M !a0)))";
    let formula = ltl::parse_co_safe(text).unwrap();
    let dfa = Dfa::translate(&formula, &TranslateOptions::default()).unwrap();
    assert_eq!(dfa.stats().states, 14);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut accepted = 0;
    for _ in 0..3000 {
        let length = rng.random_range(1..=6);
        let trace: Vec<BTreeSet<String>> = (0..length)
            .map(|_| dfa.propositions().iter().filter(|_| rng.random_bool(0.5)).cloned().collect())
            .collect();
        let meaning = semantics::satisfied_by_some_prefix(formula.formula(), &trace);
        assert_eq!(dfa.accepts(&letters(&dfa, &trace)), meaning, "{trace:?}");
        accepted += usize::from(meaning);
    }
    assert!((100..2900).contains(&accepted), "both outcomes are tried: {accepted} of 3 000 accepted");
}

#[test]
fn eventually_each_of_twelve_propositions_needs_a_state_per_subset_of_them_seen() {
    // Issue 12's scaling case: with symbolic letters one progression per state, not per letter of 2^12.
    let text: Vec<String> = (0..12).map(|i| format!("F q{i}")).collect();
    let formula = ltl::parse_co_safe(&text.join(" & ")).unwrap();
    let stats = Dfa::translate(&formula, &TranslateOptions::default()).unwrap().stats();
    assert_eq!((stats.states, stats.accepting_states, stats.propositions), (4096, 1, 12));
    // From the state that has seen the set S, a letter leads to the state of S ∪ letter: one edge per subset of the
    // rest, 3^12 in all.
    assert_eq!(stats.edges, 531_441);
}

fn task_error(text: &str) -> scene::Error {
    TaskSpec::parse(text, Path::new("specs/bad.toml")).expect_err("the task file is bad")
}

#[test]
fn bad_task_files_name_the_file_and_the_place() {
    let unbound = task_error("formula = \"F p\"\n[propositions]\nq = { object = \"meat\", label = \"heat\" }\n");
    assert!(matches!(&unbound, scene::Error::UnboundProposition { name, known, .. } if name == "p" && known == &["q"]));
    assert!(unbound.to_string().contains("specs/bad.toml"), "{unbound}");

    let unknown_field = task_error("formula = \"F p\"\n[propositions]\np = { object = \"meat\", lable = \"heat\" }\n");
    let scene::Error::Toml { line, message, .. } = &unknown_field else { panic!("{unknown_field:?}") };
    assert_eq!(*line, 3);
    assert!(message.contains("lable") && message.contains("label"), "{message}");

    let malformed = task_error("formula = \"F p\n");
    assert!(matches!(malformed, scene::Error::Toml { line: 1, .. }), "{malformed:?}");

    let missing = task_error("[propositions]\n");
    assert!(matches!(&missing, scene::Error::Toml { message, .. } if message.contains("formula")), "{missing:?}");

    let not_co_safe = task_error("formula = \"F p & G p\"\n[propositions]\np = { object = \"m\", label = \"l\" }\n");
    assert!(matches!(not_co_safe, scene::Error::Formula { line: 1, column: 18, .. }), "{not_co_safe:?}");
}

// ---------------------------------------------------------------------------------------------------------------
// HOA v1.

/// Checks the HOA text by reading it back: header, body, guards over the declared APs, and the same transitions as
/// `dfa`: for each state and each letter exactly one guard holds and its edge goes where the DFA goes, or none
/// holds when the DFA goes to the rejecting sink (which HOA leaves out).
pub(super) fn check_hoa(text: &str, dfa: &Dfa) -> Result<(), String> {
    let mut lines = text.lines();
    let mut header = std::collections::HashMap::new();
    if lines.next() != Some("HOA: v1") {
        return Err("the first line must be `HOA: v1`".into());
    }
    for line in lines.by_ref() {
        if line == "--BODY--" {
            break;
        }
        let (key, value) = line.split_once(": ").ok_or(format!("bad header line `{line}`"))?;
        header.insert(key.to_string(), value.to_string());
    }
    let states: usize = header.get("States").ok_or("no States:")?.parse().map_err(|_| "States: not a number")?;
    let start: usize = header.get("Start").ok_or("no Start:")?.parse().map_err(|_| "Start: not a number")?;
    if start >= states {
        return Err("Start: out of range".into());
    }
    let ap = header.get("AP").ok_or("no AP:")?;
    let (count, names) = ap.split_once(' ').unwrap_or((ap, ""));
    let ap_count: usize = count.parse().map_err(|_| "AP: count")?;
    let quoted = names.matches('"').count();
    if quoted != 2 * ap_count || ap_count != dfa.propositions().len() {
        return Err(format!("AP: declares {ap_count} but lists {} names", quoted / 2));
    }
    if header.get("Acceptance").map(String::as_str) != Some("1 Inf(0)") {
        return Err("expected `Acceptance: 1 Inf(0)`".into());
    }
    let mut seen = vec![false; states];
    let mut edges: Vec<Vec<(&str, usize)>> = vec![Vec::new(); states];
    let mut current: Option<usize> = None;
    let mut ended = false;
    for line in lines {
        if line == "--END--" {
            ended = true;
            break;
        }
        if let Some(rest) = line.strip_prefix("State: ") {
            let id: usize = rest.split(' ').next().unwrap().parse().map_err(|_| format!("bad `{line}`"))?;
            if id >= states || seen[id] {
                return Err(format!("state {id} out of range or listed twice"));
            }
            seen[id] = true;
            let accepting = rest.ends_with("{0}");
            if accepting != dfa.is_accepting(StateId(id as u32)) {
                return Err(format!("state {id} acceptance differs"));
            }
            current = Some(id);
            continue;
        }
        let state = current.ok_or("an edge before any State:")?;
        let (guard, target) = line.strip_prefix('[').and_then(|l| l.split_once("] ")).ok_or(format!("bad `{line}`"))?;
        let target: usize = target.parse().map_err(|_| format!("bad target in `{line}`"))?;
        if target >= states {
            return Err(format!("edge to missing state {target}"));
        }
        edges[state].push((guard, target));
    }
    if !ended || seen.iter().any(|s| !s) {
        return Err("missing --END-- or a state".into());
    }
    for (state, edges) in edges.iter().enumerate() {
        for l in 0..dfa.letter_count() as u32 {
            let mut targets = Vec::new();
            for &(guard, target) in edges {
                if eval_hoa_guard(guard, Letter(l), ap_count)? {
                    targets.push(target);
                }
            }
            let expected = dfa.step(StateId(state as u32), Letter(l));
            let wanted = if Some(expected) == dfa.rejecting_sink() { vec![] } else { vec![expected.index()] };
            if targets != wanted {
                return Err(format!("state {state} letter {l}: HOA goes to {targets:?}, the DFA to {wanted:?}"));
            }
        }
    }
    Ok(())
}

/// Evaluates a HOA label expression (`t`, `f`, AP indices, `!`, `&`, `|`, parentheses) on a letter.
fn eval_hoa_guard(guard: &str, letter: Letter, ap_count: usize) -> Result<bool, String> {
    guard
        .split('|')
        .map(|cube| {
            cube.split('&').try_fold(true, |acc, literal| {
                let literal = literal.trim();
                let (negated, body) = literal.strip_prefix('!').map_or((false, literal), |b| (true, b));
                let value = match body {
                    "t" => true,
                    "f" => false,
                    index => {
                        let i: usize = index.parse().map_err(|_| format!("bad literal `{literal}`"))?;
                        if i >= ap_count {
                            return Err(format!("AP index {i} out of range"));
                        }
                        letter.contains(i)
                    }
                };
                Ok(acc && value != negated)
            })
        })
        .try_fold(false, |acc, cube| Ok(acc || cube?))
}

#[test]
fn hoa_output_of_both_tasks_is_well_formed_and_matches_the_dfa() {
    for file in ["specs/task1.toml", "specs/task2.toml"] {
        let task = TaskSpec::load(&root().join(file)).unwrap();
        let dfa = translate(&task.formula, Minimisation::Minimal);
        let hoa = export::to_hoa(&dfa, &task.formula_text);
        assert_eq!(check_hoa(&hoa, &dfa), Ok(()), "{file}:\n{hoa}");
        let dot = export::to_dot(&dfa, &task.formula_text);
        assert_eq!(dot.matches(" -> ").count(), dfa.stats().edges + 1, "one DOT edge per DFA edge, plus the start");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn hoa_output_matches_the_dfa_for_random_formulas(f in co_safe_formula()) {
        let dfa = translate(&CoSafe::new(f.clone()).unwrap(), Minimisation::Minimal);
        prop_assert_eq!(check_hoa(&export::to_hoa(&dfa, &f.to_string()), &dfa), Ok(()));
    }
}
