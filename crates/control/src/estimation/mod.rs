//! State estimation from wheel encoders and GPS.
//!
//! [`Odometry`] turns encoder counts into the paper's pose increments;
//! [`ComplementaryFilter`] is the paper's fusion `x^ = alpha GPS + (1 - alpha)
//! odom`; [`Ekf`] fuses the same inputs with the paper's EKF prediction and
//! update equations. [`Estimator`] selects one at run time.

mod complementary;
mod ekf;
mod odometry;
mod settle;
mod track;

pub use complementary::ComplementaryFilter;
pub use ekf::{Ekf, EkfNoise};
pub use odometry::{Odometry, OdometryStep};
pub use settle::{Settle, DEPLOYED_HEADING_SIGMA, SETTLE_CROSS_DRIFT_M};
pub use track::HeadingFromTrack;

use serde::{Deserialize, Serialize};
use swarmform_core::{Pose, Vec2};

/// Which estimator a robot runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// Encoders only (dead reckoning).
    Odometry,
    /// The paper's complementary filter.
    Complementary,
    /// Extended Kalman filter over (x, y, theta).
    Ekf,
}

/// A running estimator of one robot's pose.
#[derive(Debug, Clone)]
pub enum Estimator {
    /// Dead reckoning only.
    DeadReckoning(Pose),
    /// Complementary filter.
    Complementary(ComplementaryFilter),
    /// Extended Kalman filter.
    Ekf(Ekf),
}

impl Estimator {
    /// Propagates the estimate by one odometry increment.
    pub fn predict(&mut self, s: OdometryStep) {
        match self {
            Estimator::DeadReckoning(p) => *p = s.apply(*p),
            Estimator::Complementary(f) => f.predict(s),
            Estimator::Ekf(f) => f.predict(s),
        }
    }

    /// Fuses a GPS fix, m.
    pub fn correct(&mut self, z: Vec2) {
        match self {
            Estimator::DeadReckoning(_) => {}
            Estimator::Complementary(f) => f.correct(z),
            Estimator::Ekf(f) => f.correct(z),
        }
    }

    /// Current pose estimate.
    pub fn pose(&self) -> Pose {
        match self {
            Estimator::DeadReckoning(p) => *p,
            Estimator::Complementary(f) => f.pose(),
            Estimator::Ekf(f) => f.pose(),
        }
    }
}
