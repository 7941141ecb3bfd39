//! Holonomic ORCA crowds, the model of RVO2's own examples, and the
//! machinery to run them fast: RVO2's k-d tree (so that our ORCA's RVO2
//! mode finds neighbours in RVO2's order) and a team of spinning, pinned
//! threads for many short parallel phases.
//!
//! Only the RVO2 check (`scripts/check_rvo2.py`) and `swarmform bench
//! orca-circle` use this crate; the simulator does not. It depends on
//! `swarmform-core`, `swarmform-control` (ORCA itself) and
//! `swarmform-sim` (the spatial hash), and nothing depends on it but the
//! binary.
#![deny(missing_docs)]

pub mod crowd;
pub mod rvo2_tree;
pub mod team;

pub use crowd::{circle, in_team, preferred, Crowd, NeighbourParams};
