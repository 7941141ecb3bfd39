//! The flow planner against an oracle: breadth-first search over every
//! joint state of small grids, with following and with alternating steps.

use super::flow::{self, plan_within};
use super::grid::{Cell, Grid};
use super::horizon::optimal;
use super::schedule::{check, uncycle};
use super::ARC_BUDGET;
use rand::{Rng, SeedableRng};
use std::collections::{BTreeSet, HashSet, VecDeque};

/// The optimal makespan by breadth-first search over sets of occupied
/// cells (robots unlabeled; one step moves any robots to free
/// neighbours or keeps them, no two into one cell, no swaps; with
/// alternating steps only robots on cells of the step's colour move).
fn brute_makespan(
    grid: &Grid,
    starts: &[Cell],
    targets: &[Cell],
    moves: flow::Moves,
) -> Option<u32> {
    let goal: BTreeSet<Cell> = targets.iter().copied().collect();
    let first: Vec<Cell> = {
        let mut s = starts.to_vec();
        s.sort();
        s
    };
    let may_move = |v: Cell, t: u32| match moves {
        flow::Moves::Following => true,
        flow::Moves::Alternating => may_move_alternating(grid, v, t),
    };
    // With alternating steps the state is the cells and the step's colour.
    let colour = |d: u32| {
        if moves == flow::Moves::Alternating {
            d % 2
        } else {
            0
        }
    };
    let mut seen = HashSet::new();
    seen.insert((first.clone(), 0));
    let mut q = VecDeque::from([(first, 0u32)]);
    while let Some((occ, d)) = q.pop_front() {
        if occ.iter().all(|c| goal.contains(c)) {
            return Some(d);
        }
        // Every combination of a move or a wait per robot.
        let opts: Vec<Vec<Cell>> = occ
            .iter()
            .map(|&v| {
                let around = grid.neighbours(v).filter(|_| may_move(v, d));
                std::iter::once(v).chain(around).collect()
            })
            .collect();
        let mut pick = vec![0usize; occ.len()];
        loop {
            let next: Vec<Cell> = pick.iter().zip(&opts).map(|(&k, o)| o[k]).collect();
            let distinct = next.iter().collect::<HashSet<_>>().len() == next.len();
            let swap = (0..occ.len())
                .any(|a| (0..occ.len()).any(|b| a != b && next[a] == occ[b] && next[b] == occ[a]));
            if distinct && !swap {
                let mut s = next.clone();
                s.sort();
                if seen.insert((s.clone(), colour(d + 1))) {
                    q.push_back((s, d + 1));
                }
            }
            let mut k = 0;
            loop {
                if k == pick.len() {
                    break;
                }
                pick[k] += 1;
                if pick[k] < opts[k].len() {
                    break;
                }
                pick[k] = 0;
                k += 1;
            }
            if k == pick.len() {
                break;
            }
        }
    }
    None
}

/// Whether alternating steps let a robot on `v` move at step `t`.
fn may_move_alternating(grid: &Grid, v: Cell, t: u32) -> bool {
    (v % grid.w + v / grid.w + t).is_multiple_of(2)
}

#[test]
fn the_flow_planner_is_optimal_on_every_small_instance_tried() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    for trial in 0..60 {
        let cells: Vec<(i32, i32)> = (0..4).flat_map(|c| (0..3).map(move |r| (c, r))).collect();
        let obstacles: Vec<(i32, i32)> = cells
            .iter()
            .copied()
            .filter(|_| rng.gen_bool(0.15))
            .collect();
        let grid = Grid::around(&cells, 0, &obstacles);
        let free: Vec<Cell> = (0..grid.len() as Cell)
            .filter(|&v| !grid.blocked(v))
            .collect();
        let n = rng.gen_range(1..=3.min(free.len() / 2).max(1));
        if free.len() < 2 * n {
            continue;
        }
        let mut pool = free.clone();
        let mut take =
            |rng: &mut rand_chacha::ChaCha8Rng| pool.remove(rng.gen_range(0..pool.len()));
        let starts: Vec<Cell> = (0..n).map(|_| take(&mut rng)).collect();
        let targets: Vec<Cell> = (0..n).map(|_| take(&mut rng)).collect();
        for moves in [flow::Moves::Following, flow::Moves::Alternating] {
            let brute = brute_makespan(&grid, &starts, &targets, moves);
            let flow = optimal(&grid, &starts, &[], &targets, 0, 30, moves, ARC_BUDGET).ok();
            assert_eq!(flow.as_ref().map(|f| f.0), brute, "trial {trial} {moves:?}");
            if let Some((t, mut steps)) = flow {
                assert_eq!(steps.len() as u32, t + 1);
                uncycle(&mut steps, grid.len());
                check(&steps, &grid).unwrap();
                let end: BTreeSet<Cell> = steps[t as usize].iter().copied().collect();
                assert_eq!(end, targets.iter().copied().collect(), "trial {trial}");
                if moves == flow::Moves::Alternating {
                    for (t, w) in steps.windows(2).enumerate() {
                        for (&a, &b) in w[0].iter().zip(&w[1]) {
                            assert!(a == b || may_move_alternating(&grid, a, t as u32));
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn no_plan_exists_below_the_optimum() {
    // Two robots in a corridor must pass a siding to trade ends.
    let cells = [(0, 0), (1, 0), (2, 0), (3, 0), (1, 1)];
    let all: Vec<(i32, i32)> = (0..4).flat_map(|c| (0..2).map(move |r| (c, r))).collect();
    let blocked: Vec<(i32, i32)> = all.iter().copied().filter(|c| !cells.contains(c)).collect();
    let grid = Grid::around(&all, 0, &blocked);
    let at = |c| grid.index(c).unwrap();
    let (starts, targets) = ([at((0, 0)), at((1, 0))], [at((3, 0)), at((2, 0))]);
    let (t, _) = optimal(
        &grid,
        &starts,
        &[],
        &targets,
        0,
        20,
        flow::Moves::Following,
        ARC_BUDGET,
    )
    .unwrap();
    assert_eq!(
        Some(t),
        brute_makespan(&grid, &starts, &targets, flow::Moves::Following)
    );
    assert_eq!(
        plan_within(
            &grid,
            &starts,
            &[],
            &targets,
            t - 1,
            flow::Moves::Following,
            ARC_BUDGET
        ),
        Ok(None)
    );
}
