//! Where a robot stood over a window of time, to tell one held still from
//! one still on its way: a halted robot between two points of its path
//! (over [`HELD_STILL_S`]), and one held short between two cells for good
//! (rule G2, over three failure timeouts).
//!
//! A window, not a mark it last moved a centimetre from: a robot held short
//! behind the robot it keeps its gap from may creep a centimetre in ten
//! seconds (its estimate wanders, its controller presses on), and with a
//! mark would seem, for a window after each centimetre, to be on its way.
//! A halted robot that reports in such a moment takes itself for stopped
//! between two cells and stays for good; a robot held short would never
//! give up. A mark set farther apart lags: set a few centimetres before the
//! robot stopped, its estimate's wander carries it past the mark later.

use super::replan::{HELD_STILL_S, SAME_PLACE_M};
use std::collections::VecDeque;
use swarmform_core::Vec2;

/// The positions of the last window, one every so often, and the newest
/// one older.
#[derive(Debug, Clone)]
pub(super) struct Track {
    positions: VecDeque<(f64, Vec2)>,
    /// How long it must have stood, s.
    window: f64,
    /// The least time between two positions kept, s (0: every one).
    every: f64,
    /// How far from where it stands now any position of the window may
    /// lie, m.
    near: f64,
}

impl Default for Track {
    /// A halted robot's: [`SAME_PLACE_M`] over [`HELD_STILL_S`], every
    /// position kept.
    fn default() -> Track {
        Track::new(HELD_STILL_S, 0.0, SAME_PLACE_M)
    }
}

impl Track {
    /// Held once every position of the last `window`, s, lies within
    /// `near`, m, of where it stands, keeping one position every `every`
    /// s.
    pub(super) fn new(window: f64, every: f64, near: f64) -> Track {
        Track {
            positions: VecDeque::new(),
            window,
            every,
            near,
        }
    }

    /// Forgets every position: it starts its window again.
    pub(super) fn clear(&mut self) {
        self.positions.clear();
    }

    /// Adds where it stands at `now`, s; whether every position of the
    /// window lies within its reach of this one.
    pub(super) fn held(&mut self, now: f64, p: Vec2) -> bool {
        if self
            .positions
            .back()
            .is_none_or(|&(t, _)| now - t >= self.every)
        {
            self.positions.push_back((now, p));
        }
        let q = &mut self.positions;
        while q.len() > 1 && q[1].0 <= now - self.window {
            q.pop_front();
        }
        q.front().is_some_and(|&(t, _)| now - t >= self.window)
            && q.iter().all(|(_, o)| o.dist(p) <= self.near)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.02;

    /// Feeds `secs` of positions along +x at `speed`, m/s, from x = 0;
    /// whether it was held at each step.
    fn drive(speed: f64, secs: f64) -> Vec<bool> {
        let mut track = Track::default();
        (0..(secs / DT).round() as usize)
            .map(|i| {
                let t = i as f64 * DT;
                track.held(t, Vec2::new(speed * t, 0.0))
            })
            .collect()
    }

    #[test]
    fn a_robot_standing_is_held_once_it_has_stood_long_enough() {
        let held = drive(0.0, 5.0);
        let first = held.iter().position(|&h| h).expect("held at last");
        assert!((first as f64 * DT - HELD_STILL_S).abs() < 1.5 * DT);
        assert!(held[first..].iter().all(|&h| h));
    }

    #[test]
    fn a_robot_creeping_a_centimetre_in_ten_seconds_stays_held() {
        let held = drive(0.001, 30.0);
        let first = held.iter().position(|&h| h).expect("held at last");
        // With a mark it would be on its way again after each centimetre,
        // from 10 s on, for two seconds every ten.
        assert!(held[first..].iter().all(|&h| h));
    }

    #[test]
    fn a_robot_on_its_way_is_never_held() {
        // A centimetre a second: well below walking, above any creep.
        assert!(drive(0.01, 30.0).iter().all(|&h| !h));
    }

    #[test]
    fn moving_a_centimetre_and_more_clears_it_for_the_window() {
        let mut track = Track::default();
        let mut t = 0.0;
        while t < 3.0 {
            track.held(t, Vec2::new(0.0, 0.0));
            t += DT;
        }
        assert!(track.held(t, Vec2::new(0.0, 0.0)));
        t += DT;
        assert!(!track.held(t, Vec2::new(0.02, 0.0)));
        let moved = t;
        while t < moved + HELD_STILL_S - DT {
            t += DT;
            assert!(!track.held(t, Vec2::new(0.02, 0.0)), "held at {t}");
        }
        t += 2.0 * DT;
        assert!(track.held(t, Vec2::new(0.02, 0.0)));
    }
}
