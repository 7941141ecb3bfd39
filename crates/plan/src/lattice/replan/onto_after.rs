//! Moving robots stopped on their way onto the lattice onto it after a
//! crash (docs/lattice.md, R4): the cells they take, and which of them
//! back out a cell first.

use super::{Replanner, LINE_M};
use std::collections::BTreeSet;
use swarmform_core::{metres, millimetres, LatticeCell, Replan, ReplanRequest, Vec2};

/// How near its heading a leg must run for a robot to drive it without
/// turning first (the cosine: within 0.3 rad).
const ALONG_AXIS_COS: f64 = 0.955;

impl Replanner {
    /// For robot `k` of the request, stopped on its way onto the lattice
    /// too near a robot that will not move again to turn there: the way
    /// it may back straight out (a unit vector along an axis), if it faces
    /// along that axis (within 0.3 rad), every robot at `obstacles` (mm)
    /// that near it stands on that line on the other side (within
    /// [`LINE_M`]), and the way back a cell keeps
    /// [`Self::standing_reach`] from every other and from every other
    /// robot of the request but those behind it on its line, which it
    /// backs away from. Backing out along y, it
    /// must stand on a lattice line in x (its x leg, which comes first,
    /// would turn it where it stands).
    pub(super) fn back_out(
        &self,
        request: &ReplanRequest,
        k: usize,
        obstacles: &[(i32, i32)],
    ) -> Option<Vec2> {
        const ON_LINE: f64 = 0.1;
        let robot = &request.robots[k];
        let [x, y, th] = robot.pose?;
        let p = metres((x, y));
        let facing = Vec2::from_angle(f64::from(th) * 1e-3);
        let reach = self.standing_reach();
        let all: Vec<Vec2> = obstacles.iter().map(|&q| metres(q)).collect();
        // (Itself among them: it stays until it backs out.)
        let split = |within: f64| -> (Vec<Vec2>, Vec<Vec2>) {
            (all.iter())
                .filter(|q| q.dist(p) > 2e-3)
                .partition(|q| q.dist(p) < within)
        };
        // None nearer than a robot may stand beside one at any heading, but
        // some nearer than it may turn: those say the way out.
        let (near, rest) = match split(reach) {
            (near, _) if near.is_empty() => split(self.turning_reach()),
            both => both,
        };
        let dirs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)];
        let back = dirs.iter().map(|&(dx, dy)| Vec2::new(dx, dy)).find(|&d| {
            facing.dot(d).abs() >= ALONG_AXIS_COS
                && !near.is_empty()
                && near
                    .iter()
                    .all(|&q| (q - p).dot(d) < 0.0 && (q - p).cross(d).abs() < LINE_M)
        })?;
        if back.y != 0.0 {
            let q = (p.x - self.setup.origin.x) / self.setup.cell;
            if (q - q.round()).abs() > ON_LINE {
                return None;
            }
        }
        // Clear of every other robot too: the order of the move onto the
        // lattice (onto.rs) is that of a rigid shift, under half a cell,
        // and a leg a cell long into a robot still standing there would
        // wait on it while it waits on the leg. A robot of the request
        // behind it on its line, the way it backs away from, is none in
        // its way.
        let end = p + back * self.setup.cell;
        let behind = |o: Vec2| (o - p).dot(back) <= 0.0 && (o - p).cross(back).abs() < LINE_M;
        let others = (0..request.robots.len())
            .filter(|&j| j != k)
            .map(|j| request.robots[j].at(|c| self.centre(c)))
            .filter(|&o| !behind(o));
        (rest.iter().all(|o| o.dist_to_segment(p, end) >= reach)
            && others
                .into_iter()
                .all(|o| o.dist_to_segment(p, end) >= reach))
        .then_some(back)
    }

    /// For robots stopped on their way onto the lattice at `positions`,
    /// m: where each starts its legs onto the lattice and the cell it ends
    /// on, or `None` where no choice keeps them apart and clear of
    /// `taken` and of the robots at `obstacles` (mm). Each axis within a
    /// tenth of a cell of a lattice line is on it (no leg); along the
    /// others all of them round the same way, as a rigid shift does, so
    /// that the order of the move onto the lattice applies as at the
    /// start. Of the four ways, the one with the shortest legs in all
    /// that keeps them clear. Where none does, the robots of each column
    /// (after the x legs, all rounded the same way) may round their y legs
    /// their own way: columns are a cell apart, and robots on two of them
    /// pass side by side as on the lattice (since 2026-12-24); so may the
    /// robots of a column on either side of something that stays on it.
    pub(super) fn onto_cells(
        &self,
        request: &ReplanRequest,
        positions: &[(Vec2, f64)],
        taken: &BTreeSet<LatticeCell>,
        obstacles_mm: &[(i32, i32)],
    ) -> Option<Vec<(Vec2, LatticeCell)>> {
        let obstacles: Vec<Vec2> = obstacles_mm.iter().map(|&q| metres(q)).collect();
        // Where it turns where it stands, the robots of the request on
        // their cells stand still too, the way they said they face (onto.rs
        // knows them only as on the lattice, facing along an axis).
        let mut standing = obstacles_mm.to_vec();
        standing.extend(
            (request.robots.iter())
                .filter(|r| r.pose.is_none())
                .map(|r| millimetres(self.centre(r.cell))),
        );
        let may_turn = |p: Vec2| self.may_turn_at(request, &standing, p);
        let onto_one = |p, wx, wy| self.onto_one(p, (wx, wy), taken, (&obstacles, &may_turn));
        let ways = [(-1, -1), (-1, 1), (1, -1), (1, 1)];
        let mut best: Option<(f64, Vec<(Vec2, LatticeCell)>)> = None;
        for (wx, wy) in ways {
            let legs: Option<Vec<Onto>> = positions.iter().map(|&p| onto_one(p, wx, wy)).collect();
            let Some(legs) = legs else {
                continue;
            };
            let cells: BTreeSet<LatticeCell> = legs.iter().map(|o| o.cell).collect();
            let total: f64 = legs.iter().map(|o| o.legs).sum();
            if cells.len() == legs.len() && best.as_ref().is_none_or(|(l, _)| total < *l - 1e-9) {
                best = Some((total, legs.iter().map(|o| (o.start, o.cell)).collect()));
            }
        }
        if let Some((_, out)) = best {
            return Some(out);
        }
        // Each column its own way round in y (x legs all the same way).
        let mut best: Option<(f64, Vec<(Vec2, LatticeCell)>)> = None;
        for wx in [-1, 1] {
            let both: Vec<[Option<Onto>; 2]> = positions
                .iter()
                .map(|&p| [-1, 1].map(|wy| onto_one(p, wx, wy)))
                .collect();
            // A robot's column does not depend on its way round in y. Robots
            // of a column with something that stays between them on it
            // never meet: each part of the column rounds its own way.
            let column = |k: usize| {
                let c = both[k].iter().flatten().next()?.cell.0;
                let x = self.centre((c, 0)).x;
                let below = obstacles
                    .iter()
                    .filter(|o| (o.x - x).abs() < 0.5 * self.setup.cell && o.y < positions[k].0.y)
                    .count();
                Some((c, below))
            };
            let of: Vec<(i32, usize)> = (0..positions.len()).filter_map(column).collect();
            if of.len() < positions.len() {
                continue;
            }
            let mut columns = of.clone();
            columns.sort_unstable();
            columns.dedup();
            let mut out: Vec<Option<Onto>> = vec![None; positions.len()];
            let mut total = 0.0;
            let mut clear = true;
            for &c in &columns {
                let members: Vec<usize> = (0..positions.len()).filter(|&k| of[k] == c).collect();
                let choice = (0..2)
                    .filter_map(|w| {
                        let legs: Option<Vec<Onto>> =
                            members.iter().map(|&k| both[k][w].clone()).collect();
                        let legs = legs?;
                        let cells: BTreeSet<LatticeCell> = legs.iter().map(|o| o.cell).collect();
                        (cells.len() == legs.len()).then_some(legs)
                    })
                    .min_by(|a, b| {
                        let sum = |l: &[Onto]| l.iter().map(|o| o.legs).sum::<f64>();
                        sum(a).total_cmp(&sum(b))
                    });
                let Some(legs) = choice else {
                    clear = false;
                    break;
                };
                for (&k, o) in members.iter().zip(legs) {
                    total += o.legs;
                    out[k] = Some(o);
                }
            }
            if clear && best.as_ref().is_none_or(|(l, _)| total < *l - 1e-9) {
                let out: Vec<(Vec2, LatticeCell)> = out
                    .into_iter()
                    .flatten()
                    .map(|o| (o.start, o.cell))
                    .collect();
                best = Some((total, out));
            }
        }
        best.map(|(_, out)| out)
    }

    /// For robot `k` of the request, stopped on its way onto the lattice
    /// on a lattice line in x, where no cell of its own column suits it
    /// (crashed robots above and below leave one cell between them for two
    /// robots): a cell of a column beside it, reached by turning where it
    /// stands, an x leg of a cell and then its y leg, if that cell is not
    /// `taken`, it turns only [`Self::turning_reach`] clear of every robot
    /// at `obstacles` (mm) and of every other robot of the request, and its
    /// legs keep [`Self::standing_reach`] from them all; from one known to
    /// face along an axis (facing.rs), the clearance from its box. Clear
    /// of the robots of the request too, for the reason
    /// [`Self::back_out`] gives. Of the cells that suit it, the one with
    /// the shortest legs.
    pub(super) fn side_step(
        &self,
        request: &ReplanRequest,
        k: usize,
        taken: &BTreeSet<LatticeCell>,
        obstacles: &[(i32, i32)],
    ) -> Option<(Vec2, LatticeCell)> {
        const ON_LINE: f64 = 0.1;
        let s = &self.setup;
        let [x, y, _] = request.robots[k].pose?;
        let p = metres((x, y));
        let q = (p - s.origin) * (1.0 / s.cell);
        if (q.x - q.x.round()).abs() > ON_LINE {
            return None;
        }
        let rows = if (q.y - q.y.round()).abs() <= ON_LINE {
            vec![q.y.round()]
        } else {
            vec![q.y.floor(), q.y.ceil()]
        };
        let (turning, standing) = (self.turning_reach(), self.standing_reach());
        // A robot that will not move again facing along a leg it was
        // heard driving is a box (facing.rs); any other robot the disk of
        // every heading.
        let others: Vec<(Vec2, Option<Vec2>)> = obstacles
            .iter()
            .map(|&q| metres(q))
            .filter(|o| o.dist(p) > 2e-3)
            .map(|o| (o, self.facing(request, o)))
            .chain(
                (0..request.robots.len())
                    .filter(|&j| j != k)
                    .map(|j| (request.robots[j].at(|c| self.centre(c)), None)),
            )
            .collect();
        let mut best: Option<(f64, LatticeCell)> = None;
        for dc in [-1, 1] {
            for &row in &rows {
                let cell = (q.x.round() as i32 + dc, row as i32);
                let end = self.centre(cell);
                let corner = Vec2::new(end.x, p.y);
                let turns = corner.dist(end) > 1e-9;
                let clear = !taken.contains(&cell)
                    && others.iter().all(|&(o, facing)| match facing {
                        Some(u) => self.clear_of_facing(o, u, p, (corner, end), turns),
                        None => {
                            o.dist(p) >= turning
                                && o.dist_to_segment(p, corner) >= standing
                                && o.dist_to_segment(corner, end) >= standing
                                && (!turns || o.dist(corner) >= turning)
                        }
                    });
                let legs = p.dist(corner) + corner.dist(end);
                if clear && best.is_none_or(|(l, _)| legs < l - 1e-9) {
                    best = Some((legs, cell));
                }
            }
        }
        best.map(|(_, cell)| (p, cell))
    }

    /// One robot at `p`, m, facing `heading`, rad, rounding `wx` and `wy`
    /// (-1 down, 1 up) onto the lattice: where its legs start, the cell
    /// they end on and their length, if that cell is not `taken` and its
    /// legs keep clear of `obstacles` (turning at the corner, if it does,
    /// by more; turning where it starts, if its first leg runs across its
    /// heading, only where `may_turn` says it may: since 2026-12-25).
    fn onto_one(
        &self,
        (p, heading): (Vec2, f64),
        (wx, wy): (i32, i32),
        taken: &BTreeSet<LatticeCell>,
        (obstacles, may_turn): (&[Vec2], &dyn Fn(Vec2) -> bool),
    ) -> Option<Onto> {
        const ON_LINE: f64 = 0.1;
        let s = &self.setup;
        let (turning, standing) = (self.turning_reach(), self.standing_reach());
        // Per axis: the lattice line it is on, or the two it stands
        // between.
        let axis = |v: f64| {
            let r = v.round();
            if (v - r).abs() <= ON_LINE {
                (r, r)
            } else {
                (v.floor(), v.ceil())
            }
        };
        let pick = |(lo, hi): (f64, f64), w: i32| if w < 0 { lo } else { hi };
        let q = (p - s.origin) * (1.0 / s.cell);
        let (ax, ay) = (axis(q.x), axis(q.y));
        let cell = (pick(ax, wx) as i32, pick(ay, wy) as i32);
        let end = self.centre(cell);
        // On a lattice line: start on it.
        let start = Vec2::new(
            if ax.0 == ax.1 { end.x } else { p.x },
            if ay.0 == ay.1 { end.y } else { p.y },
        );
        let corner = Vec2::new(end.x, start.y);
        let turns = start.dist(corner) > 1e-9 && corner.dist(end) > 1e-9;
        let first = if start.dist(corner) > 1e-9 {
            corner - start
        } else {
            end - corner
        };
        let across = first.norm() > 1e-9
            && first.normalized().dot(Vec2::from_angle(heading)).abs() < ALONG_AXIS_COS;
        let clear = !taken.contains(&cell)
            && (!across || may_turn(start))
            && obstacles.iter().all(|o| {
                o.dist_to_segment(start, corner) >= standing
                    && o.dist_to_segment(corner, end) >= standing
                    && (!turns || o.dist(corner) >= turning)
            });
        clear.then(|| Onto {
            start,
            cell,
            legs: start.dist(corner) + corner.dist(end),
        })
    }
}

/// One robot's move onto the lattice after a crash.
#[derive(Debug, Clone)]
struct Onto {
    start: Vec2,
    cell: LatticeCell,
    legs: f64,
}
