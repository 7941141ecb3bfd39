//! What a halted lattice robot sees before it says where it stands
//! (docs/lattice.md, rule R3): whether the robots it sees have settled,
//! and where its entry conditions put robots it takes for crashed.

use super::replan::{SAME_PLACE_M, SAME_ROBOT_M, SETTLED_OFF_CELL_S, STANDING_SPEED};
use super::LatticeRobot;
use crate::Neighbour;
use std::collections::BTreeMap;
use swarmform_core::{millimetres, RobotId, Stage, Vec2};

/// The path index of a lattice robot's first lattice cell (the plan's
/// `onto::ON_LATTICE`: index 0 is where it was deployed, 1 the end of its
/// x leg onto the lattice).
const ON_LATTICE: u32 = 2;

/// How far apart the points put along the leg a crashed robot was last
/// heard on are, m.
const ALONG_WAY_M: f64 = 0.01;

impl LatticeRobot {
    /// Whether every robot it sees stands, each on a cell's centre or, off
    /// every centre, where it has stood for [`SETTLED_OFF_CELL_S`] since
    /// this robot stopped: only then is where it sees them worth sending.
    pub(super) fn neighbours_settled(&mut self, now: f64, neighbours: &[Neighbour]) -> bool {
        let (Some(planner), Some(h)) = (self.rp.planner.clone(), self.rp.halt.as_mut()) else {
            return false;
        };
        let here = self.estimate.p;
        let standing: Vec<(Vec2, f64)> = neighbours
            .iter()
            .map(|n| {
                let p = here + n.rel_pos;
                let since = h
                    .standing
                    .iter()
                    .find(|(q, _)| q.dist(p) <= SAME_PLACE_M)
                    .map_or(now, |&(_, t)| t);
                (
                    p,
                    if n.vel.norm() < STANDING_SPEED {
                        since
                    } else {
                        now
                    },
                )
            })
            .collect();
        let settled = neighbours.iter().zip(&standing).all(|(n, &(p, since))| {
            let on_cell = planner.centre(planner.cell_of(p)).dist(p) <= 0.5 * SAME_ROBOT_M;
            n.vel.norm() < STANDING_SPEED && (on_cell || now - since >= SETTLED_OFF_CELL_S)
        });
        h.standing = standing;
        settled
    }

    /// Where robots it takes for crashed may stand on its way, as far as
    /// its entry conditions tell: a cell of its path ahead that it may
    /// enter only once such a robot has left it, which that robot was last
    /// heard to have reached and not left, or which is the next cell of
    /// that robot's path (its news of getting there may have been lost, or
    /// never sent). Reported as seen there, so that the new plan keeps
    /// clear of it where no robot taking part stands near enough to see it
    /// (the range sensor's reach is 0.5 m).
    pub(super) fn crashed_ahead(&self) -> Vec<Vec2> {
        // Past the move onto the lattice (path indices 0 to 2), where
        // every wait is for a robot to leave the cell waited for.
        let from = (self.hold.reached() as usize + 1).max(ON_LATTICE as usize + 1);
        let mut out = Vec::new();
        for (k, waits) in self.plan.after.iter().enumerate().skip(from) {
            for w in waits.iter().filter(|w| self.rp.failed().contains(&w.robot)) {
                // The index of that robot on this cell (a plan comes over
                // the network to a robot process: nothing here may panic).
                let Some(on) = w.index.checked_sub(u32::from(!w.left)) else {
                    continue;
                };
                if on < ON_LATTICE {
                    continue;
                }
                let here = self.hold.known(w.robot).is_some_and(|(index, stage)| {
                    (index == on && stage < Stage::Left) || index.saturating_add(1) == on
                });
                if let Some(&cell) = self.plan.path.get(k).filter(|_| here) {
                    out.push(cell);
                }
            }
        }
        out
    }

    /// Where robots it takes for crashed may stand, by the furthest the
    /// robots that report heard each get (`heard`: the index of its path,
    /// and whether it had left that point): every point, a centimetre
    /// apart, of the leg it was on, or the point it stood on (heard of by
    /// none, its first leg). The robots that plan keep clear of them, as
    /// of HALTED's `ahead`, where no robot taking part stands near enough
    /// to see them empty: a robot that crashed on its way onto the
    /// lattice, before the robots around it moved on, is seen by none and
    /// in no entry condition of theirs (since 2026-12-24). A robot not in
    /// the plan driven (one that crashed before it) has no path here.
    pub(super) fn crashed_as_heard(&self, heard: &BTreeMap<RobotId, (u32, Stage)>) -> Vec<Vec2> {
        let mut out = Vec::new();
        for &r in self.rp.failed() {
            let path = self.path_driven(r);
            let (index, gone) = heard
                .get(&r)
                .map_or((0, true), |&(index, stage)| (index, stage == Stage::Left));
            let from = index as usize;
            // Past its last point (its news came over the network), none.
            let Some(&a) = path.get(from) else {
                continue;
            };
            let b = if gone {
                path.get(from + 1).copied().unwrap_or(a)
            } else {
                a
            };
            let steps = (a.dist(b) / ALONG_WAY_M).ceil().max(1.0) as u32;
            out.extend((0..=steps).map(|k| a + (b - a) * (f64::from(k) / f64::from(steps))));
        }
        out
    }

    /// The legs robots it takes for crashed were last heard to face
    /// along, mm: for each heard to have turned at or left a point of its
    /// path (by any report, `heard`), the leg from that point to the
    /// next, where it runs along an axis. Such a robot turns again only
    /// at that leg's end: one seen on the leg short of its end faces
    /// along it (docs/lattice.md, R4).
    pub(super) fn crashed_driving(
        &self,
        heard: &BTreeMap<RobotId, (u32, Stage)>,
    ) -> Vec<((i32, i32), (i32, i32))> {
        let mut out = Vec::new();
        for &r in self.rp.failed() {
            let Some(&(index, stage)) = heard.get(&r) else {
                continue;
            };
            if stage < Stage::Turned {
                continue;
            }
            let path = self.path_driven(r);
            let from = index as usize;
            let (Some(&a), Some(&b)) = (path.get(from), path.get(from + 1)) else {
                continue;
            };
            let (a, b) = (millimetres(a), millimetres(b));
            if a != b && (a.0 == b.0 || a.1 == b.1) {
                out.push((a, b));
            }
        }
        out.sort_unstable();
        out
    }

    /// `robot`'s path in the plan this robot drove (the first plan's,
    /// before any re-plan; empty where it has none).
    fn path_driven(&self, robot: RobotId) -> Vec<Vec2> {
        let Some(planner) = &self.rp.planner else {
            return Vec::new();
        };
        match &self.rp.plans {
            Some((ids, plans)) => ids
                .iter()
                .position(|&id| id == robot)
                .and_then(|i| plans.get(i))
                .map_or_else(Vec::new, |p| p.path.clone()),
            None => planner.first_path(robot),
        }
    }
}
