//! Stage 0: faults start and end. A crashed robot's controller stops (no
//! commands, no messages, its last status frozen) and its body stops where
//! it is.

use crate::event::Event;
use crate::world::World;
use swarmform_control::fleet::Fleet;

/// Applies this step's faults and logs every one that starts or ends.
pub fn faults(world: &mut World, fleet: &mut dyn Fleet) {
    if world.faults.is_empty() {
        return;
    }
    let t = world.now();
    let dt = world.scenario.dt;
    for f in &world.faults {
        let starts = f.start <= t && t < f.start + dt;
        let ends = f.end.is_finite() && f.end <= t && t < f.end + dt;
        if starts || ends {
            world.events.push(Event::Fault {
                t,
                robot: f.robot,
                fault: f.kind.name().to_string(),
                started: starts,
            });
        }
    }
    let was: Vec<bool> = world.effects.crashed.clone();
    world.effects.at(&world.faults, t);
    for (i, (&now, &before)) in world.effects.crashed.iter().zip(&was).enumerate() {
        if now && !before {
            fleet.crash(i);
            let b = &mut world.bodies[i];
            b.v = 0.0;
            b.w = 0.0;
        }
    }
}
