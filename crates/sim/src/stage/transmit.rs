//! Stage 4: outboxes go on the air, judged against the positions the
//! controllers decided from.

use crate::event::Event;
use crate::world::World;
use swarmform_core::{Channel, Message};

/// Sends every robot's outbox, robots in id order.
pub fn transmit(world: &mut World) {
    let t = world.now();
    world.radio.advance_links(&mut world.link_rng);
    world.positions.clear();
    world
        .positions
        .extend(world.bodies.iter().map(|b| b.pose.p));
    for i in 0..world.outputs.len() {
        for (channel, msg) in std::mem::take(&mut world.outputs[i].outbox) {
            // The log shows protocol messages: a relay's first hop as the
            // message it carries; heartbeats and relays handed on are only
            // counted.
            let (logged, quiet) = match &msg {
                Message::Heartbeat(_) => (None, true),
                Message::Relay {
                    origin, msg: inner, ..
                } => {
                    if *origin != i as u32 {
                        world.relayed += 1;
                        (None, true)
                    } else if matches!(**inner, Message::Heartbeat(_)) {
                        (None, true)
                    } else {
                        (Some((**inner).clone()), false)
                    }
                }
                m => (Some(m.clone()), false),
            };
            if quiet && logged.is_none() && !is_forward(&msg, i as u32) {
                world.heartbeats += 1;
            }
            // Without a global channel everything goes out locally.
            let channel = if world.scenario.radio.global {
                channel
            } else {
                Channel::Local
            };
            let rec = world.radio.send(
                world.step_index,
                i as u32,
                channel,
                msg,
                &world.positions,
                &mut world.radio_rng[i],
                quiet,
            );
            let Some(msg) = logged else {
                continue;
            };
            world.events.push(Event::Sent {
                t,
                id: rec.id,
                from: i as u32,
                channel,
                msg,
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

/// A relay this robot hands on for another.
fn is_forward(msg: &Message, me: u32) -> bool {
    matches!(msg, Message::Relay { origin, .. } if *origin != me)
}
