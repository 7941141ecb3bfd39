//! The makespan-optimal reference: maximum flow on the time-expanded
//! lattice (Yu and LaValle, "Multi-agent path planning and network flow",
//! 2013).
//!
//! For a horizon `T`, every free cell has a copy per time step `t = 0..=T`,
//! split into an in-node and an out-node joined by an arc of capacity one
//! (one robot per cell per step). A robot at a cell at `t` may stay or
//! move to a neighbour at `t + 1`. The source feeds every start at `t = 0`
//! and every target at `t = T` drains to the sink. The robots are
//! unlabeled (any robot may fill any target), so a flow of `n` units is a
//! plan of makespan `T` with no two robots in one cell at once; head-on
//! swaps and rotations, which the flow allows, are cancelled afterwards
//! ([`crate::lattice::schedule`]). The smallest `T` with a flow of `n`
//! is the optimal makespan.
//!
//! Copies `(v, t)` that no start can reach by `t`, or from which no target
//! is reachable by `T`, carry no flow and are left out.

use super::grid::{Cell, Grid, FAR};
use super::network::Network;

/// Which moves a step allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Moves {
    /// Yu and LaValle's model: a robot may enter a cell in the step its
    /// occupant leaves it (trains of robots move as one).
    Following,
    /// A robot may move only in steps of its cell's colour on the
    /// checkerboard (ours): then no robot ever enters a cell in the step
    /// its occupant leaves, a train moves with a cell between robots, and
    /// a robot that keeps moving moves every step. This is how robots that
    /// hold both cells while between them can execute a plan.
    Alternating,
}

/// Cells of the robots at every step: `steps[t][i]` is where robot `i`
/// is at time `t`.
pub type Steps = Vec<Vec<Cell>>;

/// Why the flow planner gave no plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowLimit {
    /// Some start cannot reach any target, or there are more robots than
    /// targets.
    Unreachable,
    /// The time-expanded graph would exceed the arc budget.
    TooLarge,
    /// No plan within the largest horizon tried.
    Horizon,
}

/// A plan of makespan exactly `horizon` moving robots from `starts` onto
/// distinct cells of `targets`, if one exists; `Err(TooLarge)` when the
/// graph would have more than `arc_budget` arcs. The robot on `starts[i]`
/// leaves it no earlier than step `release[i]` (none missing: 0).
pub fn plan_within(
    grid: &Grid,
    starts: &[Cell],
    release: &[u32],
    targets: &[Cell],
    horizon: u32,
    moves: Moves,
    arc_budget: usize,
) -> Result<Option<Steps>, FlowLimit> {
    let inst = Instance::new(grid, starts, release, targets, moves, arc_budget);
    match within(&inst, horizon, &Warm::default(), false)? {
        Outcome::Complete(steps) => Ok(Some(steps)),
        Outcome::Partial(_) => Ok(None),
    }
}

/// One instance, to be expanded in time at any horizon.
pub(super) struct Instance<'a> {
    grid: &'a Grid,
    starts: &'a [Cell],
    targets: &'a [Cell],
    /// Lattice distances from the nearest start and to the nearest target.
    ds: Vec<u32>,
    pub(super) dg: Vec<u32>,
    /// Per cell, the step before which no robot moves out of it (a start's
    /// release; 0 elsewhere).
    stay_until: Vec<u32>,
    /// Per cell, its neighbours, the move most along the way from the
    /// starts to the targets first.
    ranked: Vec<Vec<Cell>>,
    moves: Moves,
    arc_budget: usize,
}

impl<'a> Instance<'a> {
    pub(super) fn new(
        grid: &'a Grid,
        starts: &'a [Cell],
        release: &'a [u32],
        targets: &'a [Cell],
        moves: Moves,
        arc_budget: usize,
    ) -> Instance<'a> {
        let mut stay_until = vec![0u32; grid.len()];
        for (&s, &r) in starts.iter().zip(release) {
            stay_until[s as usize] = r;
        }
        let way = general_direction(grid, starts, targets);
        let ranked = (0..grid.len() as Cell)
            .map(|v| {
                let mut around: Vec<Cell> = grid.neighbours(v).collect();
                around.sort_by_key(|&u| preference(grid, v, u, way));
                around
            })
            .collect();
        Instance {
            ranked,
            grid,
            starts,
            targets,
            ds: grid.distances(starts),
            dg: grid.distances_to(targets),
            stay_until,
            moves,
            arc_budget,
        }
    }

    /// Whether the time-expanded graph of `horizon` has a copy of cell
    /// `v` at step `t`: some start reaches it by then, and some target
    /// is reachable from it by the horizon.
    pub(super) fn exists(&self, v: Cell, t: u32, horizon: u32) -> bool {
        let (ds, dg) = (self.ds[v as usize], self.dg[v as usize]);
        ds != FAR && dg != FAR && ds <= t && dg + t <= horizon
    }

    /// Whether a robot on cell `v` at step `t` may move to a neighbour
    /// (otherwise it can only stay).
    fn may_move(&self, v: Cell, t: u32) -> bool {
        t >= self.stay_until[v as usize]
            && match self.moves {
                Moves::Following => true,
                Moves::Alternating => (v % self.grid.w + v / self.grid.w + t).is_multiple_of(2),
            }
    }
}

/// The flow of `inst` at `horizon`: warm-started with the units of
/// `warm`, or, with `cheapest`, of least cost (then `Partial` with no
/// paths where that would cost more than [`CHEAPEST_WORK`]).
pub(super) fn within(
    inst: &Instance<'_>,
    horizon: u32,
    warm: &Warm,
    cheapest: bool,
) -> Result<Outcome, FlowLimit> {
    let (grid, starts, targets) = (inst.grid, inst.starts, inst.targets);
    let (ds, dg, arc_budget) = (&inst.ds[..], &inst.dg[..], inst.arc_budget);
    let cells = grid.len();
    let t_max = horizon as usize;
    // Which copies exist, numbered densely.
    let allowed = |v: usize, t: usize| inst.exists(v as Cell, t as u32, horizon);
    let mut copies = 0usize;
    for t in 0..=t_max {
        for v in 0..cells {
            if allowed(v, t) {
                copies += 1;
            }
        }
    }
    if copies.saturating_mul(7) > arc_budget {
        return Err(FlowLimit::TooLarge);
    }
    if cheapest && copies.saturating_mul(7).saturating_mul(starts.len()) > CHEAPEST_WORK {
        return Ok(Outcome::Partial(Warm::default()));
    }
    // A copy that can only be entered by waiting and only be left by
    // waiting (with alternating steps, every copy off its cell's colour)
    // needs no split for the maximum flow: one node (a quarter of the
    // nodes fewer). Running the wait arc past it instead (half the nodes)
    // made push-relabel's labels favour waiting, whose plans ran 5 % slower
    // at 1,024 robots. The cheapest flow splits every copy, so that its
    // choice among plans of equal cost is the one it always made.
    let pass = |v: usize, t: usize| {
        !cheapest
            && t > 0
            && t < t_max
            && !inst.may_move(v as Cell, t as u32)
            && allowed(v, t - 1)
            && allowed(v, t + 1)
            && grid
                .predecessors(v as Cell)
                .all(|u| !(allowed(u as usize, t - 1) && inst.may_move(u, t as u32 - 1)))
    };
    let mut id = vec![u32::MAX; cells * (t_max + 1)];
    let mut nodes = Nodes {
        cell_of: Vec::with_capacity(copies),
        first: Vec::with_capacity(copies),
        copy_of: vec![u32::MAX, u32::MAX],
    };
    for t in 0..=t_max {
        for v in 0..cells {
            if allowed(v, t) {
                id[t * cells + v] = nodes.add(v as Cell, !pass(v, t));
            }
        }
    }
    let copies = nodes.cell_of.len();
    let (src, sink) = (0u32, 1u32);
    let (node_in, node_out) = (|c: u32| nodes.node_in(c), |c: u32| nodes.node_out(c));
    let mut arcs: Vec<(u32, u32)> = Vec::with_capacity(copies * 6 + starts.len() * 2);
    for &s in starts {
        let c = id[s as usize];
        if c == u32::MAX {
            return Ok(Outcome::Partial(Warm::default()));
        }
        arcs.push((src, node_in(c)));
    }
    let mut next: Vec<Cell> = Vec::with_capacity(5);
    // Per arc, 1 for a move and 0 for the rest (filled only when the
    // cheapest flow is wanted; arcs past its end cost 0).
    let mut costs: Vec<i32> = Vec::new();
    for t in 0..=t_max {
        for v in 0..cells {
            let c = id[t * cells + v];
            if c == u32::MAX {
                continue;
            }
            if node_in(c) != node_out(c) {
                arcs.push((node_in(c), node_out(c)));
            }
            if t == t_max {
                continue;
            }
            // Moves toward the nearest target first, then waiting, then
            // the rest: the search prefers progress over detours; among
            // moves, those along the way from the starts to the targets
            // first, so that robots go straight and turn late.
            next.clear();
            let v32 = v as Cell;
            let may_move = inst.may_move(v32, t as u32);
            let around = &inst.ranked[v];
            if may_move {
                next.extend(around.iter().copied().filter(|&u| dg[u as usize] < dg[v]));
                // Among the targets, deeper in (away from the starts)
                // before waiting, so that the first robots in leave the
                // way in free for those behind them.
                next.extend(
                    around
                        .iter()
                        .copied()
                        .filter(|&u| dg[v] == 0 && dg[u as usize] == 0 && ds[u as usize] > ds[v]),
                );
            }
            next.push(v32);
            if may_move {
                next.extend(around.iter().copied().filter(|&u| {
                    dg[u as usize] >= dg[v]
                        && !(dg[v] == 0 && dg[u as usize] == 0 && ds[u as usize] > ds[v])
                }));
            }
            for &u in &next {
                let d = id[(t + 1) * cells + u as usize];
                if d != u32::MAX {
                    if cheapest {
                        costs.resize(arcs.len(), 0);
                        costs.push(i32::from(u != v32));
                    }
                    arcs.push((node_out(c), node_in(d)));
                }
            }
        }
    }
    for &g in targets {
        let c = id[t_max * cells + g as usize];
        if c != u32::MAX {
            arcs.push((node_out(c), sink));
        }
    }
    if cheapest {
        costs.resize(arcs.len(), 0);
    }
    let mut net = Network::new(nodes.copy_of.len(), &arcs, &costs);
    drop(arcs);
    drop(costs);
    let n = starts.len();
    if cheapest {
        let flow = net.min_cost_flow(src, sink, n);
        return Ok(read_off(&net, grid, starts, &id, &nodes, t_max, flow));
    }
    // Warm start: a shorter horizon's maximum preflow. Its graph is part
    // of this one (a copy there is one here), so its units that got
    // through do again, each waiting on its target for the steps added,
    // and those it could not get through start where they were left.
    let mut have = 0;
    let mut stuck = Vec::with_capacity(warm.stuck.len());
    let mut along = Vec::new();
    let units = warm.through.iter().map(|p| (p, None));
    for (path, left_at) in units.chain(warm.stuck.iter().map(|(p, out)| (p, Some(*out)))) {
        along.clear();
        along.push(src);
        let end = left_at.map_or(t_max, |_| path.len().saturating_sub(1));
        for t in 0..=end {
            let v = path.get(t).or(path.last()).copied().unwrap_or(0);
            let c = id.get(t * cells + v as usize).copied().unwrap_or(u32::MAX);
            if c == u32::MAX {
                along.clear();
                break;
            }
            along.push(node_in(c));
            if node_out(c) != node_in(c) && (t < end || left_at != Some(false)) {
                along.push(node_out(c));
            }
        }
        if along.len() < 2 {
            continue;
        }
        if left_at.is_none() {
            along.push(sink);
        }
        if net.push_along(&along) {
            match left_at {
                None => have += 1,
                Some(_) => stuck.push(along[along.len() - 1]),
            }
        }
    }
    let excess = net.max_preflow(src, sink, &stuck);
    let flow = have + excess[sink as usize].max(0) as usize;
    if flow < starts.len() {
        return Ok(Outcome::Partial(decompose(&net, &nodes)));
    }
    Ok(read_off(&net, grid, starts, &id, &nodes, t_max, flow))
}

/// A maximum preflow of `net` as units from the source: those that got
/// to the sink, each its cells from step 0 to the horizon, and those left
/// on a node with excess, each its cells up to that node's copy (every
/// forward arc with flow is followed by exactly one unit).
fn decompose(net: &Network, nodes: &Nodes) -> Warm {
    let (src, sink) = (0u32, 1u32);
    let cell = |v: u32| nodes.cell_of[nodes.copy_of[v as usize] as usize];
    // Per node, the next arc slot that may carry a unit on.
    let mut cursor: Vec<u32> = net.start[..net.start.len() - 1].to_vec();
    let mut next_unit = |v: u32| {
        let end = net.start[v as usize + 1];
        while cursor[v as usize] < end {
            let a = cursor[v as usize] as usize;
            cursor[v as usize] += 1;
            if net.forward[a] && !net.cap[a] {
                return Some(net.to[a]);
            }
        }
        None
    };
    let mut warm = Warm::default();
    while let Some(first) = next_unit(src) {
        let mut path = vec![cell(first)];
        let mut v = first;
        loop {
            match next_unit(v) {
                Some(w) if w == sink => {
                    warm.through.push(path);
                    break;
                }
                Some(w) => {
                    if nodes.copy_of[w as usize] != nodes.copy_of[v as usize] {
                        path.push(cell(w));
                    }
                    v = w;
                }
                None => {
                    // A copy is one node or an in-node and an out-node,
                    // numbered in that order.
                    let out = nodes.node_in(nodes.copy_of[v as usize]) != v;
                    warm.stuck.push((path, out));
                    break;
                }
            }
        }
    }
    warm
}

/// The units' paths read off a flow of `flow` units: every used copy
/// passes its unit on along exactly one forward arc.
fn read_off(
    net: &Network,
    grid: &Grid,
    starts: &[Cell],
    id: &[u32],
    nodes: &Nodes,
    t_max: usize,
    flow: usize,
) -> Outcome {
    let cells = grid.len();
    let (src, sink) = (0u32, 1u32);
    let n = starts.len();
    let paths: Vec<Vec<Cell>> = starts
        .iter()
        .filter_map(|&s| {
            let first = id[s as usize];
            let used = net
                .arcs(src)
                .any(|a| net.to[a] == nodes.node_in(first) && !net.cap[a]);
            used.then(|| {
                let mut path = vec![s];
                for t in 0..t_max {
                    let v = *path.last().unwrap_or(&s);
                    let out = nodes.node_out(id[t * cells + v as usize]);
                    let next = net
                        .arcs(out)
                        .find(|&a| net.forward[a] && !net.cap[a] && net.to[a] != sink)
                        .map_or(v, |a| {
                            nodes.cell_of[nodes.copy_of[net.to[a] as usize] as usize]
                        });
                    path.push(next);
                }
                path
            })
        })
        .collect();
    if flow < n {
        return Outcome::Partial(Warm {
            through: paths,
            stuck: Vec::new(),
        });
    }
    // Every start carries a unit: `paths[i]` is robot i's.
    let steps: Steps = (0..=t_max)
        .map(|t| paths.iter().map(|p| p[t]).collect())
        .collect();
    Outcome::Complete(steps)
}

/// The most work (arcs times robots, each robot one shortest-path search
/// over the arcs) spent on finding, among the plans of the optimal
/// makespan, one with the fewest moves; a larger instance keeps the first
/// plan found.
pub const CHEAPEST_WORK: usize = 400_000_000;

/// The nodes of the copies: a copy is an in-node and an out-node joined
/// by an arc of capacity one, or, where it can only be entered and left
/// by waiting, one node (its one arc in already carries at most one unit).
struct Nodes {
    /// Per copy, its cell and its first node.
    cell_of: Vec<Cell>,
    first: Vec<u32>,
    /// Per node, its copy (the source and the sink: none).
    copy_of: Vec<u32>,
}

impl Nodes {
    /// A copy of `cell`, split in two nodes or not; returns its number.
    fn add(&mut self, cell: Cell, split: bool) -> u32 {
        let c = self.cell_of.len() as u32;
        self.cell_of.push(cell);
        self.first.push(self.copy_of.len() as u32);
        self.copy_of.push(c);
        if split {
            self.copy_of.push(c);
        }
        c
    }

    fn node_in(&self, c: u32) -> u32 {
        self.first[c as usize]
    }

    fn node_out(&self, c: u32) -> u32 {
        let next = self.first.get(c as usize + 1).copied();
        let end = next.unwrap_or(self.copy_of.len() as u32);
        end - 1
    }
}

/// What one horizon gave.
pub(super) enum Outcome {
    /// A plan for every robot.
    Complete(Steps),
    /// As many units as could get through, and the rest where they were
    /// left.
    Partial(Warm),
}

/// A horizon's maximum preflow, to warm-start a longer horizon with.
#[derive(Debug, Default)]
pub(super) struct Warm {
    /// The units that got through, each its cells from step 0 to the
    /// horizon.
    pub(super) through: Vec<Vec<Cell>>,
    /// The units that could not, each its cells from step 0 to the copy
    /// where it was left, and whether on that copy's out-node.
    stuck: Vec<(Vec<Cell>, bool)>,
}

/// The mean displacement from the starts to the targets, in cells.
fn general_direction(grid: &Grid, starts: &[Cell], targets: &[Cell]) -> (f64, f64) {
    let mean = |cells: &[Cell]| {
        let n = cells.len().max(1) as f64;
        let (sx, sy) = cells.iter().fold((0i64, 0i64), |(x, y), &c| {
            let (cx, cy) = grid.coords(c);
            (x + cx as i64, y + cy as i64)
        });
        (sx as f64 / n, sy as f64 / n)
    };
    let (a, b) = (mean(starts), mean(targets));
    (b.0 - a.0, b.1 - a.1)
}

/// Rank of the move from `v` to its neighbour `u`: 0 for the one most
/// along `way`, 3 for the one most against it.
fn preference(grid: &Grid, v: Cell, u: Cell, way: (f64, f64)) -> (i64, u32) {
    let (vx, vy) = grid.coords(v);
    let (ux, uy) = grid.coords(u);
    let along = (ux - vx) as f64 * way.0 + (uy - vy) as f64 * way.1;
    (-(along * 1e6).round() as i64, u)
}
