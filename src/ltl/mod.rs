//! Co-safe linear temporal logic: the formula language of task specifications, its reference semantics, and its
//! translation to a minimal DFA (Pereira & Adorno, §II-B and §III-A; the paper used Spot for this step).
//!
//! * [`parse`] reads Spot's syntax ([`parse::parse`] has the grammar) and reports problems with byte spans.
//! * [`CoSafe`] checks that a formula is a syntactic guarantee formula once negations are pushed inward
//!   ([`formula`] has the rules), e.g. `!G a` is accepted as `F !a`, `G a` is refused.
//! * [`semantics`] is the oracle: finite traces, strong next.
//! * [`Dfa`] is built by progression and minimised ([`dfa`] has the construction); [`export`] writes DOT and HOA.
//!
//! This module uses `std` only.

mod bdd;
pub mod dfa;
pub mod export;
pub mod formula;
pub mod parse;
pub mod semantics;

use std::fmt;

pub use dfa::{Dfa, DfaStats, Letter, MAX_PROPOSITIONS, Minimisation, StateId, TranslateOptions};
pub use formula::{BinaryOp, CoSafe, Formula, UnaryOp};
pub use parse::parse;

/// A byte range `start..end` of the input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

/// The spans of a parsed formula's subformulas, mirroring its tree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct SpanTree {
    pub span: Span,
    pub children: Vec<SpanTree>,
}

impl SpanTree {
    pub(crate) fn leaf(span: Span) -> SpanTree {
        SpanTree { span, children: Vec::new() }
    }
}

/// What went wrong while parsing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParseErrorKind {
    Empty,
    UnexpectedCharacter {
        found: String,
    },
    UnexpectedToken {
        found: String,
        expected: &'static str,
    },
    UnexpectedEnd {
        expected: &'static str,
    },
    UnclosedParenthesis,
    UnmatchedParenthesis,
    TrailingInput {
        found: String,
    },
    UnterminatedString,
    EmptyProposition,
    /// Nested deeper than [`parse::MAX_NESTING`].
    TooDeep {
        max: usize,
    },
}

/// A syntax error and the span of the input it concerns.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{kind}")]
pub struct ParseError {
    pub kind: ParseErrorKind,
    pub span: Span,
}

impl fmt::Display for ParseErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParseErrorKind::Empty => write!(f, "the formula is empty"),
            ParseErrorKind::UnexpectedCharacter { found } => {
                write!(f, "`{found}` is not part of Spot's LTL syntax")
            }
            ParseErrorKind::UnexpectedToken { found, expected } => write!(f, "expected {expected}, found {found}"),
            ParseErrorKind::UnexpectedEnd { expected } => write!(f, "the formula ends where {expected} was expected"),
            ParseErrorKind::UnclosedParenthesis => write!(f, "this `(` is never closed"),
            ParseErrorKind::UnmatchedParenthesis => write!(f, "this `)` has no matching `(`"),
            ParseErrorKind::TooDeep { max } => {
                write!(
                    f,
                    "the formula nests deeper than {max} levels here: each operator inside another counts, and so \
                     does each `&` or `|` of a chain (`a & b & c` is `(a & b) & c`); write it flatter, or group a long \
                     chain in parentheses (`(a & b) & (c & d)`)"
                )
            }
            ParseErrorKind::TrailingInput { found } => {
                write!(f, "the formula is complete but {found} follows; is an operator missing?")
            }
            ParseErrorKind::UnterminatedString => write!(f, "this quoted proposition is never closed by `\"`"),
            ParseErrorKind::EmptyProposition => write!(f, "a quoted proposition cannot be empty"),
        }
    }
}

/// Errors of this module.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Parse(#[from] ParseError),
    /// `suggestion` is the co-safe way to say what was most likely meant (`!p U goal` for `G !p`).
    #[error("`{subformula}` is not co-safe: {reason}; {suggestion}")]
    NotCoSafe { subformula: String, reason: &'static str, suggestion: String, span: Option<Span> },
    #[error("the formula uses {count} propositions; at most {max} are supported")]
    TooManyPropositions { count: usize, max: usize },
    /// `states` counts the states found before minimisation, which can be many times the minimal DFA's.
    #[error(
        "the DFA grows past its budget ({states} states found before minimisation × {letters} letters; at most {max_states} states and {max_table} table entries): {}",
        too_large_hint(*.states, *.letters, *.max_table)
    )]
    TooLarge { states: usize, letters: usize, max_states: usize, max_table: usize },
    #[error(
        "the formula's residuals grow past their budget ({nodes} BDD nodes after {states} DFA states found; at most {max}, {}): raise --max-bdd-nodes, or write the formula with fewer nested U/M (its automaton may be very large)",
        memory(*.max, BYTES_PER_BDD_NODE)
    )]
    TooManyBddNodes { nodes: usize, states: usize, max: usize },
}

/// Memory per node of the residuals' BDDs, with their tables and memos (a translation stopped at 4 M nodes peaked at
/// 332 MB resident).
const BYTES_PER_BDD_NODE: usize = 80;

/// Memory per transition-table entry while the table is built (`F q0 & … & F q11`, 16.8 M entries, peaked at 210 MB
/// resident).
const BYTES_PER_TABLE_ENTRY: usize = 12;

/// The memory `count` things of `size` bytes take, for a message: "about 240 MB", "under 1 MB".
fn memory(count: usize, size: usize) -> String {
    match count.saturating_mul(size) / 1_000_000 {
        0 => "under 1 MB".to_owned(),
        mb => format!("about {mb} MB"),
    }
}

/// What to try when the DFA is past its budget: the table budget, when it is reached (raising `--max-states`
/// would not help then), else the state budget.
fn too_large_hint(states: usize, letters: usize, max_table: usize) -> String {
    if states.saturating_mul(letters) > max_table {
        format!(
            "raise --max-table (now {}), or write the task with fewer propositions (each one doubles the \
             letters) or a simpler formula (nested U/M grow fastest before minimisation)",
            memory(max_table, BYTES_PER_TABLE_ENTRY)
        )
    } else {
        "raise --max-states, or write a simpler formula (nested U/M grow fastest)".to_owned()
    }
}

impl Error {
    /// The span of the input the error concerns, when there is one.
    pub fn span(&self) -> Option<Span> {
        match self {
            Error::Parse(e) => Some(e.span),
            Error::NotCoSafe { span, .. } => *span,
            Error::TooManyPropositions { .. } | Error::TooLarge { .. } | Error::TooManyBddNodes { .. } => None,
        }
    }
}

/// Parses `input` and checks it is co-safe; errors point into `input`.
pub fn parse_co_safe(input: &str) -> Result<CoSafe, Error> {
    let (formula, spans) = parse::parse_spanned(input)?;
    CoSafe::checked(formula, Some(&spans))
}

/// Two lines for a terminal: `input`, then a caret line under `span` (at least one caret, columns in characters as
/// shown). What would not be seen, or would move the caret (a tab, a zero-width space, a direction override), is
/// shown escaped, as the error message names it.
pub fn caret_lines(input: &str, span: Span) -> String {
    // The line the span starts on (a formula may span several lines of a task file).
    let start = span.start.min(input.len());
    let line_start = input[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = input[start..].find('\n').map_or(input.len(), |i| start + i);
    let shown: Vec<String> = input[line_start..line_end].chars().map(parse::printable).collect();
    let cells = |range: std::ops::Range<usize>| shown[range].iter().map(|s| s.chars().count()).sum::<usize>();
    // Positions and lengths below count characters of the input line; `cells` turns them into columns.
    let column = input[line_start..start].chars().count();
    let end = span.end.clamp(start, line_end);
    let width = input[start..end].chars().count();
    // A long line is shown as a window around the span, so that a huge formula does not flood the terminal.
    const CONTEXT: usize = 40;
    const LONGEST: usize = 100;
    let (from, to, width) = if cells(0..shown.len()) <= LONGEST {
        (0, shown.len(), width)
    } else {
        let width = width.clamp(1, LONGEST - 2 * CONTEXT);
        (column.saturating_sub(CONTEXT), (column + width + CONTEXT).min(shown.len()), width)
    };
    let (lead, tail) = (if from > 0 { "…" } else { "" }, if to < shown.len() { "…" } else { "" });
    let text = shown[from..to].concat();
    let offset = cells(from..column) + lead.chars().count();
    format!(
        "{lead}{text}{tail}\n{}{}",
        " ".repeat(offset),
        "^".repeat(cells(column..(column + width).min(shown.len())).max(1))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dfa_past_its_budget_is_told_what_to_try_by_the_limit_it_reached() {
        let too_large =
            |states, letters| Error::TooLarge { states, letters, max_states: 1000, max_table: 200_000 }.to_string();
        // The state budget only: 1001 × 2 entries fit the table.
        let states = too_large(1001, 2);
        assert!(states.contains("1001 states found before minimisation × 2 letters"), "{states}");
        assert!(states.contains("raise --max-states") && !states.contains("fewer propositions"), "{states}");
        // The table budget (800 × 256 > 200 000), alone or with the state budget: --max-states would not help.
        for (count, letters) in [(800, 256), (1001, 256)] {
            let table = too_large(count, letters);
            assert!(table.contains("raise --max-table (now about 2 MB)"), "{table}");
            assert!(table.contains("fewer propositions") && table.contains("simpler formula"), "{table}");
            assert!(!table.contains("raise --max-states"), "{table}");
        }
    }

    #[test]
    fn not_co_safe_errors_point_at_the_subformula_as_written() {
        let input = "F a & !F b";
        let err = parse_co_safe(input).unwrap_err();
        let Error::NotCoSafe { subformula, span, .. } = &err else { panic!("{err:?}") };
        assert_eq!(subformula, "G !b");
        assert_eq!(&input[span.unwrap().start..span.unwrap().end], "!F b");
        assert_eq!(caret_lines(input, span.unwrap()), "F a & !F b\n      ^^^^");
    }

    #[test]
    fn a_formula_refused_as_not_co_safe_comes_with_the_co_safe_way_to_say_it() {
        for (input, suggested) in [
            ("F a & G !p", "!p U a"),
            ("G !p & F(a & X F b)", "!p U (a & X F b)"),
            ("G !p", "!p U goal"),
            ("F a -> b", "!a U goal"),
            ("a W b", "a U b"),
            ("F c & a R b", "a M b"),
        ] {
            let err = parse_co_safe(input).unwrap_err();
            let Error::NotCoSafe { suggestion, .. } = &err else { panic!("{err:?}") };
            assert!(suggestion.contains(&format!("write `{suggested}`")), "{input}: {err}");
            assert!(err.to_string().ends_with(suggestion.as_str()), "{err}");
            // What it suggests is co-safe.
            assert!(parse_co_safe(suggested).is_ok(), "{suggested}");
        }
    }

    #[test]
    fn the_caret_stands_under_the_right_line_and_long_lines_are_windowed() {
        let input = "F a\n& G b";
        assert_eq!(caret_lines(input, Span { start: 6, end: 9 }), "& G b\n  ^^^");
        let long = format!("{}G b", "a & ".repeat(100));
        let lines = caret_lines(&long, Span { start: 400, end: 403 });
        let (text, caret) = lines.split_once('\n').unwrap();
        assert!(text.starts_with('…') && text.ends_with("G b") && text.chars().count() < 100, "{text}");
        assert_eq!(text.chars().nth(caret.find('^').unwrap()), Some('G'), "{lines}");
    }

    #[test]
    fn invisible_characters_are_shown_escaped_and_the_caret_stays_under_its_place() {
        // A tab, a zero-width space and a right-to-left override before the span, the span itself invisible.
        let input = "F\ta\u{200b} | \u{202e}b & \u{200b}";
        let end = input.len();
        let start = end - '\u{200b}'.len_utf8();
        let shown = r"F\ta\u{200b} | \u{202e}b & \u{200b}";
        let caret = format!("{}{}", " ".repeat(shown.len() - 8), "^".repeat(8));
        assert_eq!(caret_lines(input, Span { start, end }), format!("{shown}\n{caret}"));
        // Past the window's start too.
        let long = format!("{}\u{200b}", "a & \t".repeat(40));
        let lines = caret_lines(&long, Span { start: long.len() - 3, end: long.len() });
        let (text, caret) = lines.split_once('\n').unwrap();
        assert!(text.starts_with('…') && text.ends_with("\\u{200b}"), "{lines}");
        let under: String = text.chars().skip(caret.find('^').unwrap()).collect();
        assert_eq!(under, r"\u{200b}", "{lines}");
        assert_eq!(caret.trim_start().len(), "\\u{200b}".len(), "{lines}");
        // A span at the end of a long line (an unexpected end of input) gets one caret after it.
        let end = caret_lines(&long, Span { start: long.len(), end: long.len() });
        assert!(end.ends_with(" ^"), "{end}");
    }
}
