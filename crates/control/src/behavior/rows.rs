//! The paper's distributed part of "Row-Based Formation with Distributed
//! Completion Tracking", run by each robot on its own.
//!
//! A robot knows only its [`RowAssignment`] (from the centralised plan), what
//! its own sensors say and what it has received. Everything it learns of the
//! others comes through messages: ROW_ROBOT_DONE fills
//! `completed_robots[n]`, ROW_MOVING(n - 2) sets `can_my_row_move`, the last
//! robot of a row re-checks completion every second and sends ROW_MOVING once
//! (`row_start_broadcast`), CLAIM reserves a target and OCCUPIED announces a
//! parked robot. See `docs/protocol.md` for the mapping to the paper.

use super::{Localizer, RobotConfig};
use crate::drive::{AxisAligned, AxisOrder, Leg};
use crate::{Controller, Inputs, Outputs, Phase, Status, Twist};
use std::collections::{BTreeMap, BTreeSet};
use swarmform_core::paper::{COMPLETION_CHECK_PERIOD_S, DELAY_BASE_S, DELAY_STEP_S};
use swarmform_core::{Channel, Message, Pose, RobotId, RowAssignment};

/// Seconds between departures of consecutive robots of one row (ours). The
/// paper staggers only the final approach (Phase 2); robots that leave the
/// start formation together along one line and turn the same corner need the
/// same: at 0.25 m spacing the next robot reaches the corner while the one
/// ahead is still turning. We reuse the paper's 3 s.
pub const DEPART_STAGGER_S: f64 = DELAY_STEP_S;

/// Waypoints of Phase 1 are reached within this many epsilons (ours). Only
/// the target needs the paper's epsilon; holding a corner to epsilon / 2 with
/// the complementary filter's 3.7 cm jitter made robots dither there for
/// seconds while the next robot caught up.
pub const ROUTE_TOLERANCE_FACTOR: f64 = 2.0;

/// Time a departing robot is given to turn along its first leg, s (ours):
/// a quarter turn under the Burger's limits takes about 1.2 s.
pub const ALIGN_ALLOWANCE_S: f64 = 1.5;

/// Staging waypoints are reached within this many epsilons (ours): 0.4
/// epsilon leaves each axis within 1 cm.
pub const STAGE_TOLERANCE_FACTOR: f64 = 0.4;

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Staging: stepping out of the target's lines, then waiting for every
    /// staged robot (ours).
    Staging {
        step: usize,
        arrived: bool,
        go_at: f64,
    },
    /// Waiting for `can_my_row_move`, then for the departure slot.
    Waiting { depart_at: Option<f64> },
    /// Phase 1, driving leg `leg` of the route.
    ToStart { leg: usize },
    /// Phase 2, at the starting point with arrival order `order`.
    AtStart { release_at: f64 },
    /// Phase 2, driving to the target.
    ToTarget,
    /// Parked on the target.
    Done,
}

/// One robot running the row protocol.
#[derive(Debug, Clone)]
pub struct RowRobot {
    cfg: RobotConfig,
    plan: RowAssignment,
    loc: Localizer,
    axis: AxisAligned,
    route_axis: AxisAligned,
    stage_axis: AxisAligned,
    estimate: Pose,
    state: State,
    started: bool,
    /// `completed_robots[n]`: robots known to have finished, by row.
    completed_robots: BTreeMap<u32, BTreeSet<RobotId>>,
    /// `can_my_row_move`.
    can_my_row_move: bool,
    /// `row_start_broadcast`.
    row_start_broadcast: bool,
    next_check: f64,
    /// Row-mates heard to have reached their starting points.
    arrived_before: BTreeSet<RobotId>,
    claimed: BTreeSet<u32>,
    occupied: BTreeSet<u32>,
    staged: BTreeMap<u32, BTreeSet<RobotId>>,
}

impl RowRobot {
    /// A robot with its share of the plan.
    pub fn new(cfg: RobotConfig, plan: RowAssignment) -> Self {
        RowRobot {
            loc: Localizer::new(&cfg),
            axis: AxisAligned::new(&cfg.params, cfg.epsilon, AxisOrder::YThenX),
            stage_axis: AxisAligned::new(
                &cfg.params,
                STAGE_TOLERANCE_FACTOR * cfg.epsilon,
                AxisOrder::YThenX,
            ),
            route_axis: AxisAligned::new(
                &cfg.params,
                ROUTE_TOLERANCE_FACTOR * cfg.epsilon,
                AxisOrder::YThenX,
            ),
            estimate: cfg.initial,
            // Rows 1 and 2 have no row n - 2 to wait for.
            can_my_row_move: plan.row <= 2,
            cfg,
            state: if !plan.staging.is_empty() {
                State::Staging {
                    step: 0,
                    arrived: false,
                    go_at: 0.0,
                }
            } else {
                State::Waiting { depart_at: None }
            },
            started: false,
            completed_robots: BTreeMap::new(),
            row_start_broadcast: false,
            next_check: 0.0,
            arrived_before: BTreeSet::new(),
            claimed: BTreeSet::new(),
            occupied: BTreeSet::new(),
            staged: BTreeMap::new(),
            plan,
        }
    }

    fn hear(&mut self, inputs: &Inputs<'_>) {
        for env in inputs.inbox {
            match env.msg {
                Message::RowRobotDone { row, robot } => {
                    self.completed_robots.entry(row).or_default().insert(robot);
                }
                Message::RowMoving { row } => {
                    if row + 2 == self.plan.row {
                        self.can_my_row_move = true;
                    }
                }
                Message::AtStart { row, robot } => {
                    if row == self.plan.row && !matches!(self.state, State::AtStart { .. }) {
                        self.arrived_before.insert(robot);
                    }
                }
                Message::Claim { target, .. } => {
                    self.claimed.insert(target);
                }
                Message::Occupied { target, .. } => {
                    self.occupied.insert(target);
                }
                Message::Staged { robot, step } => {
                    self.staged.entry(step).or_default().insert(robot);
                }
            }
        }
    }

    /// Phase 0: within epsilon of the assigned target already.
    fn on_target(&self) -> bool {
        self.estimate.p.dist(self.plan.target_pos) <= self.cfg.epsilon
    }

    fn finish(&mut self, out: &mut Vec<(Channel, Message)>) {
        let id = self.cfg.id;
        out.push((
            Channel::Global,
            Message::Occupied {
                robot: id,
                target: self.plan.target,
                pos: self.estimate.p,
            },
        ));
        out.push((
            Channel::Global,
            Message::RowRobotDone {
                row: self.plan.row,
                robot: id,
            },
        ));
        self.completed_robots
            .entry(self.plan.row)
            .or_default()
            .insert(id);
        self.occupied.insert(self.plan.target);
        self.state = State::Done;
    }

    /// The last robot's periodic verification: every second after it is
    /// done, ROW_MOVING once the whole row is known to be done.
    fn verify_row(&mut self, now: f64, out: &mut Vec<(Channel, Message)>) {
        if !self.plan.is_last || self.row_start_broadcast || now + 1e-9 < self.next_check {
            return;
        }
        self.next_check = now + COMPLETION_CHECK_PERIOD_S;
        let done = self
            .completed_robots
            .get(&self.plan.row)
            .map_or(0, BTreeSet::len);
        if done >= self.plan.row_size {
            out.push((Channel::Global, Message::RowMoving { row: self.plan.row }));
            self.row_start_broadcast = true;
        }
    }
}

impl Controller for RowRobot {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        self.estimate = self.loc.update(inputs);
        self.hear(inputs);
        let now = inputs.now;
        let mut out = Vec::new();
        if !self.started {
            self.started = true;
            // Phase 0, early check.
            if self.on_target() {
                self.finish(&mut out);
            }
        }
        let mut cmd = Twist::default();
        loop {
            match self.state {
                State::Staging {
                    step,
                    arrived: false,
                    go_at,
                } => {
                    if now + 1e-9 < go_at {
                        break;
                    }
                    // Staged robots stand 0.25 m apart and turn in place
                    // next; two turning footprints need 0.225 m, so the
                    // staged lattice is held tighter than the paper's epsilon.
                    let goal = self.plan.staging[step];
                    let (c, arrived) = self.stage_axis.command(self.estimate, goal);
                    if arrived {
                        let id = self.cfg.id;
                        out.push((
                            Channel::Global,
                            Message::Staged {
                                robot: id,
                                step: step as u32,
                            },
                        ));
                        self.staged.entry(step as u32).or_default().insert(id);
                        self.state = State::Staging {
                            step,
                            arrived: true,
                            go_at,
                        };
                        continue;
                    }
                    cmd = c;
                }
                State::Staging {
                    step,
                    arrived: true,
                    ..
                } => {
                    let heard = self.staged.get(&(step as u32)).map_or(0, BTreeSet::len);
                    if heard >= self.plan.stagers {
                        self.stage_axis.reset();
                        self.state = if step + 1 < self.plan.staging.len() {
                            State::Staging {
                                step: step + 1,
                                arrived: false,
                                go_at: now
                                    + self
                                        .plan
                                        .staging_delays
                                        .get(step + 1)
                                        .copied()
                                        .unwrap_or(0.0),
                            }
                        } else {
                            State::Waiting { depart_at: None }
                        };
                        continue;
                    }
                }
                State::Waiting { depart_at: None } => {
                    if self.can_my_row_move {
                        self.state = State::Waiting {
                            depart_at: Some(now + self.plan.slot as f64 * DEPART_STAGGER_S),
                        };
                        continue;
                    }
                }
                State::Waiting { depart_at: Some(t) } => {
                    if now + 1e-9 < t {
                        break;
                    }
                    // (ours) At its departure time a robot first turns along
                    // its first leg, then leaves at `t + ALIGN_ALLOWANCE_S`
                    // whatever turn it needed, so the 3 s between departures
                    // stay 3 s on the way. Its neighbours stand still then.
                    let aligned = match self.plan.route.first() {
                        Some(&first) => {
                            let leg = if (first.x - self.estimate.p.x).abs()
                                >= (first.y - self.estimate.p.y).abs()
                            {
                                Leg::X
                            } else {
                                Leg::Y
                            };
                            let (c, done) = self.route_axis.align(self.estimate, leg);
                            cmd = c;
                            done
                        }
                        None => true,
                    };
                    if aligned && now + 1e-9 >= t + ALIGN_ALLOWANCE_S {
                        self.route_axis.reset();
                        self.state = State::ToStart { leg: 0 };
                        continue;
                    }
                }
                State::ToStart { leg } => {
                    let Some(&goal) = self.plan.route.get(leg) else {
                        // Reached the starting point: arrival order is the
                        // number of row-mates heard arriving before.
                        let order = self.arrived_before.len();
                        out.push((
                            Channel::Global,
                            Message::AtStart {
                                row: self.plan.row,
                                robot: self.cfg.id,
                            },
                        ));
                        self.state = State::AtStart {
                            release_at: now + DELAY_BASE_S + DELAY_STEP_S * order as f64,
                        };
                        continue;
                    };
                    let (c, arrived) = self.route_axis.command(self.estimate, goal);
                    if arrived {
                        self.state = State::ToStart { leg: leg + 1 };
                        continue;
                    }
                    cmd = c;
                }
                State::AtStart { release_at } => {
                    let leader_gone = self
                        .plan
                        .leader_target
                        .is_none_or(|t| self.claimed.contains(&t));
                    if now + 1e-9 >= release_at && leader_gone {
                        // Phase 0, late check.
                        if self.on_target() {
                            self.finish(&mut out);
                            continue;
                        }
                        out.push((
                            Channel::Global,
                            Message::Claim {
                                robot: self.cfg.id,
                                target: self.plan.target,
                            },
                        ));
                        self.claimed.insert(self.plan.target);
                        self.axis.reset();
                        self.state = State::ToTarget;
                        continue;
                    }
                }
                State::ToTarget => {
                    let (c, arrived) = self.axis.command(self.estimate, self.plan.target_pos);
                    if arrived {
                        self.finish(&mut out);
                        continue;
                    }
                    cmd = c;
                }
                State::Done => self.verify_row(now, &mut out),
            }
            break;
        }
        Outputs { cmd, outbox: out }
    }

    fn status(&self) -> Status {
        Status {
            id: self.cfg.id,
            phase: match self.state {
                State::Staging { .. } => Phase::Staging,
                State::Waiting { .. } => Phase::Waiting,
                State::ToStart { .. } => Phase::ToStart,
                State::AtStart { .. } => Phase::AtStart,
                State::ToTarget => Phase::ToTarget,
                State::Done => Phase::Done,
            },
            estimate: self.estimate,
            target: Some(self.plan.target_pos),
            row: Some(self.plan.row),
            avoid: Default::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::DriveKind;
    use crate::estimation::{EkfNoise, EstimatorKind};
    use crate::Sensors;
    use swarmform_core::{Envelope, RobotParams, Side, Vec2};

    fn cfg(id: RobotId, at: Vec2) -> RobotConfig {
        RobotConfig {
            id,
            params: RobotParams::turtlebot3_burger(),
            initial: Pose::new(at.x, at.y, 0.0),
            estimator: EstimatorKind::Odometry,
            alpha: 0.7,
            noise: EkfNoise {
                gps_sigma: 0.05,
                k1: 0.0,
                k2: 0.0,
                floor: 0.0,
            },
            initial_sigma: 0.01,
            epsilon: 0.05,
            drive: DriveKind::Axis,
        }
    }

    fn plan(
        row: u32,
        target: Vec2,
        route: Vec<Vec2>,
        is_last: bool,
        row_size: usize,
    ) -> RowAssignment {
        RowAssignment {
            row,
            side: Side::of_row(row),
            row_size,
            target: 0,
            target_pos: target,
            all_targets: vec![target],
            slot: 0,
            is_last,
            route,
            leader_target: None,
            staging: Vec::new(),
            staging_delays: Vec::new(),
            stagers: 0,
        }
    }

    fn step(r: &mut RowRobot, now: f64, inbox: &[Envelope]) -> Outputs {
        r.step(&Inputs {
            now,
            dt: 0.02,
            sensors: Sensors::default(),
            inbox,
            neighbours: &[],
        })
    }

    fn kinds(o: &Outputs) -> Vec<&'static str> {
        o.outbox.iter().map(|(_, m)| m.kind()).collect()
    }

    fn env(msg: Message) -> Envelope {
        Envelope {
            from: 99,
            channel: Channel::Global,
            msg,
        }
    }

    #[test]
    fn phase0_robot_announces_and_is_done() {
        let p = Vec2::new(1.0, 1.0);
        let mut r = RowRobot::new(cfg(0, p), plan(1, p, Vec::new(), false, 6));
        let o = step(&mut r, 0.0, &[]);
        assert_eq!(kinds(&o), ["OCCUPIED", "ROW_ROBOT_DONE"]);
        assert_eq!(r.status().phase, Phase::Done);
        assert_eq!(o.cmd, Twist::default());
    }

    #[test]
    fn row_three_waits_for_row_moving_of_row_one() {
        let p = Vec2::new(0.0, 0.0);
        let far = Vec2::new(5.0, 0.0);
        let mut r = RowRobot::new(
            cfg(12, p),
            plan(3, far, vec![Vec2::new(2.0, 0.0)], false, 6),
        );
        for k in 0..100 {
            let o = step(&mut r, k as f64 * 0.02, &[]);
            assert_eq!(o.cmd, Twist::default());
            assert_eq!(r.status().phase, Phase::Waiting);
        }
        // ROW_MOVING of row 2 is not for row 3.
        step(&mut r, 2.0, &[env(Message::RowMoving { row: 2 })]);
        step(&mut r, 2.02, &[]);
        assert_eq!(r.status().phase, Phase::Waiting);
        step(&mut r, 2.04, &[env(Message::RowMoving { row: 1 })]);
        // Slot 0: it aligns with its first leg, then leaves within the allowance.
        let mut t = 2.06;
        while r.status().phase == Phase::Waiting && t < 2.04 + ALIGN_ALLOWANCE_S + 0.1 {
            step(&mut r, t, &[]);
            t += 0.02;
        }
        assert_eq!(r.status().phase, Phase::ToStart);
        assert!(t >= 2.04 + ALIGN_ALLOWANCE_S - 1e-9);
    }

    #[test]
    fn last_robot_sends_row_moving_once_the_row_is_done_rechecking_each_second() {
        let p = Vec2::new(1.0, 1.0);
        let mut r = RowRobot::new(cfg(5, p), plan(1, p, Vec::new(), true, 3));
        // Done at once (Phase 0): one of three.
        let o = step(&mut r, 0.0, &[]);
        assert!(!kinds(&o).contains(&"ROW_MOVING"));
        let done = |robot| env(Message::RowRobotDone { row: 1, robot });
        let o = step(&mut r, 0.5, &[done(3)]);
        assert!(o.outbox.is_empty());
        // The third arrives at 0.6 s; the next check is at 1.0 s.
        let o = step(&mut r, 0.6, &[done(4)]);
        assert!(o.outbox.is_empty(), "checked before its period");
        let o = step(&mut r, 1.0, &[]);
        assert_eq!(kinds(&o), ["ROW_MOVING"]);
        let o = step(&mut r, 2.0, &[]);
        assert!(o.outbox.is_empty(), "ROW_MOVING twice");
    }

    #[test]
    fn arrival_order_sets_the_staggered_delay() {
        // Already at its starting point: arrives at once, after hearing two
        // row-mates arrive, so o = 2 and it waits 1 + 3 * 2 = 7 s.
        let p = Vec2::new(0.0, 0.0);
        let target = Vec2::new(-1.0, 0.0);
        let mut r = RowRobot::new(cfg(1, p), plan(1, target, vec![p], false, 6));
        let at = |robot| env(Message::AtStart { row: 1, robot });
        step(&mut r, 0.0, &[at(2), at(3)]);
        let mut t = 0.02;
        let mut arrived_at = None;
        let mut claimed_at = None;
        while t < 20.0 && claimed_at.is_none() {
            let o = step(&mut r, t, &[]);
            if kinds(&o).contains(&"AT_START") {
                arrived_at = Some(t);
            }
            if kinds(&o).contains(&"CLAIM") {
                claimed_at = Some(t);
            }
            t += 0.02;
        }
        let (a, c) = (arrived_at.unwrap(), claimed_at.unwrap());
        assert!((c - a - 7.0).abs() < 0.03, "delay {}", c - a);
        assert_eq!(r.status().phase, Phase::ToTarget);
    }
}
