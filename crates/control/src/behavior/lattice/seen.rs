//! What a halted lattice robot sees before it says where it stands
//! (docs/lattice.md, rule R3): whether the robots it sees have settled,
//! and where its entry conditions put robots it takes for crashed.

use super::replan::{SAME_PLACE_M, SAME_ROBOT_M, SETTLED_OFF_CELL_S, STANDING_SPEED};
use super::LatticeRobot;
use crate::Neighbour;
use swarmform_core::{Stage, Vec2};

/// The path index of a lattice robot's first lattice cell (the plan's
/// `onto::ON_LATTICE`: index 0 is where it was deployed, 1 the end of its
/// x leg onto the lattice).
const ON_LATTICE: u32 = 2;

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
}
