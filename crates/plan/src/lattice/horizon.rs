//! The shortest horizon with a plan: one maximum flow of
//! [`super::flow`] per horizon tried.
//!
//! A plan of one horizon is one of every longer horizon (the robots wait
//! on their targets), so the shortest is searched for from the lower
//! bound up, by the secant of the units through ([`optimal`]). Each try
//! starts from the maximum preflow of the longest horizon without a plan;
//! on a large instance a second try runs beside it on another thread
//! (`beside`). Both are deterministic, and their results are taken in
//! the order of their horizons, so the plan does not depend on which
//! thread ends first.

use super::flow::{within, FlowLimit, Instance, Moves, Outcome, Steps, Warm};
use super::grid::{Cell, Grid, FAR};

/// Where the line through two horizons without a plan and their units
/// reaches `n` units; one step past the last without two, and twice the
/// last stride past it where the units did not grow.
fn secant(below: Option<(u32, usize)>, before: Option<(u32, usize)>, n: usize) -> u32 {
    match (below, before) {
        (Some((h, f)), Some((h0, f0))) if f > f0 && h > h0 => {
            let per_step = (f - f0) as f64 / f64::from(h - h0);
            h + (n.saturating_sub(f) as f64 / per_step).ceil().max(1.0) as u32
        }
        // No more units than before: gallop.
        (Some((h, _)), Some((h0, _))) => h + 2 * h.saturating_sub(h0).max(1),
        (Some((h, _)), None) => h + 1,
        (None, _) => 0,
    }
}

/// Copies of cells in the time-expanded graph of the lower bound's
/// horizon from which each try runs beside a second one (1,024 robots of
/// `scripts/swarm.py`: 0.18 million; 4,096: 1.4 million).
const PAIR_COPIES: usize = 100_000;

/// The horizon to try beside `horizon`, on another thread: the one after
/// it where it is the lower bound (the search's next try if it has no
/// plan), else a sixteenth of the stride from the longest horizon without
/// a plan further up; none above `high` or where `pair` is off.
fn beside(pair: bool, horizon: u32, below: Option<(u32, usize)>, high: u32) -> Option<u32> {
    let stride = below.map_or(1, |(h, _)| horizon.saturating_sub(h).div_ceil(16).max(1));
    let h2 = horizon.saturating_add(stride);
    (pair && h2 <= high).then_some(h2)
}

/// How many copies the time-expanded graph of `horizon` has.
fn copies(inst: &Instance<'_>, cells: usize, horizon: u32) -> usize {
    (0..=horizon)
        .map(|t| {
            (0..cells)
                .filter(|&v| inst.exists(v as Cell, t, horizon))
                .count()
        })
        .sum()
}

/// The smallest horizon from `lower` up to `upper` with a plan, and the
/// plan.
#[allow(clippy::too_many_arguments)]
pub fn optimal(
    grid: &Grid,
    starts: &[Cell],
    release: &[u32],
    targets: &[Cell],
    lower: u32,
    upper: u32,
    moves: Moves,
    arc_budget: usize,
) -> Result<(u32, Steps), FlowLimit> {
    if starts.len() > targets.len() {
        return Err(FlowLimit::Unreachable);
    }
    let inst = Instance::new(grid, starts, release, targets, moves, arc_budget);
    if starts.iter().any(|&s| inst.dg[s as usize] == FAR) {
        return Err(FlowLimit::Unreachable);
    }
    // A plan of one horizon is one of every longer horizon (the robots
    // wait on their targets), so the shortest is searched for from the
    // lower bound up. The units that get through grow about linearly with
    // the horizon (as many more per step as the way into the targets
    // admits), so each next try is where the line through the last two
    // horizons without a plan reaches every robot (the secant), kept
    // inside the bracket once a horizon with a plan is known (halving it
    // after two tries in a row with a plan, which the line overshot). Each
    // try starts from the maximum preflow of the longest horizon without
    // a plan. On a large instance a second try runs beside each, on
    // another thread, a little further up ([`beside`]).
    let n = starts.len();
    let pair = copies(&inst, grid.len(), lower) > PAIR_COPIES;
    let mut warm = Warm::default();
    // The longest horizon without a plan and its units, and the one
    // before it.
    let mut below: Option<(u32, usize)> = None;
    let mut before: Option<(u32, usize)> = None;
    let mut found: Option<(u32, Steps)> = None;
    let mut plans_in_a_row = 0;
    let (mut horizon, mut high) = (lower, upper);
    loop {
        let second = beside(pair, horizon, below, high);
        let (first, other) = match second {
            Some(h2) => std::thread::scope(|scope| {
                let job = scope.spawn(|| within(&inst, h2, &warm, false));
                let first = within(&inst, horizon, &warm, false);
                let other = job.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
                (first, Some((h2, other)))
            }),
            None => (within(&inst, horizon, &warm, false), None),
        };
        // Only the first try counts toward halving: the second one's plan
        // is one the line was not aimed at.
        plans_in_a_row = match first {
            Ok(Outcome::Complete(_)) => plans_in_a_row + 1,
            _ => 0,
        };
        // In order of horizon: the longest without a plan is the last.
        for (h, outcome) in std::iter::once((horizon, first)).chain(other) {
            match outcome? {
                Outcome::Complete(steps) => {
                    if found.as_ref().is_none_or(|&(f, _)| h < f) {
                        found = Some((h, steps));
                    }
                }
                Outcome::Partial(left) => {
                    before = below;
                    below = Some((h, left.through.len()));
                    warm = left;
                }
            }
        }
        let low = below.map_or(lower, |(h, _)| h + 1);
        if found.as_ref().is_some_and(|&(h, _)| low >= h) {
            break;
        }
        high = found.as_ref().map_or(upper, |(h, _)| h - 1);
        if low > upper {
            return Err(FlowLimit::Horizon);
        }
        horizon = if plans_in_a_row >= 2 {
            low + (high - low) / 2
        } else {
            secant(below, before, n).clamp(low, high.max(low))
        };
    }
    let Some((best, steps)) = found else {
        return Err(FlowLimit::Horizon);
    };
    // Of the plans of this makespan, one with the fewest moves (no detour
    // a wait would do), where that is cheap enough.
    Ok(match within(&inst, best, &Warm::default(), true)? {
        Outcome::Complete(fewer) => (best, fewer),
        Outcome::Partial(_) => (best, steps),
    })
}
