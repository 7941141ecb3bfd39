//! Stage 7: phase changes, completion, trajectory rows and events go to the
//! recorder.

use crate::event::Event;
use crate::world::World;

/// Logs phase changes, checks completion and writes this step's records.
pub fn record(world: &mut World) {
    let t = world.now();
    for (i, c) in world.controllers.iter().enumerate() {
        let phase = c.status().phase;
        if phase != world.phases[i] {
            world.events.push(Event::Phase {
                t,
                robot: i as u32,
                from: world.phases[i],
                to: phase,
            });
            world.phases[i] = phase;
        }
    }
    if world.completed_at.is_none() && world.formation_complete() {
        world.completed_at = Some(t);
        world.events.push(Event::Completed { t });
    }
    if let Some(rec) = world.recorder.as_mut() {
        rec.step(
            world.step_index,
            t,
            &world.bodies,
            &world.controllers,
            &world.events,
        );
    }
    world.events.clear();
}
