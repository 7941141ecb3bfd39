//! The simulated world of swarmform.
//!
//! It owns what no controller may see: every robot's true pose, its devices
//! (encoders with slip, GPS with noise), the radio medium, collisions and
//! the recorder. Each step runs the fixed pipeline in [`stage`]; controllers
//! get only `Inputs` and give back `Outputs` (see `swarmform-control`).
//!
//! It plans once ([`Plan`]) and steps a [`swarmform_control::fleet::Fleet`]
//! it borrows: whether the controllers run here or in other processes is
//! the fleet's business. It depends on `swarmform-core`, `-control` and
//! `-plan`, and never on a transport or a viewer.
//!
//! Determinism: one ChaCha8 stream per (seed, robot, purpose), a fixed step,
//! robots visited in id order, no hash-map iteration, no wall clock in the
//! simulation. The same scenario and seed give the same bytes.
#![deny(missing_docs)]

pub mod bag;
pub mod bench_support;
pub mod body;
pub mod collision;
pub mod event;
pub mod fault;
pub mod fixed;
pub mod metrics;
pub mod outcome;
pub mod plan;
pub mod radio;
pub mod recorder;
pub mod replan;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod scratch;
pub mod spatial;
pub mod stage;
pub mod state;
pub mod tally;
pub mod world;

pub use metrics::Metrics;
pub use plan::{Plan, PlanError};
pub use scenario::{Scenario, ScenarioError};
pub use world::World;
