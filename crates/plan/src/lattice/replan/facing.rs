//! Robots that will not move again that are known to face along an axis
//! (docs/lattice.md, R4): one seen on a leg it was last heard driving,
//! short of the leg's end, where alone it turns again. Such a robot is a
//! box, not the disk of every heading, and a robot boxed in on its line
//! by two of them, 0.2 m away each side, can turn where it stands.

use super::{Replanner, LINE_M};
use std::f64::consts::FRAC_PI_2;
use swarmform_core::{metres, Replan, ReplanRequest, Vec2};

/// How far short of the end of its leg, m, a robot seen on it is taken
/// to drive along it still: a robot turns at the points of its path, to
/// within its estimate's error, and is seen to within the error of the
/// estimate of the robot that sees it (`LINE_M`'s two estimates).
const SHORT_OF_END_M: f64 = LINE_M;

/// How far from its leg's axis, rad, a robot driving along it is taken
/// to turn at most: the axis controller's heading error on a leg is a few
/// hundredths of a radian (0.004 to 0.052 rad for the six crashed robots
/// that boxed a robot in, in 3 of 200 runs of three crashes).
const HEADING_SLACK_RAD: f64 = 0.1;

/// How far from an axis, rad, the heading a robot reported may be for it
/// to be taken to face along that axis, within [`HEADING_SLACK_RAD`]: its
/// estimate's heading error is a few hundredths of a radian.
const REPORTED_SLACK_RAD: f64 = 0.05;

/// An axis-aligned box, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Bounds {
    lo: Vec2,
    hi: Vec2,
}

impl Bounds {
    fn around(c: Vec2, half: Vec2) -> Bounds {
        Bounds {
            lo: c - half,
            hi: c + half,
        }
    }

    /// How far `p` is from the box (0 inside).
    pub(super) fn dist(&self, p: Vec2) -> f64 {
        let dx = (self.lo.x - p.x).max(p.x - self.hi.x).max(0.0);
        let dy = (self.lo.y - p.y).max(p.y - self.hi.y).max(0.0);
        dx.hypot(dy)
    }

    /// The gap between two boxes along the axis they are furthest apart
    /// on (negative where they overlap).
    pub(super) fn gap(&self, o: &Bounds) -> f64 {
        let gx = (o.lo.x - self.hi.x).max(self.lo.x - o.hi.x);
        let gy = (o.lo.y - self.hi.y).max(self.lo.y - o.hi.y);
        gx.max(gy)
    }
}

impl Replanner {
    /// The axis, a unit vector, along which the robot seen at `o` faces
    /// (either way), where it stands on a leg of the request's `driving`
    /// short of that leg's end, or where it is a robot of the request
    /// that said which way it faces (HALTED's `pose` or `facing`), within
    /// [`REPORTED_SLACK_RAD`] of an axis.
    pub(super) fn facing(&self, request: &ReplanRequest, o: Vec2) -> Option<Vec2> {
        let reported = request.robots.iter().find_map(|r| {
            let heading = match r.pose {
                Some([x, y, th]) => (metres((x, y)).dist(o) < 2e-3).then_some(th)?,
                None => (self.centre(r.cell).dist(o) < 2e-3).then_some(r.facing?)?,
            };
            let th = f64::from(heading) * 1e-3;
            let axis = (th / FRAC_PI_2).round() * FRAC_PI_2;
            ((th - axis).abs() <= REPORTED_SLACK_RAD).then(|| Vec2::from_angle(axis))
        });
        if reported.is_some() {
            return reported;
        }
        request.driving.iter().find_map(|&(a, b)| {
            let (a, b) = (metres(a), metres(b));
            let len = a.dist(b);
            if len <= 0.0 {
                return None;
            }
            let u = (b - a) * (1.0 / len);
            let along = (o - a).dot(u);
            let on =
                (o - a).cross(u).abs() < LINE_M && along > -LINE_M && along < len - SHORT_OF_END_M;
            on.then_some(u)
        })
    }

    /// The box a robot at `c` facing along the axis `u` covers at any
    /// heading within [`HEADING_SLACK_RAD`] of it; driving from `c` to
    /// `to` (along `u`), the box of the whole leg.
    pub(super) fn facing_box(&self, c: Vec2, to: Vec2, u: Vec2) -> Bounds {
        let f = self.setup.footprint;
        let (a, b) = (0.5 * f.length, 0.5 * f.width);
        let (cos, sin) = (HEADING_SLACK_RAD.cos(), HEADING_SLACK_RAD.sin());
        let (along, across) = (a * cos + b * sin, b * cos + a * sin);
        let half_len = 0.5 * c.dist(to);
        let half = if u.x.abs() >= u.y.abs() {
            Vec2::new(half_len + along, across)
        } else {
            Vec2::new(across, half_len + along)
        };
        Bounds::around((c + to) * 0.5, half)
    }

    /// Whether a robot may turn at `p` clear of every robot at `others`
    /// (mm) that will not move again: of one that faces along an axis
    /// ([`Self::facing`]), the box of its headings along it; of any other,
    /// the disk of every heading.
    pub(super) fn may_turn_at(
        &self,
        request: &ReplanRequest,
        others: &[(i32, i32)],
        p: Vec2,
    ) -> bool {
        let s = &self.setup;
        let turn = s.footprint.circumradius() + s.clearance;
        others.iter().all(|&q| {
            let o = metres(q);
            match self.facing(request, o) {
                Some(u) => self.facing_box(o, o, u).dist(p) >= turn,
                None => o.dist(p) >= self.turning_reach(),
            }
        })
    }

    /// Whether a robot turning at `p`, then driving its legs `p` to
    /// `corner` (turning there where `turns`) and `corner` to `end`, keeps
    /// the clearance from the robot seen at `o` that faces along `u`.
    pub(super) fn clear_of_facing(
        &self,
        o: Vec2,
        u: Vec2,
        p: Vec2,
        (corner, end): (Vec2, Vec2),
        turns: bool,
    ) -> bool {
        let s = &self.setup;
        let turn = s.footprint.circumradius() + s.clearance;
        let other = self.facing_box(o, o, u);
        let leg = |from: Vec2, to: Vec2| {
            let d = to - from;
            let along = if d.norm() > 0.0 {
                d * (1.0 / d.norm())
            } else {
                u
            };
            self.facing_box(from, to, along)
        };
        other.dist(p) >= turn
            && (p.dist(corner) <= 0.0 || leg(p, corner).gap(&other) >= s.clearance)
            && (corner.dist(end) <= 0.0 || leg(corner, end).gap(&other) >= s.clearance)
            && (!turns || other.dist(corner) >= turn)
    }
}

#[cfg(test)]
mod tests {
    use super::Bounds;
    use swarmform_core::Vec2;

    #[test]
    fn a_point_s_distance_to_a_box_and_the_gap_between_boxes() {
        let b = Bounds::around(Vec2::new(1.0, 0.0), Vec2::new(0.5, 0.25));
        assert_eq!(b.dist(Vec2::new(1.0, 0.0)), 0.0);
        assert!((b.dist(Vec2::new(1.0, 1.25)) - 1.0).abs() < 1e-12);
        assert!((b.dist(Vec2::new(2.5, 1.25)) - 2f64.sqrt()).abs() < 1e-12);
        let beside = Bounds::around(Vec2::new(1.0, 0.75), Vec2::new(0.5, 0.25));
        assert!((b.gap(&beside) - 0.25).abs() < 1e-12);
        let over = Bounds::around(Vec2::new(1.2, 0.1), Vec2::new(0.5, 0.25));
        assert!(b.gap(&over) < 0.0);
    }
}
