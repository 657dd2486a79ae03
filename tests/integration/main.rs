//! Integration tests, in one binary so that the dependency tree is linked once.

mod batch;
mod cli;
mod control;
mod episode;
mod hostile;
mod ltl;
mod planner;
mod robot;
mod sim;
mod strategies;
mod verify;
