//! Robot model parameters and footprint.

use serde::{Deserialize, Serialize};

/// Kinematic and geometric parameters of a differential-drive robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotParams {
    /// Max linear speed, m/s.
    pub v_max: f64,
    /// Max angular speed, rad/s.
    pub w_max: f64,
    /// Max linear acceleration, m/s^2.
    pub a_max: f64,
    /// Max angular acceleration, rad/s^2.
    pub alpha_max: f64,
    /// Wheel radius r, m.
    pub wheel_radius: f64,
    /// Wheelbase L (distance between the wheels), m.
    pub wheelbase: f64,
    /// Encoder ticks per wheel revolution.
    pub ticks_per_rev: u32,
    /// The robot's rectangular footprint.
    pub footprint: Footprint,
    /// Radius of the disk used by avoidance, m.
    pub radius: f64,
}

/// A rectangle centred on the robot's position and turning with it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// Extent along the heading, m.
    pub length: f64,
    /// Extent across the heading, m.
    pub width: f64,
}

impl Footprint {
    /// Radius of the circle through its corners, m: what it sweeps
    /// turning on the spot.
    pub fn circumradius(&self) -> f64 {
        0.5 * self.length.hypot(self.width)
    }

    /// How near a robot standing at any heading the centre of one facing
    /// along an axis may come, side by side, m: one's circumradius and
    /// the other's half longer side.
    pub fn beside_any_heading(&self) -> f64 {
        self.circumradius() + 0.5 * self.length.max(self.width)
    }
}

impl RobotParams {
    /// The TurtleBot3 Burger: the paper's limits and geometry (0.22 m/s,
    /// 2.84 rad/s, r = 0.033 m, L = 0.16 m), its 138 mm x 178 mm footprint,
    /// a 4096-tick encoder per wheel turn, and acceleration limits of
    /// 1.0 m/s^2 and 5.0 rad/s^2, which are ours: the paper gives none, and
    /// these let the robot reach full speed in 0.22 s and full turn rate in
    /// about 0.6 s, as a Burger on a hard floor does.
    pub fn turtlebot3_burger() -> Self {
        RobotParams {
            v_max: 0.22,
            w_max: 2.84,
            a_max: 1.0,
            alpha_max: 5.0,
            wheel_radius: 0.033,
            wheelbase: 0.16,
            ticks_per_rev: 4096,
            footprint: Footprint {
                length: 0.138,
                width: 0.178,
            },
            radius: 0.105,
        }
    }

    /// Radians of wheel rotation per encoder tick.
    pub fn rad_per_tick(&self) -> f64 {
        std::f64::consts::TAU / self.ticks_per_rev as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_footprints_reaches_bound_it_at_every_heading_and_are_tight() {
        let f = RobotParams::turtlebot3_burger().footprint;
        let (a, b) = (0.5 * f.length, 0.5 * f.width);
        // How far the footprint reaches along x at heading theta.
        let reach_x = |theta: f64| a * theta.cos().abs() + b * theta.sin().abs();
        let most = (0..=3600)
            .map(|k| reach_x(k as f64 * std::f64::consts::TAU / 3600.0))
            .fold(0.0, f64::max);
        // Turning on the spot it sweeps its circumradius, and no more.
        assert!(most <= f.circumradius() + 1e-12, "{most}");
        assert!(most >= f.circumradius() - 1e-5, "{most}");
        // Beside one at any heading, an axis-aligned robot reaches at most
        // its half longer side toward it: side by side they need exactly
        // the two together.
        let axis_aligned = reach_x(0.0).max(reach_x(std::f64::consts::FRAC_PI_2));
        assert!((most + axis_aligned - f.beside_any_heading()).abs() < 1e-5);
    }
}
