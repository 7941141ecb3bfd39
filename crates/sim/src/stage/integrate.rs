//! Stage 5: every body moves under its command for one step.

use crate::body::Slip;
use crate::world::World;

/// Moves every body.
pub fn integrate(world: &mut World) {
    let s = &world.scenario;
    let slip = Slip {
        k1: s.sensors.k1,
        k2: s.sensors.k2,
    };
    for (i, body) in world.bodies.iter_mut().enumerate() {
        body.actuate(
            world.outputs[i].cmd,
            &s.robot,
            s.dt,
            slip,
            &mut world.slip_rng[i],
        );
    }
    world.step_index += 1;
}
