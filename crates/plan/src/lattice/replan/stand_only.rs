//! Cells near enough a robot that will not move again to stand on but
//! not to turn on (docs/lattice.md, R4): a robot passing through one
//! would turn there, or might, so none does. A target there is a dead
//! end, where a robot may end its path; a robot standing on any other
//! such cell leaves it, and no robot enters it.

use super::Replanner;
use std::collections::BTreeSet;
use swarmform_core::{metres, LatticeCell, Replan, ReplanRequest};

impl Replanner {
    /// The targets near enough a robot standing at one of `others` (mm)
    /// for a robot to stand on (facing any way) but not to turn on (by the
    /// box of its headings where it is known to face along an axis,
    /// facing.rs): a robot may end its path on one, but not pass through
    /// it (it would turn there, or might).
    fn dead_ends(&self, request: &ReplanRequest, others: &[(i32, i32)]) -> BTreeSet<LatticeCell> {
        let standing = self.standing_reach();
        let mut out = BTreeSet::new();
        for &c in &self.setup.targets {
            let centre = self.centre(c);
            let stands = others.iter().all(|&q| metres(q).dist(centre) >= standing);
            if stands && !self.may_turn_at(request, others, centre) {
                out.insert(c);
            }
        }
        out
    }

    /// For the robots of `moving` round the robots of `fixed` that will
    /// not move again (`exits`: those backing out, and where to; `blocked`:
    /// the cells no robot may enter): the dead ends, and for each robot on
    /// the lattice standing on a cell it may not turn on, that cell and
    /// each free cell beside it it may leave it for (one way out; a dead
    /// end where none is free).
    pub(super) fn stand_only(
        &self,
        request: &ReplanRequest,
        fixed: &[usize],
        moving: &[usize],
        exits: &[(usize, LatticeCell)],
        blocked: &BTreeSet<LatticeCell>,
    ) -> (Vec<LatticeCell>, Vec<(LatticeCell, LatticeCell)>) {
        let robots = &request.robots;
        let staying = self.obstacles(request, fixed);
        let backing = |c: &LatticeCell| exits.iter().any(|&(k, _)| robots[k].cell == *c);
        let mut ends: Vec<LatticeCell> = self
            .dead_ends(request, &staying)
            .into_iter()
            .filter(|c| !blocked.contains(c) && !backing(c))
            .collect();
        let near = self.blocked(&staying);
        let mut ways_out = Vec::new();
        for &k in moving {
            let c = robots[k].cell;
            let on_cell = robots[k].pose.is_none();
            let turns = || self.may_turn_at(request, &staying, self.centre(c));
            if !on_cell || !near.contains(&c) || exits.iter().any(|e| e.0 == k) || turns() {
                continue;
            }
            let free: Vec<LatticeCell> = [(1, 0), (0, 1), (-1, 0), (0, -1)]
                .iter()
                .map(|&(dc, dr)| (c.0 + dc, c.1 + dr))
                .filter(|n| !blocked.contains(n))
                .collect();
            if free.is_empty() {
                ends.push(c);
            }
            ways_out.extend(free.into_iter().map(|n| (c, n)));
        }
        (ends, ways_out)
    }
}
