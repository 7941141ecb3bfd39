//! What the simulator's lattice robots re-plan around crashed robots with
//! (`control`'s `behavior::lattice::replan`): the scenario's lattice,
//! targets and planner ([`swarmform_plan::lattice::replan`]). A robot
//! process gets the same setup in its `Assign` frame and plans alike.

use crate::plan::{lattice_turn_margin, LATTICE_CLEARANCE_M};
use crate::scenario::Scenario;
use swarmform_plan::lattice::replan::ReplanSetup;

/// The re-planning setup of `s`: its robots' footprint, target cells,
/// lattice and planner settings, and each robot's path in the first plan
/// (`first_paths`, by id, mm).
pub fn setup(s: &Scenario, first_paths: Vec<Vec<(i32, i32)>>) -> ReplanSetup {
    ReplanSetup {
        footprint: s.robot.footprint,
        clearance: LATTICE_CLEARANCE_M,
        turn_margin: lattice_turn_margin(s.sensors.estimator),
        targets: s.target.cells.clone(),
        cell: s.target.cell,
        origin: s.target.origin,
        margin: s.planner.margin,
        moves: s.planner.moves,
        paths: s.planner.paths,
        sight: (!s.radio.global).then_some(swarmform_control::drive::guard::GUARD_RANGE_M),
        swarm: s.start.len() as u32,
        first_paths,
    }
}
