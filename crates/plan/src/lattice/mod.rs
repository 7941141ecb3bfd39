//! The lattice planner: unlabeled multi-robot path finding on the target's
//! cell lattice, handed to the robots as an order they keep without a
//! shared clock.
//!
//! 1. **Onto the lattice.** A start formation that is a translate of the
//!    target's lattice moves onto it by the smallest rigid shift (less than
//!    half a cell per axis); each robot shifts once the robots its new
//!    cell overlaps have shifted out of it.
//! 2. **Lower bound.** The bottleneck assignment on lattice distances:
//!    no plan finishes in fewer moves than its longest trip.
//! 3. **Paths.** [`flow`]: makespan-optimal, by maximum flow on the
//!    time-expanded lattice from the lower bound up; or [`swap`]: target
//!    swapping (TSWAP) from the bottleneck assignment, fast but far from
//!    the bound, as a baseline.
//! 4. **Order.** [`schedule`]: rings cancelled, then for every cell the
//!    order in which robots pass it; each robot's [`LatticeAssignment`]
//!    lists, per cell of its path, whom it waits for.

mod check;
pub mod flow;
pub mod grid;
pub mod horizon;
mod network;
pub mod onto;
#[cfg(test)]
mod oracle_tests;
mod prune;
mod push_relabel;
pub mod region;
pub mod replan;
#[cfg(test)]
mod replan_tests;
pub mod schedule;
mod sight;
#[cfg(test)]
mod sight_tests;
pub mod swap;
#[cfg(test)]
mod tests;
mod turns;

use crate::assignment::{bottleneck_matching, bottleneck_matching_manhattan};
use grid::{Cell, Grid, FAR};
use onto::Onto;
use region::Body;
use std::collections::HashMap;
use swarmform_core::{Footprint, LatticeAssignment, Vec2};
use turns::Turns;

/// Default arc budget of the time-expanded graph (about 1.5 GB at most).
pub const ARC_BUDGET: usize = 120_000_000;

/// How the paths are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Paths {
    /// Maximum flow on the time-expanded lattice ([`flow`]):
    /// makespan-optimal within its steps.
    Flow,
    /// Target swapping ([`swap`], TSWAP): milliseconds where the flow
    /// takes seconds, but 1.7 to 4.5 times the lower bound on the paper's
    /// and the square-to-chevron instances; the related work's baseline.
    Swap,
}

/// What the lattice planner plans from.
#[derive(Debug, Clone, Copy)]
pub struct LatticeInput<'a> {
    /// Deployed positions, by robot id, m.
    pub starts: &'a [Vec2],
    /// Deployed headings, by robot id, rad.
    pub headings: &'a [f64],
    /// The robots' footprint.
    pub footprint: Footprint,
    /// Least gap kept between the regions two robots may cover at once
    /// while moving onto the lattice, m.
    pub clearance: f64,
    /// More gap kept between two robots turning on the spot at once while
    /// moving onto the lattice, m, for their estimates' error: where two
    /// turns are nearer, the robot on a cell of colour 1 turns once the
    /// one of colour 0 has (0: none).
    pub turn_margin: f64,
    /// Target cells, lattice coordinates.
    pub targets: &'a [(i32, i32)],
    /// Lattice spacing, m.
    pub cell: f64,
    /// World position of lattice cell (0, 0), m.
    pub origin: Vec2,
    /// Free cells around the bounding box of starts and targets.
    pub margin: u32,
    /// Blocked cells, lattice coordinates.
    pub obstacles: &'a [(i32, i32)],
    /// Cells one way out, and the cell each may be left for (re-planning:
    /// a robot too near a crashed robot to turn backs out along its line):
    /// blocked, but a robot starting on one leaves it for one of its
    /// exits (a robot on a cell it may not turn on, for any free cell
    /// beside it).
    pub exits: &'a [grid::OneWay],
    /// Cells a robot may enter and stay on but never leave (re-planning:
    /// targets near enough a crashed robot to stand on, not to turn on).
    pub ends: &'a [(i32, i32)],
    /// Each robot's first lattice cell, where the caller chose them (when
    /// re-planning, robots stopped on their way onto the lattice take
    /// cells clear of the robots that will not move); `None`: the cells of
    /// the smallest rigid shift.
    pub cells: Option<&'a [(i32, i32)]>,
    /// Largest time-expanded graph the optimal planner may build, arcs.
    pub arc_budget: usize,
    /// Which moves a step of the plan allows.
    pub moves: flow::Moves,
    /// How the paths are found.
    pub paths: Paths,
    /// Whether a robot behind another on a line of cells, driving the
    /// same way, drives in as that one drives out (rule H5), rather than
    /// once it has reached its next cell.
    pub follow: bool,
    /// The range sensor's reach, m, where robots may also find a wait met
    /// by seeing the way of the robot waited for empty (rule S, for a
    /// local radio; `None`: by news alone).
    pub sight: Option<f64>,
}

/// Why a lattice plan could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LatticeError {
    /// The start formation is not one translate of the target's lattice.
    #[error(
        "robot {robot} does not stand on the grid of the others at the target's spacing; \
         the lattice planner needs a start formation on one grid of that spacing"
    )]
    OffLattice {
        /// The first robot off the others' grid.
        robot: usize,
    },
    /// Fewer targets than robots.
    #[error("{robots} robots but {targets} targets")]
    TooFewTargets {
        /// Robots.
        robots: usize,
        /// Targets.
        targets: usize,
    },
    /// A start or target is blocked or cut off.
    #[error("robot {robot} cannot reach any target on the lattice")]
    Unreachable {
        /// The robot.
        robot: usize,
    },
    /// Cells too small for two robots side by side, turning.
    #[error(
        "cells of {cell} m are too small for this footprint: two robots on neighbouring \
         cells, both turning, need {need:.3} m"
    )]
    CellTooSmall {
        /// The cell, m.
        cell: f64,
        /// Twice the circumscribed radius plus the clearance, m.
        need: f64,
    },
    /// The optimal planner's graph is over budget.
    #[error(
        "the time-expanded graph for this instance exceeds {budget} arcs \
         (the optimal planner's budget)"
    )]
    TooLarge {
        /// The budget, arcs.
        budget: usize,
    },
    /// No plan within the horizons tried.
    #[error("no plan within {moves} moves")]
    Horizon {
        /// The largest horizon tried, moves.
        moves: u32,
    },
    /// The planner produced a plan that breaks its own rules (a bug).
    #[error("internal: {0}")]
    Internal(String),
}

/// A lattice plan.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticePlan {
    /// Every robot's share, by id.
    pub robots: Vec<LatticeAssignment>,
    /// The rigid shift onto the lattice, m (zero where the caller chose
    /// the first cells).
    pub shift: Vec2,
    /// Moves on the lattice of the longest route (the shift not counted).
    pub makespan: u32,
    /// The bottleneck of lattice distances: no plan needs fewer moves.
    pub lower_bound: u32,
    /// Moves of all robots together, waits not counted.
    pub sum_of_costs: u64,
    /// Columns and rows of the lattice searched.
    pub grid: (u32, u32),
    /// How the paths were found.
    pub paths: Paths,
}

/// Plans `input`.
pub fn plan_lattice(input: &LatticeInput<'_>) -> Result<LatticePlan, LatticeError> {
    let n = input.starts.len();
    if input.targets.len() < n {
        return Err(LatticeError::TooFewTargets {
            robots: n,
            targets: input.targets.len(),
        });
    }
    let body = Body::of(input.footprint);
    let need = 2.0 * body.r + input.clearance;
    if input.cell < need {
        return Err(LatticeError::CellTooSmall {
            cell: input.cell,
            need,
        });
    }
    let (start_cells, shift) = match input.cells {
        Some(cells) if cells.len() == n => (cells.to_vec(), Vec2::ZERO),
        Some(cells) => {
            return Err(LatticeError::Internal(format!(
                "{} first cells for {n} robots",
                cells.len()
            )))
        }
        None => snap(input)?,
    };
    let mut all = start_cells.clone();
    all.extend_from_slice(input.targets);
    let grid = Grid::around(&all, input.margin, input.obstacles)
        .with_exits(input.exits)
        .with_ends(input.ends);
    let index = |c: (i32, i32)| grid.index(c).unwrap_or(0);
    let starts: Vec<Cell> = start_cells.iter().map(|&c| index(c)).collect();
    let targets: Vec<Cell> = input.targets.iter().map(|&c| index(c)).collect();
    if let Some(robot) = starts.iter().position(|&s| !grid.may_start(s)) {
        return Err(LatticeError::Unreachable { robot });
    }
    let (lower_bound, mut goal) = bottleneck(&grid, &starts, &targets)?;
    if input.paths == Paths::Swap {
        if let Some(fewer) = fewest_moves_within(&grid, &starts, &targets, lower_bound) {
            goal = fewer;
        }
    }
    let body = Body::of(input.footprint);
    // Each robot's own shift where the caller chose its cell; a robot
    // already on its cell has none (not a rounding error's worth).
    let own = |p: Vec2, (c, r): (i32, i32)| {
        let d = input.origin + Vec2::new(c as f64 * input.cell, r as f64 * input.cell) - p;
        let keep = |v: f64| if v.abs() < 1e-9 { 0.0 } else { v };
        Vec2::new(keep(d.x), keep(d.y))
    };
    let shifts: Vec<Vec2> = match input.cells {
        Some(_) => input
            .starts
            .iter()
            .zip(&start_cells)
            .map(|(&p, &c)| own(p, c))
            .collect(),
        None => vec![shift; n],
    };
    let colours: Vec<bool> = start_cells.iter().map(|&(c, r)| (c + r) & 1 == 1).collect();
    let onto = Onto::new(
        input.starts,
        input.headings,
        &shifts,
        &colours,
        body,
        (input.clearance, input.turn_margin),
        input.follow,
    );
    let release = match input.moves {
        flow::Moves::Following => Vec::new(),
        flow::Moves::Alternating => onto.release(),
    };
    let upper = 2 * lower_bound + 16 + release.iter().copied().max().unwrap_or(0);
    let paths = input.paths;
    let mut steps = if paths == Paths::Swap {
        // Target swapping may take longer than the flow's horizons.
        let most = 4 * upper + 64;
        swap::plan(&grid, &starts, &release, &targets, goal, most)
            .ok_or(LatticeError::Horizon { moves: most })?
    } else {
        horizon::optimal(
            &grid,
            &starts,
            &release,
            &targets,
            lower_bound,
            upper,
            input.moves,
            input.arc_budget,
        )
        .map_err(|e| match e {
            flow::FlowLimit::Unreachable => LatticeError::Unreachable { robot: 0 },
            flow::FlowLimit::TooLarge => LatticeError::TooLarge {
                budget: input.arc_budget,
            },
            flow::FlowLimit::Horizon => LatticeError::Horizon { moves: upper },
        })?
        .1
    };
    let makespan = steps.len().saturating_sub(1) as u32;
    schedule::uncycle(&mut steps, grid.len());
    schedule::undetour(&mut steps, &grid);
    schedule::straighten(&mut steps, &grid);
    schedule::check(&steps, &grid).map_err(LatticeError::Internal)?;
    if input.moves == flow::Moves::Alternating && paths == Paths::Flow {
        schedule::check_no_following(&steps, grid.len()).map_err(LatticeError::Internal)?;
    }
    let routes = schedule::routes(&steps);
    let mut after = schedule::order(&routes, &grid, onto::ON_LATTICE, input.follow);
    let centre = |v: Cell| {
        let (c, r) = grid.coords(v);
        input.origin + Vec2::new(c as f64 * input.cell, r as f64 * input.cell)
    };
    // Robots by the lattice cell nearest their deployed position, to find
    // those whose moves onto the lattice are near a leg.
    let mut deployed: HashMap<(i32, i32), Vec<usize>> = HashMap::new();
    let cell_of = |p: Vec2| {
        let q = (p - input.origin) * (1.0 / input.cell);
        (q.x.round() as i32, q.y.round() as i32)
    };
    for (k, &p) in input.starts.iter().enumerate() {
        deployed.entry(cell_of(p)).or_default().push(k);
    }
    let near = |a: Vec2, b: Vec2| {
        let (ca, cb) = (cell_of(a), cell_of(b));
        let mut out = Vec::new();
        for c in ca.0.min(cb.0) - 2..=ca.0.max(cb.0) + 2 {
            for r in ca.1.min(cb.1) - 2..=ca.1.max(cb.1) + 2 {
                if let Some(ks) = deployed.get(&(c, r)) {
                    out.extend_from_slice(ks);
                }
            }
        }
        out.sort_unstable();
        out
    };
    // Target swapping's steps follow (a robot may enter as another leaves).
    let following = input.moves == flow::Moves::Following || paths == Paths::Swap;
    let lattice_turns = Turns::of(&routes, &grid, &shifts, following);
    let mut robots = Vec::with_capacity(n);
    for (i, (r, lattice_after)) in routes.iter().zip(after.iter_mut()).enumerate() {
        let p = input.starts[i];
        // The shift's points, with the lattice's own coordinates where
        // they are on its lines (so that every leg is exactly on an axis).
        let s = centre(r.cells[0]);
        let x = Vec2::new(s.x, p.y);
        let mut path = vec![p, x, s];
        path.extend(r.cells.iter().skip(1).map(|&v| centre(v)));
        let mut waits = vec![Vec::new(), onto.leg_waits(i, onto::AFTER_X, &near(p, x))];
        waits.push(onto.leg_waits(i, onto::ON_LATTICE, &near(x, s)));
        waits[2].append(&mut lattice_after[0]);
        for k in 1..r.cells.len() {
            let (from, to) = (path[k + 1], path[k + 2]);
            let mut w = std::mem::take(&mut lattice_after[k]);
            w.extend(onto.lattice_waits(i, from, to, &near(from, to)));
            waits.push(w);
        }
        // Turns on the spot: at the deployed point and after the x leg as
        // the move onto the lattice orders them; on the lattice, only
        // where a robot still off it stands near.
        let mut turns = vec![
            onto.turn_waits(i, 0, &near(p, p)),
            onto.turn_waits(i, onto::AFTER_X, &near(x, x)),
        ];
        for (k, &at) in path.iter().enumerate().skip(2) {
            let mut w = onto.lattice_turn_waits(i, at, &near(at, at));
            w.extend(lattice_turns.waits(i, k - 2));
            turns.push(w);
        }
        for w in waits.iter_mut().chain(turns.iter_mut()) {
            w.retain(|c| c.robot as usize != i);
            w.sort_unstable();
            w.dedup();
        }
        robots.push(LatticeAssignment {
            path,
            after: waits,
            turn_after: turns,
            cell: input.cell,
            swarm: input.starts.len() as u32,
            seen: Vec::new(),
        });
    }
    check::acyclic(&robots).map_err(LatticeError::Internal)?;
    prune::prune(&mut robots);
    check::acyclic(&robots).map_err(LatticeError::Internal)?;
    if let Some(reach) = input.sight {
        sight::add(&mut robots, reach);
    }
    let sum_of_costs = routes.iter().map(|r| r.cells.len() as u64 - 1).sum();
    Ok(LatticePlan {
        robots,
        shift,
        makespan,
        lower_bound,
        sum_of_costs,
        grid: (grid.w, grid.h),
        paths,
    })
}

/// The lattice cell of every start after the smallest rigid shift that
/// puts them all on the target's lattice, and that shift.
fn snap(input: &LatticeInput<'_>) -> Result<(Vec<(i32, i32)>, Vec2), LatticeError> {
    let Some(&first) = input.starts.first() else {
        return Ok((Vec::new(), Vec2::ZERO));
    };
    let frac = |p: Vec2| {
        let q = (p - input.origin) * (1.0 / input.cell);
        (q.x - q.x.floor(), q.y - q.y.floor())
    };
    let (fx, fy) = frac(first);
    const SAME: f64 = 1e-6;
    for (i, &p) in input.starts.iter().enumerate() {
        let (gx, gy) = frac(p);
        let off = |a: f64, b: f64| (a - b).abs().min(1.0 - (a - b).abs());
        if off(gx, fx) > SAME || off(gy, fy) > SAME {
            return Err(LatticeError::OffLattice { robot: i });
        }
    }
    // Toward the target where the shift could go either way.
    let mean = |ps: &mut dyn Iterator<Item = Vec2>, k: usize| {
        ps.fold(Vec2::ZERO, |a, p| a + p) * (1.0 / k.max(1) as f64)
    };
    let start_mean = mean(&mut input.starts.iter().copied(), input.starts.len());
    let target_mean = mean(
        &mut input
            .targets
            .iter()
            .map(|&(c, r)| input.origin + Vec2::new(c as f64, r as f64) * input.cell),
        input.targets.len(),
    );
    let toward = target_mean - start_mean;
    let round = |f: f64, dir: f64| {
        if (f - 0.5).abs() <= SAME {
            if dir >= 0.0 {
                1.0 - f
            } else {
                -f
            }
        } else if f < 0.5 {
            -f
        } else {
            1.0 - f
        }
    };
    let shift = Vec2::new(round(fx, toward.x), round(fy, toward.y)) * input.cell;
    let cells = input
        .starts
        .iter()
        .map(|&p| {
            let q = (p + shift - input.origin) * (1.0 / input.cell);
            (q.x.round() as i32, q.y.round() as i32)
        })
        .collect();
    Ok((cells, shift))
}

/// The smallest number of moves within which every robot can reach a
/// distinct target, the bottleneck of lattice distances, and an
/// assignment that achieves it (robot `i` to `targets[goal[i]]`).
fn bottleneck(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
) -> Result<(u32, Vec<usize>), LatticeError> {
    let m = targets.len();
    if grid.open() {
        // Manhattan distances: the targets in a k-d tree.
        let cells = |cs: &[Cell]| cs.iter().map(|&c| grid.coords(c)).collect::<Vec<_>>();
        return bottleneck_matching_manhattan(&cells(starts), &cells(targets))
            .ok_or(LatticeError::Unreachable { robot: 0 });
    }
    // Breadth-first distances from every target.
    let tables: Vec<Vec<u32>> = targets.iter().map(|&g| grid.distances_to(&[g])).collect();
    let d = |i: usize, j: usize| tables[j][starts[i] as usize];
    if let Some(robot) = (0..starts.len()).find(|&i| (0..m).all(|j| d(i, j) == FAR)) {
        return Err(LatticeError::Unreachable { robot });
    }
    bottleneck_matching(starts.len(), m, FAR, d).ok_or(LatticeError::Unreachable { robot: 0 })
}

/// The most work (robots squared times targets) spent on the fewest-moves
/// assignment among the bottleneck-optimal ones that target swapping
/// starts from; a larger instance keeps the bottleneck matching's.
const FEWEST_MOVES_WORK: usize = 100_000_000;

/// Of the assignments none of whose trips is longer than `bound`, one of
/// the fewest moves in all (the Hungarian method, a trip over the bound
/// costing more than all the others together), where that is within
/// [`FEWEST_MOVES_WORK`].
fn fewest_moves_within(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    bound: u32,
) -> Option<Vec<usize>> {
    let (n, m) = (starts.len(), targets.len());
    if n.saturating_mul(n).saturating_mul(m) > FEWEST_MOVES_WORK || n == 0 {
        return None;
    }
    let tables: Vec<Vec<u32>> = if grid.open() {
        Vec::new()
    } else {
        targets.iter().map(|&g| grid.distances_to(&[g])).collect()
    };
    let d = |i: usize, j: usize| match tables.get(j) {
        Some(t) => t[starts[i] as usize],
        None => grid.manhattan(starts[i], targets[j]),
    };
    let over = (n as f64 + 1.0) * f64::from(bound.max(1)) * 4.0;
    let cost = |i: usize, j: usize| {
        let c = d(i, j);
        if c <= bound {
            f64::from(c)
        } else {
            over
        }
    };
    let goal = crate::assignment::hungarian(n, m, cost);
    goal.iter()
        .enumerate()
        .all(|(i, &j)| d(i, j) <= bound)
        .then_some(goal)
}
