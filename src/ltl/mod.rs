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
    UnexpectedCharacter { found: String },
    UnexpectedToken { found: String, expected: &'static str },
    UnexpectedEnd { expected: &'static str },
    UnclosedParenthesis,
    UnmatchedParenthesis,
    TrailingInput { found: String },
    UnterminatedString,
    EmptyProposition,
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
    #[error("`{subformula}` is not co-safe: {reason}")]
    NotCoSafe { subformula: String, reason: &'static str, span: Option<Span> },
    #[error("the formula uses {count} propositions; at most {max} are supported")]
    TooManyPropositions { count: usize, max: usize },
}

impl Error {
    /// The span of the input the error concerns, when there is one.
    pub fn span(&self) -> Option<Span> {
        match self {
            Error::Parse(e) => Some(e.span),
            Error::NotCoSafe { span, .. } => *span,
            Error::TooManyPropositions { .. } => None,
        }
    }
}

/// Parses `input` and checks it is co-safe; errors point into `input`.
pub fn parse_co_safe(input: &str) -> Result<CoSafe, Error> {
    let (formula, spans) = parse::parse_spanned(input)?;
    CoSafe::checked(formula, Some(&spans))
}

/// Two lines for a terminal: `input`, then a caret line under `span` (at least one caret, columns in characters).
pub fn caret_lines(input: &str, span: Span) -> String {
    let start = input.get(..span.start).map_or(0, |s| s.chars().count());
    let width = input.get(span.start..span.end).map_or(1, |s| s.chars().count().max(1));
    format!("{input}\n{}{}", " ".repeat(start), "^".repeat(width))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_co_safe_errors_point_at_the_subformula_as_written() {
        let input = "F a & !F b";
        let err = parse_co_safe(input).unwrap_err();
        let Error::NotCoSafe { subformula, span, .. } = &err else { panic!("{err:?}") };
        assert_eq!(subformula, "G !b");
        assert_eq!(&input[span.unwrap().start..span.unwrap().end], "!F b");
        assert_eq!(caret_lines(input, span.unwrap()), "F a & !F b\n      ^^^^");
    }
}
