//! Stage 0: faults start and end. A crashed robot's controller is replaced
//! by a dead one (no commands, no messages) and its body stops where it is.

use crate::event::Event;
use crate::world::World;
use swarmform_control::{Controller, Inputs, Outputs, Phase, Status};

/// A crashed robot: silent and still, its last telemetry frozen.
struct Dead(Status);

impl Controller for Dead {
    fn step(&mut self, _: &Inputs<'_>) -> Outputs {
        Outputs::default()
    }

    fn status(&self) -> Status {
        self.0
    }
}

/// Applies this step's faults and logs every one that starts or ends.
pub fn faults(world: &mut World) {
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
            let mut last = world.controllers[i].status();
            last.phase = Phase::Crashed;
            last.terminated = true;
            world.controllers[i] = Box::new(Dead(last));
            let b = &mut world.bodies[i];
            b.v = 0.0;
            b.w = 0.0;
        }
    }
}
