//! Stage 1: every robot's devices read the true state (encoders, GPS).

use crate::world::World;
use rand_distr::{Distribution, Normal};
use swarmform_control::Sensors;
use swarmform_core::Vec2;

/// Fills `world.sensors` from the bodies.
pub fn sense(world: &mut World) {
    let gps_due = world.step_index.is_multiple_of(world.gps_period);
    let sigma = world.scenario.sensors.gps_sigma;
    let noise = Normal::new(0.0, sigma).ok().filter(|_| sigma > 0.0);
    for (i, body) in world.bodies.iter().enumerate() {
        let gps = gps_due.then(|| {
            let rng = &mut world.gps_rng[i];
            let n = noise.map_or(Vec2::ZERO, |n| Vec2::new(n.sample(rng), n.sample(rng)));
            body.pose.p + n
        });
        world.sensors[i] = Sensors {
            ticks: body.ticks(&world.scenario.robot),
            gps,
        };
    }
}
