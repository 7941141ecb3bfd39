//! The robot's true body: differential-drive kinematics with limits and
//! wheel slip, integrated exactly over each step.

use rand::Rng;
use rand_distr::StandardNormal;
use swarmform_control::Twist;
use swarmform_core::{Pose, RobotParams};

/// True state of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// True pose.
    pub pose: Pose,
    /// Linear speed applied in the last step, m/s.
    pub v: f64,
    /// Angular speed applied in the last step, rad/s.
    pub w: f64,
    /// Cumulative rotation of the left and right wheels, rad.
    pub wheel: [f64; 2],
}

/// Slip coefficients of the paper's odometry drift `sigma^2 ~ k1 d + k2 |dtheta|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// Variance of the distance error per metre driven, m^2/m.
    pub k1: f64,
    /// Variance of the heading error per radian turned, rad^2/rad.
    pub k2: f64,
}

impl Body {
    /// A body at rest.
    pub fn at(pose: Pose) -> Self {
        Body {
            pose,
            v: 0.0,
            w: 0.0,
            wheel: [0.0; 2],
        }
    }

    /// Whether the body is at rest.
    pub fn stopped(&self) -> bool {
        self.v == 0.0 && self.w == 0.0
    }

    /// Applies a command for one step of `dt` seconds: the command is clamped
    /// to the speed limits, the change of speed to the acceleration limits;
    /// the wheels turn by exactly what the resulting (v, w) needs, and the
    /// body moves along the exact arc of that (v, w) plus slip: the distance
    /// and the turn each get zero-mean Gaussian noise of variance
    /// `k1 |ds|` and `k2 |dtheta|`.
    pub fn actuate(
        &mut self,
        cmd: Twist,
        p: &RobotParams,
        dt: f64,
        slip: Slip,
        rng: &mut impl Rng,
    ) {
        let v_cmd = cmd.v.clamp(-p.v_max, p.v_max);
        let w_cmd = cmd.w.clamp(-p.w_max, p.w_max);
        let (dv, dw) = (p.a_max * dt, p.alpha_max * dt);
        self.v += (v_cmd - self.v).clamp(-dv, dv);
        self.w += (w_cmd - self.w).clamp(-dw, dw);
        let ds = self.v * dt;
        let dtheta = self.w * dt;
        let half = 0.5 * p.wheelbase * dtheta;
        self.wheel[0] += (ds - half) / p.wheel_radius;
        self.wheel[1] += (ds + half) / p.wheel_radius;
        // Zero-mean normal slip of variance k |x|: the standard normal
        // scaled, as `Normal::new(0, sigma)` draws it, bit for bit.
        let mut noisy = |x: f64, k: f64| {
            if k > 0.0 && x != 0.0 {
                let z: f64 = rng.sample(StandardNormal);
                x + (0.0 + (k * x.abs()).sqrt() * z)
            } else {
                x
            }
        };
        let ds_true = noisy(ds, slip.k1);
        let dtheta_true = noisy(dtheta, slip.k2);
        self.pose = self.pose.advanced(ds_true, dtheta_true);
    }

    /// Encoder counts `[left, right]` for this wheel rotation.
    pub fn ticks(&self, p: &RobotParams) -> [i64; 2] {
        let per = p.rad_per_tick();
        [
            (self.wheel[0] / per).floor() as i64,
            (self.wheel[1] / per).floor() as i64,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const NO_SLIP: Slip = Slip { k1: 0.0, k2: 0.0 };

    fn run(cmd: Twist, seconds: f64) -> Body {
        let p = RobotParams::turtlebot3_burger();
        let mut b = Body::at(Pose::new(0.0, 0.0, 0.0));
        let mut rng = crate::rng::stream(1, 0, crate::rng::Purpose::Slip);
        for _ in 0..(seconds / 0.01).round() as usize {
            b.actuate(cmd, &p, 0.01, NO_SLIP, &mut rng);
        }
        b
    }

    #[test]
    fn speed_and_acceleration_limits() {
        let p = RobotParams::turtlebot3_burger();
        let mut b = Body::at(Pose::default());
        let mut rng = crate::rng::stream(1, 0, crate::rng::Purpose::Slip);
        b.actuate(Twist { v: 5.0, w: -9.0 }, &p, 0.01, NO_SLIP, &mut rng);
        assert!((b.v - 0.01).abs() < 1e-12 && (b.w + 0.05).abs() < 1e-12);
        for _ in 0..200 {
            b.actuate(Twist { v: 5.0, w: -9.0 }, &p, 0.01, NO_SLIP, &mut rng);
        }
        assert_eq!(b.v, p.v_max);
        assert_eq!(b.w, -p.w_max);
    }

    #[test]
    fn circle_closes_exactly() {
        // Constant (v, w) once at speed: the arc integration is exact, so the
        // position after each full turn is independent of the step.
        let p = RobotParams::turtlebot3_burger();
        let mut b = Body::at(Pose::new(0.0, 0.0, 0.0));
        b.v = 0.2;
        b.w = 1.0;
        let mut rng = crate::rng::stream(1, 0, crate::rng::Purpose::Slip);
        let steps = 1000;
        let dt = 2.0 * PI / steps as f64;
        for _ in 0..steps {
            b.actuate(Twist { v: 0.2, w: 1.0 }, &p, dt, NO_SLIP, &mut rng);
        }
        assert!(b.pose.p.norm() < 1e-10, "{:?}", b.pose);
    }

    #[test]
    fn encoders_follow_the_wheels() {
        let p = RobotParams::turtlebot3_burger();
        let b = run(Twist { v: 0.1, w: 0.0 }, 10.0);
        let t = b.ticks(&p);
        let metres = t[0] as f64 * p.rad_per_tick() * p.wheel_radius;
        assert!(
            (metres - b.pose.p.x).abs() < 1e-4,
            "{metres} vs {}",
            b.pose.p.x
        );
        let spin = run(Twist { v: 0.0, w: 1.0 }, 3.0);
        let t = spin.ticks(&p);
        assert!(t[0] < 0 && t[1] > 0 && (t[0] + t[1]).abs() <= 1);
        assert!(spin.pose.p.norm() < 1e-12);
    }
}
