//! Fault injection: the `[[faults]]` of a scenario, resolved to concrete
//! robots and times from the run's seed, and their effect on each step.

use crate::rng::{stream, Purpose};
use crate::scenario::{FaultKind, FaultRobots, FaultSpec, FaultTime};
use rand::Rng;
use swarmform_core::Vec2;

/// One fault on one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What it does.
    pub kind: FaultKind,
    /// The robot.
    pub robot: u32,
    /// Start, s.
    pub start: f64,
    /// End, s (infinite for a crash).
    pub end: f64,
}

/// Every fault of `specs` for `n` robots under `seed`, in entry order, then
/// robot order. Random picks come from entry `i`'s own stream, so adding an
/// entry never changes what another picks.
pub fn resolve(specs: &[FaultSpec], n: usize, seed: u64) -> Vec<Fault> {
    let mut out = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        let mut rng = stream(seed, i as u32, Purpose::Faults);
        let mut robots: Vec<u32> = match &spec.robots {
            FaultRobots::List(l) => l.clone(),
            FaultRobots::All => (0..n as u32).collect(),
            FaultRobots::Random(c) => {
                // A partial Fisher-Yates shuffle: the first c of a seeded
                // permutation.
                let mut ids: Vec<u32> = (0..n as u32).collect();
                for k in 0..(*c).min(n) {
                    let j = rng.gen_range(k..n);
                    ids.swap(k, j);
                }
                ids.truncate(*c);
                ids
            }
        };
        robots.sort_unstable();
        robots.dedup();
        for robot in robots {
            let start = match spec.time {
                FaultTime::At(t) => t,
                FaultTime::Between(a, b) if b > a => rng.gen_range(a..=b),
                FaultTime::Between(a, _) => a,
            };
            out.push(Fault {
                kind: spec.kind,
                robot,
                start,
                end: start + spec.duration,
            });
        }
    }
    out
}

/// What the faults do to each robot at one instant.
#[derive(Debug, Clone, Default)]
pub struct Effects {
    /// Crashed (for good).
    pub crashed: Vec<bool>,
    /// Wheels held still.
    pub stalled: Vec<bool>,
    /// No GPS.
    pub gps_off: Vec<bool>,
    /// Offset added to GPS fixes, m.
    pub gps_bias: Vec<Vec2>,
    /// Factor on the slip variances.
    pub slip_factor: Vec<f64>,
}

impl Effects {
    /// No faults on `n` robots.
    pub fn none(n: usize) -> Self {
        Effects {
            crashed: vec![false; n],
            stalled: vec![false; n],
            gps_off: vec![false; n],
            gps_bias: vec![Vec2::ZERO; n],
            slip_factor: vec![1.0; n],
        }
    }

    /// The effects at time `t`; a crash, once started, stays.
    pub fn at(&mut self, faults: &[Fault], t: f64) {
        let n = self.crashed.len();
        let crashed = std::mem::take(&mut self.crashed);
        *self = Effects::none(n);
        self.crashed = crashed;
        for f in faults {
            let i = f.robot as usize;
            if i >= n || t < f.start || (t >= f.end && f.kind != FaultKind::Crash) {
                continue;
            }
            match f.kind {
                FaultKind::Crash => self.crashed[i] = true,
                FaultKind::Stall => self.stalled[i] = true,
                FaultKind::GpsOutage => self.gps_off[i] = true,
                FaultKind::GpsBias(b) => self.gps_bias[i] += b,
                FaultKind::SlipBurst(k) => self.slip_factor[i] *= k,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(robots: FaultRobots, time: FaultTime) -> FaultSpec {
        FaultSpec {
            kind: FaultKind::Crash,
            robots,
            time,
            duration: f64::INFINITY,
        }
    }

    #[test]
    fn random_picks_are_seeded_distinct_and_in_the_window() {
        let s = [spec(FaultRobots::Random(6), FaultTime::Between(10.0, 20.0))];
        let a = resolve(&s, 36, 7);
        assert_eq!(a, resolve(&s, 36, 7));
        assert_ne!(a, resolve(&s, 36, 8));
        assert_eq!(a.len(), 6);
        let mut ids: Vec<u32> = a.iter().map(|f| f.robot).collect();
        ids.dedup();
        assert_eq!(ids.len(), 6);
        assert!(a.iter().all(|f| (10.0..=20.0).contains(&f.start)));
    }

    #[test]
    fn windows_open_and_close_and_crashes_stay() {
        let faults = [
            Fault {
                kind: FaultKind::Stall,
                robot: 1,
                start: 5.0,
                end: 8.0,
            },
            Fault {
                kind: FaultKind::Crash,
                robot: 0,
                start: 6.0,
                end: f64::INFINITY,
            },
        ];
        let mut e = Effects::none(2);
        e.at(&faults, 4.0);
        assert!(!e.stalled[1] && !e.crashed[0]);
        e.at(&faults, 7.0);
        assert!(e.stalled[1] && e.crashed[0]);
        e.at(&faults, 9.0);
        assert!(!e.stalled[1] && e.crashed[0]);
    }
}
