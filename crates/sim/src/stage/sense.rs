//! Stage 1: every robot's devices read the true state (encoders, GPS).

use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;
use rand_distr::{Distribution, Normal};
use swarmform_control::Sensors;
use swarmform_core::Vec2;

/// Fills the sensors (and the range sensor's lists) from the bodies.
pub fn sense(s: &Scenario, state: &mut State, scratch: &mut Scratch) {
    range(s, state, scratch);
    let gps_due = state.clock.step.is_multiple_of(state.gps_period);
    let sigma = s.sensors.gps_sigma;
    let noise = Normal::new(0.0, sigma).ok().filter(|_| sigma > 0.0);
    for (i, body) in state.bodies.iter().enumerate() {
        let gps = (gps_due && !state.effects.gps_off[i]).then(|| {
            let rng = &mut state.rng.gps[i];
            let n = noise.map_or(Vec2::ZERO, |n| Vec2::new(n.sample(rng), n.sample(rng)));
            body.pose.p + n + state.effects.gps_bias[i]
        });
        scratch.sensors[i] = Sensors {
            ticks: body.ticks(&s.robot),
            gps,
        };
    }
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
    crate::collision::near_pairs(
        &scratch.positions,
        reach,
        &mut scratch.cells,
        &mut scratch.pairs,
    );
    for n in scratch.neighbours.iter_mut() {
        n.clear();
    }
    let vel = |b: &crate::body::Body| Vec2::from_angle(b.pose.theta) * b.v;
    for &(a, b) in &scratch.pairs {
        let (ba, bb) = (&state.bodies[a as usize], &state.bodies[b as usize]);
        scratch.neighbours[a as usize].push(swarmform_control::Neighbour {
            rel_pos: bb.pose.p - ba.pose.p,
            vel: vel(bb),
        });
        scratch.neighbours[b as usize].push(swarmform_control::Neighbour {
            rel_pos: ba.pose.p - bb.pose.p,
            vel: vel(ba),
        });
    }
    for n in scratch.neighbours.iter_mut() {
        n.sort_by(|x, y| x.rel_pos.norm_sq().total_cmp(&y.rel_pos.norm_sq()));
    }
}
