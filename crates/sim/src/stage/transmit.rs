//! Stage 4: outboxes go on the air, judged against the positions the
//! controllers decided from.

use crate::event::Event;
use crate::world::World;

/// Sends every robot's outbox, robots in id order.
pub fn transmit(world: &mut World) {
    let t = world.now();
    world.positions.clear();
    world
        .positions
        .extend(world.bodies.iter().map(|b| b.pose.p));
    for i in 0..world.outputs.len() {
        for (channel, msg) in std::mem::take(&mut world.outputs[i].outbox) {
            let rec = world.radio.send(
                world.step_index,
                i as u32,
                channel,
                msg,
                &world.positions,
                &mut world.radio_rng[i],
            );
            world.events.push(Event::Sent {
                t,
                id: rec.id,
                from: i as u32,
                channel,
                msg: rec.env.msg,
                receivers: rec.queued.len(),
            });
            if !rec.dropped.is_empty() {
                world.events.push(Event::Dropped {
                    t,
                    id: rec.id,
                    to: rec.dropped,
                });
            }
        }
    }
}
