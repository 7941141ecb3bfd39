//! Stage 3: every controller turns its inputs into outputs. Controllers see
//! only their own sensors and inbox.

use crate::world::World;
use swarmform_control::Inputs;

/// Fills `world.outputs`. Controllers in other processes get their inputs
/// first, all of them, so they compute side by side; then every controller
/// steps, in id order.
pub fn control(world: &mut World) {
    let (now, dt) = (world.now(), world.scenario.dt);
    let inputs = |i: usize| Inputs {
        now,
        dt,
        sensors: world.sensors[i],
        inbox: &world.inboxes[i],
        neighbours: &world.neighbours[i],
    };
    if world.remote {
        for (i, c) in world.controllers.iter_mut().enumerate() {
            c.post(&inputs(i));
        }
    }
    for (i, c) in world.controllers.iter_mut().enumerate() {
        world.outputs[i] = c.step(&inputs(i));
    }
}
