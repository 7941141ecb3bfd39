//! Stage 4: outboxes go on the air, judged against the positions the
//! controllers decided from.

use crate::event::Event;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;
use crate::tally::Tally;
use swarmform_core::{Channel, Message};

/// Sends every robot's outbox, robots in id order.
pub fn transmit(s: &Scenario, state: &mut State, scratch: &mut Scratch, tally: &mut Tally) {
    let t = state.now();
    state.radio.advance_links(&mut state.rng.link);
    // A step in which nobody sends (the direct planner's every step)
    // costs one look at each outbox.
    let Some(first) = scratch.outputs.iter().position(|o| !o.outbox.is_empty()) else {
        return;
    };
    scratch.positions.clear();
    scratch
        .positions
        .extend(state.bodies.iter().map(|b| b.pose.p));
    for i in first..scratch.outputs.len() {
        for (channel, msg) in std::mem::take(&mut scratch.outputs[i].outbox) {
            let kind = classify(&msg, i as u32);
            match kind {
                Kind::Heartbeat => tally.heartbeats += 1,
                Kind::Forwarded => tally.relayed += 1,
                Kind::Logged(_) => {}
            }
            // Without a global channel everything goes out locally.
            let channel = if s.radio.global {
                channel
            } else {
                Channel::Local
            };
            let rec = state.radio.send(
                state.clock.step,
                i as u32,
                channel,
                msg,
                &scratch.positions,
                &mut state.rng.radio[i],
                !matches!(kind, Kind::Logged(_)),
            );
            let Kind::Logged(msg) = kind else {
                continue;
            };
            scratch.events.push(Event::Sent {
                t,
                id: rec.id,
                from: i as u32,
                channel,
                msg,
                receivers: rec.queued.len(),
            });
            if !rec.dropped.is_empty() {
                scratch.events.push(Event::Dropped {
                    t,
                    id: rec.id,
                    to: rec.dropped,
                });
            }
        }
    }
}

/// What an outgoing message is, for the log and the counters.
enum Kind {
    /// A protocol message, logged as itself (a relay's first hop as the
    /// message it carries).
    Logged(Message),
    /// A heartbeat, own or in a relay's first hop: counted, not logged.
    Heartbeat,
    /// A relay handed on for another robot: counted, not logged.
    Forwarded,
}

fn classify(msg: &Message, me: u32) -> Kind {
    match msg {
        Message::Relay { origin, .. } if *origin != me => Kind::Forwarded,
        Message::Relay { msg: inner, .. } => classify(inner, me),
        Message::Heartbeat(_) | Message::Reached { repeat: true, .. } => Kind::Heartbeat,
        Message::Halted(h) if h.repeat => Kind::Heartbeat,
        Message::News(_) => Kind::Heartbeat,
        m => Kind::Logged(m.clone()),
    }
}
