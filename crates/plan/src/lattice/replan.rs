//! Re-planning around crashed robots (`control`'s
//! `behavior::lattice::replan`): the planner a lattice robot is handed,
//! built from the facts of its scenario that planning needs
//! ([`ReplanSetup`]), so that the simulator and a robot process plan
//! alike.
//!
//! Every robot that re-plans asks with the same request and must get the
//! same plan; planning is a pure function of the request, so the answer
//! is kept and handed to every robot that asks the same: in the
//! simulator, which hands one planner to all its robots, a swarm of n
//! robots plans once, not n times. What each robot gets is exactly what it
//! would have computed itself, as a robot process does.

use super::flow::Moves;
use super::{plan_lattice, LatticeInput, Paths, ARC_BUDGET};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeSet, HashMap};
use std::sync::{Arc, Mutex};
use swarmform_core::{Footprint, LatticeAssignment, LatticeCell, Replan, ReplanRequest, Vec2};

type Answer = Result<Arc<Vec<LatticeAssignment>>, String>;

/// What re-planning needs of a scenario: its robots, targets, lattice and
/// planner settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplanSetup {
    /// The robots' footprint.
    pub footprint: Footprint,
    /// Clearance kept between footprints, m.
    pub clearance: f64,
    /// The target cells.
    pub targets: Vec<LatticeCell>,
    /// The lattice's spacing, m.
    pub cell: f64,
    /// Where the lattice's cell (0, 0) is, m.
    pub origin: Vec2,
    /// Free cells around the bounding box of robots and targets.
    pub margin: u32,
    /// The moves a step allows.
    pub moves: Moves,
    /// How the paths are found.
    pub paths: Paths,
    /// The range sensor's reach on a local-only radio, m (none: global).
    pub sight: Option<f64>,
    /// Robots in the whole swarm (repeats and timeouts stay the swarm's).
    pub swarm: u32,
}

/// The lattice planner of a [`ReplanSetup`], for re-planning.
#[derive(Debug)]
pub struct Replanner {
    setup: ReplanSetup,
    answers: Mutex<HashMap<ReplanRequest, Answer>>,
}

impl Replanner {
    /// The planner of `setup`.
    pub fn new(setup: ReplanSetup) -> Replanner {
        Replanner {
            setup,
            answers: Mutex::new(HashMap::new()),
        }
    }

    /// The cells on which a robot could touch a robot standing at one of
    /// `others` (mm) facing any way: turning there, or, on a target (where
    /// a robot ends its path and never turns), standing there.
    fn blocked(&self, others: &[(i32, i32)]) -> BTreeSet<LatticeCell> {
        let f = self.setup.footprint;
        let circumradius = 0.5 * f.length.hypot(f.width);
        let turning = 2.0 * circumradius + self.setup.clearance;
        let standing = circumradius + 0.5 * f.length.max(f.width) + self.setup.clearance;
        let targets: BTreeSet<LatticeCell> = self.setup.targets.iter().copied().collect();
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
        let s = &self.setup;
        // A robot taking part that stands nearer a robot that will not
        // move again than an axis-aligned robot beside one turning may
        // (the Burger's half width and its turning radius) stays where it
        // is too: the others plan round it, and the target it stands on,
        // if any, is filled.
        let f = s.footprint;
        let too_near = 0.5 * f.length.hypot(f.width) + 0.5 * f.length.max(f.width) + s.clearance;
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
            .targets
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
            .targets
            .iter()
            .copied()
            .filter(|c| !blocked.contains(c))
            .collect();
        let plan = plan_lattice(&LatticeInput {
            starts: &starts,
            headings: &headings,
            footprint: s.footprint,
            clearance: s.clearance,
            targets: &targets,
            cell: s.cell,
            origin: s.origin,
            margin: s.margin,
            obstacles: &obstacles,
            arc_budget: ARC_BUDGET,
            moves: s.moves,
            paths: s.paths,
            follow: true,
            sight: s.sight,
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
            a.swarm = s.swarm;
            robots[k] = Some(a);
        }
        for &k in &fixed {
            let here = self.centre(request.robots[k].1);
            robots[k] = Some(LatticeAssignment {
                path: vec![here; 3],
                after: vec![Vec::new(); 3],
                turn_after: vec![Vec::new(); 3],
                cell: s.cell,
                swarm: s.swarm,
                seen: Vec::new(),
            });
        }
        Ok(Arc::new(robots.into_iter().flatten().collect()))
    }
}

impl Replan for Replanner {
    fn cell_of(&self, p: Vec2) -> LatticeCell {
        let q = (p - self.setup.origin) * (1.0 / self.setup.cell);
        (q.x.round() as i32, q.y.round() as i32)
    }

    fn centre(&self, (c, r): LatticeCell) -> Vec2 {
        let cell = self.setup.cell;
        self.setup.origin + Vec2::new(c as f64 * cell, r as f64 * cell)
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
