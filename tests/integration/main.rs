//! Integration tests, in one binary so that the dependency tree is linked once.

mod cli;
mod control;
mod ltl;
mod planner;
mod robot;
mod strategies;
