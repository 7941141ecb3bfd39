//! Everything that runs on a robot: state estimation, drive controllers and
//! the swarm behaviours (the paper's row protocol and its baselines).
//!
//! The boundary that matters most in swarmform: **a controller never sees the
//! world.** Each step it is handed [`Inputs`] (the time, its own sensor
//! readings and the messages it received) and returns [`Outputs`] (a velocity
//! command and messages to send). The simulator builds `Inputs` from true
//! state plus modelled noise; a real robot builds them from its devices. This
//! crate therefore depends on `swarmform-core` only, has no I/O, no clock and
//! no randomness of its own.
#![deny(missing_docs)]

pub mod avoid;
pub mod behavior;
pub mod consensus;
pub mod drive;
pub mod estimation;
pub mod fleet;
pub mod spec;

use serde::{Deserialize, Serialize};
use swarmform_core::{Channel, Envelope, Message, Pose, Progress, RobotId, Vec2};

/// A velocity command for a differential-drive base.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear speed, m/s (positive forward).
    pub v: f64,
    /// Angular speed, rad/s (positive counter-clockwise).
    pub w: f64,
}

/// One step's sensor readings, as the robot's own devices report them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensors {
    /// Cumulative encoder counts of the left and right wheels, ticks.
    pub ticks: [i64; 2],
    /// A GPS fix, m, when one arrived this step.
    pub gps: Option<Vec2>,
}

/// Everything a controller gets in one step.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// Time since the run started, s.
    pub now: f64,
    /// Length of this step, s.
    pub dt: f64,
    /// This step's sensor readings.
    pub sensors: Sensors,
    /// Messages received since the last step, in arrival order.
    pub inbox: &'a [Envelope],
    /// Robots its range sensor sees: filled when avoidance is on, and for
    /// the row protocol's proximity guard; empty otherwise.
    pub neighbours: &'a [Neighbour],
}

/// One robot seen by the range sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Neighbour {
    /// Its position relative to this robot, world axes, m.
    pub rel_pos: Vec2,
    /// Its velocity, world axes, m/s.
    pub vel: Vec2,
}

/// Everything a controller returns from one step.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// Velocity command for the base.
    pub cmd: Twist,
    /// Messages to send, with the channel for each.
    pub outbox: Vec<(Channel, Message)>,
}

/// Where a robot is in its behaviour, for telemetry and plots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Staging: stepping out of the target's lines before the protocol
    /// starts (ours, see `docs/protocol.md`).
    Staging,
    /// Waiting for permission to move (row n waits for row n - 2).
    Waiting,
    /// Phase 1: driving to the starting point.
    ToStart,
    /// Phase 2: at the starting line, in the staggered delay.
    AtStart,
    /// Phase 2: driving to the target.
    ToTarget,
    /// Holding its target; finished.
    Done,
    /// Alive, but gave up: its way is blocked for good (ours).
    Blocked,
    /// Declared failed by the swarm: stopped and silent (ours).
    Evicted,
    /// Crashed: set by the fleet when the robot dies (fault injection,
    /// or a robot process that stopped answering), never by a behaviour.
    Crashed,
}

impl Phase {
    /// Still on its way: it has not parked, given up or stopped for good.
    pub fn underway(self) -> bool {
        matches!(
            self,
            Phase::Staging | Phase::Waiting | Phase::ToStart | Phase::AtStart | Phase::ToTarget
        )
    }

    /// The phase as a heartbeat reports it: the wire has one word for
    /// every robot that will not move again of its own accord.
    pub fn progress(self) -> Progress {
        match self {
            Phase::Staging => Progress::Staging,
            Phase::Waiting => Progress::Waiting,
            Phase::ToStart => Progress::ToStart,
            Phase::AtStart => Progress::AtStart,
            Phase::ToTarget => Progress::ToTarget,
            Phase::Done => Progress::Done,
            Phase::Blocked | Phase::Evicted | Phase::Crashed => Progress::Blocked,
        }
    }
}

/// What a controller reports about itself: telemetry for the recorder, and
/// one fact the world acts on, `terminated`, to end a run that cannot
/// complete (as an operator reading the robots' reports would).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Status {
    /// The robot's id.
    pub id: RobotId,
    /// Current phase.
    pub phase: Phase,
    /// Current pose estimate.
    pub estimate: Pose,
    /// The target it is assigned, if any.
    pub target: Option<Vec2>,
    /// Its row (1-based), if the behaviour has rows.
    pub row: Option<u32>,
    /// Avoidance counters, if avoidance is on.
    pub avoid: AvoidStats,
    /// By what it knows, no robot has anything left to do (the run can end).
    pub terminated: bool,
    /// How many robots it has declared failed.
    pub known_failed: u32,
    /// Steps in which the proximity guard held it.
    pub guard_holds: u64,
    /// Times it took a detour round a robot in its way.
    pub detours: u32,
    /// Its consensus value of the swarm's heartbeat-loss rate, if the
    /// behaviour has a failure detector.
    pub agreed_loss: Option<f64>,
    /// Its failure timeout now, s, if it has a failure detector.
    pub fail_timeout_s: Option<f64>,
}

/// Counters of the avoidance layer.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AvoidStats {
    /// Constraints (half-planes or cones) built.
    pub constraints: u64,
    /// Steps in which the constraints had to be relaxed.
    pub relaxed: u64,
    /// Steps in which avoidance changed the command.
    pub overrides: u64,
}

/// A robot's controller: called once per fixed step.
pub trait Controller: Send {
    /// Advances one step.
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs;
    /// Telemetry about the controller's state after the last step.
    fn status(&self) -> Status;
}
