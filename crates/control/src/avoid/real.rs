//! The number type ORCA computes in. We plan in `f64`; RVO2 computes in
//! `f32`, so [`crate::avoid::orca`] is written once over [`Real`] and run in
//! `f32` to reproduce RVO2's velocities bit for bit (the same operations in
//! the same order, each rounded to single precision).
//!
//! [`Real::lesser`] and [`Real::greater`] pick as C++'s `std::min` and
//! `std::max` do (the first argument on a tie), so that even the sign of a
//! zero comes out as RVO2's does.

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};
use swarmform_core::Vec2;

/// A floating-point scalar: `f32` or `f64`.
pub trait Real:
    Copy
    + Debug
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 0.5.
    const HALF: Self;
    /// Square root, correctly rounded.
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// The nearest value of this type to `x`.
    fn of(x: f64) -> Self;
    /// Exactly this value as `f64`.
    fn to_f64(self) -> f64;
    /// `other` if it is smaller, else `self` (C++'s `std::min(self, other)`).
    fn lesser(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    /// `other` if it is larger, else `self` (C++'s `std::max(self, other)`).
    fn greater(self, other: Self) -> Self {
        if self < other {
            other
        } else {
            self
        }
    }
}

/// `Real` for a primitive float type; `as` converts to and from `f64`
/// (rounding to nearest, and exactly for `f32` to `f64`).
macro_rules! real {
    ($t:ident) => {
        impl Real for $t {
            const ZERO: $t = 0.0;
            const ONE: $t = 1.0;
            const HALF: $t = 0.5;
            fn sqrt(self) -> $t {
                $t::sqrt(self)
            }
            fn abs(self) -> $t {
                $t::abs(self)
            }
            fn of(x: f64) -> $t {
                x as $t
            }
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    };
}

real!(f64);
real!(f32);

/// A plane vector of any [`Real`]; `V2<f64>` converts to and from
/// [`Vec2`] for free.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct V2<S> {
    /// x component.
    pub x: S,
    /// y component.
    pub y: S,
}

impl<S: Real> V2<S> {
    /// A vector from its components.
    pub fn new(x: S, y: S) -> Self {
        V2 { x, y }
    }

    /// The zero vector.
    pub fn zero() -> Self {
        V2::new(S::ZERO, S::ZERO)
    }

    /// The nearest vector of this type to `v`.
    pub fn of(v: Vec2) -> Self {
        V2::new(S::of(v.x), S::of(v.y))
    }

    /// Exactly this vector in `f64`.
    pub fn to_vec2(self) -> Vec2 {
        Vec2::new(self.x.to_f64(), self.y.to_f64())
    }

    /// Dot product.
    pub fn dot(self, o: Self) -> S {
        self.x * o.x + self.y * o.y
    }

    /// z component of the cross product (`self x o`).
    pub fn cross(self, o: Self) -> S {
        self.x * o.y - self.y * o.x
    }

    /// Squared length.
    pub fn norm_sq(self) -> S {
        self.dot(self)
    }

    /// Length.
    pub fn norm(self) -> S {
        self.norm_sq().sqrt()
    }

    /// Divided by `s`, as a multiplication by `1 / s`.
    pub fn over(self, s: S) -> Self {
        self * (S::ONE / s)
    }

    /// Scaled to unit length (not guarded: the zero vector gives NaN).
    pub fn unit(self) -> Self {
        self.over(self.norm())
    }
}

impl<S: Real> Add for V2<S> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        V2::new(self.x + o.x, self.y + o.y)
    }
}

impl<S: Real> Sub for V2<S> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        V2::new(self.x - o.x, self.y - o.y)
    }
}

impl<S: Real> Mul<S> for V2<S> {
    type Output = Self;
    fn mul(self, s: S) -> Self {
        V2::new(self.x * s, self.y * s)
    }
}

impl<S: Real> Neg for V2<S> {
    type Output = Self;
    fn neg(self) -> Self {
        V2::new(-self.x, -self.y)
    }
}

impl From<Vec2> for V2<f64> {
    fn from(v: Vec2) -> Self {
        V2::new(v.x, v.y)
    }
}

impl From<V2<f64>> for Vec2 {
    fn from(v: V2<f64>) -> Self {
        Vec2::new(v.x, v.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_pick_the_first_argument_as_cpp_does() {
        assert_eq!(0.0f32.lesser(-0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!((-0.0f64).greater(0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(1.0f32.lesser(2.0), 1.0);
        assert_eq!(1.0f64.greater(2.0), 2.0);
    }

    #[test]
    fn single_precision_rounds_every_operation() {
        // 0.1 + 0.2 differs between the two precisions' roundings.
        let a = V2::<f32>::of(Vec2::new(0.1, 0.2));
        let s = a.x + a.y;
        assert_eq!(s, 0.1f32 + 0.2f32);
        assert_ne!(s.to_f64(), 0.1 + 0.2);
        assert_eq!(
            V2::<f64>::of(Vec2::new(0.1, 0.2)).to_vec2(),
            Vec2::new(0.1, 0.2)
        );
    }
}
