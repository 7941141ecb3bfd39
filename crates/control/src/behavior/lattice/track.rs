//! Where a halted robot stood over the last [`HELD_STILL_S`], to tell one
//! held still between two points of its path from one still on its way.
//!
//! A window, not a mark it last moved a centimetre from: a robot held short
//! behind the robot it keeps its gap from may creep a centimetre in ten
//! seconds (its estimate wanders, its controller presses on), and with a
//! mark would seem, for [`HELD_STILL_S`] after each centimetre, to be on
//! its way. A robot that reports in such a moment takes itself for stopped
//! between two cells and stays for good.

use super::replan::{HELD_STILL_S, SAME_PLACE_M};
use std::collections::VecDeque;
use swarmform_core::Vec2;

/// The positions of the last [`HELD_STILL_S`], and the newest one older.
#[derive(Debug, Clone, Default)]
pub(super) struct Track(VecDeque<(f64, Vec2)>);

impl Track {
    /// Adds where it stands at `now`, s; whether every position of the
    /// last [`HELD_STILL_S`] lies within [`SAME_PLACE_M`] of this one.
    pub(super) fn held(&mut self, now: f64, p: Vec2) -> bool {
        self.0.push_back((now, p));
        while self.0.len() > 1 && self.0[1].0 <= now - HELD_STILL_S {
            self.0.pop_front();
        }
        self.0
            .front()
            .is_some_and(|&(t, _)| now - t >= HELD_STILL_S)
            && self.0.iter().all(|(_, q)| q.dist(p) <= SAME_PLACE_M)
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
