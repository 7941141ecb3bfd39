//! Recovery (ours, `docs/protocol.md`, "Faults"): robots that will not
//! move again as obstacles, detours round them, moving inward into a
//! target a failed robot left, and the progress watchdog.

use super::*;

/// A robot held by the proximity guard this long without a break gives up
/// as blocked, s (ours): twice the failure timeout at 50 % loss, so a robot
/// held by one that died is normally told first.
pub const GUARD_GIVE_UP_S: f64 = 30.0;

/// A robot whose lane is blocked by a failed or blocked robot takes a lane
/// this many cells further out (ours): two cells clear the guard's 0.30 m.
pub const DETOUR_CELLS: f64 = 2.0;

/// A driving robot that has come no closer to its goal (by a cm) for this
/// long gives up, s (ours): nothing else ends a robot pinned against
/// another or dithering short of its target.
pub const PROGRESS_TIMEOUT_S: f64 = 30.0;

/// A failed or blocked robot closer than this to what is left of a robot's
/// route blocks it, m (ours): the proximity guard's corridor, less a cm for
/// the estimates.
pub const BLOCK_CLEARANCE_M: f64 = 0.19;

impl RowRobot {
    /// Positions of robots that will not move again and are not parked on
    /// targets out of everyone's way: failed ones and blocked ones.
    pub(super) fn obstacles(&self) -> Vec<Vec2> {
        self.peers
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != self.cfg.id as usize && self.stopped(j))
            .filter_map(|(_, p)| p.pos)
            .collect()
    }

    /// What is left of the robot's way: from where it is through the
    /// remaining waypoints to its target.
    pub(super) fn remaining_way(&self) -> Vec<Vec2> {
        let mut way = vec![self.estimate.p];
        match self.state {
            State::Waiting { .. } => way.extend(self.route.iter().copied()),
            State::ToStart { leg } => way.extend(self.route.iter().skip(leg).copied()),
            State::AtStart { .. } | State::ToTarget => {}
            _ => return Vec::new(),
        }
        way.push(self.target_pos);
        way
    }

    /// Whether a failed or blocked robot stands on what is left of the way.
    pub(super) fn way_blocked(&self) -> bool {
        if self.stopped_count == 0 {
            return false;
        }
        let way = self.remaining_way();
        if way.len() < 2 {
            return false;
        }
        let obstacles = self.obstacles();
        way.windows(2).any(|seg| {
            obstacles
                .iter()
                .any(|&o| o.dist_to_segment(seg[0], seg[1]) < BLOCK_CLEARANCE_M)
        })
    }

    /// (ours) A way round a failed or blocked robot standing on the lane:
    /// the lane leg moved `DETOUR_CELLS` further out (with a side step onto
    /// it if the robot is on the lane already), if that way is clear.
    /// Returns the new remaining waypoints.
    pub(super) fn detour(&self) -> Option<Vec<Vec2>> {
        let leg = match self.state {
            State::Waiting { .. } => 0,
            State::ToStart { leg } => leg,
            _ => return None,
        };
        // The lane leg: the vertical leg ending at waypoint k.
        let k = (1..self.route.len()).find(|&k| {
            (self.route[k].x - self.route[k - 1].x).abs() < 1e-9
                && (self.route[k].y - self.route[k - 1].y).abs() > 1e-9
        })?;
        if leg > k {
            return None;
        }
        let shift = Side::of_row(self.plan.row).sign() * DETOUR_CELLS * self.plan.cell;
        let lane = self.route[k].x + shift;
        let mut way: Vec<Vec2> = Vec::new();
        if leg == k {
            // On the lane: step sideways onto the new one first.
            way.push(Vec2::new(lane, self.estimate.p.y));
        }
        for (i, &w) in self.route.iter().enumerate().skip(leg) {
            way.push(if i == k || i + 1 == k {
                Vec2::new(lane, w.y)
            } else {
                w
            });
        }
        let obstacles = self.obstacles();
        let mut from = self.estimate.p;
        for &w in way.iter().chain(std::iter::once(&self.target_pos)) {
            if obstacles
                .iter()
                .any(|&o| o.dist_to_segment(from, w) < BLOCK_CLEARANCE_M)
            {
                return None;
            }
            from = w;
        }
        Some(way)
    }

    /// The target a robot holds now, by what this robot knows.
    pub(super) fn holder_target(&self, id: RobotId) -> Option<u32> {
        if id == self.cfg.id {
            return (self.state != State::Blocked).then_some(self.target);
        }
        self.peers.get(id as usize).and_then(|p| p.target)
    }

    /// A target nobody holds: its robots are failed before reaching it,
    /// blocked, or have moved on.
    pub(super) fn free(&self, t: u32) -> bool {
        (0..self.peers.len() as RobotId).all(|j| {
            if self.holder_target(j) != Some(t) {
                return true;
            }
            let parked = self
                .peers
                .get(j as usize)
                .is_some_and(|p| p.progress == Some(Progress::Done))
                || self.row_of(j).is_some_and(|r| self.done(j, r));
            j != self.cfg.id && self.failed(j) && !parked
        })
    }

    /// Recovery: the target next inward on this robot's line, if a failed
    /// robot left it and it belongs to the same side, with the way clear.
    pub(super) fn hole_inward(&self) -> Option<u32> {
        if self.failed_count == 0 {
            return None;
        }
        let side = Side::of_row(self.plan.row);
        let want = self.target_pos - Vec2::new(side.sign() * self.plan.cell, 0.0);
        let h = self
            .plan
            .all_targets
            .iter()
            .position(|&p| p.dist(want) < 1e-6 * self.plan.cell.max(1.0))? as u32;
        let planned = self.planned_holder.get(h as usize).copied().flatten()?;
        let planned_side = Side::of_row(self.row_of(planned)?);
        if planned_side != side || !self.free(h) {
            return None;
        }
        let to = self.plan.all_targets[h as usize];
        let clear = self
            .obstacles()
            .iter()
            .all(|&o| o.dist_to_segment(self.estimate.p, to) >= BLOCK_CLEARANCE_M);
        clear.then_some(h)
    }

    /// The progress watchdog: whether the goal being driven to has come no
    /// closer for [`PROGRESS_TIMEOUT_S`].
    pub(super) fn stuck(&mut self, now: f64) -> bool {
        let goal = match self.state {
            State::Staging {
                step,
                arrived: false,
                go_at,
            } if now >= go_at => self.plan.staging.get(step).copied(),
            State::ToStart { leg } => self.route.get(leg).copied(),
            State::ToTarget => Some(self.target_pos),
            _ => None,
        };
        self.watchdog.no_progress(goal, self.estimate.p, now)
    }

    /// A blocked way: a detour round it, or give up; and a robot waiting on
    /// news that has heard none for [`STRANDED_TIMEOUT_S`] gives up too.
    pub(super) fn recover(&mut self, now: f64) {
        if matches!(
            self.state,
            State::Waiting { .. } | State::ToStart { .. } | State::AtStart { .. } | State::ToTarget
        ) && self.way_blocked()
        {
            match self.detour() {
                Some(way) => {
                    self.detours += 1;
                    self.route = way;
                    self.route_axis.reset();
                    if let State::ToStart { .. } = self.state {
                        self.state = State::ToStart { leg: 0 };
                    }
                }
                None => self.state = State::Blocked,
            }
        }
        let waiting_on_news = matches!(
            self.state,
            State::Staging { arrived: true, .. }
                | State::Waiting { depart_at: None }
                | State::AtStart { .. }
        );
        if waiting_on_news && now - self.last_news > STRANDED_TIMEOUT_S {
            // (ours) Stranded: treated as blocked by everyone.
            self.state = State::Blocked;
        }
    }

    /// The progress watchdog and the guard's give-up: a robot that comes
    /// no closer to its goal, or that the proximity guard (`held` this
    /// step) holds too long, is blocked.
    pub(super) fn watch(&mut self, now: f64, held: bool) {
        if self.stuck(now) {
            self.state = State::Blocked;
        }
        if self.watchdog.held_too_long(held, now) {
            self.state = State::Blocked;
        }
    }
}

/// The progress watchdog and the proximity guard's clock.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct Watchdog {
    /// The goal being driven to, the closest the robot has come, and when.
    progress: Option<(Vec2, f64, f64)>,
    /// Since when the proximity guard has held the robot without a break.
    held_since: Option<f64>,
    /// Steps in which the guard held it.
    pub guard_holds: u64,
}

impl Watchdog {
    /// Whether the robot at `at` has come no closer (by a cm) to `goal`
    /// for [`PROGRESS_TIMEOUT_S`]; no goal (not driving) resets it.
    pub fn no_progress(&mut self, goal: Option<Vec2>, at: Vec2, now: f64) -> bool {
        let Some(goal) = goal else {
            self.progress = None;
            return false;
        };
        let d = at.dist(goal);
        match &mut self.progress {
            Some((g, best, since)) if *g == goal => {
                if d < *best - 0.01 {
                    *best = d;
                    *since = now;
                }
                now - *since > PROGRESS_TIMEOUT_S
            }
            _ => {
                self.progress = Some((goal, d, now));
                false
            }
        }
    }

    /// How long the guard has held the robot without a break, s (0 if
    /// it did not hold it at the last step).
    pub fn held_for(&self, now: f64) -> f64 {
        self.held_since.map_or(0.0, |t| now - t)
    }

    /// Whether the guard, which `held` the robot this step, has held it
    /// for [`GUARD_GIVE_UP_S`] without a break.
    pub fn held_too_long(&mut self, held: bool, now: f64) -> bool {
        if !held {
            self.held_since = None;
            return false;
        }
        self.guard_holds += 1;
        let since = *self.held_since.get_or_insert(now);
        now - since >= GUARD_GIVE_UP_S
    }
}
