//! Heading from the track (ours, settling rule 9 in `docs/protocol.md`):
//! what the robot learns of its dead-reckoned heading's error from how the
//! estimator's corrections drift as it drives.
//!
//! The paper's complementary filter fuses GPS into position only; its
//! heading is dead reckoning's, whose error grows with turning (`k2` per
//! radian) and is never corrected: 0.05 to 0.1 rad late in a run. A robot
//! steering onto a line with a look-ahead `L` and a heading `b` off holds
//! its lane `L b` beside the line, 2 to 3 cm at `L` = 0.25 m, toward
//! robots parked on the next line 7 cm away. Yet the error shows in the
//! filter's own output: with dead reckoning's heading `b` too large, the
//! true way is dead reckoning's rotated by `-b`, so the correction the
//! filter makes to dead reckoning (estimate minus dead reckoning) drifts
//! by `-b` times the perpendicular of every step driven. A three-state
//! Kalman filter on `(e_x, e_y, b)`, with `e` that correction, fed the
//! filter's estimates as they come, recovers `b`: the filter's equation
//! and the noise stay as the paper has them; the robot only reads its
//! estimates over distance, as a navigator reads a compass's deviation off
//! a known track.

use super::ekf::EkfNoise;
use super::OdometryStep;
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector2, Vector3};
use swarmform_core::Vec2;

/// The dead-reckoned heading's error, learnt from the track.
#[derive(Debug, Clone)]
pub struct HeadingFromTrack {
    /// `(e_x, e_y, b)`: the true position minus dead reckoning's, m, and
    /// dead reckoning's heading minus the true one, rad.
    x: Vector3<f64>,
    p: Matrix3<f64>,
    k1: f64,
    k2: f64,
    /// Variance of one estimate of the filter as a measurement of the
    /// true position, per axis, m^2.
    r: f64,
}

impl HeadingFromTrack {
    /// Deployed with its heading known to `heading_sigma` (rad) and its
    /// position exactly; the estimates it is fed are the complementary
    /// filter's at weight `alpha` on fixes of `noise.gps_sigma`.
    pub fn new(heading_sigma: f64, alpha: f64, noise: EkfNoise) -> Self {
        // The filter's estimate after a fix is an AR(1) process of the GPS
        // noise with coefficient 1 - alpha: per axis variance
        // alpha / (2 - alpha) sigma^2, and a slowly varying quantity
        // seen through it has (1 + rho) / (1 - rho) times that.
        let a = alpha.clamp(1e-3, 1.0);
        let rho = 1.0 - a;
        let var = a / (2.0 - a) * noise.gps_sigma * noise.gps_sigma;
        HeadingFromTrack {
            x: Vector3::zeros(),
            p: Matrix3::from_diagonal(&Vector3::new(1e-8, 1e-8, heading_sigma * heading_sigma)),
            k1: noise.k1.max(0.0),
            k2: noise.k2.max(0.0),
            r: (var * (1.0 + rho) / (1.0 - rho)).max(1e-8),
        }
    }

    /// Dead reckoning moved by `d` (m) with the odometry step `s`.
    pub fn predict(&mut self, d: Vec2, s: OdometryStep) {
        // The true step is dead reckoning's rotated by -b: e gains
        // -b perp(d) = (b d_y, -b d_x).
        let b = self.x[2];
        self.x[0] += b * d.y;
        self.x[1] -= b * d.x;
        let f = Matrix3::new(1.0, 0.0, d.y, 0.0, 1.0, -d.x, 0.0, 0.0, 1.0);
        let q = Vector3::new(
            self.k1 * s.ds.abs(),
            self.k1 * s.ds.abs(),
            self.k2 * s.dtheta.abs(),
        );
        self.p = f * self.p * f.transpose() + Matrix3::from_diagonal(&q);
    }

    /// The estimator, after a fix, puts the robot `correction` (m) from
    /// dead reckoning.
    pub fn correct(&mut self, correction: Vec2) {
        let s = self.p.fixed_view::<2, 2>(0, 0).into_owned() + Matrix2::identity() * self.r;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k: Matrix3x2<f64> = self.p.fixed_view::<3, 2>(0, 0).into_owned() * s_inv;
        let innovation = Vector2::new(correction.x - self.x[0], correction.y - self.x[1]);
        self.x += k * innovation;
        let mut kh = Matrix3::zeros();
        kh.fixed_view_mut::<3, 2>(0, 0).copy_from(&k);
        self.p = (Matrix3::identity() - kh) * self.p;
        self.p = 0.5 * (self.p + self.p.transpose());
    }

    /// Dead reckoning's heading minus the true one, as learnt, rad.
    pub fn bias(&self) -> f64 {
        self.x[2]
    }

    /// The standard deviation of [`HeadingFromTrack::bias`], rad.
    pub fn bias_sigma(&self) -> f64 {
        self.p[(2, 2)].max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use swarmform_core::Pose;

    fn noise() -> EkfNoise {
        EkfNoise {
            gps_sigma: 0.05,
            k1: 1e-4,
            k2: 1e-4,
            floor: 0.0,
        }
    }

    #[test]
    fn learns_a_heading_error_from_a_filtered_track() {
        // Dead reckoning believes it faces 0.08 rad more to the left than
        // it does; the robot drives a square of 1.5 m sides at 2.2 cm a
        // fix, and a complementary filter at alpha = 0.7 fuses GPS fixes
        // of sigma 0.05 m into dead reckoning's positions.
        let bias = 0.08;
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let gps = Normal::new(0.0, 0.05).unwrap();
        let mut h = HeadingFromTrack::new(0.1, 0.7, noise());
        let (mut truth, mut dr) = (Pose::default(), Pose::default());
        let mut est = Vec2::ZERO;
        let ds = 0.022;
        for side in 0..4 {
            if side > 0 {
                // A quarter turn on the spot: both turn alike.
                let s = OdometryStep {
                    ds: 0.0,
                    dtheta: std::f64::consts::FRAC_PI_2,
                };
                truth.theta += s.dtheta;
                dr.theta += s.dtheta;
                h.predict(Vec2::ZERO, s);
            }
            for _ in 0..68 {
                let before = dr.p;
                let s = OdometryStep { ds, dtheta: 0.0 };
                truth.p += Vec2::from_angle(truth.theta) * ds;
                dr.p += Vec2::from_angle(truth.theta + bias) * ds;
                est += dr.p - before;
                h.predict(dr.p - before, s);
                let z = truth.p + Vec2::new(gps.sample(&mut rng), gps.sample(&mut rng));
                est += (z - est) * 0.7;
                h.correct(est - dr.p);
            }
        }
        assert!(
            (h.bias() - bias).abs() < 2.5 * h.bias_sigma(),
            "{} +- {}",
            h.bias(),
            h.bias_sigma()
        );
        assert!(h.bias_sigma() < 0.03, "{}", h.bias_sigma());
    }

    #[test]
    fn standing_still_teaches_nothing_of_the_heading() {
        let mut h = HeadingFromTrack::new(0.01, 0.7, noise());
        for i in 0..200 {
            h.predict(
                Vec2::ZERO,
                OdometryStep {
                    ds: 0.0,
                    dtheta: 0.0,
                },
            );
            h.correct(Vec2::new(0.03 * ((i % 7) as f64 - 3.0), 0.02));
        }
        assert_eq!(h.bias(), 0.0);
        assert!((h.bias_sigma() - 0.01).abs() < 1e-12);
    }
}
