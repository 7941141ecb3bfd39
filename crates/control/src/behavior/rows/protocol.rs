//! The paper's rules, each robot on its own: Phase 0 (already on a
//! target), Phase 1 (to the starting point, row n after row n - 2), Phase 2
//! (the staggered delay, then the target), and the last robot's periodic
//! completion check; with our staging and departure spacing
//! (`docs/protocol.md`).

use super::*;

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

/// With settling, a robot that reaches a staging point facing more than
/// this far off an axis, rad, squares up on the nearest one (ours): one
/// that stops mid-turn stands diagonally, its corners 0.113 m out, where
/// a neighbour 0.22 m away turning on the spot touches it (one contact
/// in 800 runs).
pub const STAGE_SQUARE_UP_RAD: f64 = 0.25;

/// A settling robot standing within this many epsilons of its goal makes
/// no correction until it has stood for the settling window (ours): small
/// corrections are where the estimate's noise is as large as the error.
pub const SETTLE_RADIUS_FACTOR: f64 = 2.0;

/// Settling: on the final approach along its target's line, a robot
/// within half of epsilon of the target along the line arrives if it is
/// within this many epsilons of it across the line (ours): within epsilon
/// of the target overall, as the paper asks.
pub const CROSS_TOLERANCE_FACTOR: f64 = 0.85;

/// Slack on the departure spacing, s (ours): a robot may start turning
/// to leave once the robot of the slot before has been heard to leave at
/// least `DEPART_STAGGER_S - ALIGN_ALLOWANCE_S - DEPART_SLACK_S` ago, so it
/// drives off at least 2.9 s after it, however late the news came.
pub const DEPART_SLACK_S: f64 = 0.1;

impl RowRobot {
    /// Phase 0: within epsilon of the assigned target already.
    pub(super) fn on_target(&self) -> bool {
        self.estimate.p.dist(self.target_pos) <= self.cfg.epsilon
    }

    pub(super) fn finish(&mut self, out: &mut Vec<(Channel, Message)>) {
        let id = self.cfg.id;
        out.push((
            Channel::Global,
            Message::Occupied {
                robot: id,
                target: self.target,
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
        self.occupied.insert(self.target);
        self.state = State::Done;
        self.trim = super::trim::Trim::default();
        self.trims = 0;
    }

    /// The last robot's periodic verification: every second after it is
    /// done, ROW_MOVING once the whole row is known to be done (a failed or
    /// blocked robot counts as finished, ours).
    pub(super) fn verify_row(&mut self, now: f64, out: &mut Vec<(Channel, Message)>) {
        if !self.plan.is_last || self.row_start_broadcast || now + 1e-9 < self.next_check {
            return;
        }
        self.next_check = now + COMPLETION_CHECK_PERIOD_S;
        let row = self.plan.row;
        if rules::row_complete(self, &self.rows, row, self.plan.row_size) {
            out.push((Channel::Global, Message::RowMoving { row }));
            self.row_start_broadcast = true;
        }
    }

    /// (ours) Row n - 2 finished without its last robot to say so: every
    /// robot of it is accounted for and the last one has failed.
    pub(super) fn row_before_finished_silently(&self) -> bool {
        rules::row_before_finished_silently(self, &self.rows, self.plan.row)
    }

    /// (ours) The robot of the slot before in this row has been heard to
    /// leave long enough ago (or never will), so leaving now keeps the
    /// stagger however late the news of the row's release came.
    pub(super) fn predecessor_clear(&self, now: f64) -> bool {
        rules::predecessor_clear(self, &self.rows, self.plan.row, self.plan.slot, |j| {
            self.departed_seen[j as usize].is_some_and(|t| {
                now + 1e-9 >= t + DEPART_STAGGER_S - ALIGN_ALLOWANCE_S - DEPART_SLACK_S
            })
        })
    }

    /// (ours, settling) A correction smaller than
    /// [`SETTLE_RADIUS_FACTOR`] epsilons from a standstill waits until the
    /// robot has stood long enough to know where it is: it neither turns
    /// nor creeps next to its neighbours on one noisy fix.
    fn unless_unsettled(&mut self, cmd: Twist, goal: Vec2) -> Twist {
        let near = self.estimate.p.dist(goal) < SETTLE_RADIUS_FACTOR * self.cfg.epsilon;
        if !near || !self.loc.settling() {
            self.correcting = false;
            return cmd;
        }
        if self.correcting {
            // Committed: the correction runs until the controller stops.
            self.correcting = cmd != Twist::default();
            return cmd;
        }
        if self.loc.steady() {
            self.correcting = cmd != Twist::default();
            cmd
        } else {
            Twist::default()
        }
    }

    /// (ours, settling) The final approach. A robot on its target's line
    /// (within epsilon of it across the line) drives along the line,
    /// steering back onto it on the way, and arrives within epsilon of the
    /// target facing along the line: it never turns on the spot beside
    /// parked neighbours to correct a few centimetres across the line, as
    /// the paper's Y-then-X controller would on a noisy estimate. Off its
    /// line, or with settling off, the paper's controller drives.
    fn approach(&mut self) -> (Twist, bool) {
        let goal = self.target_pos;
        let err = goal - self.estimate.p;
        let eps = self.cfg.epsilon;
        let tol = 0.5 * eps;
        let leg = if !self.loc.settling() {
            None
        } else if let Some(leg) = self.squaring {
            // Arrived along the line: square up on it, nothing else.
            let (c, aligned) = self.axis.align(self.estimate, leg);
            self.squaring = (!aligned).then_some(leg);
            return (c, aligned);
        } else if err.y.abs() <= eps && err.x.abs() > tol {
            Some(Leg::X)
        } else if err.x.abs() <= eps && err.y.abs() > tol {
            Some(Leg::Y)
        } else {
            None
        };
        let Some(leg) = leg else {
            return self.axis.command(self.estimate, goal);
        };
        let (c, along_done) = self.axis.command_along(self.estimate, goal, leg, tol);
        if !along_done {
            return (c, false);
        }
        let across = match leg {
            Leg::X => err.y,
            Leg::Y => err.x,
        };
        if across.abs() <= CROSS_TOLERANCE_FACTOR * eps {
            let (c, aligned) = self.axis.align(self.estimate, leg);
            self.squaring = (!aligned).then_some(leg);
            return (c, aligned);
        }
        // Too far across after all: the paper's controller corrects it.
        self.axis.command(self.estimate, goal)
    }

    /// Everyone who stages has staged `step`, or failed or gave up. Each
    /// of these is final, so the robots found so are counted once, not
    /// looked at again.
    pub(super) fn all_staged(&mut self, step: u32) -> bool {
        if self.staged_upto.0 != step {
            self.staged_upto = (step, 0);
        }
        let heard = self.staged.get(&step);
        let done = self.stagers[self.staged_upto.1..]
            .iter()
            .take_while(|&&j| {
                heard.is_some_and(|s| s.contains(&j)) || self.failed(j) || self.blocked(j)
            })
            .count();
        self.staged_upto.1 += done;
        self.staged_upto.1 == self.stagers.len()
    }

    /// The paper's state machine, with our staging and departure rules:
    /// moves through as many states as this step allows and returns the
    /// drive command of the one it stops in.
    pub(super) fn advance(&mut self, now: f64, out: &mut Vec<(Channel, Message)>) -> Twist {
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
                    let c = self.unless_unsettled(c, goal);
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
                    if self.all_staged(step as u32) {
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
                    if now + 1e-9 < t || !self.predecessor_clear(now) {
                        break;
                    }
                    // (ours) At its departure time a robot first turns along
                    // its first leg, then leaves at `t + ALIGN_ALLOWANCE_S`
                    // whatever turn it needed, so the 3 s between departures
                    // stay 3 s on the way. Its neighbours stand still then.
                    let aligned = match self.route.first() {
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
                    let Some(&goal) = self.route.get(leg) else {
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
                    let c = self.unless_unsettled(c, goal);
                    if arrived {
                        self.state = State::ToStart { leg: leg + 1 };
                        continue;
                    }
                    cmd = c;
                }
                State::AtStart { release_at } => {
                    // The robot ahead in the queue has claimed its target,
                    // or it will never move again (ours).
                    let leader_gone = self.plan.leader_target.is_none_or(|t| {
                        self.claimed.contains(&t)
                            || self
                                .planned_holder
                                .get(t as usize)
                                .copied()
                                .flatten()
                                .is_some_and(|j| self.failed(j) || self.blocked(j))
                    });
                    if now + 1e-9 >= release_at && leader_gone {
                        // Phase 0, late check.
                        if self.on_target() {
                            self.finish(out);
                            continue;
                        }
                        out.push((
                            Channel::Global,
                            Message::Claim {
                                robot: self.cfg.id,
                                target: self.target,
                            },
                        ));
                        self.claimed.insert(self.target);
                        self.axis.reset();
                        self.backoffs = 0;
                        self.state = State::ToTarget;
                        continue;
                    }
                }
                State::ToTarget => {
                    if let Some(c) = self.back_off(now) {
                        cmd = c;
                        break;
                    }
                    let (c, arrived) = self.approach();
                    let c = self.unless_unsettled(c, self.target_pos);
                    if arrived {
                        self.finish(out);
                        continue;
                    }
                    cmd = c;
                }
                State::Done => {
                    self.verify_row(now, out);
                    cmd = self.trim_step();
                    if let Some(h) = self.hole_inward() {
                        // (ours) Move inward along the line into the target
                        // a failed robot left, and announce it.
                        self.target = h;
                        self.target_pos = self.plan.all_targets[h as usize];
                        out.push((
                            Channel::Global,
                            Message::Claim {
                                robot: self.cfg.id,
                                target: h,
                            },
                        ));
                        self.claimed.insert(h);
                        self.axis.reset();
                        self.backoffs = 0;
                        self.state = State::ToTarget;
                        continue;
                    }
                }
                State::Blocked => self.verify_row(now, out),
                State::Evicted => {}
            }
            break;
        }
        cmd
    }
}
