//! Waits a robot may also find met by looking (rule S, ours, for a local
//! radio).
//!
//! On a local radio a robot may come to the cell where it waits only once
//! the robot it waits for has driven on out of radio range: that robot
//! announced the cell it reached while this one was still far behind,
//! and nobody in between carried the news (a swarm's stragglers then wait
//! for good). But this robot knows how far the other has got at least:
//! by news it heard of it earlier, or by its own entries (it entered its
//! cells only after robots that had waited for the other in turn: the
//! implications of `prune`). Where the other's way from that point to the
//! cell waited for lies within the range sensor's reach, a way seen empty
//! means the other has driven through it. The plan lists, for such waits,
//! the end of that way within reach ([`Sighting`]); the robot looks along
//! it while it stands waiting.

use super::prune::{self, Progress};
use swarmform_core::{LatticeAssignment, RobotId, Sighting, Stage};

/// Adds to every robot's plan the waits it may meet by looking: those on a
/// robot reaching an index whose cell before it lies within `reach` of
/// the cell where it waits, each with the end of that robot's path within
/// reach and the index its own entries imply that robot has reached.
/// Returns how many.
pub(super) fn add(robots: &mut [LatticeAssignment], reach: f64) -> usize {
    let table = prune::implied(robots);
    let mut found: Vec<Vec<Sighting>> = vec![Vec::new(); robots.len()];
    for (i, r) in robots.iter().enumerate() {
        let me = i as RobotId;
        let lists = r.after.iter().enumerate().map(|(m, l)| (m, l, false));
        let lists = lists.chain(r.turn_after.iter().enumerate().map(|(m, l)| (m, l, true)));
        for (m, list, turn) in lists {
            // Where it stands while it waits, and how far it has got.
            let (here, own): (usize, Progress) = match (turn, m) {
                (true, m) => (m, (m as u32, Stage::Reached)),
                (false, 0) => continue,
                (false, m) => (m - 1, (m as u32 - 1, Stage::Reached)),
            };
            let Some(&stand) = r.path.get(here) else {
                continue;
            };
            let through = prune::waited_for(&table, me, own);
            for w in list
                .iter()
                .filter(|w| w.robot != me && w.progress().1 == Stage::Reached)
            {
                let Some(other) = robots.get(w.robot as usize) else {
                    continue;
                };
                // The furthest the other is known to have got: by this
                // robot's own waits on it, or by those of the robots it
                // waited for (one level, as `prune`).
                let best = through
                    .iter()
                    .filter_map(|&(v, p)| prune::implied_progress(&table, v, p, w.robot))
                    .max();
                let implied = best.map_or(0, |(k, _)| k);
                if (implied, Stage::Reached) >= w.progress() {
                    continue;
                }
                // The end of its path within reach: from the last point
                // out of reach on (never before what is implied).
                let Some(way) = other.path.get(..=w.index as usize) else {
                    continue;
                };
                let from = way
                    .iter()
                    .rposition(|q| q.dist(stand) > reach + 1e-9)
                    .map_or(0, |k| k + 1)
                    .max(implied as usize);
                if from + 2 > way.len() {
                    continue;
                }
                found[i].push(Sighting {
                    at: m as u32,
                    turn,
                    wait: *w,
                    implied,
                    from: from as u32,
                    route: way[from..].to_vec(),
                });
            }
        }
    }
    let mut n = 0;
    for (r, seen) in robots.iter_mut().zip(found) {
        n += seen.len();
        r.seen = seen;
    }
    n
}
