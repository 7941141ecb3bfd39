//! Planner kind `rows`: the paper's protocol (filled in below).

use crate::scenario::Scenario;
use crate::setup::SetupError;
use swarmform_control::Controller;

pub(crate) fn controllers(_s: &Scenario) -> Result<Vec<Box<dyn Controller>>, SetupError> {
    Err(SetupError {
        key: "planner.kind".into(),
        message: "rows is not built yet".into(),
    })
}
