//! Cells near enough a robot that will not move again to stand on but
//! not to turn on (docs/lattice.md, R4): a robot passing through one
//! would turn there, or might, so none does. A target there is a dead
//! end, where a robot may end its path; a robot standing on any other
//! such cell leaves it, and no robot enters it.

use super::Replanner;
use std::collections::BTreeSet;
use swarmform_core::{metres, wrap_angle, LatticeCell, Replan, ReplanRequest, Vec2};

/// How far off an axis, rad, the heading of a robot standing on its cell
/// may be for it to leave straight along that axis: one that stopped on
/// its cell squared up to an axis to within a few degrees; one further off
/// stopped mid-turn, and leaves no way without turning.
const ALONG_AXIS_RAD: f64 = 0.3;

/// What deciding where robots on cells they may not turn on may go
/// needs, found once per plan: where the robots that will not move again
/// stand (mm), the cells near enough them to stand on but not to turn
/// on, those backing out (and where to), and the cells no robot may
/// enter.
struct Round<'a> {
    staying: Vec<(i32, i32)>,
    near: BTreeSet<LatticeCell>,
    exits: &'a [(usize, LatticeCell)],
    blocked: &'a BTreeSet<LatticeCell>,
}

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

    /// The round of robots of `moving` round the robots of `fixed` that
    /// will not move again (`exits`: those backing out, and where to;
    /// `blocked`: the cells no robot may enter).
    fn round<'a>(
        &self,
        request: &ReplanRequest,
        fixed: &[usize],
        exits: &'a [(usize, LatticeCell)],
        blocked: &'a BTreeSet<LatticeCell>,
    ) -> Round<'a> {
        let staying = self.obstacles(request, fixed);
        let near = self.blocked(&staying);
        Round {
            staying,
            near,
            exits,
            blocked,
        }
    }

    /// For robot `k` of the request, on the lattice: where it stands on a
    /// cell near enough a robot that will not move again to stand on but
    /// not to turn on, each free cell beside it it may leave that cell
    /// for. Where its heading is known (HALTED's `facing`), those are only
    /// the cells straight ahead and behind it whose way there keeps
    /// [`Self::standing_reach`] from every robot that will not move again,
    /// or, from one nearer, the distance it stands at: it leaves without
    /// turning. `None` where it may turn where it stands.
    fn leaves_for(
        &self,
        request: &ReplanRequest,
        round: &Round,
        k: usize,
    ) -> Option<Vec<LatticeCell>> {
        let robot = &request.robots[k];
        let staying = &round.staying;
        let c = robot.cell;
        let p = self.centre(c);
        let near = round.near.contains(&c);
        let backs_out = round.exits.iter().any(|e| e.0 == k);
        if robot.pose.is_some() || !near || backs_out || self.may_turn_at(request, staying, p) {
            return None;
        }
        let reach = self.standing_reach();
        let straight = |n: LatticeCell| {
            let end = self.centre(n);
            robot.facing.is_none_or(|th| {
                let off = wrap_angle((end - p).angle() - f64::from(th) * 1e-3).abs();
                let along = off.min(std::f64::consts::PI - off) <= ALONG_AXIS_RAD;
                // No nearer any of them on the way than it stands now, if
                // nearer than that reach: straight away from one is fine.
                let keeps = |q: Vec2| q.dist_to_segment(p, end) >= reach.min(q.dist(p)) - 1e-9;
                along && staying.iter().all(|&q| keeps(metres(q)))
            })
        };
        let free = [(1, 0), (0, 1), (-1, 0), (0, -1)]
            .iter()
            .map(|&(dc, dr)| (c.0 + dc, c.1 + dr))
            .filter(|&n| !round.blocked.contains(&n) && straight(n))
            .collect();
        Some(free)
    }

    /// The robots of `moving` round the robots of `fixed` (`exits` and
    /// `blocked` as for `stand_only`) on a cell they may not turn on with
    /// no cell to leave it for ([`Self::leaves_for`]): they stay where
    /// they are.
    pub(super) fn stuck(
        &self,
        request: &ReplanRequest,
        (fixed, moving): (&[usize], &[usize]),
        exits: &[(usize, LatticeCell)],
        blocked: &BTreeSet<LatticeCell>,
    ) -> Vec<usize> {
        let round = self.round(request, fixed, exits, blocked);
        let none = |k: &usize| {
            self.leaves_for(request, &round, *k)
                .is_some_and(|free| free.is_empty())
        };
        moving.iter().copied().filter(none).collect()
    }

    /// For the robots of `moving` round the robots of `fixed` that will
    /// not move again (`exits`: those backing out, and where to; `blocked`:
    /// the cells no robot may enter): the dead ends, and for each robot on
    /// the lattice standing on a cell it may not turn on, that cell and
    /// each cell it may leave it for ([`Self::leaves_for`]; one way out,
    /// a dead end where there is none).
    pub(super) fn stand_only(
        &self,
        request: &ReplanRequest,
        (fixed, moving): (&[usize], &[usize]),
        exits: &[(usize, LatticeCell)],
        blocked: &BTreeSet<LatticeCell>,
    ) -> (Vec<LatticeCell>, Vec<(LatticeCell, LatticeCell)>) {
        let robots = &request.robots;
        let round = self.round(request, fixed, exits, blocked);
        let backing = |c: &LatticeCell| exits.iter().any(|&(k, _)| robots[k].cell == *c);
        let mut ends: Vec<LatticeCell> = self
            .dead_ends(request, &round.staying)
            .into_iter()
            .filter(|c| !blocked.contains(c) && !backing(c))
            .collect();
        let mut ways_out = Vec::new();
        for &k in moving {
            let Some(free) = self.leaves_for(request, &round, k) else {
                continue;
            };
            let c = robots[k].cell;
            if free.is_empty() {
                ends.push(c);
            }
            ways_out.extend(free.into_iter().map(|n| (c, n)));
        }
        (ends, ways_out)
    }
}
