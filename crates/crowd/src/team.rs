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
//! [`SPINS_BEFORE_YIELD`] rounds (about a millisecond) a waiting thread
//! yields its core between checks, so a team left idle costs little. Each
//! thread is pinned to its own core ([`pin`]): spinning threads that share
//! one wait out each other's spinning.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// Idle rounds (13 ns each on our machine) a waiting thread spins before
/// it starts yielding its core between checks: about a millisecond, long
/// enough to bridge the serial part of a step.
pub const SPINS_BEFORE_YIELD: u32 = 1 << 16;

/// Waits until `ready()`: spins, then yields between checks.
fn wait_until(mut ready: impl FnMut() -> bool) {
    let mut rounds = 0u32;
    while !ready() {
        rounds = rounds.saturating_add(1);
        if rounds < SPINS_BEFORE_YIELD {
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

/// Pins the calling thread to core `member` modulo the cores there are
/// (Linux; elsewhere, and on any error, nothing happens). Two spinning team
/// threads left on one core wait out each other's spinning: on our 2-core
/// machine, unpinned, about one run in eight took seven times as long.
/// Returns the thread's previous core set, for [`unpin`].
#[cfg(target_os = "linux")]
pub fn pin(member: usize) -> Option<libc::cpu_set_t> {
    // SAFETY: cpu_set_t is plain data; the calls get valid pointers and
    // the set's true size, and only affect this thread (pid 0).
    unsafe {
        let mut old: libc::cpu_set_t = std::mem::zeroed();
        let size = std::mem::size_of::<libc::cpu_set_t>();
        if libc::sched_getaffinity(0, size, &mut old) != 0 {
            return None;
        }
        let cores: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &old))
            .collect();
        if cores.len() < 2 {
            return None;
        }
        let mut one: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cores[member % cores.len()], &mut one);
        (libc::sched_setaffinity(0, size, &one) == 0).then_some(old)
    }
}

/// Gives the calling thread back the core set [`pin`] returned.
#[cfg(target_os = "linux")]
pub fn unpin(old: Option<libc::cpu_set_t>) {
    if let Some(old) = old {
        // SAFETY: as in `pin`.
        unsafe {
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &old);
        }
    }
}

/// Elsewhere: no pinning.
#[cfg(not(target_os = "linux"))]
pub fn pin(_member: usize) -> Option<()> {
    None
}

/// Elsewhere: no pinning.
#[cfg(not(target_os = "linux"))]
pub fn unpin(_old: Option<()>) {}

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
            wait_until(|| {
                self.stop.load(Ordering::Acquire) || self.phase.load(Ordering::Acquire) != seen
            });
            if self.stop.load(Ordering::Acquire) {
                return;
            }
            seen = self.phase.load(Ordering::Acquire);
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
        wait_until(|| {
            assert!(
                !self.stop.load(Ordering::Acquire),
                "a team thread stopped or panicked during a phase"
            );
            self.done.load(Ordering::Acquire) == self.members - 1
        });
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
