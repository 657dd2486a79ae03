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
        self.dfa
            .propositions()
            .iter()
            .enumerate()
            .filter(|(i, _)| letter.contains(*i))
            .map(|(_, p)| p.clone())
            .collect()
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
