//! Collision avoidance: the paper's velocity obstacles ([`vo`]) and ORCA
//! ([`orca`], van den Berg, Guy, Lin and Manocha, "Reciprocal n-Body
//! Collision Avoidance", 2011), plus the mapping of a holonomic velocity to a
//! differential-drive command ([`diff_drive`]).
//!
//! Everything here is plain functions on plain data: the caller (the
//! simulator, or a robot's perception) supplies the neighbours.

pub mod diff_drive;
pub mod orca;
pub mod real;
pub mod vo;

use swarmform_core::Vec2;

/// What an agent knows of itself and of one neighbour.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agent {
    /// Position, m.
    pub p: Vec2,
    /// Current velocity, m/s.
    pub v: Vec2,
    /// Radius, m.
    pub r: f64,
}
