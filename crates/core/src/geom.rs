//! Plane geometry: vectors, poses and angle wrapping.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A point or vector in the plane, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    /// x component, m.
    pub x: f64,
    /// y component, m.
    pub y: f64,
}

impl Vec2 {
    /// The zero vector.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// A vector from its components.
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }

    /// The unit vector at angle `theta` (rad) from +x.
    pub fn from_angle(theta: f64) -> Self {
        Vec2::new(theta.cos(), theta.sin())
    }

    /// Dot product.
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// z component of the cross product (`self x o`).
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Squared length.
    pub fn norm_sq(self) -> f64 {
        self.dot(self)
    }

    /// Euclidean length.
    pub fn norm(self) -> f64 {
        self.norm_sq().sqrt()
    }

    /// Distance to another point.
    pub fn dist(self, o: Vec2) -> f64 {
        (self - o).norm()
    }

    /// Where this point projects onto the line through `a` and `b`, as a
    /// fraction of the way from `a` (0) to `b` (1), unclamped; 0 if the
    /// two coincide.
    pub fn along(self, a: Vec2, b: Vec2) -> f64 {
        let ab = b - a;
        let len_sq = ab.norm_sq();
        if len_sq == 0.0 {
            0.0
        } else {
            (self - a).dot(ab) / len_sq
        }
    }

    /// Distance from this point to the segment from `a` to `b`.
    pub fn dist_to_segment(self, a: Vec2, b: Vec2) -> f64 {
        self.dist(a + (b - a) * self.along(a, b).clamp(0.0, 1.0))
    }

    /// This vector scaled to unit length, or zero if it is zero.
    pub fn normalized(self) -> Vec2 {
        let n = self.norm();
        if n > 0.0 {
            self * (1.0 / n)
        } else {
            Vec2::ZERO
        }
    }

    /// Rotated by +90 degrees.
    pub fn perp(self) -> Vec2 {
        Vec2::new(-self.y, self.x)
    }

    /// Angle from +x, rad, in (-pi, pi].
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl AddAssign for Vec2 {
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, s: f64) -> Vec2 {
        Vec2::new(self.x * s, self.y * s)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// A planar pose: position (m) and heading `theta` (rad, from +x, in [-pi, pi)).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub p: Vec2,
    /// Heading, rad.
    pub theta: f64,
}

impl Pose {
    /// A pose from coordinates; the heading is wrapped.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose {
            p: Vec2::new(x, y),
            theta: wrap_angle(theta),
        }
    }

    /// Moves the pose along an arc of length `ds` (m) while turning by
    /// `dtheta` (rad): exact integration of the unicycle with constant
    /// speeds over the arc. Falls back to the midpoint rule, which is exact
    /// to second order, when the turn is too small for the arc formula to be
    /// well conditioned.
    pub fn advanced(self, ds: f64, dtheta: f64) -> Pose {
        let th = self.theta;
        let (dx, dy) = if dtheta.abs() < 1e-9 {
            let m = th + 0.5 * dtheta;
            (ds * m.cos(), ds * m.sin())
        } else {
            let radius = ds / dtheta;
            (
                radius * ((th + dtheta).sin() - th.sin()),
                -radius * ((th + dtheta).cos() - th.cos()),
            )
        };
        Pose::new(self.p.x + dx, self.p.y + dy, th + dtheta)
    }
}

/// Wraps an angle into [-pi, pi).
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2 pi for tiny negative inputs.
    if w >= PI {
        w - 2.0 * PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_point_projects_onto_a_segment_and_measures_its_distance() {
        let (a, b) = (Vec2::new(1.0, 0.0), Vec2::new(3.0, 0.0));
        assert_eq!(Vec2::new(2.0, 1.0).along(a, b), 0.5);
        assert_eq!(Vec2::new(4.0, 0.0).along(a, b), 1.5);
        assert_eq!(Vec2::new(2.0, 1.0).dist_to_segment(a, b), 1.0);
        // Past an end: the distance to that end.
        assert_eq!(Vec2::new(4.0, 0.0).dist_to_segment(a, b), 1.0);
        assert_eq!(Vec2::new(0.0, 0.0).dist_to_segment(a, b), 1.0);
        // A segment of one point.
        assert_eq!(Vec2::new(1.0, 2.0).along(a, a), 0.0);
        assert_eq!(Vec2::new(1.0, 2.0).dist_to_segment(a, a), 2.0);
    }

    #[test]
    fn wrap_angle_range() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(PI), -PI);
    }

    #[test]
    fn quarter_circle_arc_is_exact() {
        // Radius 1 m, a quarter turn to the left from the origin facing +x.
        let p = Pose::new(0.0, 0.0, 0.0).advanced(PI / 2.0, PI / 2.0);
        assert!((p.p.x - 1.0).abs() < 1e-12);
        assert!((p.p.y - 1.0).abs() < 1e-12);
        assert!((p.theta - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn straight_line_and_spin_in_place() {
        let p = Pose::new(1.0, 2.0, PI / 4.0).advanced(2.0_f64.sqrt(), 0.0);
        assert!((p.p.x - 2.0).abs() < 1e-12 && (p.p.y - 3.0).abs() < 1e-12);
        let q = Pose::new(1.0, 2.0, 0.0).advanced(0.0, 1.0);
        assert_eq!(q.p, Vec2::new(1.0, 2.0));
        assert!((q.theta - 1.0).abs() < 1e-15);
    }
}
