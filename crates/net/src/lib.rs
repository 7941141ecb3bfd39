//! Distributed mode: the world and every robot as separate processes,
//! talking over Eclipse Zenoh.
//!
//! - [`keys`]: every key expression, in one place.
//! - [`frame`]: the one codec of what the processes send each other.
//! - [`session`]: loopback-only, client-of-one-router defaults.
//! - [`remote`]: the world's proxy of a robot process, behind the
//!   controller's unchanged `Inputs -> Outputs` boundary.
//! - [`robot`]: one robot's process.
//! - [`world`]: the simulator's process.
//! - [`launch`]: a router, the world and one process per robot, on loopback.
//! - [`ros`]: ROS 2 `Twist`, `TwistStamped` and `Odometry` in CDR.
#![deny(missing_docs)]

pub mod frame;
pub mod keys;
pub mod launch;
pub mod remote;
pub mod robot;
pub mod ros;
pub mod session;
pub mod world;

/// The Zenoh crate this mode is built on, for callers that hold a session.
pub use zenoh;
