//! Exhaustive model check of the lattice planner's holding protocol,
//! driving the real transition code ([`Holding`]) on plans the real
//! planner makes for small grids.
//!
//! Every interleaving of: a robot starting its move into the next cell
//! (only if it may enter it, and may turn where its path turns), a robot
//! leaving its cell on the way (it announces that), a robot arriving (it
//! announces the index; a robot driving in behind one that drives out of
//! the same cell the same way arrives only after that one has, as the
//! speed law keeps it behind), a robot repeating its newest state, and
//! every message in flight being delivered, lost or delivered twice (a
//! copy kept in flight); with and without one robot crashing (it stops
//! moving and sending, for good, at any point; not for the three-robot
//! plan of the reference `following` moves, to keep the check to minutes).
//!
//! Checked in every reachable state: no cell is held by two robots (a
//! robot holds the cell it reached and every further cell it may enter),
//! but for a robot that has left a cell and the one driving into it
//! behind it the same way (rule H5).
//! Checked without a crash: from every reachable state, delivering what
//! is sent reaches the state where every robot stands on its last cell
//! (no robot waits forever, every target fills).

mod common;

use rustc_hash::FxHashMap;
use std::collections::{BTreeSet, HashMap};
use std::rc::Rc;
use swarmform_control::behavior::lattice::hold::Holding;
use swarmform_core::{Footprint, LatticeAssignment, Stage, Vec2};
use swarmform_plan::lattice::flow::Moves;
use swarmform_plan::lattice::{plan_lattice, LatticeInput, Paths, ARC_BUDGET};

const CELL: f64 = 0.25;

#[derive(Clone, PartialEq, Eq, Hash)]
struct Model {
    hold: Vec<Holding>,
    moving: Vec<bool>,
    crashed: Option<usize>,
    /// Messages in flight: (from, to, index, stage); any of them may
    /// arrive in any order.
    flight: BTreeSet<(usize, usize, u32, Stage)>,
}

struct Instance {
    plans: Vec<LatticeAssignment>,
    /// How many messages per sender and receiver may be in flight at once
    /// (more than one: they may overtake each other).
    in_flight: usize,
}

impl Instance {
    fn new(
        starts: &[(i32, i32)],
        targets: &[(i32, i32)],
        moves: Moves,
        in_flight: usize,
    ) -> Instance {
        let pos: Vec<Vec2> = starts
            .iter()
            .map(|&(c, r)| Vec2::new(c as f64 * CELL, r as f64 * CELL))
            .collect();
        let headings = vec![std::f64::consts::FRAC_PI_2; pos.len()];
        let plan = plan_lattice(&LatticeInput {
            starts: &pos,
            headings: &headings,
            footprint: Footprint {
                length: 0.138,
                width: 0.178,
            },
            clearance: 0.01,
            turn_margin: 0.0,
            targets,
            cell: CELL,
            origin: Vec2::ZERO,
            margin: 0,
            obstacles: &[],
            exits: &[],
            ends: &[],
            cells: None,
            arc_budget: ARC_BUDGET,
            moves,
            paths: Paths::Flow,
            follow: true,
            sight: None,
        })
        .expect("plans");
        Instance {
            plans: plan.robots,
            in_flight,
        }
    }

    fn key(p: Vec2) -> (i64, i64) {
        ((p.x / CELL).round() as i64, (p.y / CELL).round() as i64)
    }

    fn start(&self) -> Model {
        Model {
            hold: self
                .plans
                .iter()
                .enumerate()
                .map(|(i, a)| Holding::new(i as u32, a.after.clone(), a.turn_after.clone()))
                .collect(),
            moving: vec![false; self.plans.len()],
            crashed: None,
            flight: BTreeSet::new(),
        }
    }

    /// Whether robot i's path turns at index k.
    fn turns_at(&self, i: usize, k: usize) -> bool {
        let p = &self.plans[i].path;
        if k == 0 || k + 1 >= p.len() {
            return false;
        }
        let (a, b) = (p[k] - p[k - 1], p[k + 1] - p[k]);
        a.norm() > 1e-9 && (a.x * b.y - a.y * b.x).abs() > 1e-9
    }

    /// The step robot `i` takes out of path index `k`, if any.
    fn out_of(&self, i: usize, k: usize) -> Option<Vec2> {
        let p = &self.plans[i].path;
        (k + 1 < p.len()).then(|| p[k + 1] - p[k])
    }

    /// Whether robot `i` drives (or may drive) into its path index `k`
    /// behind robot `j`, which is driving out of that cell the same way.
    fn behind(&self, m: &Model, i: usize, k: usize, j: usize) -> bool {
        let kj = m.hold[j].reached() as usize;
        let (pi, pj) = (&self.plans[i].path, &self.plans[j].path);
        m.moving[j]
            && k >= 1
            && Self::key(pi[k]) == Self::key(pj[kj])
            && self
                .out_of(j, kj)
                .is_some_and(|d| d.dist(pi[k] - pi[k - 1]) < 1e-9)
    }

    fn send(&self, m: &mut Model, from: usize) {
        let (index, stage) = (m.hold[from].reached(), m.hold[from].stage());
        for to in 0..self.plans.len() {
            if to != from {
                m.flight.insert((from, to, index, stage));
                // Past the bound, the oldest of the pair is lost.
                let pair: Vec<_> = m
                    .flight
                    .iter()
                    .copied()
                    .filter(|&(f, t, _, _)| f == from && t == to)
                    .collect();
                for &old in pair.iter().take(pair.len().saturating_sub(self.in_flight)) {
                    m.flight.remove(&old);
                }
            }
        }
    }

    /// Every successor of `m`; `faults`: loss, duplication and a crash.
    fn next(&self, m: &Model, faults: bool) -> Vec<Model> {
        let mut out = Vec::new();
        let n = self.plans.len();
        for i in 0..n {
            if m.crashed == Some(i) {
                continue;
            }
            let k = m.hold[i].reached() as usize;
            if m.moving[i] && m.hold[i].stage() < Stage::Left {
                let mut s = m.clone();
                assert!(s.hold[i].leave(), "a moving robot holds its next cell");
                self.send(&mut s, i);
                out.push(s);
            } else if m.moving[i] {
                if !(0..n).any(|j| j != i && self.behind(m, i, k + 1, j)) {
                    let mut s = m.clone();
                    s.moving[i] = false;
                    s.hold[i]
                        .arrive()
                        .expect("a moving robot holds its next cell");
                    self.send(&mut s, i);
                    out.push(s);
                }
            } else if k + 1 < self.plans[i].path.len()
                && m.hold[i].may_enter(k + 1)
                && (!self.turns_at(i, k) || m.hold[i].may_turn(k))
            {
                // It turned (or needed no turn) and sets off: it says so.
                let mut s = m.clone();
                s.moving[i] = true;
                s.hold[i].turn_done();
                self.send(&mut s, i);
                out.push(s);
            }
            // The periodic repeat of its newest index.
            let mut s = m.clone();
            self.send(&mut s, i);
            if s != *m {
                out.push(s);
            }
            if faults && m.crashed.is_none() {
                let mut s = m.clone();
                s.crashed = Some(i);
                s.flight.retain(|&(f, _, _, _)| f != i);
                out.push(s);
            }
        }
        for &msg @ (from, to, index, stage) in &m.flight {
            let mut delivered = m.clone();
            delivered.flight.remove(&msg);
            if delivered.crashed != Some(to) {
                delivered.hold[to].hear(from as u32, index, stage);
            }
            if faults {
                let mut lost = m.clone();
                lost.flight.remove(&msg);
                out.push(lost);
                let mut twice = delivered.clone();
                twice.flight.insert(msg);
                out.push(twice);
            }
            out.push(delivered);
        }
        out
    }

    /// No cell held by two robots, but for one that has left it and one
    /// driving (or to drive) into it behind it the same way; and that only
    /// while the one ahead is leaving.
    fn safe(&self, m: &Model) -> Result<(), String> {
        let mut owner: HashMap<(i64, i64), (usize, usize)> = HashMap::new();
        for (i, h) in m.hold.iter().enumerate() {
            let path = &self.plans[i].path;
            let from = h.reached() as usize;
            for (k, &cell) in path
                .iter()
                .enumerate()
                .take(h.holds_to() as usize + 1)
                .skip(from)
            {
                if let Some((j, kj)) = owner.insert(Self::key(cell), (i, k)) {
                    let leaving = |r: usize| m.hold[r].stage() == Stage::Left;
                    let shared = (leaving(j) && self.behind(m, i, k, j))
                        || (leaving(i) && self.behind(m, j, kj, i));
                    if j != i && !shared {
                        return Err(format!("robots {j} and {i} both hold {cell:?}"));
                    }
                }
            }
        }
        Ok(())
    }

    fn done(&self, m: &Model) -> bool {
        m.hold.iter().all(Holding::done) && !m.moving.iter().any(|&x| x)
    }
}

/// Explores every state; returns the number of states.
fn check(inst: &Instance, faults: bool) -> usize {
    let first = Rc::new(inst.start());
    let mut seen: FxHashMap<Rc<Model>, u32> = FxHashMap::default();
    seen.insert(first.clone(), 0);
    let mut order = vec![first];
    // The edges reversed, for the liveness check (kept without faults only).
    let mut back: Vec<Vec<u32>> = vec![Vec::new()];
    let mut at = 0;
    while at < order.len() {
        let m = order[at].clone();
        inst.safe(&m).unwrap();
        for s in inst.next(&m, faults) {
            let (id, new) = common::number(&mut seen, &mut order, s);
            if new && !faults {
                back.push(Vec::new());
            }
            if !faults {
                back[id as usize].push(at as u32);
            }
        }
        at += 1;
    }
    if !faults {
        // Liveness: every state reaches the end (backward search from the
        // final states over the reversed edges).
        let live = common::reaching(&back, |i| inst.done(&order[i]));
        assert!(
            live.iter().any(|&l| l),
            "no state has every robot on its last cell"
        );
        let stuck = live.iter().filter(|&&l| !l).count();
        assert_eq!(stuck, 0, "{stuck} states cannot reach the end");
    }
    order.len()
}

/// Two robots side by side and two in a column moving across a 3 x 2
/// grid (messages may overtake each other), and three robots on it.
fn instances(moves: Moves) -> Vec<Instance> {
    vec![
        Instance::new(&[(0, 0), (1, 0)], &[(2, 1), (2, 0)], moves, 2),
        Instance::new(&[(0, 0), (0, 1)], &[(2, 1), (2, 0)], moves, 2),
        Instance::new(
            &[(0, 0), (1, 0), (0, 1)],
            &[(2, 0), (2, 1), (1, 1)],
            moves,
            1,
        ),
    ]
}

/// The instances of both kinds of move, each plan once (on the smallest
/// instances both kinds may plan alike).
fn distinct() -> Vec<(Moves, usize, Instance)> {
    let mut out: Vec<(Moves, usize, Instance)> = Vec::new();
    for moves in [Moves::Alternating, Moves::Following] {
        for (k, inst) in instances(moves).into_iter().enumerate() {
            if !out.iter().any(|(_, _, o)| o.plans == inst.plans) {
                out.push((moves, k, inst));
            }
        }
    }
    out
}

#[test]
fn no_cell_is_ever_held_twice_and_every_robot_arrives() {
    for (moves, k, inst) in distinct() {
        let states = check(&inst, false);
        println!("{moves:?} instance {k}: {states} states without faults");
        assert!(states > 10);
    }
}

#[test]
fn loss_duplication_and_a_crash_never_let_two_robots_hold_a_cell() {
    for (moves, k, inst) in distinct() {
        // The three-robot plan of the reference moves (3.3 million states
        // with faults, minutes) is checked without faults only.
        if moves == Moves::Following && inst.plans.len() > 2 {
            continue;
        }
        let states = check(&inst, true);
        println!("{moves:?} instance {k}: {states} states with faults");
    }
}

#[test]
fn some_robot_drives_in_behind_another_in_the_instances() {
    // Rule H5 is exercised: some wait is for a robot to have left a cell.
    let follows = distinct()
        .iter()
        .flat_map(|(_, _, inst)| &inst.plans)
        .flat_map(|p| &p.after)
        .flatten()
        .filter(|w| w.left)
        .count();
    assert!(follows > 0);
}
