//! Centralised planning: who goes where, and how fast it could possibly be
//! done.
//!
//! [`assignment`] holds the optimal min-sum assignment and the bottleneck
//! assignment (the smallest possible longest trip, whose length over `v_max`
//! is the completion-time lower bound); [`rows`] is the paper's row
//! partition, side split and centre-out ordering. Depends on
//! `swarmform-core` only; knows nothing of the simulator.
#![deny(missing_docs)]

pub mod assignment;
mod bottleneck;
pub mod lattice;
pub mod rows;
pub mod unreached;

pub use assignment::{bottleneck_assignment, min_sum_assignment, Assignment};
