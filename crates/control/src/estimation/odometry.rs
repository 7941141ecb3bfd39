//! Wheel odometry: the paper's pose update from encoder increments.

use swarmform_core::{Pose, RobotParams};

/// One odometry increment: distance along the arc and change of heading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdometryStep {
    /// `Delta s = r/2 (Delta phi_R + Delta phi_L)`, m.
    pub ds: f64,
    /// `Delta theta = r/L (Delta phi_R - Delta phi_L)`, rad.
    pub dtheta: f64,
}

impl OdometryStep {
    /// The paper's update: `x += ds cos(theta + dtheta/2)`, likewise y, and
    /// `theta += dtheta`.
    pub fn apply(self, p: Pose) -> Pose {
        let m = p.theta + 0.5 * self.dtheta;
        Pose::new(
            p.p.x + self.ds * m.cos(),
            p.p.y + self.ds * m.sin(),
            p.theta + self.dtheta,
        )
    }
}

/// Converts cumulative encoder counts into [`OdometryStep`]s.
#[derive(Debug, Clone)]
pub struct Odometry {
    last: Option<[i64; 2]>,
    rad_per_tick: f64,
    wheel_radius: f64,
    wheelbase: f64,
}

impl Odometry {
    /// An odometer for a robot with these wheels.
    pub fn new(params: &RobotParams) -> Self {
        Odometry {
            last: None,
            rad_per_tick: params.rad_per_tick(),
            wheel_radius: params.wheel_radius,
            wheelbase: params.wheelbase,
        }
    }

    /// The increment since the previous reading (zero on the first reading).
    /// `ticks` is `[left, right]`.
    pub fn update(&mut self, ticks: [i64; 2]) -> OdometryStep {
        let prev = self.last.replace(ticks).unwrap_or(ticks);
        let dphi_l = (ticks[0] - prev[0]) as f64 * self.rad_per_tick;
        let dphi_r = (ticks[1] - prev[1]) as f64 * self.rad_per_tick;
        OdometryStep {
            ds: 0.5 * self.wheel_radius * (dphi_r + dphi_l),
            dtheta: self.wheel_radius / self.wheelbase * (dphi_r - dphi_l),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn ticks_for(p: &RobotParams, meters: f64) -> i64 {
        (meters / p.wheel_radius / p.rad_per_tick()).round() as i64
    }

    #[test]
    fn straight_line_from_equal_wheel_turns() {
        let p = RobotParams::turtlebot3_burger();
        let mut o = Odometry::new(&p);
        o.update([0, 0]);
        let n = ticks_for(&p, 1.0);
        let s = o.update([n, n]);
        assert!((s.ds - 1.0).abs() < 1e-4, "{s:?}");
        assert_eq!(s.dtheta, 0.0);
        let pose = s.apply(Pose::new(0.0, 0.0, PI / 2.0));
        assert!(pose.p.x.abs() < 1e-12 && (pose.p.y - 1.0).abs() < 1e-4);
    }

    #[test]
    fn turning_in_place_from_opposite_wheel_turns() {
        let p = RobotParams::turtlebot3_burger();
        let mut o = Odometry::new(&p);
        o.update([100, 100]);
        // A half turn in place: each wheel travels pi L / 2.
        let n = ticks_for(&p, PI * p.wheelbase / 2.0);
        let s = o.update([100 - n, 100 + n]);
        assert!(s.ds.abs() < 1e-12);
        assert!((s.dtheta - PI).abs() < 2e-3, "{s:?}");
    }

    #[test]
    fn arc_matches_closed_form_over_many_small_steps() {
        // Quarter circle of radius 0.5 m, 1000 increments.
        let p = RobotParams::turtlebot3_burger();
        let mut o = Odometry::new(&p);
        let radius = 0.5;
        let (sl, sr) = (
            (radius - p.wheelbase / 2.0) * PI / 2.0,
            (radius + p.wheelbase / 2.0) * PI / 2.0,
        );
        let mut pose = Pose::new(0.0, 0.0, 0.0);
        o.update([0, 0]);
        for i in 1..=1000 {
            let f = i as f64 / 1000.0;
            pose = o
                .update([ticks_for(&p, sl * f), ticks_for(&p, sr * f)])
                .apply(pose);
        }
        // Closed form end point: (R, R) heading pi/2; quantisation of 4096
        // ticks per turn bounds the error to well under a millimetre.
        assert!((pose.p.x - radius).abs() < 1e-3, "{pose:?}");
        assert!((pose.p.y - radius).abs() < 1e-3, "{pose:?}");
        assert!((pose.theta - PI / 2.0).abs() < 1e-3);
    }
}
