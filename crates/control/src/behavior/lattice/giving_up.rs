//! Giving up (docs/lattice.md, rules G and G2): a lattice robot that
//! waits on a robot that gave up or fell silent, or that is held short
//! between two cells for good, holds its cells for good and says so.

use super::{direction, LatticeRobot, HELD_GIVE_UP_TIMEOUTS};
use swarmform_core::{RobotId, Vec2};

impl LatticeRobot {
    /// Standing, waiting to enter its next cell (or to turn toward it):
    /// if a robot it waits for has given up, or has not been heard from
    /// for [`super::FAIL_TIMEOUT_S`] (stretched as its repeats are), it gives up too (it holds its cell for
    /// good, and says so, so that whoever waits on it gives up in turn).
    pub(super) fn give_up_if_waiting_in_vain(&mut self, now: f64) {
        if !self.parked || self.run.is_some() || self.hold.done() {
            return;
        }
        let from = self.hold.reached() as usize;
        let path = &self.plan.path;
        let turn = path.get(from + 1).is_some_and(|&b| {
            let d = direction(path[from], b);
            d.is_some_and(|d| {
                let (s, c) = self.estimate.theta.sin_cos();
                (Vec2::new(c, s).dot(d)).abs() < (self.axis.turn_in_place).cos()
            })
        });
        let missing = self.hold.missing(from + 1, turn);
        let timeout = self.fail_timeout();
        let failed: Vec<RobotId> = missing
            .into_iter()
            .filter(|r| {
                let (t, stuck) = self.heard.get(r).copied().unwrap_or((0.0, false));
                if self.rp.planner.is_some() {
                    // Its own bad spell is no silence (hearing.rs).
                    return stuck || self.rp.hearing.silent(*r, now, timeout, None);
                }
                let t = self.rp.hearing.last_heard(*r).map_or(t, |h| h.max(t));
                // On a local-only radio a robot out of reach is silent
                // however alive: silence counts from when it parked here.
                let t = match self.cfg.radio_range {
                    Some(_) => t.max(self.parked_since),
                    None => t,
                };
                stuck || now - t > timeout
            })
            .collect();
        if failed.is_empty() {
            return;
        }
        if self.rp.planner.is_some() {
            self.halt_for(now, &failed);
        } else {
            self.stuck = true;
            self.failed = failed.len() as u32;
        }
    }

    /// Between two cells, not parked, and not a centimetre on for
    /// [`HELD_GIVE_UP_TIMEOUTS`] failure timeouts: it gives up.
    pub(super) fn give_up_if_held_for_good(&mut self, now: f64) {
        let p = self.estimate.p;
        if self.parked || p.dist(self.progress.0) > 0.01 {
            self.progress = (p, now);
        } else if now - self.progress.1 > HELD_GIVE_UP_TIMEOUTS * self.fail_timeout() {
            self.stuck = true;
        }
    }
}
