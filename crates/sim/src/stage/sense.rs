//! Stage 1: every robot's devices read the true state (encoders, GPS).

use crate::world::World;
use rand_distr::{Distribution, Normal};
use swarmform_control::Sensors;
use swarmform_core::Vec2;

/// Fills `world.sensors` (and the range sensor's lists) from the bodies.
pub fn sense(world: &mut World) {
    range(world);
    let gps_due = world.step_index.is_multiple_of(world.gps_period);
    let sigma = world.scenario.sensors.gps_sigma;
    let noise = Normal::new(0.0, sigma).ok().filter(|_| sigma > 0.0);
    for (i, body) in world.bodies.iter().enumerate() {
        let gps = (gps_due && !world.effects.gps_off[i]).then(|| {
            let rng = &mut world.gps_rng[i];
            let n = noise.map_or(Vec2::ZERO, |n| Vec2::new(n.sample(rng), n.sample(rng)));
            body.pose.p + n + world.effects.gps_bias[i]
        });
        world.sensors[i] = Sensors {
            ticks: body.ticks(&world.scenario.robot),
            gps,
        };
    }
}

/// The range sensor: every robot within the neighbour distance, nearest
/// first (ties by id), as true relative position and velocity. Run when
/// avoidance is on, and for the row protocol's proximity guard (out to
/// `GUARD_RANGE_M`).
pub fn range(world: &mut World) {
    let guarded = world.scenario.planner.kind == crate::scenario::PlannerKind::Rows;
    let reach = match (world.scenario.avoidance.avoid, guarded) {
        (Some(_), _) => world.scenario.avoidance.neighbor_dist,
        (None, true) => swarmform_control::drive::guard::GUARD_RANGE_M,
        (None, false) => return,
    };
    world.positions.clear();
    world
        .positions
        .extend(world.bodies.iter().map(|b| b.pose.p));
    crate::collision::near_pairs(
        &world.positions,
        reach,
        &mut world.scratch_cells,
        &mut world.scratch_pairs,
    );
    for n in world.neighbours.iter_mut() {
        n.clear();
    }
    let vel = |b: &crate::body::Body| Vec2::from_angle(b.pose.theta) * b.v;
    for &(a, b) in &world.scratch_pairs {
        let (ba, bb) = (&world.bodies[a as usize], &world.bodies[b as usize]);
        world.neighbours[a as usize].push(swarmform_control::Neighbour {
            rel_pos: bb.pose.p - ba.pose.p,
            vel: vel(bb),
        });
        world.neighbours[b as usize].push(swarmform_control::Neighbour {
            rel_pos: ba.pose.p - bb.pose.p,
            vel: vel(ba),
        });
    }
    for n in world.neighbours.iter_mut() {
        n.sort_by(|x, y| x.rel_pos.norm_sq().total_cmp(&y.rel_pos.norm_sq()));
    }
}
