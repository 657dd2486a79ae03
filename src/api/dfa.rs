//! A translated DFA read by proposition names: the state a set of true propositions leads to, whether a trace of
//! such sets is accepted. For a front end that hands the automaton out (the Python package's `Dfa`), so that it
//! neither indexes the transition table itself nor builds letters from bits.
//!
//! States are numbered `0..state_count()` in breadth-first order from the start (state 0), the rejecting sink
//! included when the formula has one; [`crate::ltl::Dfa::stats`] counts them as Spot does, without the sink.

use super::{Error, Translation};
use crate::ltl::{Letter, StateId};

impl Translation {
    /// Every state, the rejecting sink included (the ids [`Translation::step`] takes and returns).
    pub fn state_count(&self) -> usize {
        self.dfa.state_count()
    }

    /// The accepting states, in increasing order.
    pub fn accepting_states(&self) -> Vec<u32> {
        (0..self.dfa.state_count() as u32).filter(|&s| self.dfa.is_accepting(StateId(s))).collect()
    }

    /// The rejecting sink (no accepting state is reachable from it), if the formula can fail.
    pub fn rejecting_sink(&self) -> Option<u32> {
        self.dfa.rejecting_sink().map(|s| s.0)
    }

    /// The letter in which exactly `true_props` hold. A name that is not one of the formula's propositions is an
    /// error (a misspelt name would otherwise read as false).
    pub fn letter<S: AsRef<str>>(&self, true_props: &[S]) -> Result<Letter, Error> {
        let known = self.dfa.propositions();
        let mut bits = 0u32;
        for name in true_props {
            let name = name.as_ref();
            let i = known
                .iter()
                .position(|p| p == name)
                .ok_or_else(|| Error::UnknownProposition { name: name.to_owned(), known: known.to_vec() })?;
            bits |= 1 << i;
        }
        Ok(Letter(bits))
    }

    /// The state reached from `state` by reading the letter in which exactly `true_props` hold.
    pub fn step<S: AsRef<str>>(&self, state: u32, true_props: &[S]) -> Result<u32, Error> {
        let count = self.dfa.state_count();
        if state as usize >= count {
            return Err(Error::NoSuchState { state, count });
        }
        Ok(self.dfa.step(StateId(state), self.letter(true_props)?).0)
    }

    /// Whether the trace (one set of true propositions per step) is accepted: read from the start, it ends in an
    /// accepting state. The empty trace is never accepted (the formula holds on some nonempty prefix).
    pub fn accepts<S: AsRef<str>, L: AsRef<[S]>>(&self, trace: &[L]) -> Result<bool, Error> {
        let letters = trace.iter().map(|l| self.letter(l.as_ref())).collect::<Result<Vec<_>, _>>()?;
        Ok(self.dfa.accepts(&letters))
    }
}

#[cfg(test)]
mod tests {
    use super::super::{FormulaInput, translate};
    use crate::ltl::TranslateOptions;

    fn translation(formula: &str) -> super::Translation {
        translate(FormulaInput::Text(formula), &TranslateOptions::default(), std::time::Instant::now).unwrap()
    }

    #[test]
    fn a_trace_of_named_sets_is_read_as_the_formula_says() {
        let t = translation("F(a & X F b)");
        assert!(t.accepts(&[vec!["a"], vec![], vec!["b"]]).unwrap());
        assert!(!t.accepts(&[vec!["b"], vec!["a"]]).unwrap());
        assert!(!t.accepts::<&str, Vec<&str>>(&[]).unwrap());
        let after_a = t.step(0, &["a"]).unwrap();
        assert!(!t.accepting_states().contains(&after_a));
        assert!(t.accepting_states().contains(&t.step(after_a, &["b"]).unwrap()));
    }

    #[test]
    fn an_unknown_proposition_or_state_is_refused_with_what_there_is() {
        let t = translation("F(a & X F b)");
        let err = t.step(0, &["c"]).unwrap_err().to_string();
        assert_eq!(err, "`c` is not a proposition of the formula (its propositions: a, b)");
        let err = t.step(99, &["a"]).unwrap_err().to_string();
        assert_eq!(err, format!("state 99: the DFA has states 0 to {}", t.state_count() - 1));
    }

    #[test]
    fn the_sink_is_counted_among_the_states_but_not_in_the_stats() {
        let t = translation("!a U b");
        let sink = t.rejecting_sink().expect("`a` before `b` fails the formula");
        assert_eq!(t.step(0, &["a"]).unwrap(), sink);
        assert_eq!(t.dfa.stats().states, t.state_count() - 1);
    }
}
