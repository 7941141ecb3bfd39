//! Planner kind `rows`: the paper's centralised plan, then one [`RowRobot`]
//! per robot holding only its own assignment.

use crate::scenario::Scenario;
use crate::setup::{positions, robot_config, SetupError};
use swarmform_control::behavior::RowRobot;
use swarmform_control::Controller;
use swarmform_plan::rows::{plan_rows, RowsInput, RowsPlan};

/// The rows plan of a scenario.
pub fn plan(s: &Scenario) -> Result<RowsPlan, SetupError> {
    let (starts, targets) = positions(s);
    plan_rows(&RowsInput {
        starts: &starts,
        targets: &targets,
        row_size: s.planner.row_size,
        cell: s.target.cell,
        epsilon: s.epsilon,
    })
    .map_err(|e| SetupError {
        key: "planner.kind".into(),
        message: format!("rows cannot plan this scenario: {e}"),
    })
}

pub(crate) fn controllers(s: &Scenario) -> Result<Vec<Box<dyn Controller>>, SetupError> {
    let p = plan(s)?;
    Ok(p.robots
        .into_iter()
        .enumerate()
        .map(|(i, a)| Box::new(RowRobot::new(robot_config(s, i as u32), a)) as Box<dyn Controller>)
        .collect())
}
