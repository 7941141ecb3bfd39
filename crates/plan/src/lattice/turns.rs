//! Turns on the spot on the lattice, ordered between neighbours.

use super::grid::{Cell, Grid};
use super::{onto, schedule};
use std::collections::HashMap;
use swarmform_core::{Reached, Vec2};

/// Turns on the spot on the lattice, ordered between neighbours: two
/// robots on neighbouring cells both turning at once leave each other
/// `cell - 2 r` (2.5 cm for the Burger on 0.25 m cells), less than a
/// stop's error plus an estimate's. Of two turns on 4-neighbouring cells,
/// the one whose robot leaves later in the plan (then the one further
/// back in a train that leaves in one step, then the one on the cell of
/// colour 1 of the checkerboard) waits until the other robot has turned
/// (or left its cell).
pub(super) struct Turns {
    /// Per robot, per route index, the robots to wait for and the route
    /// index at which each has left.
    waits: Vec<Vec<Vec<(u32, u32)>>>,
}

impl Turns {
    /// `shifts`: each robot's shift onto the lattice; `chains`: whether
    /// a robot may enter a cell in the step its occupant leaves.
    pub(super) fn of(
        routes: &[schedule::Route],
        grid: &Grid,
        shifts: &[Vec2],
        chains: bool,
    ) -> Turns {
        let dir = |a: Cell, b: Cell| {
            let ((ax, ay), (bx, by)) = (grid.coords(a), grid.coords(b));
            (bx - ax, by - ay)
        };
        // Heading when the robot arrives on the lattice: along its last
        // leg onto it (y, else x), or as deployed (unknown: assume a turn).
        let arrive = |shift: Vec2| {
            if shift.y != 0.0 {
                Some((0, 1))
            } else if shift.x != 0.0 {
                Some((1, 0))
            } else {
                None
            }
        };
        let parallel = |a: (i32, i32), b: (i32, i32)| a.0 * b.1 == a.1 * b.0;
        // Every turn: (cell, robot, route index, entered, left).
        let mut at_cell: HashMap<Cell, Vec<(u32, u32, u32, u32)>> = HashMap::new();
        for (i, r) in routes.iter().enumerate() {
            for k in 0..r.cells.len().saturating_sub(1) {
                let out = dir(r.cells[k], r.cells[k + 1]);
                let came = if k == 0 {
                    shifts.get(i).and_then(|&s| arrive(s))
                } else {
                    Some(dir(r.cells[k - 1], r.cells[k]))
                };
                if came.is_some_and(|c| parallel(c, out)) {
                    continue;
                }
                at_cell.entry(r.cells[k]).or_default().push((
                    i as u32,
                    k as u32,
                    r.enter[k],
                    r.enter[k + 1],
                ));
            }
        }
        // With following, two robots may leave neighbouring cells in one
        // step (paper-l with target swapping's paths, seed 65: two robots
        // of one column turning toward the same side at once, 0.2 m apart,
        // touched; before, neither waited). Of two such turns, the one
        // nearer the head of its train (the robots that drive off in that
        // step each into the cell the one ahead leaves) turns first, then
        // the one on a cell of colour 0 of the checkerboard, so that a row
        // side by side turns in two waves, not one robot after another.
        // A robot's turn waits only for turns before it in this order and
        // its departure only for departures nearer the head, so no wait
        // closes a cycle, even where having turned is taken for having
        // driven off (a robot that need not turn there, `check::acyclic`).
        // With alternating steps neighbouring cells are left in different
        // steps: the step alone orders them.
        let leaving: HashMap<(Cell, u32), (usize, usize)> = if chains {
            routes
                .iter()
                .enumerate()
                .flat_map(|(i, r)| {
                    (1..r.cells.len()).map(move |k| ((r.cells[k - 1], r.enter[k]), (i, k - 1)))
                })
                .collect()
        } else {
            HashMap::new()
        };
        let colour = |c: Cell| {
            let (x, y) = grid.coords(c);
            (x + y).rem_euclid(2)
        };
        // Robot i's place in the train that leaves with it from route
        // index k: how many robots ahead of it leave in that step, each
        // from the cell the one behind it enters.
        let depth = |i: usize, k: usize| {
            let (mut at, mut d) = ((i, k), 0u32);
            while let Some(&ahead) =
                leaving.get(&(routes[at.0].cells[at.1 + 1], routes[at.0].enter[at.1 + 1]))
            {
                if d as usize > routes.len() {
                    break;
                }
                (at, d) = (ahead, d + 1);
            }
            d
        };
        let mut waits: Vec<Vec<Vec<(u32, u32)>>> = routes
            .iter()
            .map(|r| vec![Vec::new(); r.cells.len()])
            .collect();
        let mut cells: Vec<&Cell> = at_cell.keys().collect();
        cells.sort_unstable();
        for &c in cells {
            for &(i, k, _, l1) in &at_cell[&c] {
                let d1 = (depth(i as usize, k as usize), colour(c));
                for n in grid.beside(c) {
                    for &(j, kj, _, l2) in at_cell.get(&n).map_or(&[][..], Vec::as_slice) {
                        let d2 = (depth(j as usize, kj as usize), colour(n));
                        if (l2, d2, j) < (l1, d1, i) {
                            waits[i as usize][k as usize].push((j, kj));
                        }
                    }
                }
            }
        }
        Turns { waits }
    }

    /// Robot `i`'s waits for turning at route index `k`, as path indices.
    pub(super) fn waits(&self, i: usize, k: usize) -> impl Iterator<Item = Reached> + '_ {
        self.waits[i][k].iter().map(|&(robot, index)| Reached {
            robot,
            index: index + onto::ON_LATTICE,
            turned: true,
            left: false,
        })
    }
}
