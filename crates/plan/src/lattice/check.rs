//! The last check of a plan: its waits can all be met.

use swarmform_core::{LatticeAssignment, Stage};

/// Checks that the waits can all be met: no robot waits, directly or
/// through others, for itself to move on.
///
/// Every robot goes through three stages at each index of its path, as
/// its holding protocol does (`Stage`): it reaches the index, turns there
/// toward its next leg (or needs no turn), and leaves it; then it reaches
/// the next. Its turn at index `k` waits for `turn_after[k]`, and leaving
/// `k` for `after[k + 1]` (it drives off only into a cell it may enter).
/// A wait for a robot's stage is met once that robot has got there. A
/// robot never leaves its last index, so a wait for that never is.
pub(super) fn acyclic(robots: &[LatticeAssignment]) -> Result<(), String> {
    const STAGES: usize = 3;
    let base: Vec<usize> = robots
        .iter()
        .scan(0, |acc, r| {
            let b = *acc;
            *acc += STAGES * r.path.len();
            Some(b)
        })
        .collect();
    let total: usize = robots.iter().map(|r| STAGES * r.path.len()).sum();
    let node = |i: usize, k: usize, stage: Stage| base[i] + STAGES * k + stage as usize;
    let mut indegree = vec![0u32; total];
    let mut next: Vec<Vec<usize>> = vec![Vec::new(); total];
    let mut edge = |from: usize, to: usize, indegree: &mut Vec<u32>| {
        next[from].push(to);
        indegree[to] += 1;
    };
    let stages = [Stage::Reached, Stage::Turned, Stage::Left];
    for (i, r) in robots.iter().enumerate() {
        let last = r.path.len().saturating_sub(1);
        for k in 0..r.path.len() {
            for s in stages.windows(2) {
                edge(node(i, k, s[0]), node(i, k, s[1]), &mut indegree);
            }
            if k < last {
                edge(
                    node(i, k, Stage::Left),
                    node(i, k + 1, Stage::Reached),
                    &mut indegree,
                );
            } else {
                // Never left: nothing ever frees it.
                indegree[node(i, k, Stage::Left)] += 1;
            }
            let turn = r.turn_after.get(k).into_iter().flatten();
            let leave = r.after.get(k + 1).into_iter().flatten();
            let waits = turn
                .map(|w| (w, Stage::Turned))
                .chain(leave.map(|w| (w, Stage::Left)));
            for (w, stage) in waits {
                let j = w.robot as usize;
                let (index, at) = w.progress();
                let index = (index as usize).min(robots[j].path.len().saturating_sub(1));
                edge(node(j, index, at), node(i, k, stage), &mut indegree);
            }
        }
    }
    let mut ready: Vec<usize> = (0..total).filter(|&v| indegree[v] == 0).collect();
    let mut seen = 0;
    while let Some(v) = ready.pop() {
        seen += 1;
        for &u in &next[v] {
            indegree[u] -= 1;
            if indegree[u] == 0 {
                ready.push(u);
            }
        }
    }
    // Every robot's leaving of its last index is never met.
    let never = robots.iter().filter(|r| !r.path.is_empty()).count();
    if seen + never == total {
        Ok(())
    } else {
        Err(format!(
            "{} stages wait in a cycle, or on a robot leaving its last cell",
            total - never - seen
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmform_core::{Reached, Vec2};

    /// A robot of three path points with these waits to enter each and to
    /// turn at each.
    fn robot(after: Vec<Vec<Reached>>, turn_after: Vec<Vec<Reached>>) -> LatticeAssignment {
        LatticeAssignment {
            path: vec![Vec2::ZERO, Vec2::new(0.0, 0.25), Vec2::new(0.0, 0.5)],
            after,
            turn_after,
            cell: 0.25,
            swarm: 2,
            seen: Vec::new(),
        }
    }

    fn at(robot: u32, index: u32, stage: Stage) -> Reached {
        Reached {
            robot,
            index,
            turned: stage == Stage::Turned,
            left: stage == Stage::Left,
        }
    }

    #[test]
    fn a_turn_after_anothers_turn_on_a_train_that_follows_it_can_be_met() {
        // Robot 1 turns at 1 once robot 0 has turned there; robot 0, behind
        // it in a train, drives off from 1 once robot 1 has left it (the
        // move onto the lattice with a turn margin). Taking a turn for
        // driving off, as this check did, found a cycle here.
        let none = || vec![Vec::new(); 3];
        let r0 = robot(vec![vec![], vec![], vec![at(1, 1, Stage::Left)]], none());
        let r1 = robot(none(), vec![vec![], vec![at(0, 1, Stage::Turned)], vec![]]);
        assert_eq!(acyclic(&[r0, r1]), Ok(()));
    }

    #[test]
    fn waits_that_close_a_cycle_or_wait_on_leaving_the_last_cell_are_refused() {
        let none = || vec![Vec::new(); 3];
        // Each turns at 1 only once the other has left it.
        let r0 = robot(none(), vec![vec![], vec![at(1, 1, Stage::Left)], vec![]]);
        let r1 = robot(none(), vec![vec![], vec![at(0, 1, Stage::Left)], vec![]]);
        assert!(acyclic(&[r0, r1.clone()]).is_err());
        // Robot 0 enters its second cell once robot 1 has left its last.
        let r0 = robot(vec![vec![], vec![at(1, 2, Stage::Left)], vec![]], none());
        let r1 = robot(none(), none());
        assert!(acyclic(&[r0.clone(), r1.clone()]).is_err());
        // Once it has turned there, it can.
        let r0 = robot(vec![vec![], vec![at(1, 2, Stage::Turned)], vec![]], none());
        assert_eq!(acyclic(&[r0, r1]), Ok(()));
    }
}
