//! The `direct` baseline: drive straight to an assigned target, no
//! coordination.

use super::{Driver, Localizer, RobotConfig};
use crate::{Controller, Inputs, Outputs, Phase, Status};
use swarmform_core::{Pose, Vec2};

/// Drives to one assigned target with the configured drive controller and
/// stops there for good. Sends no messages.
#[derive(Debug, Clone)]
pub struct Direct {
    cfg: RobotConfig,
    loc: Localizer,
    driver: Driver,
    goal: Vec2,
    done: bool,
    estimate: Pose,
}

impl Direct {
    /// A robot that will drive to `goal` (m).
    pub fn new(cfg: RobotConfig, goal: Vec2) -> Self {
        Direct {
            loc: Localizer::new(&cfg),
            driver: Driver::new(&cfg),
            estimate: cfg.initial,
            cfg,
            goal,
            done: false,
        }
    }
}

impl Controller for Direct {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        self.estimate = self.loc.update(inputs);
        if self.done {
            return Outputs::default();
        }
        let (cmd, arrived) = self.driver.command(self.estimate, self.goal, inputs.dt);
        self.done = arrived;
        Outputs {
            cmd,
            outbox: Vec::new(),
        }
    }

    fn status(&self) -> Status {
        Status {
            id: self.cfg.id,
            phase: if self.done {
                Phase::Done
            } else {
                Phase::ToTarget
            },
            estimate: self.estimate,
            target: Some(self.goal),
            row: None,
            avoid: Default::default(),
            // Nothing to recover: done once at its goal.
            terminated: self.done,
            known_failed: 0,
            guard_holds: 0,
            detours: 0,
            agreed_loss: None,
            fail_timeout_s: None,
        }
    }
}
