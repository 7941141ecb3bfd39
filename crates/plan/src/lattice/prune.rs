//! Waits that other waits already imply, dropped.
//!
//! A robot that waits for robot `k` to get to some point of its path also
//! knows, when it hears that, everything `k` had to wait for to get there:
//! `k` could not have entered its cells without it. So a wait that another
//! wait of the same moment, or the robot's own earlier entries, already
//! imply is dropped. Safety does not depend on it (the fact waited for is
//! true either way); it spares messages and, with a local radio, spares a
//! robot waiting to hear of a robot that has long left its range (a move
//! near the shift's start waited for robots that had left the start area).
//! One level of implication is followed: a wait's own robot's entry
//! conditions, not theirs in turn.

use std::collections::BTreeMap;
use swarmform_core::{LatticeAssignment, Reached, RobotId, Stage};

/// Progress along a path: an index and the stage there.
pub(super) type Progress = (u32, Stage);

/// For one robot, for every robot it ever waits for before entering a
/// cell, the entries (path index, furthest progress waited for up to that
/// index), in path order.
type Waits = BTreeMap<RobotId, Vec<(u32, Progress)>>;

/// [`Waits`] of every robot.
pub(super) type Implied = Vec<Waits>;

pub(super) fn implied(robots: &[LatticeAssignment]) -> Implied {
    robots
        .iter()
        .map(|r| {
            let mut by = Waits::new();
            for (m, conds) in r.after.iter().enumerate() {
                for w in conds {
                    let list = by.entry(w.robot).or_default();
                    let best = list
                        .last()
                        .map_or(w.progress(), |&(_, p)| p.max(w.progress()));
                    list.push((m as u32, best));
                }
            }
            by
        })
        .collect()
}

/// The furthest progress of robot `b` that robot `k`, got as far as `at`,
/// must have found on the way (it entered every cell up to `at`'s index,
/// and, having left it, holds the next one): `at` itself for `b = k`.
pub(super) fn implied_progress(
    table: &Implied,
    k: RobotId,
    at: Progress,
    b: RobotId,
) -> Option<Progress> {
    if k == b {
        return Some(at);
    }
    let limit = at.0 + u32::from(at.1 == Stage::Left);
    let list = table.get(k as usize)?.get(&b)?;
    let n = list.partition_point(|&(m, _)| m <= limit);
    n.checked_sub(1).map(|i| list[i].1)
}

/// The robots `k`, got as far as `at`, waited for on the way, each with
/// the furthest progress waited for.
pub(super) fn waited_for(table: &Implied, k: RobotId, at: Progress) -> Vec<(RobotId, Progress)> {
    table.get(k as usize).map_or_else(Vec::new, |by| {
        by.keys()
            .filter_map(|&v| implied_progress(table, k, at, v).map(|p| (v, p)))
            .collect()
    })
}

/// Whether robot `k`, got as far as `at`, must have found `w` true on the
/// way.
fn implies(table: &Implied, k: RobotId, at: Progress, w: &Reached) -> bool {
    implied_progress(table, k, at, w.robot).is_some_and(|p| p >= w.progress())
}

/// Drops, from every robot's waits, those implied by another wait of the
/// same list or by the robot's own entries before; returns how many.
pub(super) fn prune(robots: &mut [LatticeAssignment]) -> usize {
    let table = implied(robots);
    let mut dropped = 0;
    for (i, r) in robots.iter_mut().enumerate() {
        let me = i as RobotId;
        let lists = r
            .after
            .iter_mut()
            .enumerate()
            .map(|(m, l)| (m, l, false))
            .chain(
                r.turn_after
                    .iter_mut()
                    .enumerate()
                    .map(|(m, l)| (m, l, true)),
            );
        for (m, list, turn) in lists {
            // Its own entries so far: before entering `m`, every cell
            // before it; before turning at `m`, `m` itself.
            let own = match (turn, m) {
                (true, m) => Some((m as u32, Stage::Reached)),
                (false, 0) => None,
                (false, m) => Some((m as u32 - 1, Stage::Reached)),
            };
            let mut keep = vec![true; list.len()];
            for a in 0..list.len() {
                let w = list[a];
                let by_own = own.is_some_and(|at| w.robot != me && implies(&table, me, at, &w));
                let by_other = (0..list.len()).any(|b| {
                    b != a && keep[b] && {
                        let v = list[b];
                        (v.robot != w.robot || v.progress() > w.progress())
                            && implies(&table, v.robot, v.progress(), &w)
                    }
                });
                if by_own || by_other {
                    keep[a] = false;
                    dropped += 1;
                }
            }
            let mut k = 0;
            list.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
    }
    dropped
}
