//! What a lattice robot on a local-only radio does besides keeping the
//! holding protocol (docs/lattice.md): it looks along the way of a robot it
//! waits for (rule S), and repeats what it heard of others (rule N), for
//! the robot it waits for may have driven out of radio range before it
//! came near.

use super::LatticeRobot;
use crate::{Neighbour, Vec2};
use std::sync::Arc;
use swarmform_core::{Message, News, Reached, RobotId, Stage};

/// How far from the way looked along a robot seen counts as on it, m:
/// half a cell, more than a robot driving it strays from its line (its
/// estimate's error and the spacing shift), less than the distance to
/// the next line of cells.
pub const SIGHT_HALF_WIDTH_M: f64 = 0.125;

/// How much nearer than the range sensor's reach the way looked along
/// must lie, m.
pub const SIGHT_REACH_SLACK_M: f64 = 0.005;

/// The most robots one NEWS tells of (rule N).
pub const NEWS_WINDOW: usize = 64;

impl LatticeRobot {
    /// Rule S: standing where it waits, a wait its plan lets it meet by
    /// looking ([`swarmform_core::Sighting`]) is met once its range sensor
    /// sees nobody along the way of the robot waited for, from the index
    /// it knows that robot reached (heard, or implied by its own entries)
    /// to where looking stops, and all of that way lies within the
    /// sensor's reach of where it stands. It then knows that robot has got
    /// as far as the wait asks, as if it had heard it (H2: news only
    /// grows).
    pub(super) fn look(&mut self, now: f64, neighbours: &[Neighbour]) {
        if !self.parked || self.run.is_some() || self.plan.seen.is_empty() {
            return;
        }
        let here = self.hold.reached();
        let mut met = Vec::new();
        let mut alive = Vec::new();
        for s in &self.plan.seen {
            let due = if s.turn {
                s.at == here
            } else {
                s.at == here + 1
            };
            let known = self.hold.known_index(s.wait.robot).unwrap_or(0);
            let Some(start) = known.max(s.implied).checked_sub(s.from) else {
                continue;
            };
            let way = s.route.get(start as usize..).unwrap_or(&[]);
            if due && way_clear(way, self.estimate.p, neighbours) {
                met.push(s.wait);
            } else if due && way_driven(way, self.estimate.p, neighbours) {
                alive.push(s.wait.robot);
            }
        }
        for w in met {
            self.hold.hear(w.robot, w.index, w.progress().1);
        }
        // A robot driving along the way of the robot it waits for: that
        // robot, or one ahead of it on its way, is alive, and the wait is
        // not in vain however long that robot has been out of earshot
        // (since 2026-12-24: a robot followed another up its column out
        // of radio range, and gave up on it as it came back within reach,
        // turning onto the cell it waited for).
        for r in alive {
            if let Some(h) = self.heard.get_mut(&r) {
                h.0 = h.0.max(now);
            }
        }
    }
}

/// Whether nobody the range sensor sees (`neighbours`, relative to
/// `here`) is within [`SIGHT_HALF_WIDTH_M`] of `route`, which ends flat,
/// and all of it lies within the sensor's reach of `here` (a route of
/// fewer than two points: no).
pub(super) fn way_clear(route: &[Vec2], here: Vec2, neighbours: &[Neighbour]) -> bool {
    if route.len() < 2 {
        return false;
    }
    let reach = crate::drive::guard::GUARD_RANGE_M - SIGHT_REACH_SLACK_M;
    if route.iter().any(|q| q.dist(here) > reach) {
        return false;
    }
    let legs = route.len() - 1;
    neighbours.iter().all(|nb| {
        let q = here + nb.rel_pos;
        !route.windows(2).enumerate().any(|(k, seg)| {
            // The last leg ends flat: a robot past where looking stops
            // (on the cell waited for, say) is not on the way.
            let past_end = k + 1 == legs && q.along(seg[0], seg[1]) > 1.0;
            !past_end && q.dist_to_segment(seg[0], seg[1]) < SIGHT_HALF_WIDTH_M
        })
    })
}

/// Whether a robot the range sensor sees (`neighbours`, relative to
/// `here`) drives along `route` (within [`SIGHT_HALF_WIDTH_M`] of it, not
/// past its flat end, faster than a robot standing).
pub(super) fn way_driven(route: &[Vec2], here: Vec2, neighbours: &[Neighbour]) -> bool {
    let legs = route.len().saturating_sub(1);
    neighbours.iter().any(|nb| {
        let q = here + nb.rel_pos;
        nb.vel.norm() >= crate::behavior::STANDING_SPEED
            && route.windows(2).enumerate().any(|(k, seg)| {
                let past_end = k + 1 == legs && q.along(seg[0], seg[1]) > 1.0;
                !past_end && q.dist_to_segment(seg[0], seg[1]) < SIGHT_HALF_WIDTH_M
            })
    })
}

impl LatticeRobot {
    /// Rule N: on a local-only radio, keeps the furthest `robot` is heard
    /// to have got, to repeat it.
    pub(super) fn note(&mut self, robot: RobotId, at: (u32, Stage)) {
        if self.cfg.radio_range.is_none() || robot == self.cfg.id {
            return;
        }
        let e = self.news_of.entry(robot).or_insert(at);
        *e = (*e).max(at);
    }

    /// Rule N: the NEWS to repeat with its REACHED, on a local-only radio:
    /// what it heard of at most [`NEWS_WINDOW`] robots, a different window
    /// each time in a swarm that has more.
    pub(super) fn news(&mut self) -> Option<Message> {
        if self.news_of.is_empty() {
            return None;
        }
        let windows = self.news_of.len().div_ceil(NEWS_WINDOW);
        let k = self.news_sent as usize % windows;
        self.news_sent = self.news_sent.wrapping_add(1);
        let of = (self.news_of.iter().skip(k * NEWS_WINDOW).take(NEWS_WINDOW))
            .map(|(&robot, &(index, stage))| Reached {
                robot,
                index,
                turned: stage >= Stage::Turned,
                left: stage == Stage::Left,
            })
            .collect();
        Some(Message::News(Arc::new(News {
            epoch: self.rp.epoch(),
            of,
        })))
    }
}
