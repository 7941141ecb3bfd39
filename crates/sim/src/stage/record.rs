//! Stage 7: phase changes, completion, trajectory rows and events go to the
//! recorder.

use crate::event::Event;
use crate::world::World;
use swarmform_control::Status;

/// Logs phase changes, checks completion and writes this step's records.
pub fn record(world: &mut World, statuses: &[Status]) {
    let t = world.now();
    for (i, s) in statuses.iter().enumerate() {
        let phase = s.phase;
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
    for (i, s) in statuses.iter().enumerate() {
        let failed = s.known_failed;
        if failed > world.known_failed[i] {
            world.known_failed[i] = failed;
            world.events.push(Event::Declared {
                t,
                robot: i as u32,
                failed,
            });
        }
    }
    if world.completed_at.is_none() && world.formation_complete() {
        world.completed_at = Some(t);
        world.events.push(Event::Completed { t });
    } else if world.completed_at.is_none()
        && world.ended.is_none()
        && statuses.iter().all(|s| s.terminated)
        && world.bodies.iter().all(crate::body::Body::stopped)
    {
        // Every robot still running says nobody has anything left to do
        // (a crashed robot's frozen status says so too).
        let reason = world.end_reason(statuses);
        world.events.push(Event::Ended {
            t,
            reason: reason.clone(),
        });
        world.ended = Some((t, reason));
    }
    if let Some(rec) = world.recorder.as_mut() {
        rec.step(
            world.step_index,
            t,
            &world.bodies,
            statuses,
            &world.events,
        );
    }
    world.events.clear();
}
