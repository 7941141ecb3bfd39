//! From a holonomic velocity to a differential-drive command, after
//! Alonso-Mora, Breitenmoser, Rufli, Beardsley and Siegwart, "Optimal
//! Reciprocal Collision Avoidance for Multiple Non-Holonomic Robots" (2010):
//! the robot tracks the holonomic velocity with a bounded error `E`, and
//! avoidance plans with the radius inflated by `E`, so what ORCA promises the
//! holonomic reference still holds for the robot.
//!
//! Tracking (ours, simpler than the paper's optimal controller): turn
//! toward the velocity (or its opposite, driving backward) at
//! `w = clamp(alpha / t_track)`, and drive at the velocity's projection on
//! the heading. The projection never exceeds the reference speed, and while
//! the heading error is alpha the robot falls behind the reference by at
//! most `|v_h| (1 - cos alpha) t_track` per step; [`tracking_speed_limit`]
//! caps the reference speed so that this stays under `E`.

use crate::Twist;
use swarmform_core::{wrap_angle, Vec2};

/// Turns toward `v_h` and drives along its projection on the heading.
pub fn track(v_h: Vec2, theta: f64, t_track: f64, v_max: f64, w_max: f64) -> Twist {
    let speed = v_h.norm();
    if speed < 1e-9 {
        return Twist::default();
    }
    let mut alpha = wrap_angle(v_h.angle() - theta);
    let mut sign = 1.0;
    if alpha.abs() > std::f64::consts::FRAC_PI_2 {
        alpha = wrap_angle(alpha + std::f64::consts::PI);
        sign = -1.0;
    }
    Twist {
        v: (sign * speed * alpha.cos()).clamp(-v_max, v_max),
        w: (alpha / t_track).clamp(-w_max, w_max),
    }
}

/// [`track`] of `v_h` with its speed first capped by
/// [`tracking_speed_limit`] for the heading error the robot has now (after
/// choosing to drive forward or backward), so that the robot stays within
/// `e` of the reference it tracks. Scaling toward zero keeps `v_h` inside
/// every half-plane that zero is in, so the hard safety lines still hold.
pub fn track_within(v_h: Vec2, theta: f64, e: f64, t_track: f64, v_max: f64, w_max: f64) -> Twist {
    let speed = v_h.norm();
    if speed < 1e-9 {
        return Twist::default();
    }
    let mut alpha = wrap_angle(v_h.angle() - theta);
    if alpha.abs() > std::f64::consts::FRAC_PI_2 {
        alpha = wrap_angle(alpha + std::f64::consts::PI);
    }
    // A zero allowance leaves nothing to cap by (a heading is never
    // exactly right): the reference is tracked as it is.
    let cap = if e > 0.0 {
        tracking_speed_limit(alpha, e, t_track)
    } else {
        f64::INFINITY
    };
    let v = if speed > cap {
        v_h * (cap / speed)
    } else {
        v_h
    };
    track(v, theta, t_track, v_max, w_max)
}

/// The largest reference speed whose tracking error stays under `e` (m)
/// for a heading error `alpha` (rad) turned away in `t_track` (s).
pub fn tracking_speed_limit(alpha: f64, e: f64, t_track: f64) -> f64 {
    let lag = (1.0 - alpha.cos()).max(1e-12) * t_track;
    e / lag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drives_forward_or_backward_along_the_reference() {
        let t = track(Vec2::new(0.2, 0.0), 0.0, 0.2, 0.22, 2.84);
        assert!((t.v - 0.2).abs() < 1e-12 && t.w == 0.0);
        let t = track(Vec2::new(-0.2, 0.0), 0.0, 0.2, 0.22, 2.84);
        assert!((t.v + 0.2).abs() < 1e-12 && t.w.abs() < 1e-12);
        let t = track(Vec2::new(0.0, 0.2), 0.0, 0.2, 0.22, 2.84);
        assert!(t.v.abs() < 1e-12 && t.w > 0.0);
        assert!(tracking_speed_limit(0.0, 0.02, 0.2) > 1e6);
    }

    #[test]
    fn the_reference_slows_while_the_heading_is_off() {
        // Aligned: no cap. Sideways: the cap E / t_track (1 - cos 90 deg).
        let t = track_within(Vec2::new(0.2, 0.0), 0.0, 0.03, 0.2, 0.22, 2.84);
        assert!((t.v - 0.2).abs() < 1e-12);
        let side = track_within(Vec2::new(0.0, 0.2), 0.0, 0.03, 0.2, 0.22, 2.84);
        let free = track(Vec2::new(0.0, 0.2), 0.0, 0.2, 0.22, 2.84);
        assert!(side.v.abs() < 1e-9 && side.w > 0.0 && side.w <= free.w);
        // 60 degrees off: capped at 0.03 / (0.5 * 0.2) = 0.3 m/s, above
        // 0.2, so unchanged; 0.01 m allows 0.1 m/s, half the reference.
        let a = Vec2::from_angle(std::f64::consts::FRAC_PI_3) * 0.2;
        let loose = track_within(a, 0.0, 0.03, 0.2, 0.22, 2.84);
        assert!((loose.v - 0.1).abs() < 1e-9, "{loose:?}");
        let tight = track_within(a, 0.0, 0.01, 0.2, 0.22, 2.84);
        assert!((tight.v - 0.05).abs() < 1e-9, "{tight:?}");
        // No allowance: no cap, rather than never moving.
        let none = track_within(a, 0.0, 0.0, 0.2, 0.22, 2.84);
        assert!((none.v - 0.1).abs() < 1e-9, "{none:?}");
    }
}
