//! Extended Kalman filter over the pose (x, y, theta), with the paper's
//! prediction and update equations.

use super::OdometryStep;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};
use swarmform_core::{wrap_angle, Pose, Vec2};

/// Noise model of the EKF.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EkfNoise {
    /// GPS standard deviation per axis, m.
    pub gps_sigma: f64,
    /// Odometry variance per metre driven, m^2/m (the paper's k1).
    pub k1: f64,
    /// Heading variance per radian turned, rad^2/rad (the paper's k2).
    pub k2: f64,
    /// Variance added to x and y every prediction, m^2: keeps the filter
    /// listening to GPS when the robot stands still for long.
    pub floor: f64,
}

/// The EKF. Prediction: `mu = g(mu, u)`, `Sigma = G Sigma G^T + R`, with `g`
/// the odometry update and `R = V M V^T` mapping the odometry noise
/// `M = diag(k1 |ds|, k2 |dtheta|)` into the state. Update with a GPS fix
/// `z = H x + n`, `H = [I 0]`: `K = Sigma H^T (H Sigma H^T + Q)^-1`,
/// `mu += K (z - H mu)`, `Sigma = (I - K H) Sigma`.
#[derive(Debug, Clone)]
pub struct Ekf {
    mu: Vector3<f64>,
    sigma: Matrix3<f64>,
    noise: EkfNoise,
}

impl Ekf {
    /// A filter at `initial` with standard deviations `pos_sigma` (m) and
    /// `theta_sigma` (rad).
    pub fn new(initial: Pose, pos_sigma: f64, theta_sigma: f64, noise: EkfNoise) -> Self {
        Ekf {
            mu: Vector3::new(initial.p.x, initial.p.y, initial.theta),
            sigma: Matrix3::from_diagonal(&Vector3::new(
                pos_sigma * pos_sigma,
                pos_sigma * pos_sigma,
                theta_sigma * theta_sigma,
            )),
            noise,
        }
    }

    /// Prediction step with one odometry increment.
    pub fn predict(&mut self, s: OdometryStep) {
        let m = self.mu[2] + 0.5 * s.dtheta;
        let (sm, cm) = m.sin_cos();
        self.mu += Vector3::new(s.ds * cm, s.ds * sm, s.dtheta);
        self.mu[2] = wrap_angle(self.mu[2]);
        let g = Matrix3::new(1.0, 0.0, -s.ds * sm, 0.0, 1.0, s.ds * cm, 0.0, 0.0, 1.0);
        let v = Matrix3x2::new(cm, -0.5 * s.ds * sm, sm, 0.5 * s.ds * cm, 0.0, 1.0);
        let mm = Matrix2::new(
            self.noise.k1 * s.ds.abs(),
            0.0,
            0.0,
            self.noise.k2 * s.dtheta.abs(),
        );
        let floor = Matrix3::from_diagonal(&Vector3::new(self.noise.floor, self.noise.floor, 0.0));
        self.sigma = g * self.sigma * g.transpose() + v * mm * v.transpose() + floor;
    }

    /// Update step with a GPS fix, m.
    pub fn correct(&mut self, z: Vec2) {
        let h = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let q = Matrix2::identity() * (self.noise.gps_sigma * self.noise.gps_sigma);
        let s = h * self.sigma * h.transpose() + q;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k = self.sigma * h.transpose() * s_inv;
        let innov = Vector2::new(z.x - self.mu[0], z.y - self.mu[1]);
        self.mu += k * innov;
        self.mu[2] = wrap_angle(self.mu[2]);
        // Joseph form: keeps Sigma symmetric and positive definite.
        let ikh = Matrix3::identity() - k * h;
        self.sigma = ikh * self.sigma * ikh.transpose() + k * q * k.transpose();
    }

    /// Current estimate.
    pub fn pose(&self) -> Pose {
        Pose::new(self.mu[0], self.mu[1], self.mu[2])
    }

    /// Current position standard deviation (root of the mean of the x and y
    /// variances), m.
    pub fn position_sigma(&self) -> f64 {
        (0.5 * (self.sigma[(0, 0)] + self.sigma[(1, 1)])).sqrt()
    }
}
