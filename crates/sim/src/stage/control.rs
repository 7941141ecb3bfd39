//! Stage 3: every controller turns its inputs into outputs. Controllers see
//! only their own sensors and inbox.

use crate::world::World;
use swarmform_control::Inputs;

/// Fills `world.outputs`.
pub fn control(world: &mut World) {
    let (now, dt) = (world.now(), world.scenario.dt);
    for (i, c) in world.controllers.iter_mut().enumerate() {
        let inputs = Inputs {
            now,
            dt,
            sensors: world.sensors[i],
            inbox: &world.inboxes[i],
            neighbours: &world.neighbours[i],
        };
        world.outputs[i] = c.step(&inputs);
    }
}
