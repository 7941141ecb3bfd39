//! The paper's PD formation control law `u = -Kp (q - q_d) - Kd q'`.

use crate::Twist;
use swarmform_core::{wrap_angle, Pose, Vec2};

/// PD gains satisfying the paper's condition `Kp > 0, Kd > 2 sqrt(Kp)`.
///
/// For the double integrator `q'' = u` that condition makes the closed loop
/// overdamped: it converges without overshoot, which is what a robot
/// parking 0.25 m from its neighbours needs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "RawGains")]
pub struct PdGains {
    kp: f64,
    kd: f64,
}

/// Gains as read, before the stability check.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGains {
    kp: f64,
    kd: f64,
}

impl TryFrom<RawGains> for PdGains {
    type Error = PdGainsError;
    fn try_from(r: RawGains) -> Result<Self, Self::Error> {
        PdGains::new(r.kp, r.kd)
    }
}

/// Gains that break the paper's stability condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGainsError {
    /// Proportional gain given, 1/s^2.
    pub kp: f64,
    /// Derivative gain given, 1/s.
    pub kd: f64,
}

impl std::fmt::Display for PdGainsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PD gains Kp = {}, Kd = {} break the stability condition Kp > 0, Kd > 2 sqrt(Kp)",
            self.kp, self.kd
        )
    }
}

impl std::error::Error for PdGainsError {}

impl PdGains {
    /// Gains, checked against `Kp > 0, Kd > 2 sqrt(Kp)`.
    pub fn new(kp: f64, kd: f64) -> Result<Self, PdGainsError> {
        if kp > 0.0 && kd > 2.0 * kp.sqrt() {
            Ok(PdGains { kp, kd })
        } else {
            Err(PdGainsError { kp, kd })
        }
    }

    /// Proportional gain, 1/s^2.
    pub fn kp(&self) -> f64 {
        self.kp
    }

    /// Derivative gain, 1/s.
    pub fn kd(&self) -> f64 {
        self.kd
    }

    /// The control law: an acceleration, m/s^2.
    pub fn control(&self, q: Vec2, q_d: Vec2, q_dot: Vec2) -> Vec2 {
        (q - q_d) * -self.kp - q_dot * self.kd
    }
}

/// Drives a differential-drive robot with the PD law: the law's acceleration
/// is integrated into a desired planar velocity, which the base follows by
/// turning toward it and driving at its projection on the heading.
#[derive(Debug, Clone)]
pub struct PdGoto {
    gains: PdGains,
    vel: Vec2,
    /// Max linear speed, m/s.
    pub v_max: f64,
    /// Max angular speed, rad/s.
    pub w_max: f64,
    /// Heading gain, 1/s.
    pub k_w: f64,
    /// Goal tolerance, m.
    pub epsilon: f64,
}

impl PdGoto {
    /// A PD go-to-point driver.
    pub fn new(gains: PdGains, v_max: f64, w_max: f64, epsilon: f64) -> Self {
        PdGoto {
            gains,
            vel: Vec2::ZERO,
            v_max,
            w_max,
            k_w: 4.0,
            epsilon,
        }
    }

    /// One step of length `dt` (s). Returns the command and whether the
    /// robot is within epsilon of the goal and nearly at rest.
    pub fn command(&mut self, pose: Pose, goal: Vec2, dt: f64) -> (Twist, bool) {
        let u = self.gains.control(pose.p, goal, self.vel);
        self.vel += u * dt;
        let n = self.vel.norm();
        if n > self.v_max {
            self.vel = self.vel * (self.v_max / n);
        }
        if pose.p.dist(goal) <= self.epsilon && self.vel.norm() < 0.02 {
            self.vel = Vec2::ZERO;
            return (Twist::default(), true);
        }
        let heading = Vec2::from_angle(pose.theta);
        let v = self.vel.dot(heading);
        let e = if self.vel.norm() > 1e-6 {
            let fwd = wrap_angle(self.vel.angle() - pose.theta);
            // Follow a velocity behind the robot by driving backward.
            if fwd.abs() > std::f64::consts::FRAC_PI_2 {
                wrap_angle(fwd + std::f64::consts::PI)
            } else {
                fwd
            }
        } else {
            0.0
        };
        let w = (self.k_w * e).clamp(-self.w_max, self.w_max);
        (Twist { v, w }, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_checked() {
        assert!(PdGains::new(1.0, 2.5).is_ok());
        assert!(PdGains::new(1.0, 2.0).is_err());
        assert!(PdGains::new(0.0, 1.0).is_err());
        assert!(PdGains::new(4.0, 3.0).is_err());
    }

    /// Double integrator under the law: with the paper's condition it
    /// converges with no overshoot; with Kd < 2 sqrt(Kp) it overshoots.
    fn overshoot(kp: f64, kd: f64) -> (f64, f64) {
        let (mut q, mut v) = (Vec2::new(-1.0, 0.0), Vec2::ZERO);
        let mut max_x = f64::MIN;
        for _ in 0..20_000 {
            let u = (q * -kp) - v * kd;
            v += u * 0.001;
            q += v * 0.001;
            max_x = max_x.max(q.x);
        }
        (max_x, q.norm())
    }

    #[test]
    fn stable_gains_do_not_overshoot() {
        let g = PdGains::new(1.0, 2.2).unwrap();
        let (max_x, end) = overshoot(g.kp(), g.kd());
        assert!(max_x <= 1e-9 && end < 1e-3, "{max_x} {end}");
        let (max_x, _) = overshoot(1.0, 0.5);
        assert!(max_x > 0.1, "underdamped gains should overshoot: {max_x}");
    }

    #[test]
    fn unicycle_reaches_goal() {
        let mut c = PdGoto::new(PdGains::new(1.0, 2.2).unwrap(), 0.22, 2.84, 0.05);
        let mut pose = Pose::new(0.0, 0.0, 1.0);
        let goal = Vec2::new(0.8, -0.4);
        for _ in 0..10_000 {
            let (t, done) = c.command(pose, goal, 0.02);
            if done {
                assert!(pose.p.dist(goal) <= 0.05);
                return;
            }
            pose = pose.advanced(t.v * 0.02, t.w * 0.02);
        }
        panic!("no arrival: {pose:?}");
    }
}
