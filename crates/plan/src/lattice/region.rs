//! The space a robot may cover while it stands, turns or drives one leg:
//! disks (turning on the spot sweeps the footprint's circumscribed
//! circle) and rectangles (driving along an axis sweeps the footprint's
//! width). Used to order the moves onto the lattice, where robots stand
//! closer than a cell apart.

use swarmform_core::{Footprint, Vec2};

/// A disk or an oriented rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    /// Centre and radius, m.
    Disk {
        /// Centre, m.
        c: Vec2,
        /// Radius, m.
        r: f64,
    },
    /// Centre, unit axis of the length, half-length and half-width, m.
    Rect {
        /// Centre, m.
        c: Vec2,
        /// Unit vector along the length.
        u: Vec2,
        /// Half of the length, m.
        hl: f64,
        /// Half of the width, m.
        hw: f64,
    },
}

/// What a robot may cover: the union of its pieces.
pub type Region = Vec<Piece>;

/// The footprint's half-length, half-width and circumscribed radius, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Half of the length along the heading, m.
    pub a: f64,
    /// Half of the width across it, m.
    pub b: f64,
    /// Circumscribed radius, m.
    pub r: f64,
}

impl Body {
    /// The body of a footprint.
    pub fn of(f: Footprint) -> Body {
        let (a, b) = (0.5 * f.length, 0.5 * f.width);
        Body {
            a,
            b,
            r: f.circumradius(),
        }
    }

    /// Standing at `c`, facing along unit `u` (either way).
    pub fn standing(&self, c: Vec2, u: Vec2) -> Region {
        vec![Piece::Rect {
            c,
            u,
            hl: self.a,
            hw: self.b,
        }]
    }

    /// Driving straight from `from` to `to`, facing along the leg, and
    /// standing there.
    pub fn drive(&self, from: Vec2, to: Vec2) -> Region {
        let d = to - from;
        let len = d.norm();
        let u = if len > 0.0 {
            d * (1.0 / len)
        } else {
            Vec2::new(1.0, 0.0)
        };
        vec![Piece::Rect {
            c: (from + to) * 0.5,
            u,
            hl: 0.5 * len + self.a,
            hw: self.b,
        }]
    }

    /// Turning on the spot at `at`: the circumscribed disk.
    pub fn turning(&self, at: Vec2) -> Region {
        vec![Piece::Disk { c: at, r: self.r }]
    }

    /// Turning on the spot at `from`, then driving straight to `to`
    /// facing along the leg, and standing there.
    pub fn leg(&self, from: Vec2, to: Vec2) -> Region {
        let mut r = self.turning(from);
        r.extend(self.drive(from, to));
        r
    }
}

/// Whether two regions are at least `m` apart (conservatively: `false`
/// may also mean "too close to tell").
pub fn apart(p: &Region, q: &Region, m: f64) -> bool {
    p.iter().all(|x| q.iter().all(|y| pieces_apart(x, y, m)))
}

fn pieces_apart(x: &Piece, y: &Piece, m: f64) -> bool {
    match (*x, *y) {
        (Piece::Disk { c: c1, r: r1 }, Piece::Disk { c: c2, r: r2 }) => c1.dist(c2) >= r1 + r2 + m,
        (Piece::Disk { c, r }, rect @ Piece::Rect { .. })
        | (rect @ Piece::Rect { .. }, Piece::Disk { c, r }) => rect_distance(&rect, c) >= r + m,
        (a @ Piece::Rect { .. }, b @ Piece::Rect { .. }) => rects_apart(&a, &b, m),
    }
}

/// Distance from `p` to a rectangle (0 inside).
fn rect_distance(rect: &Piece, p: Vec2) -> f64 {
    let Piece::Rect { c, u, hl, hw } = *rect else {
        return 0.0;
    };
    let d = p - c;
    let x = (d.dot(u).abs() - hl).max(0.0);
    let y = (d.dot(u.perp()).abs() - hw).max(0.0);
    x.hypot(y)
}

/// Separating axes of both rectangles: apart if the gap along one of them
/// is at least `m` (a lower bound on the true distance).
fn rects_apart(a: &Piece, b: &Piece, m: f64) -> bool {
    let (
        Piece::Rect {
            c: ca,
            u: ua,
            hl: la,
            hw: wa,
        },
        Piece::Rect {
            c: cb,
            u: ub,
            hl: lb,
            hw: wb,
        },
    ) = (*a, *b)
    else {
        return false;
    };
    let radius =
        |u: Vec2, l: f64, w: f64, axis: Vec2| l * u.dot(axis).abs() + w * u.perp().dot(axis).abs();
    [ua, ua.perp(), ub, ub.perp()].into_iter().any(|axis| {
        let gap = (cb - ca).dot(axis).abs() - radius(ua, la, wa, axis) - radius(ub, lb, wb, axis);
        gap >= m
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn burger() -> Body {
        Body::of(Footprint {
            length: 0.138,
            width: 0.178,
        })
    }

    #[test]
    fn robots_on_adjacent_cells_may_turn_but_not_closer() {
        let b = burger();
        let (p, q) = (Vec2::ZERO, Vec2::new(0.25, 0.0));
        assert!(apart(&b.leg(p, p), &b.leg(q, q), 0.02));
        assert!(!apart(&b.leg(p, p), &b.leg(q, q), 0.03));
        let near = Vec2::new(0.2, 0.0);
        assert!(!apart(
            &b.leg(p, p),
            &b.standing(near, Vec2::new(0.0, 1.0)),
            0.0
        ));
    }

    #[test]
    fn a_short_sideways_step_clears_a_neighbour_that_faces_along_the_column() {
        let b = burger();
        let y = Vec2::new(0.0, 1.0);
        let step = b.leg(Vec2::ZERO, Vec2::new(0.056, 0.0));
        assert!(apart(&step, &b.standing(Vec2::new(0.25, 0.0), y), 0.01));
        // Turning back to the column at the new point would not.
        let back = b.leg(Vec2::new(0.056, 0.0), Vec2::new(0.056, 0.125));
        assert!(!apart(&back, &b.standing(Vec2::new(0.25, 0.0), y), 0.0));
    }
}
