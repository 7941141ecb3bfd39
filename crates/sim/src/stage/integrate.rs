//! Stage 5: every body moves under its command for one step.

use crate::body::Slip;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::stage::collide::PARALLEL_CHUNK;
use crate::state::State;
use rayon::prelude::*;

/// Moves every body.
pub fn integrate(s: &Scenario, state: &mut State, scratch: &Scratch) {
    let slip = Slip {
        k1: s.sensors.k1,
        k2: s.sensors.k2,
    };
    let e = &state.effects;
    let one = |i: usize, body: &mut crate::body::Body, rng: &mut _| {
        if e.crashed[i] || e.stalled[i] {
            // Wheels held: the body stands, the encoders read nothing new.
            body.v = 0.0;
            body.w = 0.0;
            return;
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
            rng,
        );
    };
    let (bodies, rngs) = (&mut state.bodies, &mut state.rng.slip);
    if bodies.len() < 2 * PARALLEL_CHUNK {
        for (i, (body, rng)) in bodies.iter_mut().zip(rngs.iter_mut()).enumerate() {
            one(i, body, rng);
        }
        return;
    }
    // Each body moves on its own command with its own slip stream: chunks
    // run on the threads of the current rayon pool, with the same bits.
    bodies
        .par_chunks_mut(PARALLEL_CHUNK)
        .zip(rngs.par_chunks_mut(PARALLEL_CHUNK))
        .enumerate()
        .for_each(|(c, (bodies, rngs))| {
            for (k, (body, rng)) in bodies.iter_mut().zip(rngs.iter_mut()).enumerate() {
                one(c * PARALLEL_CHUNK + k, body, rng);
            }
        });
}
