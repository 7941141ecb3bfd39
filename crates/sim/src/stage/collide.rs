//! Stage 6: exact footprint contacts and the closest approach.

use crate::collision::{footprints_touch, near_pairs};
use crate::event::Event;
use crate::world::World;

/// Centre distance within which pairs are examined, m. Footprints cannot
/// touch beyond their diagonal (0.225 m for the Burger); the closest
/// approach is tracked among pairs within this reach.
pub const REACH: f64 = 0.5;

/// Counts new contacts (a pair that touches now and did not touch in the
/// previous step is one event) and tracks the minimum centre distance.
pub fn collide(world: &mut World) {
    let t = world.now();
    world.positions.clear();
    world
        .positions
        .extend(world.bodies.iter().map(|b| b.pose.p));
    let reach = REACH.max(
        world
            .scenario
            .robot
            .footprint
            .length
            .hypot(world.scenario.robot.footprint.width),
    );
    near_pairs(
        &world.positions,
        reach,
        &mut world.scratch_cells,
        &mut world.scratch_pairs,
    );
    let f = world.scenario.robot.footprint;
    let mut touching = std::mem::take(&mut world.touching_next);
    touching.clear();
    for &(a, b) in &world.scratch_pairs {
        let (pa, pb) = (world.bodies[a as usize].pose, world.bodies[b as usize].pose);
        world.min_separation = world.min_separation.min(pa.p.dist(pb.p));
        if footprints_touch(pa, pb, f) {
            touching.push((a, b));
            if world.touching.binary_search(&(a, b)).is_err() {
                world.collisions += 1;
                world.events.push(Event::Collision { t, a, b });
            }
        }
    }
    world.touching_next = std::mem::replace(&mut world.touching, touching);
}
