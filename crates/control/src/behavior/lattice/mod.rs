//! A robot executing its share of a lattice plan: cell to cell with the
//! paper's axis-aligned controller, entering a cell only when it holds it
//! ([`hold`]), with no shared clock. Delays, noise and lost messages change
//! when it moves, never whether two robots meet.
//!
//! It drives through a straight run of cells it holds without stopping,
//! turns only standing on a cell, and counts a cell as reached once it is
//! within half of epsilon of its centre along the run: from then on it is
//! a cell or more from the one it left, which it releases by announcing
//! the index (REACHED). See `docs/protocol.md`, "The lattice planner".

pub mod hold;

use super::{Localizer, RobotConfig};
use crate::drive::{AxisAligned, AxisOrder};
use crate::{Controller, Inputs, Outputs, Phase, Status, Twist};
use hold::Holding;
use swarmform_core::{Channel, LatticeAssignment, Message, Pose, Vec2};

/// How often a robot repeats its newest REACHED, s.
pub const REPEAT_PERIOD_S: f64 = 0.5;

/// One robot running its part of a lattice plan.
#[derive(Debug, Clone)]
pub struct LatticeRobot {
    cfg: RobotConfig,
    plan: LatticeAssignment,
    hold: Holding,
    loc: Localizer,
    axis: AxisAligned,
    estimate: Pose,
    /// Direction of the run being driven; `None` standing.
    run: Option<Vec2>,
    /// Standing still on the cell reached, the route's next cell not held.
    parked: bool,
    next_repeat: f64,
}

impl LatticeRobot {
    /// A robot with its share of the plan.
    pub fn new(cfg: RobotConfig, plan: LatticeAssignment) -> LatticeRobot {
        LatticeRobot {
            hold: Holding::new(cfg.id, plan.after.clone()),
            loc: Localizer::new(&cfg),
            axis: AxisAligned::new(&cfg.params, cfg.epsilon, AxisOrder::YThenX),
            estimate: cfg.initial,
            run: None,
            parked: false,
            next_repeat: 0.0,
            cfg,
            plan,
        }
    }

    /// Whether the estimate has reached cell `k`, the next one.
    fn passed(&self, k: usize) -> bool {
        let (a, b) = (self.plan.path[k - 1], self.plan.path[k]);
        let tol = 0.5 * self.cfg.epsilon;
        let err = self.estimate.p - b;
        match direction(a, b) {
            // Along a run: within tolerance short of the centre, or past it.
            Some(dir) => err.dot(dir) >= -tol && err.dot(dir.perp()).abs() <= 0.5 * self.plan.cell,
            // The shift onto the lattice, or a cell it already stands on.
            None => err.x.abs() <= tol && err.y.abs() <= tol,
        }
    }

    /// The last index of the straight run from the cell reached through
    /// cells it holds.
    fn run_end(&self) -> usize {
        let from = self.hold.reached() as usize;
        let path = &self.plan.path;
        if from + 1 >= path.len() || !self.hold.may_enter(from + 1) {
            return from;
        }
        let Some(dir) = direction(path[from], path[from + 1]) else {
            return from + 1;
        };
        let mut k = from + 1;
        while k + 1 < path.len()
            && self.hold.may_enter(k + 1)
            && direction(path[k], path[k + 1]) == Some(dir)
        {
            k += 1;
        }
        k
    }

    fn drive(&mut self) -> Twist {
        let from = self.hold.reached() as usize;
        let to = self.run_end();
        let path = &self.plan.path;
        if to == from {
            // Hold the cell: finish stopping on its centre, then stand.
            if self.run.take().is_some() {
                self.axis.reset();
                self.parked = false;
            }
            if self.parked {
                return Twist::default();
            }
            let (cmd, arrived) = self.axis.command(self.estimate, path[from]);
            self.parked = arrived;
            return cmd;
        }
        let dir = direction(path[from], path[from + 1]).unwrap_or(Vec2::ZERO);
        if self.run != Some(dir) {
            self.axis.reset();
            self.run = Some(dir);
        }
        self.parked = false;
        self.axis.command(self.estimate, path[to]).0
    }
}

/// The unit axis direction from `a` to `b`, if they are a lattice step
/// apart along an axis.
fn direction(a: Vec2, b: Vec2) -> Option<Vec2> {
    let d = b - a;
    let len = d.norm();
    if len < 1e-9 || (d.x.abs() > 1e-9 && d.y.abs() > 1e-9) {
        return None;
    }
    Some(d * (1.0 / len))
}

impl Controller for LatticeRobot {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        self.estimate = self.loc.update(inputs);
        for env in inputs.inbox {
            if let Message::Reached { robot, index, .. } = env.msg {
                self.hold.hear(robot, index);
            }
        }
        let mut news = false;
        loop {
            let k = self.hold.reached() as usize + 1;
            if k >= self.plan.path.len() || !self.hold.may_enter(k) || !self.passed(k) {
                break;
            }
            news |= self.hold.arrive().is_some();
        }
        let cmd = self.drive();
        let mut outbox = Vec::new();
        if news || inputs.now >= self.next_repeat {
            outbox.push((
                Channel::Global,
                Message::Reached {
                    robot: self.cfg.id,
                    index: self.hold.reached(),
                    repeat: !news,
                },
            ));
            self.next_repeat = inputs.now + REPEAT_PERIOD_S;
        }
        Outputs { cmd, outbox }
    }

    fn status(&self) -> Status {
        let done = self.hold.done() && self.parked;
        let phase = if done {
            Phase::Done
        } else if self.run.is_some() || !self.parked {
            Phase::ToTarget
        } else {
            Phase::Waiting
        };
        Status {
            id: self.cfg.id,
            phase,
            estimate: self.estimate,
            target: Some(self.plan.target()),
            row: None,
            avoid: Default::default(),
            terminated: done,
            known_failed: 0,
            guard_holds: 0,
            detours: 0,
            agreed_loss: None,
            fail_timeout_s: None,
        }
    }
}
