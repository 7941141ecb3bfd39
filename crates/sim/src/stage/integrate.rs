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
    let e = &world.effects;
    for (i, body) in world.bodies.iter_mut().enumerate() {
        if e.crashed[i] || e.stalled[i] {
            // Wheels held: the body stands, the encoders read nothing new.
            body.v = 0.0;
            body.w = 0.0;
            continue;
        }
        let k = e.slip_factor[i];
        body.actuate(
            world.outputs[i].cmd,
            &s.robot,
            s.dt,
            Slip {
                k1: slip.k1 * k,
                k2: slip.k2 * k,
            },
            &mut world.slip_rng[i],
        );
    }
}
