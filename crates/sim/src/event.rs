//! Events of a run, as written to `events.jsonl`.

use serde::Serialize;
use swarmform_control::Phase;
use swarmform_core::{Channel, Message, RobotId};

/// One thing that happened, at simulated time `t` (s).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    /// A robot sent a message.
    Sent {
        /// Time, s.
        t: f64,
        /// Message number.
        id: u64,
        /// Sender.
        from: RobotId,
        /// Channel.
        channel: Channel,
        /// The message.
        msg: Message,
        /// Receivers it will reach.
        receivers: usize,
    },
    /// A message reached receivers.
    Delivered {
        /// Time, s.
        t: f64,
        /// Message number.
        id: u64,
        /// Receivers.
        to: Vec<RobotId>,
    },
    /// A message was lost on its way to receivers.
    Dropped {
        /// Time, s.
        t: f64,
        /// Message number.
        id: u64,
        /// Receivers that lost it.
        to: Vec<RobotId>,
    },
    /// Two footprints came into contact.
    Collision {
        /// Time, s.
        t: f64,
        /// Lower robot id.
        a: RobotId,
        /// Higher robot id.
        b: RobotId,
    },
    /// A robot's controller changed phase (`to = done` is an arrival).
    Phase {
        /// Time, s.
        t: f64,
        /// Robot.
        robot: RobotId,
        /// Previous phase.
        from: Phase,
        /// New phase.
        to: Phase,
    },
    /// Every target is held and every robot has stopped.
    Completed {
        /// Time, s.
        t: f64,
    },
    /// An injected fault started or ended.
    Fault {
        /// Time, s.
        t: f64,
        /// Robot.
        robot: RobotId,
        /// crash, stall, gps_outage, gps_bias or slip_burst.
        fault: String,
        /// Whether it started (or ended).
        started: bool,
    },
    /// A robot's count of robots it has declared failed went up.
    Declared {
        /// Time, s.
        t: f64,
        /// The robot that declared.
        robot: RobotId,
        /// How many it now holds failed.
        failed: u32,
    },
    /// Every live robot reports nothing left to do, but the formation is
    /// not complete: the run ends as infeasible.
    Ended {
        /// Time, s.
        t: f64,
        /// Why.
        reason: String,
    },
}
