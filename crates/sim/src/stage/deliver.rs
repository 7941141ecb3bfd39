//! Stage 2: the radio hands over every message due this step.

use crate::event::Event;
use crate::world::World;

/// Fills `world.inboxes`.
pub fn deliver(world: &mut World) {
    let t = world.now();
    for (id, to) in world.radio.deliver(world.step_index, &mut world.inboxes) {
        world.events.push(Event::Delivered { t, id, to });
    }
}
