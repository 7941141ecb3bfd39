//! A team of threads for many short parallel phases, as OpenMP runs them:
//! between phases the helpers spin instead of sleeping, so a phase starts
//! and ends without a wake-up. On our 2-core machine a hand-off to rayon's
//! pool and back costs 68-79 us, a quarter of a 1,000-agent ORCA step; a
//! spinning helper picks a phase up within a microsecond.
//!
//! The work is fixed when the team starts: [`Team::serve`] gives a helper
//! its closure, and each phase runs it once per helper with the helper's
//! index, while the caller of [`Team::run`] does share 0 itself. Data that
//! changes between phases lives behind a lock the work takes.
//!
//! Spinning burns the helper's core while the caller works alone; after
//! [`SPINS_BEFORE_YIELD`] idle rounds a helper yields its core between
//! checks, so a team left idle costs little.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// Idle rounds before a helper starts yielding between checks.
pub const SPINS_BEFORE_YIELD: u32 = 1 << 16;

/// The shared counters of a team of `members` threads (the caller included).
#[derive(Debug)]
pub struct Team {
    members: usize,
    phase: AtomicU64,
    done: AtomicUsize,
    stop: AtomicBool,
}

impl Team {
    /// A team of `members` threads, the caller of [`Team::run`] being one.
    pub fn new(members: usize) -> Team {
        Team {
            members: members.max(1),
            phase: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
        }
    }

    /// Threads in the team, the caller included.
    pub fn members(&self) -> usize {
        self.members
    }

    /// A helper's loop: runs `work(member)` once per phase until
    /// [`Team::stop`]. Run it on its own thread, once per member
    /// `1..members`.
    pub fn serve(&self, member: usize, work: impl Fn(usize)) {
        let mut seen = 0;
        loop {
            let mut idle = 0u32;
            let phase = loop {
                if self.stop.load(Ordering::Acquire) {
                    return;
                }
                let p = self.phase.load(Ordering::Acquire);
                if p != seen {
                    break p;
                }
                idle = idle.saturating_add(1);
                if idle < SPINS_BEFORE_YIELD {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            };
            seen = phase;
            // Counted even if the work panics, so the caller is not left
            // waiting; it then finds the team stopped.
            let _done = Done(self);
            work(member);
        }
    }

    /// One phase: every helper runs its work, the caller runs `mine` (share
    /// 0), and this returns once all have finished.
    pub fn run(&self, mine: impl FnOnce()) {
        self.done.store(0, Ordering::Release);
        self.phase.fetch_add(1, Ordering::AcqRel);
        mine();
        let mut idle = 0u32;
        while self.done.load(Ordering::Acquire) < self.members - 1 {
            assert!(
                !self.stop.load(Ordering::Acquire),
                "a team thread stopped or panicked during a phase"
            );
            idle = idle.saturating_add(1);
            if idle < SPINS_BEFORE_YIELD {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }

    /// Ends every helper's [`Team::serve`].
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Release);
    }
}

/// Counts a helper's phase as done when dropped; stops the team if the
/// helper is unwinding from a panic.
struct Done<'a>(&'a Team);

impl Drop for Done<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.stop();
        }
        self.0.done.fetch_add(1, Ordering::AcqRel);
    }
}

/// The index range of share `k` of `n` items split into `shares`
/// contiguous shares.
pub fn share(n: usize, shares: usize, k: usize) -> std::ops::Range<usize> {
    let size = n.div_ceil(shares.max(1));
    (k * size).min(n)..((k + 1) * size).min(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn every_phase_runs_every_share_once() {
        let team = Team::new(3);
        let n = 1000;
        let slots: Vec<Mutex<Vec<u64>>> = (0..3).map(|_| Mutex::new(Vec::new())).collect();
        let round = AtomicU64::new(0);
        std::thread::scope(|s| {
            for m in 1..3 {
                let (team, slots, round) = (&team, &slots, &round);
                s.spawn(move || {
                    team.serve(m, |m| {
                        let r = round.load(Ordering::Acquire);
                        slots[m]
                            .lock()
                            .unwrap()
                            .extend(share(n, 3, m).map(|i| r * 10_000 + i as u64));
                    })
                });
            }
            for r in 0..200u64 {
                round.store(r, Ordering::Release);
                team.run(|| {
                    slots[0]
                        .lock()
                        .unwrap()
                        .extend(share(n, 3, 0).map(|i| r * 10_000 + i as u64));
                });
                // After run returns, every share of this phase is in.
                let total: usize = slots.iter().map(|s| s.lock().unwrap().len()).sum();
                assert_eq!(total, (r as usize + 1) * n);
            }
            team.stop();
        });
        let mut all: Vec<u64> = slots
            .into_iter()
            .flat_map(|s| s.into_inner().unwrap())
            .collect();
        all.sort_unstable();
        let want: Vec<u64> = (0..200u64)
            .flat_map(|r| (0..n as u64).map(move |i| r * 10_000 + i))
            .collect();
        assert_eq!(all, want);
    }

    #[test]
    fn shares_cover_the_range() {
        for n in [0usize, 1, 7, 1000] {
            for k in 1..5 {
                let v: Vec<usize> = (0..k).flat_map(|j| share(n, k, j)).collect();
                assert_eq!(v, (0..n).collect::<Vec<_>>());
            }
        }
    }
}
