//! A robot's whole share of a plan as one value: what is uploaded to a
//! robot before a run, in-process or over the network, and the one place
//! that turns it into the robot's controller stack.
//!
//! The world plans once and hands every robot its [`RobotSpec`]; a robot
//! process receives its spec in a frame and builds the same controller
//! from it as the simulator does in-process, so it needs neither the
//! scenario nor the planner.

use crate::behavior::{
    AvoidConfig, Avoiding, Direct, LatticeRobot, Relaying, RobotConfig, RowRobot,
};
use crate::Controller;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use swarmform_core::{LatticeAssignment, Replan, RowAssignment, Vec2};

/// What a robot does, with its part of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Behavior {
    /// The `direct` baseline: drive to this goal, m.
    Direct {
        /// The goal, m.
        goal: Vec2,
    },
    /// The paper's row protocol with this robot's assignment.
    Rows(RowAssignment),
    /// The lattice planner's path and waits for this robot.
    Lattice(LatticeAssignment),
}

/// Everything a robot's controller is built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Its own configuration (id, base, estimator, drive, radio).
    pub config: RobotConfig,
    /// Its behaviour and share of the plan.
    pub behavior: Behavior,
    /// Hop limit of the flooding relay, when only a local channel exists.
    pub relay_ttl: Option<u16>,
    /// The avoidance layer around the behaviour, if on.
    pub avoid: Option<AvoidConfig>,
}

impl RobotSpec {
    /// The controller stack: the behaviour, inside the relay (local-only
    /// radio), inside the avoidance layer (if on).
    pub fn build(&self) -> Box<dyn Controller> {
        self.build_with(None)
    }

    /// [`RobotSpec::build`], a lattice robot handed `replanner` to plan
    /// anew around crashed robots with (the controller crate knows no
    /// planner; without one it gives up where it waits on a crashed robot).
    pub fn build_with(&self, replanner: Option<Arc<dyn Replan>>) -> Box<dyn Controller> {
        let mut c: Box<dyn Controller> = match &self.behavior {
            Behavior::Direct { goal } => Box::new(Direct::new(self.config, *goal)),
            Behavior::Rows(a) => Box::new(RowRobot::new(self.config, a.clone())),
            Behavior::Lattice(a) => Box::new(LatticeRobot::with_replanner(
                self.config,
                a.clone(),
                replanner,
            )),
        };
        if let Some(ttl) = self.relay_ttl {
            c = Box::new(Relaying::new(c, self.config.id, ttl));
        }
        if let Some(cfg) = self.avoid {
            c = Box::new(Avoiding::new(c, cfg, self.config.params));
        }
        c
    }
}
