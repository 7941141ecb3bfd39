//! Silence that counts (ours, docs/lattice.md, rule R1): a robot takes
//! another for crashed by its silence only while it hears the rest of the
//! swarm well itself.
//!
//! On a bursty radio (`radio.burst`, Gilbert-Elliott per receiver) a
//! robot's own link may go bad for seconds, and then every robot seems
//! silent to it. Taking one of them for crashed then stops a live robot
//! for good, and leaves its target unfilled. So each robot keeps a
//! listening clock that runs only while it has heard, within the last
//! [`HEARD_WITHIN_REPEATS`] repeat periods, at least [`HEARING_SHARE`] of
//! the robots it does not take for crashed; a robot is silent for the
//! failure timeout only once that much time has passed on both clocks.
//! Where it hears well throughout, the two clocks agree and nothing
//! changes. A swarm too small to tell (fewer than [`FEWEST_TO_TELL`]
//! others) always counts as heard well, and a silence longer than
//! [`DEAF_BACKSTOP`] failure timeouts counts whatever the listening clock
//! says.

use std::collections::BTreeSet;
use swarmform_core::RobotId;

/// The window a robot must have been heard in to count as heard, in
/// repeat periods: at 50 % independent loss, 7 of 8 live robots are; on a
/// link gone bad (90 % loss), about 1 in 4.
pub const HEARD_WITHIN_REPEATS: f64 = 3.0;

/// The share of the robots not taken for crashed that must have been
/// heard within the window for the listening clock to run.
pub const HEARING_SHARE: f64 = 0.5;

/// Below this many other robots not taken for crashed, a robot cannot
/// tell its own bad link from their silence, and counts as hearing well.
pub const FEWEST_TO_TELL: usize = 4;

/// A silence this many failure timeouts long counts even if the robot
/// did not hear well meanwhile (a bad spell that long is all but
/// impossible: at 2 s on average, e^-15 for 30 s).
pub const DEAF_BACKSTOP: f64 = 3.0;

/// When each robot was last heard, on the wall clock and on the
/// listening clock.
#[derive(Debug, Clone, Default)]
pub struct Hearing {
    /// When each robot was last heard from, s.
    heard: Vec<f64>,
    /// The listening clock when each robot was last heard from, s.
    heard_on: Vec<f64>,
    /// The listening clock, s.
    clock: f64,
    /// The time of the last step, s.
    last: f64,
    /// Whether it heard well at the last look.
    well: bool,
    /// When next to look at how well it hears, s.
    next_look: f64,
}

/// A moment on both clocks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    wall: f64,
    clock: f64,
}

impl Hearing {
    /// Hearing in a swarm of `swarm` robots, all heard at time 0.
    pub fn new(swarm: u32) -> Hearing {
        Hearing {
            heard: vec![0.0; swarm as usize],
            heard_on: vec![0.0; swarm as usize],
            well: true,
            ..Hearing::default()
        }
    }

    /// Advances both clocks to `now`, and once every `every` seconds,
    /// where `judge`, looks at how well robot `me` hears the robots not in
    /// `failed` (without `judge` it always counts as hearing well).
    pub fn tick(
        &mut self,
        now: f64,
        every: f64,
        me: RobotId,
        failed: &BTreeSet<RobotId>,
        judge: bool,
    ) {
        if self.well {
            self.clock += (now - self.last).max(0.0);
        }
        self.last = now;
        if !judge {
            self.well = true;
            return;
        }
        if now < self.next_look {
            return;
        }
        self.next_look = now + every;
        let window = HEARD_WITHIN_REPEATS * every;
        let (mut all, mut heard) = (0usize, 0usize);
        for (r, &t) in self.heard.iter().enumerate() {
            let r = r as RobotId;
            if r == me || failed.contains(&r) {
                continue;
            }
            all += 1;
            heard += usize::from(now - t <= window);
        }
        self.well = all < FEWEST_TO_TELL || heard as f64 >= HEARING_SHARE * all as f64;
    }

    /// `robot` was heard from at `now` (the time of the last tick).
    pub fn heard_from(&mut self, robot: RobotId, now: f64) {
        let r = robot as usize;
        if let (Some(t), Some(c)) = (self.heard.get_mut(r), self.heard_on.get_mut(r)) {
            *t = now;
            *c = self.clock;
        }
    }

    /// This moment, on both clocks.
    pub fn mark(&self) -> Mark {
        Mark {
            wall: self.last,
            clock: self.clock,
        }
    }

    /// Whether `robot` has been silent for more than `timeout` seconds at
    /// `now`, counted from `since` at the earliest: on the wall clock, and
    /// on the listening clock or for [`DEAF_BACKSTOP`] timeouts.
    pub fn silent(&self, robot: RobotId, now: f64, timeout: f64, since: Option<Mark>) -> bool {
        let r = robot as usize;
        let (Some(&t), Some(&c)) = (self.heard.get(r), self.heard_on.get(r)) else {
            return false;
        };
        let (t, c) = since.map_or((t, c), |s| (t.max(s.wall), c.max(s.clock)));
        now - t > timeout && (self.clock - c > timeout || now - t > DEAF_BACKSTOP * timeout)
    }

    /// When `robot` was last heard from on the wall clock, s.
    pub fn last_heard(&self, robot: RobotId) -> Option<f64> {
        self.heard.get(robot as usize).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ten robots, robot 0 listening, stepped every 0.02 s to `until`;
    /// robots `heard` are heard every 0.5 s while `well(t)`, and robot 9
    /// never. Returns when robot 0 first finds robot 9 silent for 10 s.
    fn first_silent(until: f64, well: impl Fn(f64) -> bool) -> Option<f64> {
        let mut h = Hearing::new(10);
        let failed = BTreeSet::new();
        let steps = (until / 0.02).round() as usize;
        for k in 0..=steps {
            let now = k as f64 * 0.02;
            h.tick(now, 0.5, 0, &failed, true);
            if k % 25 == 0 && well(now) {
                for r in 1..9 {
                    h.heard_from(r, now);
                }
            }
            if h.silent(9, now, 10.0, None) {
                return Some(now);
            }
        }
        None
    }

    #[test]
    fn hearing_well_a_silence_counts_at_the_timeout() {
        let t = first_silent(60.0, |_| true).unwrap_or(f64::NAN);
        assert!(t > 10.0 && t < 10.05, "{t}");
    }

    #[test]
    fn a_bad_spell_of_its_own_does_not_count_toward_silence() {
        // Deaf from 2 s to 9 s: the listening clock stands still for most
        // of that (it notices only once the window has passed).
        let t = first_silent(60.0, |t| !(2.0..9.0).contains(&t)).unwrap_or(f64::NAN);
        assert!(t > 15.5 && t < 16.5, "{t}");
    }

    #[test]
    fn deaf_for_good_it_still_counts_silence_after_the_backstop() {
        let t = first_silent(60.0, |t| t < 1.0).unwrap_or(f64::NAN);
        assert!(t > 30.0 && t < 30.05, "{t}");
    }

    #[test]
    fn a_swarm_too_small_to_tell_always_hears_well() {
        let mut h = Hearing::new(3);
        let failed = BTreeSet::new();
        for k in 0..=1000 {
            h.tick(k as f64 * 0.02, 0.5, 0, &failed, true);
        }
        assert!(h.silent(1, 20.0, 10.0, None));
        let mark = h.mark();
        assert!(!h.silent(1, 20.0, 10.0, Some(mark)));
    }
}
