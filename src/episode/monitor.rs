//! The runtime monitor: the task's DFA driven by what is observed, not by what was planned.
//!
//! It reads one letter per abstract node the episode passes through: the label of the observed world
//! (`L(observed node)`, [`crate::task::Labeller`]) once at the start, then after each action once for every plan node
//! the action covered (an action interrupted by a failure covers one). A plan's nodes inside one action share the
//! label of its last node, so when the world behaves the monitor reads exactly the plan's label trace.
//! The task is met once the state accepts (accepting states are absorbing); it can no longer be met once the
//! state is the rejecting sink (no path to acceptance).

use crate::ltl::{Dfa, Letter, StateId};

/// The DFA state and the observed label trace. Owned by the episode loop.
#[derive(Clone, Debug)]
pub struct Monitor<'a> {
    dfa: &'a Dfa,
    state: StateId,
    trace: Vec<Vec<String>>,
    states: Vec<StateId>,
}

impl<'a> Monitor<'a> {
    /// Before the first letter: the DFA's start state, an empty trace.
    pub fn new(dfa: &'a Dfa) -> Monitor<'a> {
        Monitor { dfa, state: dfa.start(), trace: Vec::new(), states: Vec::new() }
    }

    /// Reads `letter` `times` times; returns the new state.
    pub fn read(&mut self, letter: Letter, times: usize) -> StateId {
        let names = self.names(letter);
        for _ in 0..times {
            self.state = self.dfa.step(self.state, letter);
            self.trace.push(names.clone());
            self.states.push(self.state);
        }
        self.state
    }

    /// The propositions of `letter`, by name, in the DFA's order.
    pub fn names(&self, letter: Letter) -> Vec<String> {
        self.dfa.names(letter)
    }

    pub fn state(&self) -> StateId {
        self.state
    }

    pub fn accepting(&self) -> bool {
        self.dfa.is_accepting(self.state)
    }

    /// The rejecting sink: no continuation of the trace can satisfy the task.
    pub fn rejected(&self) -> bool {
        self.dfa.distance_to_accepting(self.state).is_none()
    }

    /// The labels read so far, one entry per letter.
    pub fn trace(&self) -> &[Vec<String>] {
        &self.trace
    }

    /// The state after each letter.
    pub fn states(&self) -> &[StateId] {
        &self.states
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ltl::{TranslateOptions, parse_co_safe};

    fn dfa(formula: &str) -> Dfa {
        Dfa::translate(&parse_co_safe(formula).unwrap(), &TranslateOptions::default()).unwrap()
    }

    #[test]
    fn the_monitor_follows_the_dfa_letter_by_letter_and_keeps_every_label_and_state() {
        // Propositions in the DFA's order: a, b, c (a is bit 0).
        let dfa = dfa("F(a & b & X F c)");
        let (ab, c) = (Letter(0b011), Letter(0b100));
        let mut m = Monitor::new(&dfa);
        assert_eq!((m.state(), m.trace(), m.states()), (dfa.start(), &[][..], &[][..]));
        assert!(!m.accepting() && !m.rejected());

        let after_ab = dfa.step(dfa.start(), ab);
        assert_ne!(after_ab, dfa.start());
        assert_eq!(m.read(ab, 2), after_ab);
        assert_eq!(m.state(), after_ab);
        assert_eq!(m.names(ab), ["a", "b"]);
        assert_eq!(m.trace(), [vec!["a".to_string(), "b".to_string()], vec!["a".to_string(), "b".to_string()]]);
        assert_eq!(m.states(), [after_ab, after_ab]);
        assert!(!m.accepting() && !m.rejected());

        let done = m.read(c, 1);
        assert_eq!(done, dfa.step(after_ab, c));
        assert!(m.accepting() && !m.rejected());
        assert_eq!(m.trace().last().unwrap(), &["c"]);
        assert_eq!(m.states(), [after_ab, after_ab, done]);
        assert_eq!(m.read(Letter(0), 0), done, "reading a letter no times changes nothing");
        assert_eq!(m.trace().len(), 3);
    }

    #[test]
    fn the_monitor_is_rejected_in_the_sink_and_never_accepting_there() {
        let dfa = dfa("!a U b");
        let mut m = Monitor::new(&dfa);
        assert!(m.names(Letter(0)).is_empty());
        m.read(Letter(0b01), 1);
        assert!(m.rejected() && !m.accepting());
        assert_eq!(m.trace(), [vec!["a".to_string()]]);
    }
}
