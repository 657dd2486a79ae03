//! A parser for Spot's LTL syntax. It never panics and never prints: every problem is a [`ParseError`] with the
//! byte span it concerns.
//!
//! Accepted (as in Spot): `!`/`~`; `&`/`&&`/`/\`; `|`/`||`/`\/`; `->`/`=>`; `<->`/`<=>`; `xor`/`^`; `X`; `F`/`<>`;
//! `G`/`[]`; `U`; `W`; `R`/`V`; `M`; `true`/`1`; `false`/`0`; identifiers `[A-Za-z_][A-Za-z0-9_]*`; and atomic
//! propositions in double quotes (`\"` and `\\` escape). An identifier starting with `F`, `G` or `X` is that prefix
//! operator applied to the rest (`GFa` is `G F a`) unless the rest is digits only (`X1` is an atom).
//!
//! Precedence climbing with Spot's table, lowest first: `-> <->` (right) < `xor` < `|` < `&` < `U W M R` (right)
//! < prefix operators.
//!
//! **Nesting is bounded.** Every algorithm on formulas (NNF, display, the co-safety check, progression, the
//! reference semantics) recurses over the tree, so the parser refuses a formula nested deeper than
//! [`MAX_NESTING`] (operators inside operators, or parentheses inside parentheses), pointing at the subformula
//! where the limit is crossed, instead of letting a later stage overflow the stack. Real tasks nest a few tens deep.

use super::formula::{BinaryOp, Formula, UnaryOp};
use super::{ParseError, ParseErrorKind, Span, SpanTree};

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    LParen,
    RParen,
    Unary(UnaryOp),
    Binary(BinaryOp),
    Bool(bool),
    Atom(String),
    End,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::Unary(op) => format!("`{}`", op.symbol()),
            Tok::Binary(op) => format!("`{}`", op.symbol()),
            Tok::Bool(b) => format!("`{b}`"),
            Tok::Atom(a) => format!("proposition `{a}`"),
            Tok::End => "the end of the formula".into(),
        }
    }
}

struct Lexer<'a> {
    src: &'a str,
    pos: usize,
}

/// Symbolic operators, longest first so that `<->` wins over `<>`… and `||` over `|`.
const SYMBOLS: &[(&str, Tok)] = &[
    ("<->", Tok::Binary(BinaryOp::Equiv)),
    ("<=>", Tok::Binary(BinaryOp::Equiv)),
    ("->", Tok::Binary(BinaryOp::Implies)),
    ("=>", Tok::Binary(BinaryOp::Implies)),
    ("<>", Tok::Unary(UnaryOp::Finally)),
    ("[]", Tok::Unary(UnaryOp::Globally)),
    ("&&", Tok::Binary(BinaryOp::And)),
    ("/\\", Tok::Binary(BinaryOp::And)),
    ("||", Tok::Binary(BinaryOp::Or)),
    ("\\/", Tok::Binary(BinaryOp::Or)),
    ("&", Tok::Binary(BinaryOp::And)),
    ("|", Tok::Binary(BinaryOp::Or)),
    ("^", Tok::Binary(BinaryOp::Xor)),
    ("!", Tok::Unary(UnaryOp::Not)),
    ("~", Tok::Unary(UnaryOp::Not)),
    ("(", Tok::LParen),
    (")", Tok::RParen),
];

impl<'a> Lexer<'a> {
    fn error(&self, kind: ParseErrorKind, start: usize, end: usize) -> ParseError {
        ParseError { kind, span: Span { start, end } }
    }

    fn next_token(&mut self) -> Result<(Tok, Span), ParseError> {
        let rest = &self.src[self.pos..];
        let trimmed = rest.trim_start();
        self.pos += rest.len() - trimmed.len();
        let start = self.pos;
        let Some(c) = trimmed.chars().next() else {
            return Ok((Tok::End, Span { start, end: start }));
        };
        for (text, tok) in SYMBOLS {
            if trimmed.starts_with(text) {
                self.pos += text.len();
                return Ok((tok.clone(), Span { start, end: self.pos }));
            }
        }
        let tok = if c == '"' {
            self.quoted(start)?
        } else if c.is_ascii_digit() {
            let len = trimmed.bytes().take_while(u8::is_ascii_digit).count();
            self.pos += len;
            match &trimmed[..len] {
                "0" => Tok::Bool(false),
                "1" => Tok::Bool(true),
                number => {
                    return Err(self.error(
                        ParseErrorKind::UnexpectedCharacter { found: number.to_string() },
                        start,
                        self.pos,
                    ));
                }
            }
        } else if c.is_ascii_alphabetic() || c == '_' {
            self.word(trimmed)
        } else {
            let end = start + c.len_utf8();
            return Err(self.error(ParseErrorKind::UnexpectedCharacter { found: printable(c) }, start, end));
        };
        Ok((tok, Span { start, end: self.pos }))
    }

    fn word(&mut self, text: &str) -> Tok {
        let len = text.bytes().take_while(|b| b.is_ascii_alphanumeric() || *b == b'_').count();
        let word = &text[..len];
        let keyword = match word {
            "U" => Some(Tok::Binary(BinaryOp::Until)),
            "W" => Some(Tok::Binary(BinaryOp::WeakUntil)),
            "R" | "V" => Some(Tok::Binary(BinaryOp::Release)),
            "M" => Some(Tok::Binary(BinaryOp::StrongRelease)),
            "xor" => Some(Tok::Binary(BinaryOp::Xor)),
            "true" => Some(Tok::Bool(true)),
            "false" => Some(Tok::Bool(false)),
            _ => None,
        };
        if let Some(tok) = keyword {
            self.pos += len;
            return tok;
        }
        let prefix = match word.as_bytes()[0] {
            b'F' => Some(UnaryOp::Finally),
            b'G' => Some(UnaryOp::Globally),
            b'X' => Some(UnaryOp::Next),
            _ => None,
        };
        let digits_only = len > 1 && word[1..].bytes().all(|b| b.is_ascii_digit());
        match prefix {
            // `GFa`: the operator alone; the rest is lexed again on the next call.
            Some(op) if !digits_only => {
                self.pos += 1;
                Tok::Unary(op)
            }
            _ => {
                self.pos += len;
                Tok::Atom(word.to_string())
            }
        }
    }

    fn quoted(&mut self, start: usize) -> Result<Tok, ParseError> {
        let mut name = String::new();
        let mut chars = self.src[start + 1..].char_indices();
        while let Some((i, c)) = chars.next() {
            match c {
                '"' => {
                    self.pos = start + 1 + i + 1;
                    if name.is_empty() {
                        return Err(self.error(ParseErrorKind::EmptyProposition, start, self.pos));
                    }
                    return Ok(Tok::Atom(name));
                }
                '\\' => match chars.next() {
                    Some((_, escaped)) => name.push(escaped),
                    None => break,
                },
                _ => name.push(c),
            }
        }
        Err(self.error(ParseErrorKind::UnterminatedString, start, self.src.len()))
    }
}

/// The deepest a formula may nest (module docs).
pub const MAX_NESTING: usize = 256;

struct Parser<'a> {
    lexer: Lexer<'a>,
    tok: Tok,
    span: Span,
    /// Open parentheses and prefix operators around the current position.
    open: usize,
}

/// A parsed subtree, the span tree that mirrors it, and its depth (a leaf is 0).
type Parsed = (Formula, SpanTree, usize);

impl<'a> Parser<'a> {
    fn advance(&mut self) -> Result<(), ParseError> {
        let (tok, span) = self.lexer.next_token()?;
        self.tok = tok;
        self.span = span;
        Ok(())
    }

    fn unexpected(&self, expected: &'static str) -> ParseError {
        let kind = if self.tok == Tok::End {
            ParseErrorKind::UnexpectedEnd { expected }
        } else {
            ParseErrorKind::UnexpectedToken { found: self.tok.describe(), expected }
        };
        ParseError { kind, span: self.span }
    }

    fn too_deep(&self, span: Span) -> ParseError {
        ParseError { kind: ParseErrorKind::TooDeep { max: MAX_NESTING }, span }
    }

    fn binary(&mut self, min_precedence: u8) -> Result<Parsed, ParseError> {
        let (mut lhs, mut lhs_spans, mut depth) = self.prefix()?;
        while let Tok::Binary(op) = self.tok {
            let p = op.precedence();
            if p < min_precedence {
                break;
            }
            self.advance()?;
            self.open += 1;
            if self.open > MAX_NESTING {
                return Err(self.too_deep(self.span));
            }
            let (rhs, rhs_spans, rhs_depth) = self.binary(if op.is_right_assoc() { p } else { p + 1 })?;
            self.open -= 1;
            let span = Span { start: lhs_spans.span.start, end: rhs_spans.span.end };
            depth = depth.max(rhs_depth) + 1;
            if depth > MAX_NESTING {
                return Err(self.too_deep(span));
            }
            lhs = Formula::binary(op, lhs, rhs);
            lhs_spans = SpanTree { span, children: vec![lhs_spans, rhs_spans] };
        }
        Ok((lhs, lhs_spans, depth))
    }

    fn prefix(&mut self) -> Result<Parsed, ParseError> {
        let start = self.span;
        if matches!(self.tok, Tok::Unary(_) | Tok::LParen) {
            self.open += 1;
            if self.open > MAX_NESTING {
                return Err(self.too_deep(start));
            }
        }
        // `prefix_inner` closes what was opened here once its operand is parsed.
        self.prefix_inner(start)
    }

    fn prefix_inner(&mut self, start: Span) -> Result<Parsed, ParseError> {
        match self.tok.clone() {
            Tok::Unary(op) => {
                self.advance()?;
                let (operand, spans, depth) = self.prefix()?;
                self.open -= 1;
                let span = Span { start: start.start, end: spans.span.end };
                if depth + 1 > MAX_NESTING {
                    return Err(self.too_deep(span));
                }
                Ok((Formula::unary(op, operand), SpanTree { span, children: vec![spans] }, depth + 1))
            }
            Tok::LParen => {
                self.advance()?;
                if self.tok == Tok::RParen {
                    return Err(self.unexpected("a formula inside the parentheses"));
                }
                let (inner, mut spans, depth) = self.binary(0)?;
                self.open -= 1;
                if self.tok != Tok::RParen {
                    return Err(match self.tok {
                        Tok::End => ParseError { kind: ParseErrorKind::UnclosedParenthesis, span: start },
                        _ => self.unexpected("an operator or `)`"),
                    });
                }
                spans.span = Span { start: start.start, end: self.span.end };
                self.advance()?;
                Ok((inner, spans, depth))
            }
            Tok::Bool(b) => {
                self.advance()?;
                Ok((Formula::Bool(b), SpanTree::leaf(start), 0))
            }
            Tok::Atom(a) => {
                self.advance()?;
                Ok((Formula::Atom(a), SpanTree::leaf(start), 0))
            }
            Tok::RParen if self.lexer.src[..start.start].trim().is_empty() => {
                Err(ParseError { kind: ParseErrorKind::UnmatchedParenthesis, span: start })
            }
            _ => Err(self.unexpected("a proposition, a constant, `(` or a prefix operator")),
        }
    }
}

/// Parses `input`, returning the formula and the span of every subformula.
pub(crate) fn parse_spanned(input: &str) -> Result<(Formula, SpanTree), ParseError> {
    let mut parser =
        Parser { lexer: Lexer { src: input, pos: 0 }, tok: Tok::End, span: Span { start: 0, end: 0 }, open: 0 };
    parser.advance()?;
    if parser.tok == Tok::End {
        return Err(ParseError { kind: ParseErrorKind::Empty, span: parser.span });
    }
    let (formula, spans, _) = parser.binary(0)?;
    match parser.tok {
        Tok::End => Ok((formula, spans)),
        Tok::RParen => Err(ParseError { kind: ParseErrorKind::UnmatchedParenthesis, span: parser.span }),
        _ => Err(ParseError {
            kind: ParseErrorKind::TrailingInput { found: parser.tok.describe() },
            span: Span { start: parser.span.start, end: input.len() },
        }),
    }
}

/// Parses a formula in Spot's syntax.
pub fn parse(input: &str) -> Result<Formula, ParseError> {
    parse_spanned(input).map(|(f, _)| f)
}

/// A character as an error message shows it: whatever would not be seen escaped (a NUL, a tab, a zero-width space, a
/// direction override, a lone combining mark), as Rust's `{:?}` escapes it; quotes and backslashes as they are.
pub(super) fn printable(c: char) -> String {
    match c {
        '\'' | '"' | '\\' => c.to_string(),
        _ => c.escape_debug().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a(s: &str) -> Formula {
        Formula::atom(s)
    }

    #[test]
    fn formulas_nested_past_the_limit_are_refused_at_the_place_not_by_a_stack_overflow() {
        let deep = |open: &str, close: &str, n: usize| format!("{}a{}", open.repeat(n), close.repeat(n));
        let cases = [
            deep("(", ")", 20_000),
            deep("!", "", 20_000),
            deep("F(", ")", 8_000),
            deep("X ", "", 30_000),
            deep("F(a & X ", ")", 5_000),
            std::iter::repeat_n("a", 20_000).collect::<Vec<_>>().join(" & "),
            std::iter::repeat_n("a", 20_000).collect::<Vec<_>>().join(" U "),
        ];
        for text in &cases {
            let err = parse(text).expect_err("too deep");
            assert_eq!(err.kind, ParseErrorKind::TooDeep { max: MAX_NESTING }, "{}", &text[..40]);
            assert!(err.span.end <= text.len() && err.span.start < err.span.end);
        }
        // Right at the limit it parses.
        assert!(parse(&deep("!", "", MAX_NESTING)).is_ok());
        assert!(parse(&deep("(", ")", MAX_NESTING)).is_ok());
        assert!(parse(&std::iter::repeat_n("a", MAX_NESTING + 1).collect::<Vec<_>>().join(" & ")).is_ok());
    }

    #[test]
    fn precedence_follows_spot() {
        use BinaryOp::*;
        let f = parse("a | b & c U d").unwrap();
        let expected =
            Formula::binary(Or, a("a"), Formula::binary(And, a("b"), Formula::binary(Until, a("c"), a("d"))));
        assert_eq!(f, expected);
        assert_eq!(parse("a -> b -> c").unwrap(), parse("a -> (b -> c)").unwrap());
        assert_eq!(parse("a & b & c").unwrap(), parse("(a & b) & c").unwrap());
        assert_eq!(parse("F a U b").unwrap(), parse("(F a) U b").unwrap());
        assert_eq!(parse("a xor b | c").unwrap(), parse("a xor (b | c)").unwrap());
        assert_eq!(parse("a <-> b xor c").unwrap(), parse("a <-> (b xor c)").unwrap());
    }

    #[test]
    fn every_spelling_of_an_operator_parses_alike() {
        let pairs = [
            ("~a && b || c", "!a & b | c"),
            ("a /\\ b \\/ c", "a & b | c"),
            ("a => b <=> c", "a -> b <-> c"),
            ("a ^ b", "a xor b"),
            ("<> a & [] b", "F a & G b"),
            ("a V b", "a R b"),
            ("1 & 0", "true & false"),
            ("GFa", "G F a"),
            ("Xtrue", "X true"),
        ];
        for (left, right) in pairs {
            assert_eq!(parse(left).unwrap(), parse(right).unwrap(), "{left} vs {right}");
        }
    }

    #[test]
    fn operator_letters_followed_by_digits_are_atoms() {
        assert_eq!(parse("X1").unwrap(), a("X1"));
        assert_eq!(parse("F12 & G0").unwrap(), Formula::binary(BinaryOp::And, a("F12"), a("G0")));
        assert_eq!(parse("Ua").unwrap(), a("Ua"));
    }

    #[test]
    fn quoted_propositions_keep_any_text() {
        assert_eq!(parse(r#""meat at heat" & "a\"b""#).unwrap().atoms(), vec!["meat at heat", "a\"b"]);
    }

    #[test]
    fn spans_cover_each_subformula() {
        let (_, spans) = parse_spanned("F (a & b)").unwrap();
        assert_eq!(spans.span, Span { start: 0, end: 9 });
        assert_eq!(spans.children[0].span, Span { start: 2, end: 9 });
        assert_eq!(spans.children[0].children[1].span, Span { start: 7, end: 8 });
    }
}
