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
use swarmform_core::{
    metres, Footprint, LatticeAssignment, LatticeCell, Replan, ReplanRequest, RobotId, Vec2,
};

mod facing;
mod late;
mod onto_after;
mod stand_only;

type Answer = Result<Arc<Vec<LatticeAssignment>>, String>;

/// How far off a robot's line, m, the robots too near it to turn may
/// stand for it to back out along that line. A robot that near on its
/// line is one it followed or one that followed it, so it faces along the
/// line; 6 cm is what re-planning takes for one robot seen twice
/// (`SAME_ROBOT_M` in control), two estimates' error.
const LINE_M: f64 = 0.06;

/// What re-planning needs of a scenario: its robots, targets, lattice and
/// planner settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplanSetup {
    /// The robots' footprint.
    pub footprint: Footprint,
    /// Clearance kept between footprints, m.
    pub clearance: f64,
    /// More clearance kept between two robots turning at once while
    /// moving onto the lattice, m ([`LatticeInput::turn_margin`]).
    #[serde(default)]
    pub turn_margin: f64,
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
    /// Per robot, by id, its path in the first plan, mm: where a robot
    /// that crashed may stand, by the last news of it, where no robot
    /// taking part sees it.
    #[serde(default)]
    pub first_paths: Vec<Vec<(i32, i32)>>,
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
        let (turning, standing) = (self.turning_reach(), self.standing_reach());
        let targets: BTreeSet<LatticeCell> = self.setup.targets.iter().copied().collect();
        let mut out = BTreeSet::new();
        for &(x, y) in others {
            let q = metres((x, y));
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

    /// How near a robot that will not move again a robot may stand and
    /// drive, m: an axis-aligned robot beside one at any heading (the
    /// Burger's half length and its turning radius).
    fn standing_reach(&self) -> f64 {
        let f = self.setup.footprint;
        f.beside_any_heading() + self.setup.clearance
    }

    /// How near a robot that will not move again a robot may turn, m: two
    /// turning radii.
    fn turning_reach(&self) -> f64 {
        let f = self.setup.footprint;
        2.0 * f.circumradius() + self.setup.clearance
    }

    fn plan(&self, request: &ReplanRequest) -> Answer {
        let mut plans = self.plan_stage(request)?;
        self.move_after_the_rest(request, &mut plans);
        Ok(Arc::new(plans))
    }

    /// The plan of every robot of the request, those that stay included.
    fn plan_stage(&self, request: &ReplanRequest) -> Result<Vec<LatticeAssignment>, String> {
        let s = &self.setup;
        let robots = &request.robots;
        let at = |k: usize| robots[k].at(|c| self.centre(c));
        // A robot taking part that stands nearer a robot that will not
        // move again than an axis-aligned robot beside one turning may
        // stays where it is too: the others plan round it, and the target
        // it stands on, if any, is filled.
        let too_near = self.standing_reach();
        let seen = |&q: &(i32, i32)| metres(q);
        let (mut fixed, mut moving): (Vec<usize>, Vec<usize>) = (0..robots.len()).partition(|&k| {
            request
                .others
                .iter()
                .any(|q| seen(q).dist(at(k)) < too_near)
        });
        // Of those, a robot with everything that near it on its own line
        // on one side backs straight out the other way instead, if the
        // cell there is clear (one way out: it may not turn where it
        // stands, and no robot may enter that cell).
        let mut exits: Vec<(usize, LatticeCell)> = Vec::new();
        let obstacles = self.obstacles(request, &fixed);
        let near_cells = self.blocked(&obstacles);
        for &k in &fixed {
            let Some(exit) = self.way_out(request, k, &fixed, &obstacles, &near_cells) else {
                continue;
            };
            exits.push((k, exit));
        }
        fixed.retain(|k| !exits.iter().any(|e| e.0 == *k));
        moving.extend(exits.iter().map(|e| e.0));
        moving.sort_unstable();
        // Robots that will not move again may stand on more targets than
        // crashed: then as many robots as there are targets move, and
        // those backing out, then those farthest from any target left,
        // stay where they are.
        let cell_of = |k: usize| robots[k].cell;
        let near = self.blocked(&self.obstacles(request, &fixed));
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
            // One that would back out stays first: where it stays, no robot
            // must leave the cell it would back out to for it.
            let backs_out = |k: usize| exits.iter().any(|e| e.0 == k);
            moving.sort_by_key(|&k| (!backs_out(k), std::cmp::Reverse(far(k)), k));
            let extra = moving.len() - free.len();
            fixed.extend(moving.drain(..extra));
            moving.sort_unstable();
            fixed.sort_unstable();
            exits.retain(|e| moving.contains(&e.0));
        }
        // So does one stopped on its way onto the lattice, facing along
        // that line, while free targets are left for it: it moves onto the
        // lattice from a cell further back along it, its first leg the way
        // back (no turn where it stands).
        let mut backs: Vec<(usize, Vec2)> = Vec::new();
        let obstacles = self.obstacles(request, &fixed);
        for &k in &fixed {
            if moving.len() + backs.len() >= free.len() {
                break;
            }
            if let Some(back) = self.back_out(request, k, &obstacles) {
                backs.push((k, back));
            }
        }
        fixed.retain(|k| !backs.iter().any(|b| b.0 == *k));
        moving.extend(backs.iter().map(|b| b.0));
        moving.sort_unstable();
        // Where a robot off the lattice starts its move onto it from.
        let from = |backs: &[(usize, Vec2)], k: usize| {
            let back = backs.iter().find(|b| b.0 == k).map_or(Vec2::ZERO, |b| b.1);
            at(k) + back * s.cell
        };
        // And which way it faces there (as where it stands: one backing
        // out faces along its way back).
        let posed = |backs: &[(usize, Vec2)], k: usize| {
            let heading = robots[k]
                .pose
                .map_or(0.0, |[_, _, th]| f64::from(th) * 1e-3);
            (from(backs, k), heading)
        };
        // Those stepping aside to the column beside theirs, and where to.
        let mut sides: Vec<(usize, (Vec2, LatticeCell))> = Vec::new();
        // So does one stopped off the lattice too near a robot that will
        // not move again to turn by the disk of every heading, where the
        // robots that near face along its line (facing.rs) and leave it
        // room to turn and step aside, while free targets are left for it.
        let boxed: Vec<usize> = fixed
            .iter()
            .copied()
            .filter(|&k| robots[k].pose.is_some() && !request.driving.is_empty())
            .collect();
        for k in boxed {
            if moving.len() >= free.len() {
                break;
            }
            let rest: Vec<usize> = fixed.iter().copied().filter(|&j| j != k).collect();
            let (_, taken) = self.taken(request, &rest, &moving, &sides);
            let obstacles = self.obstacles(request, &rest);
            if let Some(side) = self.side_step(request, k, &taken, &obstacles) {
                sides.push((k, side));
                fixed = rest;
                moving.push(k);
                moving.sort_unstable();
            }
        }
        // Robots stopped on their way onto the lattice take cells clear of
        // everything that stays (onto_after.rs). Where no choice suits
        // them all, some stay, as below, and the rest choose again.
        let mut off: Vec<usize> = moving
            .iter()
            .copied()
            .filter(|&k| robots[k].pose.is_some() && !sides.iter().any(|s| s.0 == k))
            .collect();
        let (blocked, onto) = loop {
            let (blocked, mut taken) = self.taken(request, &fixed, &moving, &sides);
            let obstacles = self.obstacles(request, &fixed);
            let positions: Vec<(Vec2, f64)> = off.iter().map(|&k| posed(&backs, k)).collect();
            if let Some(onto) = self.onto_cells(request, &positions, &taken, &obstacles) {
                break (blocked, onto);
            }
            // Where no choice suits them all, those with no cell of their
            // own stay first, then those that do not fit beside the ones
            // before them in order (a robot backing out counted from where
            // it backs out to).
            let mut stay: Vec<usize> = off
                .iter()
                .copied()
                .filter(|&k| {
                    (self.onto_cells(request, &[posed(&backs, k)], &taken, &obstacles)).is_none()
                })
                .collect();
            if stay.is_empty() {
                let mut kept: Vec<(Vec2, f64)> = Vec::new();
                for &k in &off {
                    kept.push(posed(&backs, k));
                    if (self.onto_cells(request, &kept, &taken, &obstacles)).is_none() {
                        kept.pop();
                        stay.push(k);
                    }
                }
            }
            if stay.is_empty() {
                stay = off.clone();
            }
            // One that would stay for want of a cell in its own column
            // steps aside to a column beside it instead, where it can; or,
            // too near a robot that stays to move off where it stands,
            // backs out along its line away from it first (once).
            // One that backed out already and still has no cell is kept
            // off the lattice while others stay, who may leave it a cell;
            // with no other left to stay, it stays (until 2026-12-25 it was
            // kept then too, and the loop never ended).
            let others_stay = stay.iter().any(|k| !backs.iter().any(|b| b.0 == *k));
            let mut stepped = Vec::new();
            for &k in &stay {
                if backs.iter().any(|b| b.0 == k) {
                    if others_stay {
                        stepped.push(k);
                    }
                    continue;
                }
                if let Some(side) = self.side_step(request, k, &taken, &obstacles) {
                    taken.insert(side.1);
                    sides.push((k, side));
                    stepped.push(k);
                } else if let Some(back) = self.back_out(request, k, &obstacles) {
                    backs.push((k, back));
                    stepped.push(k);
                }
            }
            stay.retain(|k| !stepped.contains(k));
            off.retain(|k| !stepped.contains(k) || backs.iter().any(|b| b.0 == *k));
            backs.retain(|b| !stay.contains(&b.0));
            fixed.extend_from_slice(&stay);
            fixed.sort_unstable();
            moving.retain(|k| !stay.contains(k));
            off.retain(|k| !stay.contains(k));
        };
        // A way out onto a cell that ended up blocked (a robot that stays
        // stands there, or near it) is none: that robot stays too, and its
        // cell, near a robot that stays already, is blocked as theirs are.
        let (mut blocked, onto) = (blocked, onto);
        let shut: Vec<usize> = exits
            .iter()
            .filter(|e| blocked.contains(&e.1))
            .map(|e| e.0)
            .collect();
        if !shut.is_empty() {
            exits.retain(|e| !shut.contains(&e.0));
            moving.retain(|k| !shut.contains(k));
            blocked.extend(shut.iter().map(|&k| cell_of(k)));
            fixed.extend_from_slice(&shut);
            fixed.sort_unstable();
        }
        // So does one on its cell too near a robot that stays to turn
        // there, with no cell it may leave it for (stand_only.rs), until
        // none is left: the cell of one that stays is blocked, and may
        // have been another's way out.
        loop {
            let stuck = self.stuck(request, (&fixed, &moving), &exits, &blocked);
            if stuck.is_empty() {
                break;
            }
            moving.retain(|k| !stuck.contains(k));
            blocked.extend(stuck.iter().map(|&k| cell_of(k)));
            fixed.extend_from_slice(&stuck);
            fixed.sort_unstable();
        }
        let (mut starts, mut headings, mut cells) = (Vec::new(), Vec::new(), Vec::new());
        for &k in &moving {
            let side = sides.iter().find(|s| s.0 == k).map(|s| s.1);
            let (mut start, cell) = match off.iter().position(|&o| o == k) {
                Some(j) if j < onto.len() => onto[j],
                _ => side.unwrap_or_else(|| (self.centre(cell_of(k)), cell_of(k))),
            };
            // One backing out starts where it stands: its first leg runs
            // back along its line to the cells chosen from further back.
            if let Some(&(_, back)) = backs.iter().find(|b| b.0 == k) {
                let p = at(k);
                if back.x != 0.0 {
                    start.x = p.x;
                } else {
                    start.y = p.y;
                }
            }
            starts.push(start);
            cells.push(cell);
            // One backing out faces along its way out (it followed, or
            // was followed, along that line): no turn where it stands.
            let out = exits.iter().find(|e| e.0 == k).map(|&(_, (c, r))| {
                let (c0, r0) = cell_of(k);
                f64::from(r - r0).atan2(f64::from(c - c0))
            });
            headings.push(out.unwrap_or_else(|| {
                robots[k]
                    .pose
                    .map_or(0.0, |[_, _, th]| f64::from(th) * 1e-3)
            }));
        }
        let obstacle_cells: Vec<LatticeCell> = blocked.iter().copied().collect();
        let mut ways_out: Vec<(LatticeCell, LatticeCell)> =
            exits.iter().map(|&(k, e)| (cell_of(k), e)).collect();
        let (ends, stand_only) = self.stand_only(request, (&fixed, &moving), &exits, &blocked);
        ways_out.extend(stand_only);
        let targets: Vec<LatticeCell> = s
            .targets
            .iter()
            .copied()
            .filter(|c| !blocked.contains(c) && !ways_out.iter().any(|w| w.0 == *c))
            .collect();
        let plan = plan_lattice(&LatticeInput {
            starts: &starts,
            headings: &headings,
            footprint: s.footprint,
            clearance: s.clearance,
            turn_margin: s.turn_margin,
            targets: &targets,
            cell: s.cell,
            origin: s.origin,
            margin: s.margin,
            obstacles: &obstacle_cells,
            exits: &ways_out,
            ends: &ends,
            cells: Some(&cells),
            arc_budget: ARC_BUDGET,
            moves: s.moves,
            paths: s.paths,
            follow: true,
            sight: s.sight,
        })
        .map_err(|e| e.to_string())?;
        let mut out: Vec<Option<LatticeAssignment>> = vec![None; robots.len()];
        for (&k, mut a) in moving.iter().zip(plan.robots) {
            // The plan names robots by their place among those moving.
            let waits = a.after.iter_mut().chain(a.turn_after.iter_mut()).flatten();
            for w in waits.chain(a.seen.iter_mut().map(|s| &mut s.wait)) {
                w.robot = robots[moving[w.robot as usize]].robot;
            }
            // Repeats and timeouts stay those of the whole swarm.
            a.swarm = s.swarm;
            out[k] = Some(a);
        }
        for &k in &fixed {
            out[k] = Some(LatticeAssignment {
                path: vec![at(k); 3],
                after: vec![Vec::new(); 3],
                turn_after: vec![Vec::new(); 3],
                cell: s.cell,
                swarm: s.swarm,
                seen: Vec::new(),
            });
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// For robot `k` of the request, standing on its cell too near a robot
    /// that will not move again to turn there: the cell it may back out
    /// to, straight along its line, if every robot at `obstacles` (mm)
    /// that near it stands on that line ahead of it (within
    /// [`LINE_M`]), and the cell behind is clear of them all (not in
    /// `near_cells`, nor a cell of `fixed`, and the way there keeps
    /// [`Self::standing_reach`] from every other robot that stays).
    fn way_out(
        &self,
        request: &ReplanRequest,
        k: usize,
        fixed: &[usize],
        obstacles: &[(i32, i32)],
        near_cells: &BTreeSet<LatticeCell>,
    ) -> Option<LatticeCell> {
        let robots = &request.robots;
        if robots[k].pose.is_some() {
            return None;
        }
        let (c, r) = robots[k].cell;
        let p = self.centre((c, r));
        let reach = self.standing_reach();
        let all: Vec<Vec2> = obstacles.iter().map(|&q| metres(q)).collect();
        let (near, rest): (Vec<Vec2>, Vec<Vec2>) = all.iter().partition(|q| q.dist(p) < reach);
        let dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)];
        let &(dx, dy) = dirs.iter().find(|&&(dx, dy)| {
            let d = Vec2::new(f64::from(dx), f64::from(dy));
            !near.is_empty()
                && near
                    .iter()
                    .all(|&q| (q - p).dot(d) > 0.0 && (q - p).cross(d).abs() < LINE_M)
        })?;
        let exit = (c - dx, r - dy);
        let end = self.centre(exit);
        let clear = !near_cells.contains(&exit)
            && !fixed
                .iter()
                .any(|&j| j != k && robots[j].cell == exit && robots[j].pose.is_none())
            && rest.iter().all(|o| o.dist_to_segment(p, end) >= reach);
        clear.then_some(exit)
    }

    /// For robots of `moving` stopped off the lattice, choosing cells onto
    /// it round `fixed`: the cells no robot of `moving` may enter
    /// ([`Self::blocked_cells`]), and those with the cells they may not
    /// end on either, the cells of `moving`'s robots on the lattice and
    /// those chosen for robots stepping aside (`sides`).
    fn taken(
        &self,
        request: &ReplanRequest,
        fixed: &[usize],
        moving: &[usize],
        sides: &[(usize, (Vec2, LatticeCell))],
    ) -> (BTreeSet<LatticeCell>, BTreeSet<LatticeCell>) {
        let robots = &request.robots;
        let blocked = self.blocked_cells(request, fixed, moving);
        let taken = moving
            .iter()
            .filter(|&&k| robots[k].pose.is_none())
            .map(|&k| robots[k].cell)
            .chain(blocked.iter().copied())
            .chain(sides.iter().map(|s| s.1 .1))
            .collect();
        (blocked, taken)
    }

    /// Where robots that will not move again stand, mm: those seen, and
    /// those of `fixed` stopped off the lattice.
    fn obstacles(&self, request: &ReplanRequest, fixed: &[usize]) -> Vec<(i32, i32)> {
        let mut out = request.others.clone();
        out.extend(
            fixed
                .iter()
                .filter_map(|&k| request.robots[k].pose.map(|[x, y, _]| (x, y))),
        );
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The cells no robot of `moving` may enter: those near a robot that
    /// will not move again, and the cells of `fixed` (less those of
    /// `moving`'s robots on the lattice).
    fn blocked_cells(
        &self,
        request: &ReplanRequest,
        fixed: &[usize],
        moving: &[usize],
    ) -> BTreeSet<LatticeCell> {
        let robots = &request.robots;
        let mut blocked = self.blocked(&self.obstacles(request, fixed));
        for &k in fixed {
            if robots[k].pose.is_none() {
                blocked.insert(robots[k].cell);
            }
        }
        for &k in moving {
            if robots[k].pose.is_none() {
                blocked.remove(&robots[k].cell);
            }
        }
        blocked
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

    fn first_path(&self, robot: RobotId) -> Vec<Vec2> {
        let path = self.setup.first_paths.get(robot as usize);
        path.map_or_else(Vec::new, |p| p.iter().map(|&q| metres(q)).collect())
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
