//! Stage 5: every body moves under its command for one step.

use crate::body::Slip;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;

/// Moves every body.
pub fn integrate(s: &Scenario, state: &mut State, scratch: &Scratch) {
    let slip = Slip {
        k1: s.sensors.k1,
        k2: s.sensors.k2,
    };
    let e = &state.effects;
    for (i, body) in state.bodies.iter_mut().enumerate() {
        if e.crashed[i] || e.stalled[i] {
            // Wheels held: the body stands, the encoders read nothing new.
            body.v = 0.0;
            body.w = 0.0;
            continue;
        }
        let k = e.slip_factor[i];
        body.actuate(
            scratch.outputs[i].cmd,
            &s.robot,
            s.dt,
            Slip {
                k1: slip.k1 * k,
                k2: slip.k2 * k,
            },
            &mut state.rng.slip[i],
        );
    }
}
