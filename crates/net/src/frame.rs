//! What the world and the robot processes send each other, and its one
//! codec: versioned JSON (the protocol version of the robots' own messages,
//! [`PROTOCOL_VERSION`], which the frames embed), decoded strictly: an
//! unknown field, a wrong version or another run's id is an error, never a
//! guess. On the wire every frame is sealed ([`crate::seal`]): it carries
//! its sender's counter `n` and ends with a tag over its key and bytes. JSON floats are written shortest-exact and parsed exactly
//! (`serde_json`'s `float_roundtrip`), so a frame carries its f64 state bit
//! for bit.

use serde::{Deserialize, Serialize};
use swarmform_control::spec::RobotSpec;
use swarmform_control::{Neighbour, Outputs, Phase, Sensors, Status};
use swarmform_core::{Envelope, PROTOCOL_VERSION};
use swarmform_plan::lattice::replan::ReplanSetup;

/// One frame on a swarm key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Frame {
    /// A robot process is up and subscribed.
    Hello {
        /// Its id.
        robot: u32,
    },
    /// The world to one robot, once, before the first step: its share of
    /// the plan, from which it builds its controller.
    Assign {
        /// Its id.
        robot: u32,
        /// Everything its controller is built from (boxed: it is far
        /// larger than the other frames).
        spec: Box<RobotSpec>,
        /// What it re-plans around crashed robots with, if it does (a
        /// lattice robot with `planner.replan` on and the global channel).
        #[serde(default)]
        replan: Option<Box<ReplanSetup>>,
    },
    /// The world to one robot: everything its controller gets this step.
    Step {
        /// Step number, from 0.
        step: u64,
        /// Simulated time, s.
        now: f64,
        /// Step length, s.
        dt: f64,
        /// Its sensor readings.
        sensors: Sensors,
        /// Messages the radio delivered to it.
        inbox: Vec<Envelope>,
        /// What its range sensor sees.
        neighbours: Vec<Neighbour>,
    },
    /// A robot to the world: its controller's answer to step `step`.
    Reply {
        /// Its id.
        robot: u32,
        /// The step answered.
        step: u64,
        /// Command and messages to send.
        outputs: Outputs,
        /// Its status after the step.
        status: Status,
    },
    /// The world to every robot: the run is over.
    Stop {
        /// Why.
        reason: String,
    },
}

/// A robot's telemetry: what a client watching a run sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Telemetry {
    /// Wire version.
    pub v: u32,
    /// Its id.
    pub robot: u32,
    /// Simulated time, s.
    pub t: f64,
    /// Its pose estimate: x, y (m) and heading (rad).
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// See `x`.
    pub theta: f64,
    /// Its phase.
    pub phase: Phase,
}

/// The envelope on the wire, as read. `v` and `run` were checked from the
/// head already; they are here so that the strict decoder accepts them.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire {
    #[allow(dead_code)]
    v: u32,
    #[allow(dead_code)]
    run: String,
    n: u64,
    frame: Frame,
}

/// The same envelope, as written (borrowing the frame).
#[derive(Serialize)]
struct WireRef<'a> {
    v: u32,
    run: &'a str,
    n: u64,
    frame: &'a Frame,
}

/// Why bytes on a swarm key were dropped.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FrameError {
    /// Not a well-formed frame.
    #[error("malformed frame: {0}")]
    Malformed(String),
    /// Written by another protocol version.
    #[error("protocol version {got}, expected {PROTOCOL_VERSION}")]
    Version {
        /// Version found.
        got: u32,
    },
    /// From another run.
    #[error("frame of run {got:?}, not this one")]
    Foreign {
        /// Run id found.
        got: String,
    },
    /// Its tag is wrong or missing: not sealed with this run's secret for
    /// the key it came on.
    #[error("forged frame (its tag does not match this run's secret and key)")]
    Forged,
    /// Genuine, but not newer than the last frame taken on its key.
    #[error("replayed frame (counter {n}, last taken {last})")]
    Replayed {
        /// Its counter.
        n: u64,
        /// The last counter taken on its key.
        last: u64,
    },
}

impl Frame {
    /// Encodes for run `run` with counter `n`, unsealed
    /// ([`crate::seal::Link::seal`] seals it).
    pub fn encode(&self, run: &str, n: u64) -> Vec<u8> {
        let w = WireRef {
            v: PROTOCOL_VERSION,
            run,
            n,
            frame: self,
        };
        // Plain data with string keys only: serialising cannot fail.
        serde_json::to_vec(&w).unwrap_or_default()
    }

    /// Decodes an unsealed frame of run `run` (the tag already checked and
    /// cut off), with its counter; rejects anything else.
    pub fn decode(bytes: &[u8], run: &str) -> Result<(u64, Frame), FrameError> {
        #[derive(Deserialize)]
        struct Head {
            v: u32,
            run: String,
        }
        let malformed = |e: serde_json::Error| FrameError::Malformed(e.to_string());
        let head: Head = serde_json::from_slice(bytes).map_err(malformed)?;
        if head.v != PROTOCOL_VERSION {
            return Err(FrameError::Version { got: head.v });
        }
        if head.run != run {
            return Err(FrameError::Foreign { got: head.run });
        }
        let w: Wire = serde_json::from_slice(bytes).map_err(malformed)?;
        Ok((w.n, w.frame))
    }
}

impl Telemetry {
    /// Encodes as JSON.
    pub fn encode(&self) -> Vec<u8> {
        serde_json::to_vec(self).unwrap_or_default()
    }
}
