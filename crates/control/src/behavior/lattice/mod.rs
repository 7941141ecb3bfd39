//! A robot executing its share of a lattice plan: cell to cell with the
//! paper's axis-aligned controller, entering a cell only when it holds it
//! ([`hold`]), with no shared clock. Delays, noise and lost messages change
//! when it moves, never whether two robots meet.
//!
//! It drives through a straight run of cells it holds without stopping,
//! turns only standing on a cell, and counts a cell as reached once it is
//! within half of epsilon of its centre along the run: from then on it is
//! a cell or more from the one it left, which it releases by announcing
//! the index (REACHED). Half of epsilon past a cell's centre, driving on,
//! it has left the cell, and says so, for the robot behind it on the same
//! line, which may then drive in behind it; every robot keeps
//! [`FOLLOW_GAP_M`] behind whatever its range sensor sees ahead on its
//! line. See docs/lattice.md.

pub mod agree;
mod giving_up;
mod hearing;
pub mod hold;
mod local;
pub mod replan;
mod seen;
mod stopping;
#[cfg(test)]
mod tests;
mod track;

use super::{Localizer, RobotConfig};
use crate::drive::{AxisAligned, AxisOrder, Leg};
use crate::{Controller, Inputs, Neighbour, Outputs, Phase, Status, Twist};
use hold::Holding;
pub use local::{NEWS_WINDOW, SIGHT_HALF_WIDTH_M, SIGHT_REACH_SLACK_M};
use replan::Replanning;
use std::collections::BTreeMap;
use std::sync::Arc;
use swarmform_core::{Channel, LatticeAssignment, Message, Pose, Replan, RobotId, Stage, Vec2};

/// Gain on the distance to the cell it stops on, 1/s (the axis
/// controller's default is 1.5): the stopping profile's deceleration
/// bounds the speed all the way but the last few millimetres
/// (paper.toml, 100 seeds: 4 gave 22.9 s, 8 gives 22.0 s, 0 contacts both).
pub const STOP_GAIN: f64 = 8.0;

/// The deceleration a robot plans its stops with, as a fraction of the
/// base's limit (the axis controller's default is half). At 0.9 a robot
/// of paper-33.toml's last row once stopped 1 cm too far and touched its
/// neighbour turning (1 run of 100); with 0.7 none of the 800 runs of the
/// eight formation scenarios touched, and paper.toml took 0.1 s longer.
pub const STOP_DECEL_FACTOR: f64 = 0.7;

/// How close to a cell's centre along its run a robot stops, in units of
/// epsilon: a quarter, tighter than the half it passes cells within,
/// because it may turn on the spot where it stops, and two neighbours
/// turning at once leave each other only 2.5 cm on 0.25 m cells.
pub const PARK_TOLERANCE_FACTOR: f64 = 0.25;

/// The angular deceleration a robot plans its turns on the spot with, as
/// a fraction of the base's limit (the axis controller's default is half).
pub const TURN_DECEL_FACTOR: f64 = 0.9;
/// Gain on the heading error of a turn on the spot, 1/s (default 4).
pub const TURN_GAIN: f64 = 8.0;

/// How far ahead a robot aims when steering back onto its cells' line,
/// m: its neighbours in the next line of cells are 7 cm from its flank.
pub const STEER_LOOKAHEAD_M: f64 = 0.1;

/// How close to its next leg's axis a robot turns on the spot before it
/// counts the turn as done, rad. From then on it steers without ever
/// pivoting on the spot again (`AxisAligned::no_pivot`): it has said it
/// has turned, and the neighbour that waited for that may be turning
/// beside it.
pub const ALIGN_WITHIN_RAD: f64 = 0.05;

/// A robot beside it may be this much closer than a cell before the robot
/// moves its line away, m.
pub const SPACING_SLACK_M: f64 = 0.005;
/// The most a robot moves its line away from a robot beside it, m.
pub const SPACING_MAX_M: f64 = 0.04;

/// How long a robot waited for may stay silent before it is taken for
/// failed, s: twenty repeats, all lost, at half the messages lost, about
/// once in a million.
pub const FAIL_TIMEOUT_S: f64 = 10.0;

/// The least distance between the centres of a robot and one its range
/// sensor sees ahead on its line, m: it never plans to stop closer. Two
/// Burgers one behind the other touch at 0.138 m; robots following each
/// other along a line of cells are a cell (0.25 m) apart, so the limit
/// bites only when the one ahead stops short of where the plan has it
/// (it crashed, or its estimate lags), never in a plan kept.
pub const FOLLOW_GAP_M: f64 = 0.2;

/// A robot held short between two cells, not parked, that has stood
/// within 5 cm of where it stands for this many failure timeouts gives
/// up (it holds both cells for good, and says so): the robot ahead of it
/// will not move again, and no rule stopped the swarm for it (one that
/// crashed where no robot taking part saw it to report it, after a
/// re-plan; or, with no re-planning, one that crashed between two cells
/// ahead of it).
pub const HELD_GIVE_UP_TIMEOUTS: f64 = 3.0;

/// How often a robot repeats its newest REACHED, s, in a swarm of up to
/// 36 ([`repeat_period`]).
pub const REPEAT_PERIOD_S: f64 = 0.5;

/// How often a robot of a plan of `swarm` robots repeats its newest
/// REACHED, s: [`REPEAT_PERIOD_S`], or as often as keeps the swarm's
/// repeats at the row protocol's cap, 72 a second (the paper's 36 robots
/// at 2 Hz), where that is less often. Without it a robot of 1,024 hears
/// 41 repeats a step, each to be read and dropped. The failure timeout
/// stretches with it (it counts repeats): a lost REACHED heals, and a
/// silent robot is taken for failed, that much later.
pub fn repeat_period(swarm: u32) -> f64 {
    REPEAT_PERIOD_S.max(f64::from(swarm) / crate::behavior::rows::SWARM_HEARTBEATS_PER_S)
}

/// The failure timeout of a robot repeating its news every `repeat_every`
/// s: [`FAIL_TIMEOUT_S`], stretched as its repeats are.
fn fail_timeout(repeat_every: f64) -> f64 {
    FAIL_TIMEOUT_S * repeat_every / REPEAT_PERIOD_S
}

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
    /// When it last parked, s.
    parked_since: f64,
    next_repeat: f64,
    /// [`repeat_period`] of its plan's swarm, s.
    repeat_every: f64,
    /// When each robot it waits for was last heard, and whether it said
    /// it had given up.
    heard: BTreeMap<RobotId, (f64, bool)>,
    /// Given up: it waits on a robot that failed or gave up.
    stuck: bool,
    /// Robots it took for failed.
    failed: u32,
    /// Re-planning around crashed robots ([`replan`]).
    rp: Replanning,
    /// It has a new HALTED to send.
    halt_news: bool,
    /// On a local-only radio, the furthest every robot was heard to have
    /// got in the plan it drives (by its REACHED, or by another robot's
    /// NEWS), which it repeats in NEWS (rule N).
    news_of: BTreeMap<RobotId, (u32, Stage)>,
    /// Repeats of NEWS sent, to pick each one's window of robots.
    news_sent: u32,
    /// Where it stood, not parked, over the last
    /// [`HELD_GIVE_UP_TIMEOUTS`] failure timeouts (rule G2).
    held_short: track::Track,
}

impl LatticeRobot {
    /// A robot with its share of the plan, which gives up where it waits
    /// on a crashed robot.
    pub fn new(cfg: RobotConfig, plan: LatticeAssignment) -> LatticeRobot {
        LatticeRobot::with_replanner(cfg, plan, None)
    }

    /// A robot with its share of the plan and, if given, the planner it
    /// re-plans with around crashed robots ([`replan`]).
    pub fn with_replanner(
        cfg: RobotConfig,
        plan: LatticeAssignment,
        planner: Option<Arc<dyn Replan>>,
    ) -> LatticeRobot {
        LatticeRobot {
            rp: Replanning::new(planner, cfg.id, plan.swarm),
            halt_news: false,
            news_of: BTreeMap::new(),
            news_sent: 0,
            hold: Holding::new(cfg.id, plan.after.clone(), plan.turn_after.clone()),
            loc: Localizer::new(&cfg),
            axis: {
                let mut a = AxisAligned::new(&cfg.params, cfg.epsilon, AxisOrder::YThenX);
                // Stop on a cell's centre briskly: the last centimetres at
                // the paper's gain cost most of a second per stop.
                a.k_v = STOP_GAIN;
                a.a_stop = STOP_DECEL_FACTOR * cfg.params.a_max;
                // Turn on the spot nearer the base's limits than the paper's
                // go-to-point profile does: a robot turns once or more per
                // path, each turn a second of its makespan.
                a.alpha_stop = TURN_DECEL_FACTOR * cfg.params.alpha_max;
                a.k_w = TURN_GAIN;
                a.lookahead = Some(STEER_LOOKAHEAD_M);
                a.no_pivot = true;
                a
            },
            estimate: cfg.initial,
            held_short: giving_up::held_short(fail_timeout(repeat_period(plan.swarm))),
            run: None,
            parked: false,
            parked_since: 0.0,
            next_repeat: 0.0,
            repeat_every: repeat_period(plan.swarm),
            heard: BTreeMap::new(),
            stuck: false,
            failed: 0,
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
            // Driving a run along the leg (so not turning on the spot),
            // within tolerance short of the centre, or past it.
            Some(dir) => {
                self.run == Some(dir)
                    && err.dot(dir) >= -tol
                    && err.dot(dir.perp()).abs() <= 0.5 * self.plan.cell
            }
            // A point it already stands on (an empty leg of the shift).
            None if a.dist(b) < 1e-9 => true,
            // Off the axes (no plan has such a leg): arrived.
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
            return from;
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

    /// One step of driving: on along the run it holds, or onto the cell
    /// reached and, standing there, turned toward its next leg when
    /// allowed, then off along it when it holds the next cell.
    fn drive(&mut self, now: f64, neighbours: &[Neighbour]) -> Twist {
        let from = self.hold.reached() as usize;
        let path = &self.plan.path;
        let next = path.get(from + 1).and_then(|&b| direction(path[from], b));
        if let (Some(dir), Some(run)) = (next, self.run) {
            if dir == run && self.hold.may_enter(from + 1) {
                // On through: no turn here.
                self.hold.turn_done();
                let to = self.run_end();
                let within = 0.5 * self.cfg.epsilon;
                let goal = self.goal(path[to], dir, neighbours);
                return self
                    .axis
                    .command_along(self.estimate, goal, leg_of(dir), within)
                    .0;
            }
        }
        // Stop on the cell reached, along the run's axis.
        if !self.parked {
            let (cmd, arrived) = match self.run {
                Some(run) => self.axis.command_along(
                    self.estimate,
                    path[from],
                    leg_of(run),
                    PARK_TOLERANCE_FACTOR * self.cfg.epsilon,
                ),
                None => self.axis.command(self.estimate, path[from]),
            };
            self.parked = arrived;
            if !arrived {
                return cmd;
            }
            self.parked_since = now;
            self.run = None;
            self.axis.reset();
        }
        let Some(dir) = next else {
            // Its last cell (or a point it is already on): no turn here.
            self.hold.turn_done();
            return Twist::default();
        };
        // Near enough the axis to set off at once (the leg's steering
        // never pivots on the spot, ALIGN_WITHIN_RAD).
        let within = ALIGN_WITHIN_RAD;
        let (turn, aligned) = self.axis.align_within(self.estimate, leg_of(dir), within);
        if !aligned {
            return if self.hold.may_turn(from) {
                turn
            } else {
                Twist::default()
            };
        }
        self.hold.turn_done();
        if !self.hold.may_enter(from + 1) {
            return Twist::default();
        }
        self.axis.reset();
        self.run = Some(dir);
        self.parked = false;
        let to = self.run_end();
        let within = 0.5 * self.cfg.epsilon;
        let goal = self.goal(path[to], dir, neighbours);
        self.axis
            .command_along(self.estimate, goal, leg_of(dir), within)
            .0
    }

    /// Where to drive along a run in direction `dir` that ends at `end`:
    /// on a line shifted away from robots beside it ([`Self::spacing`]),
    /// and no nearer than [`FOLLOW_GAP_M`] to a robot ahead on the line.
    fn goal(&self, end: Vec2, dir: Vec2, neighbours: &[Neighbour]) -> Vec2 {
        let goal = end + dir.perp() * self.spacing(dir, neighbours);
        // Driving a new plan (after a crash), a robot standing ahead
        // counts as on its line up to a cell less two estimates' error to
        // the side (SAME_ROBOT_M): one that crashed between lines where no
        // robot saw it to report it, so that the plan did not keep clear
        // of it, does (R5). Otherwise, and for a moving one, within half a
        // cell: robots on the next line pass it side by side, and with
        // the paper's filter two estimates may be 3 to 4 cm off each
        // toward the other. The wider band is measured from the line it
        // drives, not from where it is: a robot off its line toward one
        // standing on the next would take that one for ahead of it, and be
        // held short of it for good.
        let cell = self.plan.cell;
        let replanned = self.rp.epoch() > 0;
        let off_line = (self.estimate.p - goal).dot(dir.perp());
        let on_line = |n: &Neighbour| {
            let side = n.rel_pos.dot(dir.perp());
            if replanned && n.vel.norm() < super::STANDING_SPEED {
                (side + off_line).abs() < (cell - replan::SAME_ROBOT_M).max(0.5 * cell)
            } else {
                side.abs() < 0.5 * cell
            }
        };
        let room = neighbours
            .iter()
            .filter(|n| on_line(n))
            .map(|n| n.rel_pos.dot(dir))
            .filter(|&ahead| ahead > 0.0)
            .fold(f64::INFINITY, f64::min)
            - FOLLOW_GAP_M;
        let along = (goal - self.estimate.p).dot(dir);
        if room < along {
            goal - dir * (along - room.max(0.0))
        } else {
            goal
        }
    }

    /// Whether it has left the cell it reached: driving the run toward
    /// the next one, half of epsilon or more past its centre.
    fn left(&self) -> bool {
        let from = self.hold.reached() as usize;
        let path = &self.plan.path;
        let Some(&next) = path.get(from + 1) else {
            return false;
        };
        direction(path[from], next).is_some_and(|dir| {
            self.run == Some(dir)
                && (self.estimate.p - path[from]).dot(dir) >= 0.5 * self.cfg.epsilon
        })
    }

    /// How far to shift the line it drives on, across the run, m: away
    /// from any robot the range sensor sees beside it closer than a cell
    /// (the plan keeps every two robots a cell apart, so the shortfall is
    /// the two estimates' error), by the shortfall, at most
    /// [`SPACING_MAX_M`].
    fn spacing(&self, dir: Vec2, neighbours: &[Neighbour]) -> f64 {
        let cell = self.plan.cell;
        let side = dir.perp();
        let shift: f64 = neighbours
            .iter()
            .filter(|n| n.rel_pos.dot(dir).abs() < 0.5 * cell)
            .map(|n| {
                let across = n.rel_pos.dot(side);
                let short = (cell - SPACING_SLACK_M - across.abs()).max(0.0);
                -across.signum() * short
            })
            .sum();
        shift.clamp(-SPACING_MAX_M, SPACING_MAX_M)
    }
}

fn leg_of(dir: Vec2) -> Leg {
    if dir.x.abs() > dir.y.abs() {
        Leg::X
    } else {
        Leg::Y
    }
}

impl LatticeRobot {
    /// How long a robot it waits for may stay silent, s:
    /// [`FAIL_TIMEOUT_S`] times its repeats' stretch.
    pub fn fail_timeout(&self) -> f64 {
        fail_timeout(self.repeat_every)
    }

    /// How often it repeats its newest REACHED, s ([`repeat_period`]).
    pub fn repeat_every(&self) -> f64 {
        self.repeat_every
    }

    /// Its newest index, at once when it has news, else every
    /// [`repeat_period`].
    fn announce(&mut self, now: f64, news: bool, cmd: Twist) -> Outputs {
        let mut outbox = Vec::new();
        if std::mem::take(&mut self.halt_news) {
            outbox.extend(self.rp.last.clone().map(|m| (Channel::Global, m)));
        } else if now >= self.next_repeat {
            outbox.extend(self.halted_repeat());
        }
        if !news && now >= self.next_repeat {
            outbox.extend(self.news().map(|m| (Channel::Global, m)));
        }
        if news || now >= self.next_repeat {
            outbox.push((
                Channel::Global,
                Message::Reached {
                    robot: self.cfg.id,
                    index: self.hold.reached(),
                    repeat: !news,
                    stuck: self.stuck,
                    turned: self.hold.turned(),
                    left: self.hold.stage() == Stage::Left,
                    epoch: self.rp.epoch(),
                },
            ));
            self.next_repeat = now + self.repeat_every;
        }
        Outputs { cmd, outbox }
    }
}

/// The unit axis direction from `a` to `b`, if they are a lattice step
/// apart along an axis.
fn direction(a: Vec2, b: Vec2) -> Option<Vec2> {
    let d = b - a;
    let (x, y) = (d.x.abs(), d.y.abs());
    // Within a micrometre of an axis: that axis, exactly.
    match (x > 1e-6, y > 1e-6) {
        (true, false) => Some(Vec2::new(d.x.signum(), 0.0)),
        (false, true) => Some(Vec2::new(0.0, d.y.signum())),
        _ => None,
    }
}

impl Controller for LatticeRobot {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        self.estimate = self.loc.update(inputs);
        let now = inputs.now;
        self.rp.tick(now, self.repeat_every, self.cfg.id);
        for env in inputs.inbox {
            match &env.msg {
                &Message::Reached {
                    robot,
                    index,
                    stuck,
                    turned,
                    left,
                    epoch,
                    ..
                } => {
                    self.rp.heard_from(robot, now);
                    if epoch == self.rp.epoch() {
                        self.note(robot, (index, Stage::of(turned, left)));
                        if self.rp.planner.is_some() {
                            let at = (index, Stage::of(turned, left));
                            let e = self.rp.furthest.entry(robot).or_insert(at);
                            *e = (*e).max(at);
                        }
                    }
                    // Only news of robots it waits for, in the plan it
                    // drives, is kept: with a global channel everyone
                    // hears everyone.
                    if self.hold.waits_on(robot) {
                        if epoch == self.rp.epoch() {
                            self.hold.hear(robot, index, Stage::of(turned, left));
                        }
                        self.heard.insert(robot, (now, stuck));
                    }
                }
                Message::Halted(h) => self.hear_halted(now, h),
                Message::News(n) if n.epoch == self.rp.epoch() => {
                    for w in &n.of {
                        if w.robot != self.cfg.id {
                            self.note(w.robot, w.progress());
                            if self.hold.waits_on(w.robot) {
                                self.hold.hear(w.robot, w.index, w.progress().1);
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        if self.stuck {
            self.stuck_step(now, inputs.neighbours);
            return self.announce(now, false, Twist::default());
        }
        if self.rp.halt.is_some() {
            let (cmd, news) = self.halted_step(now, inputs.neighbours);
            return self.announce(now, news, cmd);
        }
        let mut news = false;
        loop {
            let k = self.hold.reached() as usize + 1;
            if k >= self.plan.path.len() || !self.hold.may_enter(k) || !self.passed(k) {
                break;
            }
            news |= self.hold.arrive().is_some();
        }
        let was_turned = self.hold.turned();
        let cmd = self.drive(now, inputs.neighbours);
        news |= self.hold.turned() && !was_turned;
        if self.left() {
            news |= self.hold.leave();
        }
        // Before it counts a silent robot against the wait: it may see
        // that robot's way empty (it has just parked where it waits).
        self.look(now, inputs.neighbours);
        self.give_up_if_waiting_in_vain(now);
        self.give_up_if_held_for_good(now);
        let silent = self.silent_on_the_way(now);
        if !silent.is_empty() {
            self.halt_for(now, &silent);
        }
        self.announce(now, news, cmd)
    }

    fn status(&self) -> Status {
        let halted = self.rp.halt.is_some();
        let stays = self.rp.stays();
        let done = self.hold.done() && self.parked && !halted;
        let phase = if done {
            Phase::Done
        } else if self.stuck || stays {
            Phase::Blocked
        } else if halted {
            Phase::Waiting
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
            terminated: done || self.stuck || stays,
            known_failed: self.failed,
            guard_holds: 0,
            detours: 0,
            agreed_loss: None,
            fail_timeout_s: None,
        }
    }
}
