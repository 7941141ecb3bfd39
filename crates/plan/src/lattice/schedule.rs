//! A timed plan on the lattice and the order it implies.
//!
//! A plan is every robot's cell at every step. Because the robots are
//! unlabeled, two robots trading cells head-on, or a ring of robots each
//! moving into the next one's cell, can be replaced by all of them
//! waiting: the same cells are filled afterwards, only by other robots.
//! [`uncycle`] does that, so every step's moves are chains, each robot
//! entering a cell the one ahead of it leaves.
//!
//! [`order`] then forgets the clock: for every cell, the robots that
//! pass through it in the plan's order. A robot may enter a cell once the
//! robot before it there has reached its next cell; that is the whole of
//! the plan the robots keep (an action dependency graph, Hönig et al.,
//! "Persistent and Robust Execution of MAPF Schedules in Warehouses",
//! 2019), and it cannot deadlock, because every wait points to an earlier
//! step, or within one step to the robot ahead in a chain.

use super::flow::Steps;
use super::grid::{Cell, Grid, FAR};
use swarmform_core::Reached;

/// Replaces every ring of moves (two robots swapping included) by waits,
/// step by step, handing the robots' later moves on so that the same
/// cells stay filled at every step.
pub fn uncycle(steps: &mut Steps, cells: usize) {
    let n = steps.first().map_or(0, Vec::len);
    let mut at = vec![FAR; cells];
    let mut on_ring = vec![false; n];
    for t in 0..steps.len().saturating_sub(1) {
        for (i, &v) in steps[t].iter().enumerate() {
            at[v as usize] = i as u32;
        }
        on_ring.fill(false);
        let mut any = false;
        for i in 0..n {
            if on_ring[i] || steps[t + 1][i] == steps[t][i] {
                continue;
            }
            // Follow the chain: the robot whose cell robot i moves into.
            let mut j = i;
            let ring = loop {
                let k = at[steps[t + 1][j] as usize];
                if k == FAR || steps[t + 1][k as usize] == steps[t][k as usize] {
                    break false;
                }
                j = k as usize;
                if j == i {
                    break true;
                }
                if on_ring[j] {
                    break false;
                }
            };
            if ring {
                let mut j = i;
                loop {
                    on_ring[j] = true;
                    j = at[steps[t + 1][j] as usize] as usize;
                    if j == i {
                        break;
                    }
                }
                any = true;
            }
        }
        if any {
            // Every robot on a ring stays; from t + 1 on it takes over the
            // moves of the robot that was to arrive in its cell.
            let later: Vec<Vec<Cell>> = steps[t + 1..].to_vec();
            let mut take = (0..n).collect::<Vec<usize>>();
            for i in 0..n {
                if on_ring[i] {
                    let into = steps[t][i];
                    // The ring member that was to move into `into`.
                    if let Some(p) = (0..n).find(|&p| on_ring[p] && steps[t + 1][p] == into) {
                        take[i] = p;
                    }
                }
            }
            for (s, row) in later.iter().enumerate() {
                for i in 0..n {
                    steps[t + 1 + s][i] = row[take[i]];
                }
            }
        }
        for &v in &steps[t] {
            at[v as usize] = FAR;
        }
    }
}

/// Checks a plan: every move to a free neighbour or a wait, no two
/// robots in a cell at once, no two trading cells, no ring of moves.
pub fn check(steps: &Steps, grid: &Grid) -> Result<(), String> {
    let n = steps.first().map_or(0, Vec::len);
    let mut at = vec![FAR; grid.len()];
    for (t, row) in steps.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            // A cell one way out holds only the robot that started there
            // (no robot may move into it).
            if grid.blocked(v) && !(grid.one_way_out(v) && steps[0][i] == v) {
                return Err(format!("robot {i} in a blocked cell at step {t}"));
            }
            if at[v as usize] != FAR {
                return Err(format!(
                    "robots {} and {i} share a cell at step {t}",
                    at[v as usize]
                ));
            }
            at[v as usize] = i as u32;
        }
        if let Some(next) = steps.get(t + 1) {
            for i in 0..n {
                let (a, b) = (row[i], next[i]);
                if a != b && !grid.neighbours(a).any(|u| u == b) {
                    return Err(format!("robot {i} jumps at step {t}"));
                }
                // Entering an occupied cell: the robot there must be
                // leaving, and not in a ring back to here.
                let mut j = at[b as usize];
                let mut hops = 0;
                while a != b && j != FAR && j as usize != i {
                    let (ja, jb) = (row[j as usize], next[j as usize]);
                    if ja == jb {
                        return Err(format!("robot {i} enters robot {j}'s cell at step {t}"));
                    }
                    hops += 1;
                    if hops > n {
                        break;
                    }
                    j = at[jb as usize];
                }
                if a != b && j as usize == i {
                    return Err(format!("robot {i} moves in a ring at step {t}"));
                }
            }
        }
        for &v in row {
            at[v as usize] = FAR;
        }
    }
    Ok(())
}

/// A robot's cells with the waits left out, and the step it enters each.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// Cells in order.
    pub cells: Vec<Cell>,
    /// Step at which it enters `cells[k]` (0 for the first).
    pub enter: Vec<u32>,
}

/// Every robot's route.
pub fn routes(steps: &Steps) -> Vec<Route> {
    let n = steps.first().map_or(0, Vec::len);
    (0..n)
        .map(|i| {
            let mut r = Route {
                cells: vec![steps[0][i]],
                enter: vec![0],
            };
            for (t, row) in steps.iter().enumerate().skip(1) {
                if row[i] != *r.cells.last().unwrap_or(&FAR) {
                    r.cells.push(row[i]);
                    r.enter.push(t as u32);
                }
            }
            r
        })
        .collect()
}

/// For every robot and every cell of its route, the robot that passed
/// through that cell just before it, and the index into that robot's
/// route at which it had left: reached its next cell, or, where it drove
/// out of the cell the way this robot drives in (one behind the other on
/// a line), only left it (rule H5, with `follow`). `offset` is added to
/// every index (the executed path may start before the route does).
pub fn order(routes: &[Route], grid: &Grid, offset: u32, follow: bool) -> Vec<Vec<Vec<Reached>>> {
    // Visits of every cell: (entry step, robot, index in its route).
    let mut visits: Vec<Vec<(u32, u32, u32)>> = vec![Vec::new(); grid.len()];
    for (i, r) in routes.iter().enumerate() {
        for (k, (&v, &t)) in r.cells.iter().zip(&r.enter).enumerate() {
            visits[v as usize].push((t, i as u32, k as u32));
        }
    }
    let mut after: Vec<Vec<Vec<Reached>>> = routes
        .iter()
        .map(|r| vec![Vec::new(); r.cells.len()])
        .collect();
    let step = |r: &Route, k: usize| r.cells.get(k + 1).map(|&b| grid_step(grid, r.cells[k], b));
    for list in &mut visits {
        list.sort_unstable();
        for w in list.windows(2) {
            let (_, j, kj) = w[0];
            let (_, i, ki) = w[1];
            let out = step(&routes[j as usize], kj as usize);
            let into = (ki as usize)
                .checked_sub(1)
                .and_then(|k| step(&routes[i as usize], k));
            let behind = follow && out.is_some() && out == into;
            after[i as usize][ki as usize].push(Reached {
                robot: j,
                index: kj + offset + u32::from(!behind),
                turned: false,
                left: behind,
            });
        }
    }
    after
}

/// Who is where at every step: `occ[t * cells + v]`, or [`FAR`].
fn occupancy(steps: &Steps, cells: usize) -> Vec<u32> {
    let mut occ = vec![FAR; steps.len() * cells];
    for (t, row) in steps.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            occ[t * cells + v as usize] = i as u32;
        }
    }
    occ
}

/// The lattice step from `a` to `b`, in cells.
fn grid_step(grid: &Grid, a: Cell, b: Cell) -> (i32, i32) {
    let ((ax, ay), (bx, by)) = (grid.coords(a), grid.coords(b));
    (bx - ax, by - ay)
}

/// Turns a robot's corners the other way round wherever that saves it a
/// turn on the spot and the other corner cell stays free meanwhile
/// (nobody there from the step before it would enter to the step after
/// it would leave), until no corner can be turned so. Every cell a robot
/// enters stays empty the step before, as before, and the other corner has
/// the same colour on the checkerboard, so an alternating plan stays
/// alternating; the makespan and every robot's number of moves do not
/// change. Returns how many turns were saved.
pub fn straighten(steps: &mut Steps, grid: &Grid) -> usize {
    let n = steps.first().map_or(0, Vec::len);
    let horizon = steps.len();
    if horizon < 3 {
        return 0;
    }
    let cells = grid.len();
    let mut occ = occupancy(steps, cells);
    let step = |a: Cell, b: Cell| grid_step(grid, a, b);
    let mut saved = 0;
    loop {
        let mut changed = false;
        for i in 0..n {
            // The robot's moves: (step index, from, to).
            let moves: Vec<(usize, Cell, Cell)> = steps
                .windows(2)
                .enumerate()
                .filter(|(_, w)| w[0][i] != w[1][i])
                .map(|(t, w)| (t, w[0][i], w[1][i]))
                .collect();
            for m in 1..moves.len() {
                let (t1, a, b) = moves[m - 1];
                let (t2, _, c) = moves[m];
                let (d1, d2) = (step(a, b), step(b, c));
                if d1 == d2 || d1 == (-d2.0, -d2.1) {
                    continue;
                }
                if grid.one_way_out(a) {
                    // Its ways out of a cell one way out are the only ones.
                    continue;
                }
                let (ax, ay) = grid.coords(a);
                let Some(other) = grid.index((ax + d2.0, ay + d2.1)) else {
                    continue;
                };
                if grid.blocked(other) || grid.dead_end(other) {
                    continue;
                }
                let before = (m >= 2).then(|| step(moves[m - 2].1, moves[m - 2].2));
                let after = moves.get(m + 1).map(|&(_, x, y)| step(x, y));
                let turns = |first: (i32, i32), second: (i32, i32)| {
                    usize::from(before.is_some_and(|p| p != first))
                        + usize::from(after.is_some_and(|q| q != second))
                };
                if turns(d2, d1) >= turns(d1, d2) {
                    continue;
                }
                // The other corner must be empty from the step before the
                // robot would enter it to the step after it would leave.
                let free = (t1..=(t2 + 1).min(horizon - 1))
                    .all(|t| occ[t * cells + other as usize] == FAR);
                if !free {
                    continue;
                }
                for t in t1 + 1..=t2 {
                    occ[t * cells + b as usize] = FAR;
                    occ[t * cells + other as usize] = i as u32;
                    steps[t][i] = other;
                }
                saved += turns(d1, d2) - turns(d2, d1);
                changed = true;
                break;
            }
        }
        if !changed {
            return saved;
        }
    }
}

/// Takes out a robot's sideways detours: a move one way across its
/// course, a run of moves along it, and a move back, become the run alone
/// on the line it started from, wherever those cells are free from the
/// step before it would enter each to the step after it would leave. Two
/// moves and two turns fewer; the makespan does not change, and every cell
/// a robot enters stays empty the step before, as before. Returns how many
/// detours were taken out.
pub fn undetour(steps: &mut Steps, grid: &Grid) -> usize {
    let n = steps.first().map_or(0, Vec::len);
    let horizon = steps.len();
    let cells = grid.len();
    let mut occ = occupancy(steps, cells);
    let step = |a: Cell, b: Cell| grid_step(grid, a, b);
    let mut removed = 0;
    for i in 0..n {
        loop {
            let moves: Vec<(usize, (i32, i32))> = steps
                .windows(2)
                .enumerate()
                .filter(|(_, w)| w[0][i] != w[1][i])
                .map(|(t, w)| (t, step(w[0][i], w[1][i])))
                .collect();
            let mut done = true;
            'pairs: for a in 0..moves.len() {
                let (t1, side) = moves[a];
                for &(t2, d) in &moves[a + 1..] {
                    if d == (-side.0, -side.1) {
                        // Shift steps t1 + 1 ..= t2 back across the course.
                        let shifted: Option<Vec<Cell>> = (t1 + 1..=t2)
                            .map(|t| {
                                let (x, y) = grid.coords(steps[t][i]);
                                grid.index((x - side.0, y - side.1))
                                    .filter(|&c| !grid.blocked(c) && !grid.dead_end(c))
                            })
                            .collect();
                        let Some(shifted) = shifted else { break };
                        let free = shifted.iter().enumerate().all(|(k, &c)| {
                            let t = t1 + 1 + k;
                            (t - 1..=(t + 1).min(horizon - 1)).all(|u| {
                                let o = occ[u * cells + c as usize];
                                o == FAR || o == i as u32
                            })
                        });
                        if !free {
                            break;
                        }
                        for (k, &c) in shifted.iter().enumerate() {
                            let t = t1 + 1 + k;
                            occ[t * cells + steps[t][i] as usize] = FAR;
                            occ[t * cells + c as usize] = i as u32;
                            steps[t][i] = c;
                        }
                        removed += 1;
                        done = false;
                        break 'pairs;
                    }
                    if d == side || d == (-side.0, -side.1) {
                        break;
                    }
                }
            }
            if done {
                break;
            }
        }
    }
    removed
}

/// Checks that no robot enters a cell in the step its occupant leaves it.
pub fn check_no_following(steps: &Steps, cells: usize) -> Result<(), String> {
    let mut at = vec![FAR; cells];
    for t in 0..steps.len().saturating_sub(1) {
        for (i, &v) in steps[t].iter().enumerate() {
            at[v as usize] = i as u32;
        }
        for (i, (&a, &b)) in steps[t].iter().zip(&steps[t + 1]).enumerate() {
            let o = at[b as usize];
            if a != b && o != FAR && o as usize != i {
                return Err(format!(
                    "robot {i} follows robot {o} into a cell at step {t}"
                ));
            }
        }
        for &v in &steps[t] {
            at[v as usize] = FAR;
        }
    }
    Ok(())
}
