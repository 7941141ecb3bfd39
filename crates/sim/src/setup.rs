//! From a scenario to the robots' controllers: the centralised planning
//! step, then one controller per robot holding only its own share of the
//! plan.

use crate::scenario::{PlannerKind, Scenario};
use swarmform_control::behavior::{Direct, Relaying, RobotConfig};
use swarmform_control::estimation::EkfNoise;
use swarmform_control::Controller;
use swarmform_core::Vec2;
use swarmform_plan::{bottleneck_assignment, min_sum_assignment};

/// Why a scenario cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct SetupError {
    /// Scenario key the problem is about.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

/// The configuration every robot's controller starts from.
pub fn robot_config(s: &Scenario, id: u32) -> RobotConfig {
    RobotConfig {
        id,
        params: s.robot,
        initial: s.start[id as usize],
        estimator: s.sensors.estimator,
        alpha: s.sensors.alpha,
        noise: EkfNoise {
            gps_sigma: s.sensors.gps_sigma.max(1e-4),
            k1: s.sensors.k1,
            k2: s.sensors.k2,
            floor: 1e-8,
        },
        initial_sigma: 0.01,
        epsilon: s.epsilon,
        drive: s.planner.drive,
        radio_range: (!s.radio.global).then_some(s.radio.local_range),
    }
}

/// Start positions and target positions of a scenario.
pub fn positions(s: &Scenario) -> (Vec<Vec2>, Vec<Vec2>) {
    let starts = s.start.iter().map(|p| p.p).collect();
    let targets = s
        .target
        .cells
        .iter()
        .map(|&c| s.target.cell_pos(c))
        .collect();
    (starts, targets)
}

/// The completion-time lower bound: the bottleneck assignment's longest
/// straight-line trip over v_max, s. No robot can finish sooner than the
/// trip it must make, and no assignment makes the longest trip shorter.
pub fn lower_bound_s(s: &Scenario) -> f64 {
    let (starts, targets) = positions(s);
    bottleneck_assignment(&starts, &targets).max / s.robot.v_max
}

/// Each robot's goal under the `direct` planner: its min-sum target.
pub fn direct_goals(s: &Scenario) -> Vec<Vec2> {
    let (starts, targets) = positions(s);
    min_sum_assignment(&starts, &targets)
        .target
        .into_iter()
        .map(|t| targets[t])
        .collect()
}

/// One controller per robot, in id order.
pub fn controllers(s: &Scenario) -> Result<Vec<Box<dyn Controller>>, SetupError> {
    let mut inner = behaviours(s)?;
    if !s.radio.global {
        inner = inner
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                Box::new(Relaying::new(c, i as u32, s.radio.relay_ttl)) as Box<dyn Controller>
            })
            .collect();
    }
    Ok(match s.avoidance.avoid {
        None => inner,
        Some(cfg) => inner
            .into_iter()
            .map(|c| {
                Box::new(swarmform_control::behavior::Avoiding::new(c, cfg, s.robot))
                    as Box<dyn Controller>
            })
            .collect(),
    })
}

fn behaviours(s: &Scenario) -> Result<Vec<Box<dyn Controller>>, SetupError> {
    match s.planner.kind {
        PlannerKind::Direct => Ok(direct_goals(s)
            .into_iter()
            .enumerate()
            .map(|(i, g)| {
                Box::new(Direct::new(robot_config(s, i as u32), g)) as Box<dyn Controller>
            })
            .collect()),
        PlannerKind::Rows => crate::rows_setup::controllers(s),
    }
}
