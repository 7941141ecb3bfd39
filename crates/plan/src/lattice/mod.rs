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
//!    time-expanded lattice from the lower bound up.
//! 4. **Order.** [`schedule`]: rings cancelled, then for every cell the
//!    order in which robots pass it; each robot's [`LatticeAssignment`]
//!    lists, per cell of its path, whom it waits for.

pub mod flow;
pub mod grid;
pub mod schedule;
#[cfg(test)]
mod tests;

use crate::assignment::hopcroft_karp;
use grid::{Cell, Grid, FAR};
use swarmform_core::{LatticeAssignment, Reached, Vec2};

/// Default arc budget of the time-expanded graph (about 1.5 GB at most).
pub const ARC_BUDGET: usize = 120_000_000;

/// What the lattice planner plans from.
#[derive(Debug, Clone, Copy)]
pub struct LatticeInput<'a> {
    /// Deployed positions, by robot id, m.
    pub starts: &'a [Vec2],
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
    /// Largest time-expanded graph the optimal planner may build, arcs.
    pub arc_budget: usize,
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
    /// The rigid shift onto the lattice, m.
    pub shift: Vec2,
    /// Moves on the lattice of the longest route (the shift not counted).
    pub makespan: u32,
    /// The bottleneck of lattice distances: no plan needs fewer moves.
    pub lower_bound: u32,
    /// Moves of all robots together, waits not counted.
    pub sum_of_costs: u64,
    /// Columns and rows of the lattice searched.
    pub grid: (u32, u32),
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
    let (start_cells, shift) = snap(input)?;
    let mut all = start_cells.clone();
    all.extend_from_slice(input.targets);
    let grid = Grid::around(&all, input.margin, input.obstacles);
    let index = |c: (i32, i32)| grid.index(c).unwrap_or(0);
    let starts: Vec<Cell> = start_cells.iter().map(|&c| index(c)).collect();
    let targets: Vec<Cell> = input.targets.iter().map(|&c| index(c)).collect();
    if let Some(robot) = starts.iter().position(|&s| grid.blocked(s)) {
        return Err(LatticeError::Unreachable { robot });
    }
    let lower_bound = bottleneck(&grid, &starts, &targets)?;
    let upper = 2 * lower_bound + 16;
    let (makespan, mut steps) = flow::optimal(
        &grid,
        &starts,
        &targets,
        lower_bound,
        upper,
        input.arc_budget,
    )
    .map_err(|e| match e {
        flow::FlowLimit::Unreachable => LatticeError::Unreachable { robot: 0 },
        flow::FlowLimit::TooLarge => LatticeError::TooLarge {
            budget: input.arc_budget,
        },
        flow::FlowLimit::Horizon => LatticeError::Horizon { moves: upper },
    })?;
    schedule::uncycle(&mut steps, grid.len());
    schedule::check(&steps, &grid).map_err(LatticeError::Internal)?;
    let routes = schedule::routes(&steps);
    let mut after = schedule::order(&routes, grid.len(), 1);
    wait_for_shifts(input, &grid, &routes, &mut after);
    let centre = |v: Cell| {
        let (c, r) = grid.coords(v);
        input.origin + Vec2::new(c as f64 * input.cell, r as f64 * input.cell)
    };
    let sum_of_costs = routes.iter().map(|r| r.cells.len() as u64 - 1).sum();
    let robots = routes
        .iter()
        .zip(after)
        .enumerate()
        .map(|(i, (r, a))| {
            let mut path = vec![input.starts[i]];
            path.extend(r.cells.iter().map(|&v| centre(v)));
            let mut waits = vec![Vec::new()];
            waits.extend(a);
            LatticeAssignment {
                path,
                after: waits,
                cell: input.cell,
            }
        })
        .collect();
    Ok(LatticePlan {
        robots,
        shift,
        makespan,
        lower_bound,
        sum_of_costs,
        grid: (grid.w, grid.h),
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

/// Adds to every entry of a cell a wait for each robot whose deployed
/// position lies closer than one cell to it, until that robot has made
/// its shift onto the lattice (index 1 of its path).
fn wait_for_shifts(
    input: &LatticeInput<'_>,
    grid: &Grid,
    routes: &[schedule::Route],
    after: &mut [Vec<Vec<Reached>>],
) {
    let mut near: Vec<Vec<u32>> = vec![Vec::new(); grid.len()];
    for (k, &p) in input.starts.iter().enumerate() {
        let q = (p - input.origin) * (1.0 / input.cell);
        let (c, r) = (q.x.floor() as i32, q.y.floor() as i32);
        for dc in -1..=2 {
            for dr in -1..=2 {
                let cell = (c + dc, r + dr);
                let centre = Vec2::new(cell.0 as f64, cell.1 as f64) * input.cell + input.origin;
                if centre.dist(p) < input.cell * (1.0 - 1e-9) {
                    if let Some(v) = grid.index(cell) {
                        near[v as usize].push(k as u32);
                    }
                }
            }
        }
    }
    for (i, r) in routes.iter().enumerate() {
        for (k, &v) in r.cells.iter().enumerate() {
            for &m in &near[v as usize] {
                let waits = &mut after[i][k];
                if m as usize != i && !waits.iter().any(|w| w.robot == m && w.index >= 1) {
                    waits.push(Reached { robot: m, index: 1 });
                }
            }
        }
    }
}

/// The smallest number of moves within which every robot can reach a
/// distinct target: the bottleneck assignment on lattice distances.
fn bottleneck(grid: &Grid, starts: &[Cell], targets: &[Cell]) -> Result<u32, LatticeError> {
    let m = targets.len();
    // Lattice distances, robot by target: Manhattan on an open grid,
    // breadth-first search from every target otherwise.
    let cost: Vec<u32> = if grid.open() {
        starts
            .iter()
            .flat_map(|&s| targets.iter().map(move |&g| grid.manhattan(s, g)))
            .collect()
    } else {
        let from: Vec<Vec<u32>> = targets.iter().map(|&g| grid.distances(&[g])).collect();
        starts
            .iter()
            .flat_map(|&s| from.iter().map(move |d| d[s as usize]))
            .collect()
    };
    let d = |i: usize, j: usize| cost[i * m + j];
    let n = starts.len();
    if n == 0 {
        return Ok(0);
    }
    if let Some(robot) = (0..n).find(|&i| (0..m).all(|j| d(i, j) == FAR)) {
        return Err(LatticeError::Unreachable { robot });
    }
    let reachable = cost.iter().copied().filter(|&x| x != FAR).max().unwrap_or(0);
    let (mut lo, mut hi) = (0u32, reachable);
    if !perfect(n, m, |i, j| d(i, j) <= hi) {
        return Err(LatticeError::Unreachable { robot: 0 });
    }
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if perfect(n, m, |i, j| d(i, j) <= mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Ok(lo)
}

fn perfect(n: usize, m: usize, edge: impl Fn(usize, usize) -> bool) -> bool {
    hopcroft_karp(n, m, edge).iter().all(Option::is_some)
}
