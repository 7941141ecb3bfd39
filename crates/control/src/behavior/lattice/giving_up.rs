//! Giving up (docs/lattice.md, rules G and G2): a lattice robot that
//! waits on a robot that gave up or fell silent, or that is held short
//! between two cells for good, holds its cells for good and says so.

use super::track::Track;
use super::{direction, LatticeRobot, HELD_GIVE_UP_TIMEOUTS};
use swarmform_core::{RobotId, Vec2};

/// How far a robot held short may have stood, over the window of rule
/// G2, from where it stands, m: a fifth of a cell. A robot on its way
/// drives a cell in seconds; one held short creeps with its estimate's
/// wander, about a centimetre in ten seconds.
pub(super) const HELD_MOVED_M: f64 = 0.05;

/// How often a robot held short keeps where it stands for rule G2, s.
const HELD_SAMPLE_S: f64 = 0.5;

/// The window of rule G2 for a robot of failure timeout `fail_timeout`,
/// s: [`HELD_GIVE_UP_TIMEOUTS`] of them.
pub(super) fn held_short(fail_timeout: f64) -> Track {
    Track::new(
        HELD_GIVE_UP_TIMEOUTS * fail_timeout,
        HELD_SAMPLE_S,
        HELD_MOVED_M,
    )
}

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

    /// Between two cells, not parked, and within [`HELD_MOVED_M`] of
    /// where it stands for [`HELD_GIVE_UP_TIMEOUTS`] failure timeouts: it
    /// gives up.
    pub(super) fn give_up_if_held_for_good(&mut self, now: f64) {
        if self.parked {
            self.held_short.clear();
        } else if self.held_short.held(now, self.estimate.p) {
            self.stuck = true;
        }
    }
}
