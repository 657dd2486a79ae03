//! Integration tests, in one binary so that the dependency tree is linked once.

mod cli;
mod ltl;
mod planner;
mod strategies;
