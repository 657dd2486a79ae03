//! The LTL syntax tree, its Spot-compatible display, negation normal form and the co-safety check.
//!
//! `Display` prints the fewest parentheses that the parser of [`super::parse`] needs to read the same tree back
//! (`parse(display(f)) == f`), using Spot's precedence (lowest first): `->`/`<->` (right associative), `xor`, `|`,
//! `&`, `U W M R` (right associative), then the prefix operators `F G X !`, which bind tighter than any binary one.
//!
//! **Negation normal form** pushes `!` down to the atoms with the dualities of LTL (Spot's): `!X a = X !a`,
//! `!F a = G !a`, `!(a U b) = !a R !b`, `!(a W b) = !a M !b` (and back), and expands `->`, `<->`, `xor`.
//! Trivial constants are folded on the way (`G true = true`, `a U false = false`, `true U b = F b`, …); each folding
//! holds under the finite-trace semantics of [`super::semantics`] as well. `X true` is kept: with a strong next it
//! still asks for one more letter.
//!
//! **Co-safety** is checked syntactically on the NNF: only `true false a !a & | X F U M` may remain (the syntactic
//! guarantee formulas, whose every model has a finite good prefix). `G`, `W` and `R` are refused, naming the
//! subformula and the span of the input it came from.

use std::fmt;

use super::{Error, Span, SpanTree};

/// A prefix operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum UnaryOp {
    /// `!`
    Not,
    /// `X`, strong next.
    Next,
    /// `F`, eventually.
    Finally,
    /// `G`, always.
    Globally,
}

/// An infix operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BinaryOp {
    /// `&`
    And,
    /// `|`
    Or,
    /// `->`
    Implies,
    /// `<->`
    Equiv,
    /// `xor`
    Xor,
    /// `U`, strong until.
    Until,
    /// `W`, weak until.
    WeakUntil,
    /// `R`, weak release.
    Release,
    /// `M`, strong release.
    StrongRelease,
}

/// An LTL formula over named atomic propositions.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Formula {
    /// `true` or `false`.
    Bool(bool),
    /// An atomic proposition.
    Atom(String),
    Unary(UnaryOp, Box<Formula>),
    Binary(BinaryOp, Box<Formula>, Box<Formula>),
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Assoc {
    Left,
    Right,
}

/// Binding strength of prefix operators: tighter than every binary operator.
const PREFIX_PRECEDENCE: u8 = 6;
/// Binding strength of atoms, constants and parenthesised formulas.
const ATOM_PRECEDENCE: u8 = 7;

impl BinaryOp {
    pub(crate) fn precedence(self) -> u8 {
        match self {
            BinaryOp::Implies | BinaryOp::Equiv => 1,
            BinaryOp::Xor => 2,
            BinaryOp::Or => 3,
            BinaryOp::And => 4,
            BinaryOp::Until | BinaryOp::WeakUntil | BinaryOp::Release | BinaryOp::StrongRelease => 5,
        }
    }

    fn assoc(self) -> Assoc {
        match self.precedence() {
            1 | 5 => Assoc::Right,
            _ => Assoc::Left,
        }
    }

    pub(crate) fn is_right_assoc(self) -> bool {
        self.assoc() == Assoc::Right
    }

    /// The operator as Spot writes it.
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::And => "&",
            BinaryOp::Or => "|",
            BinaryOp::Implies => "->",
            BinaryOp::Equiv => "<->",
            BinaryOp::Xor => "xor",
            BinaryOp::Until => "U",
            BinaryOp::WeakUntil => "W",
            BinaryOp::Release => "R",
            BinaryOp::StrongRelease => "M",
        }
    }
}

impl UnaryOp {
    /// The operator as Spot writes it.
    pub fn symbol(self) -> &'static str {
        match self {
            UnaryOp::Not => "!",
            UnaryOp::Next => "X",
            UnaryOp::Finally => "F",
            UnaryOp::Globally => "G",
        }
    }
}

impl Formula {
    pub fn atom(name: impl Into<String>) -> Formula {
        Formula::Atom(name.into())
    }

    pub fn unary(op: UnaryOp, f: Formula) -> Formula {
        Formula::Unary(op, Box::new(f))
    }

    pub fn binary(op: BinaryOp, l: Formula, r: Formula) -> Formula {
        Formula::Binary(op, Box::new(l), Box::new(r))
    }

    pub fn negation(f: Formula) -> Formula {
        Formula::unary(UnaryOp::Not, f)
    }

    /// The atomic propositions in order of first appearance (left to right), each once.
    pub fn atoms(&self) -> Vec<&str> {
        fn walk<'a>(f: &'a Formula, out: &mut Vec<&'a str>) {
            match f {
                Formula::Bool(_) => {}
                Formula::Atom(a) => {
                    if !out.contains(&a.as_str()) {
                        out.push(a);
                    }
                }
                Formula::Unary(_, g) => walk(g, out),
                Formula::Binary(_, l, r) => {
                    walk(l, out);
                    walk(r, out);
                }
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }

    /// Number of nodes of the syntax tree.
    pub fn size(&self) -> usize {
        match self {
            Formula::Bool(_) | Formula::Atom(_) => 1,
            Formula::Unary(_, g) => 1 + g.size(),
            Formula::Binary(_, l, r) => 1 + l.size() + r.size(),
        }
    }

    fn precedence(&self) -> u8 {
        match self {
            Formula::Bool(_) | Formula::Atom(_) => ATOM_PRECEDENCE,
            Formula::Unary(..) => PREFIX_PRECEDENCE,
            Formula::Binary(op, ..) => op.precedence(),
        }
    }

    /// Negation normal form (see the module docs). The result uses only `true false a !a & | X F G U W R M`.
    pub fn nnf(&self) -> Formula {
        nnf(self, None, Polarity::Positive).to_formula()
    }
}

/// True when `name` reads back as one identifier token (not a keyword, not split into prefix operators).
pub(crate) fn is_plain_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    if !(first.is_ascii_alphabetic() || first == '_') || !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return false;
    }
    if matches!(name, "U" | "W" | "R" | "V" | "M" | "xor" | "true" | "false") {
        return false;
    }
    if matches!(first, 'F' | 'G' | 'X') {
        let rest = &name[1..];
        return !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit());
    }
    true
}

fn write_atom(f: &mut fmt::Formatter<'_>, name: &str) -> fmt::Result {
    if is_plain_identifier(name) {
        return f.write_str(name);
    }
    f.write_str("\"")?;
    for c in name.chars() {
        if c == '"' || c == '\\' {
            f.write_str("\\")?;
        }
        write!(f, "{c}")?;
    }
    f.write_str("\"")
}

fn write_operand(f: &mut fmt::Formatter<'_>, g: &Formula, parenthesise: bool) -> fmt::Result {
    if parenthesise { write!(f, "({g})") } else { write!(f, "{g}") }
}

impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Formula::Bool(true) => f.write_str("true"),
            Formula::Bool(false) => f.write_str("false"),
            Formula::Atom(name) => write_atom(f, name),
            Formula::Unary(op, g) => {
                f.write_str(op.symbol())?;
                let parenthesise = g.precedence() < PREFIX_PRECEDENCE;
                if *op != UnaryOp::Not && !parenthesise {
                    f.write_str(" ")?;
                }
                write_operand(f, g, parenthesise)
            }
            Formula::Binary(op, l, r) => {
                let p = op.precedence();
                let (left_paren, right_paren) = match op.assoc() {
                    Assoc::Left => (l.precedence() < p, r.precedence() <= p),
                    Assoc::Right => (l.precedence() <= p, r.precedence() < p),
                };
                write_operand(f, l, left_paren)?;
                write!(f, " {} ", op.symbol())?;
                write_operand(f, r, right_paren)
            }
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Polarity {
    Positive,
    Negative,
}

impl Polarity {
    fn flip(self) -> Polarity {
        match self {
            Polarity::Positive => Polarity::Negative,
            Polarity::Negative => Polarity::Positive,
        }
    }
}

/// A formula in negation normal form, each node remembering the span of the input it came from.
#[derive(Clone, Debug)]
pub(crate) struct Nnf {
    pub kind: NnfKind,
    pub span: Option<Span>,
}

#[derive(Clone, Debug)]
pub(crate) enum NnfKind {
    Bool(bool),
    Literal { atom: String, positive: bool },
    Next(Box<Nnf>),
    Finally(Box<Nnf>),
    Globally(Box<Nnf>),
    Binary(BinaryOp, Box<Nnf>, Box<Nnf>),
}

impl Nnf {
    fn new(kind: NnfKind, span: Option<Span>) -> Nnf {
        Nnf { kind, span }
    }

    fn constant(&self) -> Option<bool> {
        match self.kind {
            NnfKind::Bool(b) => Some(b),
            _ => None,
        }
    }

    pub(crate) fn to_formula(&self) -> Formula {
        match &self.kind {
            NnfKind::Bool(b) => Formula::Bool(*b),
            NnfKind::Literal { atom, positive } => {
                let a = Formula::atom(atom.clone());
                if *positive { a } else { Formula::negation(a) }
            }
            NnfKind::Next(g) => Formula::unary(UnaryOp::Next, g.to_formula()),
            NnfKind::Finally(g) => Formula::unary(UnaryOp::Finally, g.to_formula()),
            NnfKind::Globally(g) => Formula::unary(UnaryOp::Globally, g.to_formula()),
            NnfKind::Binary(op, l, r) => Formula::binary(*op, l.to_formula(), r.to_formula()),
        }
    }

    /// The first subformula (preorder) outside the co-safe fragment, with why it is refused.
    pub(crate) fn first_non_co_safe(&self) -> Option<(&Nnf, &'static str)> {
        match &self.kind {
            NnfKind::Bool(_) | NnfKind::Literal { .. } => None,
            NnfKind::Globally(_) => Some((
                self,
                "`G` (always) is never satisfied by a finite prefix: only an infinite run can show it holds",
            )),
            NnfKind::Binary(BinaryOp::WeakUntil, ..) => Some((
                self,
                "`W` (weak until) also holds when its left side holds forever, which no finite prefix can show",
            )),
            NnfKind::Binary(BinaryOp::Release, ..) => Some((
                self,
                "`R` (release) also holds when its right side holds forever, which no finite prefix can show",
            )),
            NnfKind::Next(g) | NnfKind::Finally(g) => g.first_non_co_safe(),
            NnfKind::Binary(_, l, r) => l.first_non_co_safe().or_else(|| r.first_non_co_safe()),
        }
    }
}

fn nnf_unary(kind: fn(Box<Nnf>) -> NnfKind, g: Nnf, span: Option<Span>) -> Nnf {
    Nnf::new(kind(Box::new(g)), span)
}

/// `l op r` with the constant foldings of the module docs. `op` is one of `& | U W R M`.
fn nnf_binary(op: BinaryOp, l: Nnf, r: Nnf, span: Option<Span>) -> Nnf {
    use BinaryOp::*;
    let bool_ = |b| Nnf::new(NnfKind::Bool(b), span);
    match (op, l.constant(), r.constant()) {
        (And, Some(false), _) | (And, _, Some(false)) => bool_(false),
        (Or, Some(true), _) | (Or, _, Some(true)) => bool_(true),
        (And, Some(true), _) | (Or, Some(false), _) => r,
        (And, _, Some(true)) | (Or, _, Some(false)) => l,
        // a U true = true, a U false = false, a R true = true, a R false = false, the same for W and M.
        (Until | WeakUntil | Release, _, Some(true)) => bool_(true),
        (Until | StrongRelease | Release, _, Some(false)) => bool_(false),
        (WeakUntil, _, Some(false)) => nnf_unary(NnfKind::Globally, l, span),
        (StrongRelease, _, Some(true)) => nnf_unary(NnfKind::Finally, l, span),
        (Until, Some(true), _) => nnf_unary(NnfKind::Finally, r, span),
        (Release, Some(false), _) => nnf_unary(NnfKind::Globally, r, span),
        (Until | WeakUntil, Some(false), _) | (Release | StrongRelease, Some(true), _) => r,
        (WeakUntil, Some(true), _) => bool_(true),
        (StrongRelease, Some(false), _) => bool_(false),
        _ => Nnf::new(NnfKind::Binary(op, Box::new(l), Box::new(r)), span),
    }
}

fn fold_finally(g: Nnf, span: Option<Span>) -> Nnf {
    match g.constant() {
        Some(b) => Nnf::new(NnfKind::Bool(b), span),
        None => nnf_unary(NnfKind::Finally, g, span),
    }
}

fn fold_globally(g: Nnf, span: Option<Span>) -> Nnf {
    match g.constant() {
        Some(b) => Nnf::new(NnfKind::Bool(b), span),
        None => nnf_unary(NnfKind::Globally, g, span),
    }
}

fn fold_next(g: Nnf, span: Option<Span>) -> Nnf {
    match g.constant() {
        Some(false) => Nnf::new(NnfKind::Bool(false), span),
        _ => nnf_unary(NnfKind::Next, g, span),
    }
}

/// The NNF of `f` (negated when `polarity` is negative). `spans` mirrors `f` when the formula came from the parser.
fn nnf(f: &Formula, spans: Option<&SpanTree>, polarity: Polarity) -> Nnf {
    use BinaryOp::*;
    let span = spans.map(|s| s.span);
    let child = |i: usize| spans.and_then(|s| s.children.get(i));
    let neg = polarity == Polarity::Negative;
    match f {
        Formula::Bool(b) => Nnf::new(NnfKind::Bool(*b != neg), span),
        Formula::Atom(a) => Nnf::new(NnfKind::Literal { atom: a.clone(), positive: !neg }, span),
        Formula::Unary(op, g) => {
            let inner = |p| nnf(g, child(0), p);
            match (op, neg) {
                // `!F a` becomes `G !a`: the result stands for the whole negated text.
                (UnaryOp::Not, _) => Nnf { span, ..inner(polarity.flip()) },
                (UnaryOp::Next, _) => fold_next(inner(polarity), span),
                (UnaryOp::Finally, false) | (UnaryOp::Globally, true) => fold_finally(inner(polarity), span),
                (UnaryOp::Globally, false) | (UnaryOp::Finally, true) => fold_globally(inner(polarity), span),
            }
        }
        Formula::Binary(op, l, r) => {
            let left = |p| nnf(l, child(0), p);
            let right = |p| nnf(r, child(1), p);
            let pos = Polarity::Positive;
            let negp = Polarity::Negative;
            match (op, neg) {
                (And, false) | (Or, true) => nnf_binary(And, left(polarity), right(polarity), span),
                (Or, false) | (And, true) => nnf_binary(Or, left(polarity), right(polarity), span),
                (Implies, false) => nnf_binary(Or, left(negp), right(pos), span),
                (Implies, true) => nnf_binary(And, left(pos), right(negp), span),
                // a <-> b = (a & b) | (!a & !b); a xor b = !(a <-> b) = (a & !b) | (!a & b).
                (Equiv, false) | (Xor, true) => nnf_binary(
                    Or,
                    nnf_binary(And, left(pos), right(pos), span),
                    nnf_binary(And, left(negp), right(negp), span),
                    span,
                ),
                (Xor, false) | (Equiv, true) => nnf_binary(
                    Or,
                    nnf_binary(And, left(pos), right(negp), span),
                    nnf_binary(And, left(negp), right(pos), span),
                    span,
                ),
                (Until, false) | (Release, true) => nnf_binary(Until, left(polarity), right(polarity), span),
                (Release, false) | (Until, true) => nnf_binary(Release, left(polarity), right(polarity), span),
                (WeakUntil, false) | (StrongRelease, true) => {
                    nnf_binary(WeakUntil, left(polarity), right(polarity), span)
                }
                (StrongRelease, false) | (WeakUntil, true) => {
                    nnf_binary(StrongRelease, left(polarity), right(polarity), span)
                }
            }
        }
    }
}

/// What to write instead of the refused subformula `bad` of `whole` (both in NNF), as a finite task says it:
/// `g U goal` for `G g` ("keep `g` until the goal"; with the goal itself when `whole` is `F goal & G g`), the
/// strong `U` for `W` and `M` for `R` (the right side must then come).
fn co_safe_suggestion(whole: &Nnf, bad: &Nnf) -> String {
    let until = |l: Formula, r: Formula| Formula::binary(BinaryOp::Until, l, r).to_string();
    match &bad.kind {
        NnfKind::Globally(g) => {
            // `F goal & G g`, in either order: the goal is the formula's own.
            let goal = match &whole.kind {
                NnfKind::Binary(BinaryOp::And, l, r) if std::ptr::eq(&**r, bad) || std::ptr::eq(&**l, bad) => {
                    let other = if std::ptr::eq(&**r, bad) { l } else { r };
                    match &other.kind {
                        NnfKind::Finally(goal) => Some(goal.to_formula()),
                        _ => None,
                    }
                }
                _ => None,
            };
            match goal {
                Some(goal) => format!(
                    "to keep `{}` until the task is done, write `{}` (it must hold until the goal does)",
                    g.to_formula(),
                    until(g.to_formula(), goal)
                ),
                None => format!(
                    "a finite task says until when: write `{}` with the task's goal for `goal` (`{}` holds until it does)",
                    until(g.to_formula(), Formula::atom("goal".to_string())),
                    g.to_formula()
                ),
            }
        }
        NnfKind::Binary(op @ (BinaryOp::WeakUntil | BinaryOp::Release), l, r) => {
            let (strong, name) = match op {
                BinaryOp::WeakUntil => (BinaryOp::Until, "`U`, which requires the right side to come"),
                _ => (BinaryOp::StrongRelease, "`M`, which requires the left side to come"),
            };
            let written = Formula::binary(strong, l.to_formula(), r.to_formula());
            format!("write `{written}` ({name})")
        }
        _ => String::new(),
    }
}

/// A formula that passed the co-safety check: the input as written and its NNF in the co-safe fragment.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CoSafe {
    original: Formula,
    nnf: Formula,
}

impl CoSafe {
    /// Checks `formula` (with no source spans to point at).
    pub fn new(formula: Formula) -> Result<CoSafe, Error> {
        CoSafe::checked(formula, None)
    }

    pub(crate) fn checked(formula: Formula, spans: Option<&SpanTree>) -> Result<CoSafe, Error> {
        let normal = nnf(&formula, spans, Polarity::Positive);
        if let Some((bad, reason)) = normal.first_non_co_safe() {
            let suggestion = co_safe_suggestion(&normal, bad);
            return Err(Error::NotCoSafe {
                subformula: bad.to_formula().to_string(),
                reason,
                suggestion,
                span: bad.span,
            });
        }
        let nnf = normal.to_formula();
        Ok(CoSafe { original: formula, nnf })
    }

    /// The formula as written.
    pub fn formula(&self) -> &Formula {
        &self.original
    }

    /// Its negation normal form, which uses only `true false a !a & | X F U M`.
    pub fn nnf(&self) -> &Formula {
        &self.nnf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ltl::parse;

    fn p(s: &str) -> Formula {
        parse(s).unwrap()
    }

    #[test]
    fn display_uses_the_fewest_parentheses_spot_needs() {
        assert_eq!(p("a & (b | c)").to_string(), "a & (b | c)");
        assert_eq!(p("(a & b) | c").to_string(), "a & b | c");
        assert_eq!(p("a U (b U c)").to_string(), "a U b U c");
        assert_eq!(p("(a U b) U c").to_string(), "(a U b) U c");
        assert_eq!(p("F(a & X F b)").to_string(), "F(a & X F b)");
        assert_eq!(p("!(a)").to_string(), "!a");
        assert_eq!(p("\"hot meat\" & G0").to_string(), "\"hot meat\" & G0");
    }

    #[test]
    fn negations_are_pushed_to_the_atoms_with_ltl_dualities() {
        assert_eq!(p("!F a").nnf(), p("G !a"));
        assert_eq!(p("!G a").nnf(), p("F !a"));
        assert_eq!(p("!X a").nnf(), p("X !a"));
        assert_eq!(p("!(a U b)").nnf(), p("!a R !b"));
        assert_eq!(p("!(a W b)").nnf(), p("!a M !b"));
        assert_eq!(p("!(a M b)").nnf(), p("!a W !b"));
        assert_eq!(p("!(a R b)").nnf(), p("!a U !b"));
        assert_eq!(p("a -> b").nnf(), p("!a | b"));
        assert_eq!(p("a xor b").nnf(), p("a & !b | !a & b"));
        assert_eq!(p("!(a <-> b)").nnf(), p("a & !b | !a & b"));
    }

    #[test]
    fn trivial_constants_are_folded() {
        assert_eq!(p("G true").nnf(), p("true"));
        assert_eq!(p("a U false").nnf(), p("false"));
        assert_eq!(p("true U b").nnf(), p("F b"));
        assert_eq!(p("a M true").nnf(), p("F a"));
        assert_eq!(p("X true").nnf(), p("X true"));
        assert_eq!(p("X false | a").nnf(), p("a"));
    }

    #[test]
    fn formulas_that_become_co_safe_in_nnf_are_accepted() {
        assert!(CoSafe::new(p("!G a")).is_ok());
        assert!(CoSafe::new(p("!(a R b)")).is_ok());
        assert!(CoSafe::new(p("G true & F a")).is_ok());
        assert!(CoSafe::new(p("!(F a -> G b)")).is_ok());
        assert!(CoSafe::new(p("F a -> G b")).is_err());
    }
}
