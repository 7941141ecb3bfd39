//! The fixed pipeline of one simulation step, one stage per file:
//! faults -> sense -> deliver -> control -> transmit -> integrate -> collide ->
//! record.
//!
//! Every stage reads the state the previous one left and every robot's new
//! command is computed from the same old state (two-phase update), so the
//! result never depends on the order robots are visited in.

pub mod collide;
pub mod control;
pub mod deliver;
pub mod faults;
pub mod integrate;
pub mod pair_cache;
pub mod record;
pub mod sense;
pub mod transmit;
