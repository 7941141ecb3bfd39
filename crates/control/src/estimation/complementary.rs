//! The paper's complementary filter.

use super::OdometryStep;
use swarmform_core::{Pose, Vec2};

/// `x^ = alpha x_GPS + (1 - alpha) x_odom` (and likewise y), where `x_odom`
/// is odometry propagated from the previous fused estimate. Heading comes
/// from odometry alone: GPS measures no heading.
///
/// Read recursively like this, a robot standing still has a stationary
/// estimate error per axis of `sigma * sqrt(alpha / (2 - alpha))`
/// (0.0367 m for the paper's alpha = 0.7 and sigma = 0.05 m), since each fix
/// enters with weight alpha and older ones decay by (1 - alpha).
#[derive(Debug, Clone)]
pub struct ComplementaryFilter {
    pose: Pose,
    alpha: f64,
}

impl ComplementaryFilter {
    /// A filter starting from a known pose with GPS weight `alpha` in [0, 1].
    pub fn new(initial: Pose, alpha: f64) -> Self {
        ComplementaryFilter {
            pose: initial,
            alpha,
        }
    }

    /// Propagates by one odometry increment.
    pub fn predict(&mut self, s: OdometryStep) {
        self.pose = s.apply(self.pose);
    }

    /// Fuses a GPS fix, m.
    pub fn correct(&mut self, z: Vec2) {
        let a = self.alpha;
        self.pose.p = z * a + self.pose.p * (1.0 - a);
    }

    /// Current estimate.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// The predicted standing-still error per axis, m.
    pub fn stationary_sigma(alpha: f64, gps_sigma: f64) -> f64 {
        gps_sigma * (alpha / (2.0 - alpha)).sqrt()
    }
}
