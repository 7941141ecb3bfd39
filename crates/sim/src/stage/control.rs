//! Stage 3: every controller turns its inputs into outputs. Controllers see
//! only their own sensors and inbox.

use crate::world::World;
use swarmform_control::fleet::{Batch, Fleet};

/// Fills `world.outputs`: the fleet steps every robot on its own inputs.
pub fn control(world: &mut World, fleet: &mut dyn Fleet) {
    let batch = Batch {
        now: world.now(),
        dt: world.scenario.dt,
        sensors: &world.sensors,
        inboxes: &world.inboxes,
        neighbours: &world.neighbours,
    };
    fleet.step_all(&batch, &mut world.outputs);
}
