//! Stage 0: faults start and end. A crashed robot's controller stops (no
//! commands, no messages, its last status frozen) and its body stops where
//! it is.

use crate::event::Event;
use crate::state::State;
use swarmform_control::fleet::Fleet;

/// Applies this step's faults and logs every one that starts or ends.
pub fn faults(state: &mut State, fleet: &mut dyn Fleet, events: &mut Vec<Event>) {
    if state.faults.is_empty() {
        return;
    }
    let t = state.now();
    let dt = state.clock.dt;
    for f in &state.faults {
        let starts = f.start <= t && t < f.start + dt;
        let ends = f.end.is_finite() && f.end <= t && t < f.end + dt;
        if starts || ends {
            events.push(Event::Fault {
                t,
                robot: f.robot,
                fault: f.kind.name().to_string(),
                started: starts,
            });
        }
    }
    let was: Vec<bool> = state.effects.crashed.clone();
    state.effects.at(&state.faults, t);
    for (i, (&now, &before)) in state.effects.crashed.iter().zip(&was).enumerate() {
        if now && !before {
            fleet.crash(i);
            let b = &mut state.bodies[i];
            b.v = 0.0;
            b.w = 0.0;
        }
    }
}
