//! ltl-twin: plans robot pick-and-place tasks from co-safe LTL specifications and executes them on a simulated
//! Kinova JACO with a constrained kinematic controller (Pereira & Adorno, "Manipulation Task Planning with
//! Constrained Kinematic Controller"). `ARCHITECTURE.md` maps the modules and who may import whom.

pub mod api;
pub mod batch;
pub mod control;
mod convert;
pub mod episode;
mod files;
pub mod ltl;
pub mod record;
pub mod robot;
pub mod scene;
pub mod sim;
pub mod task;

pub use files::abandon_unfinished_outputs;
