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
use swarmform_core::{LatticeAssignment, Reached, RobotId, Sighting, Stage, Vec2};

/// How far short of the cell a robot is waited for to reach looking along
/// its way stops, m: that robot may stand there for good (the cell may be
/// its target), at the edge of the range sensor's reach. Seen nowhere
/// before, it is within this and the looking robot's estimate's error of
/// the cell's centre: about as near as reaching the cell by its own
/// estimate (half of epsilon, and that estimate's error) puts it.
pub(super) const SIGHT_SHORT_M: f64 = 0.03;

/// How far past the centre of a cell a robot is waited for to have left
/// (driving on, rule H5) looking along its way stops, m: seen nowhere
/// before, it is at least this less the looking robot's estimate's error
/// past the centre, about where leaving the cell by its own estimate
/// (half of epsilon past it) puts it.
pub(super) const SIGHT_PAST_M: f64 = 0.05;

/// Adds to every robot's plan the waits it may meet by looking: those on a
/// robot reaching an index, or turning there or leaving it, whose last leg up
/// to where looking stops ([`SIGHT_SHORT_M`], [`SIGHT_PAST_M`]) lies
/// within `reach` of the cell where it waits, each with the end of that
/// robot's way within reach and the index its own entries imply that
/// robot has reached. Returns how many.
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
            for w in list.iter().filter(|w| w.robot != me) {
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
                if best.is_some_and(|p| p >= w.progress()) {
                    continue;
                }
                let implied = best.map_or(0, |(k, _)| k);
                let Some(way) = way_to(&other.path, w) else {
                    continue;
                };
                // The end of its way within reach: from the last point out
                // of reach on (never before what is implied).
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

/// The path of the robot waited for in `w` up to where looking along it
/// stops: [`SIGHT_SHORT_M`] short of the cell it is waited for to reach,
/// or, waited for to have turned at a cell or left it driving on,
/// [`SIGHT_PAST_M`] past that cell's centre on its next leg.
fn way_to(path: &[Vec2], w: &Reached) -> Option<Vec<Vec2>> {
    let j = w.index as usize;
    // Turned there: seen gone past it on its next leg, it has left it, so
    // turned before.
    let on = w.progress().1 != Stage::Reached;
    let (a, b) = if on {
        (*path.get(j)?, *path.get(j + 1)?)
    } else {
        (*path.get(j.checked_sub(1)?)?, *path.get(j)?)
    };
    let leg = b - a;
    let len = leg.norm();
    if len <= SIGHT_SHORT_M.max(SIGHT_PAST_M) {
        return None;
    }
    let (mut way, end) = if on {
        (path[..=j].to_vec(), a + leg * (SIGHT_PAST_M / len))
    } else {
        (path[..j].to_vec(), b - leg * (SIGHT_SHORT_M / len))
    };
    way.push(end);
    Some(way)
}
