//! Shared vocabulary of swarmform: plane geometry, lattice shapes, robot
//! parameters, the paper's constants and the swarm's messages.
//!
//! This crate sits at the bottom of the workspace. It depends on nothing of
//! ours and does no I/O beyond parsing text it is handed, so the on-robot
//! `control` crate, the centralised `plan` crate and the simulator can all
//! speak the same types.
#![deny(missing_docs)]

pub mod geom;
pub mod lattice;
pub mod message;
pub mod paper;
pub mod robot;
pub mod rows;
pub mod scene;
pub mod shape;

pub use geom::{wrap_angle, Pose, Vec2};
pub use lattice::{
    metres, millimetres, LatticeAssignment, LatticeCell, Reached, Replan, ReplanRequest,
    ReplanRobot, Sighting, Stage,
};
pub use message::{
    Channel, Envelope, Halted, Heartbeat, Message, News, Progress, RobotId, Side, PROTOCOL_VERSION,
};
pub use robot::{Footprint, RobotParams};
pub use rows::{Member, RowAssignment};
pub use shape::{Shape, ShapeError};
