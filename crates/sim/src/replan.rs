//! The planner the simulator hands its lattice robots for re-planning
//! around crashed robots (`control`'s `behavior::lattice::replan`): the
//! scenario's lattice and targets, planned with the scenario's planner.
//!
//! Every robot that re-plans asks with the same request and must get the
//! same plan; planning is a pure function of the request, so the answer
//! is kept and handed to every robot that asks the same, and a swarm of n
//! robots plans once, not n times. What each robot gets is exactly what it
//! would have computed itself, as a robot process does.

use crate::plan::LATTICE_CLEARANCE_M;
use crate::scenario::Scenario;
use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex};
use swarmform_core::{LatticeAssignment, LatticeCell, Replan, ReplanRequest, Vec2};
use swarmform_plan::lattice::{plan_lattice, LatticeInput, ARC_BUDGET};

type Answer = Result<Arc<Vec<LatticeAssignment>>, String>;

/// A scenario's lattice planner, for re-planning.
#[derive(Debug)]
pub struct LatticeReplanner {
    s: Scenario,
    swarm: u32,
    answers: Mutex<HashMap<ReplanRequest, Answer>>,
}

impl LatticeReplanner {
    /// The planner of `s`.
    pub fn new(s: &Scenario) -> LatticeReplanner {
        LatticeReplanner {
            s: s.clone(),
            swarm: s.start.len() as u32,
            answers: Mutex::new(HashMap::new()),
        }
    }

    /// The cells on which a robot could touch a robot standing at one of
    /// `others` (mm) facing any way: turning there, or, on a target (where
    /// a robot ends its path and never turns), standing there.
    fn blocked(&self, others: &[(i32, i32)]) -> BTreeSet<LatticeCell> {
        let f = self.s.robot.footprint;
        let circumradius = 0.5 * f.length.hypot(f.width);
        let turning = 2.0 * circumradius + LATTICE_CLEARANCE_M;
        let standing = circumradius + 0.5 * f.length.max(f.width) + LATTICE_CLEARANCE_M;
        let targets: BTreeSet<LatticeCell> = self.s.target.cells.iter().copied().collect();
        let mut out = BTreeSet::new();
        for &(x, y) in others {
            let q = Vec2::new(f64::from(x), f64::from(y)) * 1e-3;
            let (c, r) = self.cell_of(q);
            for dc in -1..=1 {
                for dr in -1..=1 {
                    let cell = (c + dc, r + dr);
                    let reach = if targets.contains(&cell) {
                        standing
                    } else {
                        turning
                    };
                    if self.centre(cell).dist(q) < reach {
                        out.insert(cell);
                    }
                }
            }
        }
        out
    }

    fn plan(&self, request: &ReplanRequest) -> Answer {
        let s = &self.s;
        // A robot taking part that stands nearer a robot that will not
        // move again than an axis-aligned robot beside one turning may
        // (the Burger's half width and its turning radius) stays where it
        // is too: the others plan round it, and the target it stands on,
        // if any, is filled.
        let f = s.robot.footprint;
        let too_near =
            0.5 * f.length.hypot(f.width) + 0.5 * f.length.max(f.width) + LATTICE_CLEARANCE_M;
        let others: Vec<Vec2> = request
            .others
            .iter()
            .map(|&(x, y)| Vec2::new(f64::from(x), f64::from(y)) * 1e-3)
            .collect();
        let (mut fixed, mut moving): (Vec<usize>, Vec<usize>) = (0..request.robots.len())
            .partition(|&k| {
                let here = self.centre(request.robots[k].1);
                others.iter().any(|q| q.dist(here) < too_near)
            });
        let near = self.blocked(&request.others);
        // Robots that will not move again may stand on more targets than
        // crashed: then as many robots as there are targets move, and
        // those farthest from any target left stay where they are.
        let cell_of = |k: usize| request.robots[k].1;
        let free: Vec<LatticeCell> = s
            .target
            .cells
            .iter()
            .copied()
            .filter(|c| !near.contains(c) && !fixed.iter().any(|&k| cell_of(k) == *c))
            .collect();
        if free.len() < moving.len() {
            let far = |k: usize| {
                let (c, r) = cell_of(k);
                free.iter()
                    .map(|&(tc, tr)| (tc - c).abs() + (tr - r).abs())
                    .min()
                    .unwrap_or(i32::MAX)
            };
            moving.sort_by_key(|&k| (std::cmp::Reverse(far(k)), k));
            let extra = moving.len() - free.len();
            fixed.extend(moving.drain(..extra));
            moving.sort_unstable();
            fixed.sort_unstable();
        }
        let mut blocked = near;
        for &k in &fixed {
            blocked.insert(cell_of(k));
        }
        for &k in &moving {
            blocked.remove(&cell_of(k));
        }
        let obstacles: Vec<LatticeCell> = blocked.iter().copied().collect();
        let starts: Vec<Vec2> = moving
            .iter()
            .map(|&k| self.centre(request.robots[k].1))
            .collect();
        let headings = vec![0.0; starts.len()];
        let targets: Vec<LatticeCell> = s
            .target
            .cells
            .iter()
            .copied()
            .filter(|c| !blocked.contains(c))
            .collect();
        let plan = plan_lattice(&LatticeInput {
            starts: &starts,
            headings: &headings,
            footprint: s.robot.footprint,
            clearance: LATTICE_CLEARANCE_M,
            targets: &targets,
            cell: s.target.cell,
            origin: s.target.origin,
            margin: s.planner.margin,
            obstacles: &obstacles,
            arc_budget: ARC_BUDGET,
            moves: s.planner.moves,
            paths: s.planner.paths,
            follow: true,
            sight: (!s.radio.global).then_some(swarmform_control::drive::guard::GUARD_RANGE_M),
        })
        .map_err(|e| e.to_string())?;
        let mut robots: Vec<Option<LatticeAssignment>> = vec![None; request.robots.len()];
        for (&k, mut a) in moving.iter().zip(plan.robots) {
            // The plan names robots by their place among those moving.
            let waits = a.after.iter_mut().chain(a.turn_after.iter_mut()).flatten();
            for w in waits.chain(a.seen.iter_mut().map(|s| &mut s.wait)) {
                w.robot = request.robots[moving[w.robot as usize]].0;
            }
            // Repeats and timeouts stay those of the whole swarm.
            a.swarm = self.swarm;
            robots[k] = Some(a);
        }
        for &k in &fixed {
            let here = self.centre(request.robots[k].1);
            robots[k] = Some(LatticeAssignment {
                path: vec![here; 3],
                after: vec![Vec::new(); 3],
                turn_after: vec![Vec::new(); 3],
                cell: s.target.cell,
                swarm: self.swarm,
                seen: Vec::new(),
            });
        }
        Ok(Arc::new(robots.into_iter().flatten().collect()))
    }
}

impl Replan for LatticeReplanner {
    fn cell_of(&self, p: Vec2) -> LatticeCell {
        let q = (p - self.s.target.origin) * (1.0 / self.s.target.cell);
        (q.x.round() as i32, q.y.round() as i32)
    }

    fn centre(&self, c: LatticeCell) -> Vec2 {
        self.s.target.cell_pos(c)
    }

    fn replan(&self, request: &ReplanRequest) -> Answer {
        // A robot that finds the lock poisoned plans for itself.
        if let Ok(answers) = self.answers.lock() {
            if let Some(a) = answers.get(request) {
                return a.clone();
            }
        }
        let answer = self.plan(request);
        if let Ok(mut answers) = self.answers.lock() {
            answers.insert(request.clone(), answer.clone());
        }
        answer
    }
}
