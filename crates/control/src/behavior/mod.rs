//! Swarm behaviours: what a robot decides to do each step.
//!
//! Every behaviour owns a [`Localizer`] (odometry + estimator) and a drive
//! controller, and talks to other robots only through its outbox.

mod avoiding;
mod direct;
pub mod lattice;
pub mod relay;
pub mod rows;

pub use avoiding::{AvoidConfig, AvoidKind, Avoiding};
pub use direct::Direct;
pub use lattice::LatticeRobot;
pub use relay::Relaying;
pub use rows::RowRobot;

use crate::drive::{AxisAligned, AxisOrder, PdGains, PdGoto};
use crate::estimation::{
    ComplementaryFilter, Ekf, EkfNoise, Estimator, EstimatorKind, HeadingFromTrack, Odometry,
    Settle, DEPLOYED_HEADING_SIGMA,
};
use crate::{Inputs, Twist};
use swarmform_core::{Pose, RobotId, RobotParams, Vec2};

/// A neighbour the range sensor sees moving slower than this counts as
/// standing, m/s (ours; the lattice robots' re-planning and the row
/// robots' back-off both ask).
pub const STANDING_SPEED: f64 = 0.01;

/// Which drive controller moves the robot to a point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum DriveKind {
    /// The paper's axis-aligned controller, Y first.
    Axis,
    /// The paper's PD law with these gains.
    Pd(PdGains),
}

/// What every robot's controller is configured with, whatever its behaviour.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// The robot's id.
    pub id: RobotId,
    /// Kinematic parameters of the base.
    pub params: RobotParams,
    /// Pose the robot was deployed at (known to it).
    pub initial: Pose,
    /// Which estimator it runs.
    pub estimator: EstimatorKind,
    /// Complementary filter weight on GPS.
    pub alpha: f64,
    /// Noise model the EKF assumes.
    pub noise: EkfNoise,
    /// Standard deviation of the deployment position, m (the EKF's prior).
    pub initial_sigma: f64,
    /// Goal tolerance epsilon, m.
    pub epsilon: f64,
    /// Drive controller.
    pub drive: DriveKind,
    /// Range of its radio, m; `None` when a global channel reaches everyone.
    pub radio_range: Option<f64>,
    /// Settling (ours): act on the mean of the estimator's corrections at
    /// the last this many GPS fixes; 0 acts on every fix as it comes (the
    /// paper, literally).
    pub settle_fixes: usize,
}

/// Odometry plus the chosen estimator: turns [`Inputs`] into a pose estimate.
#[derive(Debug, Clone)]
pub struct Localizer {
    odometry: Odometry,
    estimator: Estimator,
    /// With settling on, what the robot acts on (ours).
    settle: Option<Settle>,
}

impl Localizer {
    /// A localizer starting at the configured deployment pose.
    pub fn new(cfg: &RobotConfig) -> Self {
        let estimator = match cfg.estimator {
            EstimatorKind::Odometry => Estimator::DeadReckoning(cfg.initial),
            EstimatorKind::Complementary => {
                Estimator::Complementary(ComplementaryFilter::new(cfg.initial, cfg.alpha))
            }
            EstimatorKind::Ekf => Estimator::Ekf(Ekf::new(
                cfg.initial,
                cfg.initial_sigma.max(1e-3),
                0.02,
                cfg.noise,
            )),
        };
        Localizer {
            odometry: Odometry::new(&cfg.params),
            estimator,
            settle: (cfg.settle_fixes > 0).then(|| {
                let s = Settle::new(cfg.initial, cfg.settle_fixes, cfg.noise.k2);
                // The complementary filter's heading is dead reckoning's:
                // the robot learns its error from the track (rule 9).
                match cfg.estimator {
                    EstimatorKind::Complementary => s.with_track(HeadingFromTrack::new(
                        DEPLOYED_HEADING_SIGMA,
                        cfg.alpha,
                        cfg.noise,
                    )),
                    _ => s,
                }
            }),
        }
    }

    /// Folds in one step's sensors and returns the pose to act on: the
    /// estimate, or with settling on, its settled form.
    pub fn update(&mut self, inputs: &Inputs<'_>) -> Pose {
        let step = self.odometry.update(inputs.sensors.ticks);
        self.estimator.predict(step);
        if let Some(s) = &mut self.settle {
            s.predict(step);
        }
        if let Some(z) = inputs.sensors.gps {
            self.estimator.correct(z);
            if let Some(s) = &mut self.settle {
                s.fix(self.estimator.pose().p);
            }
        }
        self.pose()
    }

    /// The pose to act on now.
    pub fn pose(&self) -> Pose {
        let estimate = self.estimator.pose();
        match &self.settle {
            Some(s) => s.pose(estimate),
            None => estimate,
        }
    }

    /// Whether settling is on.
    pub fn settling(&self) -> bool {
        self.settle.is_some()
    }

    /// Whether the robot stands and has stood long enough, with settling
    /// on, to know where it is.
    pub fn steady(&self) -> bool {
        self.settle.as_ref().is_some_and(Settle::steady)
    }

    /// With settling on, the fixes taken since the robot last moved (0
    /// without settling).
    pub fn stood(&self) -> usize {
        self.settle.as_ref().map_or(0, Settle::stood)
    }

    /// The estimator's own output, as the paper's filter (or the EKF)
    /// computes it.
    pub fn estimate(&self) -> Pose {
        self.estimator.pose()
    }
}

/// A go-to-point driver of either kind.
#[derive(Debug, Clone)]
pub enum Driver {
    /// Axis-aligned, Y first.
    Axis(AxisAligned),
    /// PD law.
    Pd(PdGoto),
}

impl Driver {
    /// The configured driver.
    pub fn new(cfg: &RobotConfig) -> Self {
        match cfg.drive {
            DriveKind::Axis => Driver::Axis(AxisAligned::new(
                &cfg.params,
                cfg.epsilon,
                AxisOrder::YThenX,
            )),
            DriveKind::Pd(g) => Driver::Pd(PdGoto::new(
                g,
                cfg.params.v_max,
                cfg.params.w_max,
                cfg.epsilon,
            )),
        }
    }

    /// One step toward `goal`; returns the command and whether it arrived.
    pub fn command(&mut self, pose: Pose, goal: Vec2, dt: f64) -> (Twist, bool) {
        match self {
            Driver::Axis(a) => a.command(pose, goal),
            Driver::Pd(p) => p.command(pose, goal, dt),
        }
    }

    /// Forgets the current route.
    pub fn reset(&mut self) {
        if let Driver::Axis(a) = self {
            a.reset();
        }
    }
}
