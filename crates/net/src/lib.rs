//! Distributed mode: the world and every robot as separate processes,
//! talking over Eclipse Zenoh.
//!
//! This crate depends on `swarmform-core` and `swarmform-control` only,
//! never on the simulator or the planner: a robot process links what a
//! real robot would (its controllers and the transport). The world's side
//! plugs [`remote::RemoteFleet`] into the simulator from the binary.
//!
//! - [`keys`]: every key expression, in one place.
//! - [`frame`]: the one codec of what the processes send each other.
//! - [`seal`]: the run's secret, and the tag and counter on every frame.
//! - [`session`]: loopback-only, client-of-one-router defaults.
//! - [`remote`]: the world's fleet of robot processes, behind the same
//!   `Fleet` interface as the in-process one.
//! - [`robot`]: one robot's process.
//! - [`launch`]: a router, the world and one process per robot, on loopback.
//! - [`ros`]: ROS 2 `Twist`, `TwistStamped` and `Odometry` in CDR.
#![deny(missing_docs)]

pub mod frame;
pub mod keys;
pub mod launch;
pub mod remote;
pub mod robot;
pub mod seal;
pub use swarmform_ros as ros;
pub mod session;

/// The Zenoh crate this mode is built on, for callers that hold a session.
pub use zenoh;
