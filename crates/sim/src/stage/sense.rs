//! Stage 1: every robot's devices read the true state (encoders, GPS).

use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::stage::collide::PARALLEL_CHUNK;
use crate::state::State;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use swarmform_control::{Neighbour, Sensors};
use swarmform_core::Vec2;

/// Fills the sensors (and the range sensor's lists) from the bodies.
pub fn sense(s: &Scenario, state: &mut State, scratch: &mut Scratch) {
    range(s, state, scratch);
    let gps_due = state.clock.step.is_multiple_of(state.gps_period);
    let sigma = s.sensors.gps_sigma;
    let noise = Normal::new(0.0, sigma).ok().filter(|_| sigma > 0.0);
    let (bodies, e) = (&state.bodies, &state.effects);
    let one = |i: usize, out: &mut Sensors, rng: &mut ChaCha8Rng| {
        let body = &bodies[i];
        let gps = (gps_due && !e.gps_off[i]).then(|| {
            let n = noise.map_or(Vec2::ZERO, |n| Vec2::new(n.sample(rng), n.sample(rng)));
            body.pose.p + n + e.gps_bias[i]
        });
        *out = Sensors {
            ticks: body.ticks(&s.robot),
            gps,
        };
    };
    let (sensors, rngs) = (&mut scratch.sensors, &mut state.rng.gps);
    if bodies.len() < 2 * PARALLEL_CHUNK {
        for (i, (out, rng)) in sensors.iter_mut().zip(rngs.iter_mut()).enumerate() {
            one(i, out, rng);
        }
        return;
    }
    // Each robot reads its own body with its own GPS stream: chunks run on
    // the threads of the current rayon pool, with the same bits.
    sensors
        .par_chunks_mut(PARALLEL_CHUNK)
        .zip(rngs.par_chunks_mut(PARALLEL_CHUNK))
        .enumerate()
        .for_each(|(c, (sensors, rngs))| {
            for (k, (out, rng)) in sensors.iter_mut().zip(rngs.iter_mut()).enumerate() {
                one(c * PARALLEL_CHUNK + k, out, rng);
            }
        });
}

/// The range sensor: every robot within the neighbour distance, nearest
/// first (ties by id), as true relative position and velocity. Run when
/// avoidance is on, for the row protocol's proximity guard and the
/// lattice robots' spacing (out to `GUARD_RANGE_M`).
pub fn range(s: &Scenario, state: &State, scratch: &mut Scratch) {
    let guarded = s.planner.kind != crate::scenario::PlannerKind::Direct;
    let reach = match (s.avoidance.avoid, guarded) {
        (Some(_), _) => s.avoidance.neighbor_dist,
        (None, true) => swarmform_control::drive::guard::GUARD_RANGE_M,
        (None, false) => return,
    };
    scratch.positions.clear();
    scratch
        .positions
        .extend(state.bodies.iter().map(|b| b.pose.p));
    // Once a robot, not once a pair: a robot in a packed formation has a
    // score of others within reach.
    scratch.velocities.clear();
    scratch
        .velocities
        .extend((state.bodies.iter()).map(|b| Vec2::from_angle(b.pose.theta) * b.v));
    let (pos, cells, near) = (&scratch.positions, &mut scratch.cells, &mut scratch.near);
    let vels = &scratch.velocities;
    cells.build(pos, reach);
    for list in near.iter_mut() {
        list.clear();
    }
    let reach_sq = reach * reach;
    // Every pair within reach once, into both robots' lists.
    for (i, &p) in pos.iter().enumerate() {
        cells.forward(i, |j, q| {
            if (q - p).norm_sq() > reach_sq {
                return;
            }
            let (a, b) = (i.min(j as usize), i.max(j as usize));
            // Each side's difference computed as it is (not negated: the
            // sign of a zero difference is kept).
            let (rel_b, rel_a) = (pos[b] - pos[a], pos[a] - pos[b]);
            let (key_b, key_a) = ((rel_b.norm_sq(), b as u32), (rel_a.norm_sq(), a as u32));
            let (nb, na) = (
                Neighbour {
                    rel_pos: rel_b,
                    vel: vels[b],
                },
                Neighbour {
                    rel_pos: rel_a,
                    vel: vels[a],
                },
            );
            near[a].push((key_b, nb));
            near[b].push((key_a, na));
        });
    }
    // Nearest first, ties by id: the lists do not depend on the order the
    // pairs were met in.
    for (list, out) in near.iter_mut().zip(scratch.neighbours.iter_mut()) {
        list.sort_unstable_by(|(x, _), (y, _)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        out.clear();
        out.extend(list.iter().map(|&(_, n)| n));
    }
}
