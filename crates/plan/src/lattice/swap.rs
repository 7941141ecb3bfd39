//! Fast paths for large swarms: target swapping (TSWAP; Okumura and
//! Défago, "Solving simultaneously target assignment and path planning
//! efficiently with time-independent execution", Artificial Intelligence,
//! 2023), in the steps our robots can execute.
//!
//! Every robot starts with a target of the bottleneck assignment and, step
//! by step, moves toward it along a shortest lattice path. When the next
//! cell is held by a robot already on its own target, the two trade
//! targets (the unlabeled robots fill the same cells either way); when a
//! chain of robots each wants the next one's cell and the last wants the
//! first's, the chain passes its targets back by one, so that each takes
//! the target of the robot behind it. Neither trade lengthens the sum of
//! the distances left; a rotation shortens it.
//!
//! Robots move one at a time in order of the distance they have left, the
//! farthest first, into a free cell or one whose robot has moved out in
//! this step (a train moves as one: the plan has following moves, which
//! the robots execute by waiting, per cell, for the robot ahead to have
//! reached its next cell, or, on a straight line, to have left). Of two
//! shortest next cells a robot takes a free one, keeping its heading where
//! it can. (Allowing only cells free as the step began, as the flow's
//! alternating steps do, livelocked: 400 robots went on trading targets
//! in a packed chevron with nobody moving for steps on end.)
//!
//! Time and memory per step are linear in the robots (distances are
//! Manhattan on an open lattice, breadth-first tables per target
//! otherwise). Measured on the square-to-chevron swarms (`scripts/swarm.py`)
//! it is fast and far from the bound: 144, 400 and 1,024 robots in 0.01,
//! 0.06 and 0.9 s at 52, 139 and 366 moves against bounds of 21, 30 and
//! 72 (the flow: 24, 37 and 76, in 0.2, 2.4 and 3 s), and 4,096 robots
//! were not all in after 1,280 steps.

use super::flow::Steps;
use super::grid::{Cell, Grid, FAR};

const NONE: u32 = u32::MAX;

/// Lattice distances to the targets.
struct Distances<'a> {
    grid: &'a Grid,
    targets: &'a [Cell],
    /// Per target, its breadth-first table (only on a lattice with
    /// obstacles; filled on first use).
    tables: Vec<Option<Vec<u32>>>,
    open: bool,
}

impl Distances<'_> {
    fn to(&mut self, target: usize, from: Cell) -> u32 {
        if self.open {
            return self.grid.manhattan(from, self.targets[target]);
        }
        let (grid, g) = (self.grid, self.targets[target]);
        self.tables[target].get_or_insert_with(|| grid.distances_to(&[g]))[from as usize]
    }
}

/// The plan's state between steps.
struct State<'a> {
    grid: &'a Grid,
    dist: Distances<'a>,
    /// Cell of every robot.
    at: Vec<Cell>,
    /// Target index of every robot.
    goal: Vec<usize>,
    /// Robot on every cell at the start of the step.
    on: Vec<u32>,
    /// The direction (cell index difference) of every robot's last move.
    heading: Vec<i64>,
    /// Per robot, the walk that last visited it in deadlock search.
    seen: Vec<u32>,
}

impl State<'_> {
    fn done(&self, i: usize) -> bool {
        self.at[i] == self.dist.targets[self.goal[i]]
    }

    /// The next cell on a shortest path from robot `i`'s cell to its
    /// target: a free one where `free` allows, the robot's own heading
    /// first; `None` on its target.
    fn next(&mut self, i: usize, free: impl Fn(Cell) -> bool) -> Option<Cell> {
        let v = self.at[i];
        let d = self.dist.to(self.goal[i], v);
        if d == 0 || d == FAR {
            return None;
        }
        let mut best: Option<(bool, bool, Cell)> = None;
        let grid = self.grid;
        for u in grid.neighbours(v) {
            if self.dist.to(self.goal[i], u) + 1 != d {
                continue;
            }
            let key = (free(u), i64::from(u) - i64::from(v) == self.heading[i], u);
            let better = match best {
                None => true,
                Some((f, h, _)) => (key.0, key.1) > (f, h),
            };
            if better {
                best = Some(key);
            }
        }
        best.map(|b| b.2)
    }

    /// The robot on `cell`, if any.
    fn holder(&self, cell: Option<Cell>) -> Option<usize> {
        let r = self.on[cell? as usize];
        (r != NONE).then_some(r as usize)
    }

    /// Robot `k`'s next cell, where every candidate is held.
    fn next_held(&mut self, k: usize) -> Option<Cell> {
        let on = std::mem::take(&mut self.on);
        let next = self.next(k, |u| on[u as usize] == NONE);
        self.on = on;
        next.filter(|&u| self.on[u as usize] != NONE)
    }

    /// Follows the held next cells from robot `i`; if they close into a
    /// ring, passes the ring's targets back by one (each takes the target
    /// of the robot behind it). `walk` numbers this search: a robot seen
    /// by an earlier one this step has no ring ahead of it.
    fn unring(&mut self, i: usize, released: &[bool], walk: u32) {
        let mut chain: Vec<usize> = vec![i];
        self.seen[i] = walk;
        let mut k = i;
        loop {
            let next = self.next_held(k);
            let Some(j) = self.holder(next) else { return };
            if self.done(j) || !released[j] {
                return;
            }
            if self.seen[j] == walk {
                let from = chain.iter().position(|&r| r == j).unwrap_or(0);
                let ring = &chain[from..];
                let last = self.goal[ring[ring.len() - 1]];
                for w in (1..ring.len()).rev() {
                    self.goal[ring[w]] = self.goal[ring[w - 1]];
                }
                self.goal[ring[0]] = last;
                return;
            }
            if self.seen[j] != 0 {
                return;
            }
            self.seen[j] = walk;
            chain.push(j);
            k = j;
        }
    }
}

/// Paths from `starts` onto `targets`, starting from the assignment
/// `goal` (robot `i` heads for `targets[goal[i]]` until it trades), the
/// robot on `starts[i]` leaving no earlier than step `release[i]`; `None`
/// if the robots are not all on targets within `max_steps` steps.
pub fn plan(
    grid: &Grid,
    starts: &[Cell],
    release: &[u32],
    targets: &[Cell],
    goal: Vec<usize>,
    max_steps: u32,
) -> Option<Steps> {
    let n = starts.len();
    let mut s = State {
        grid,
        dist: Distances {
            grid,
            targets,
            tables: vec![None; targets.len()],
            open: grid.open(),
        },
        at: starts.to_vec(),
        goal,
        on: vec![NONE; grid.len()],
        heading: vec![0; n],
        seen: vec![0; n],
    };
    for (i, &c) in starts.iter().enumerate() {
        s.on[c as usize] = i as u32;
    }
    let mut steps: Steps = vec![s.at.clone()];
    let mut order: Vec<usize> = (0..n).collect();
    let mut walk = 0u32;
    for t in 0..max_steps {
        if (0..n).all(|i| s.done(i)) {
            return Some(steps);
        }
        let released: Vec<bool> = (0..n)
            .map(|i| release.get(i).is_none_or(|&r| t >= r))
            .collect();
        // The farthest first.
        let left: Vec<u32> = (0..n).map(|i| s.dist.to(s.goal[i], s.at[i])).collect();
        order.sort_by_key(|&i| (std::cmp::Reverse(left[i]), i));
        s.seen.fill(0);
        for &i in &order {
            if !released[i] || s.done(i) {
                continue;
            }
            let next = s.next_held(i);
            let Some(j) = s.holder(next) else { continue };
            if s.done(j) {
                // It sits on its target in the way: trade targets.
                s.goal.swap(i, j);
            } else if s.seen[i] == 0 {
                walk += 1;
                s.unring(i, &released, walk);
            }
        }
        // Moves, one robot at a time, into cells free now.
        for &i in &order {
            if !released[i] || s.done(i) {
                continue;
            }
            let on = std::mem::take(&mut s.on);
            let free = |u: Cell| on[u as usize] == NONE;
            let next = s.next(i, free).filter(|&u| free(u));
            s.on = on;
            let Some(u) = next else { continue };
            let v = s.at[i];
            s.heading[i] = i64::from(u) - i64::from(v);
            s.at[i] = u;
            s.on[v as usize] = NONE;
            s.on[u as usize] = i as u32;
        }
        steps.push(s.at.clone());
    }
    (0..n).all(|i| s.done(i)).then_some(steps)
}
