//! Stage 2: the radio hands over every message due this step.

use crate::event::Event;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;

/// Fills the inboxes, and logs who got what when `output.deliveries`.
pub fn deliver(s: &Scenario, state: &mut State, scratch: &mut Scratch) {
    let t = state.now();
    for (id, to) in state.radio.deliver(state.clock.step, &mut scratch.inboxes) {
        if s.output.deliveries {
            scratch.events.push(Event::Delivered { t, id, to });
        }
    }
}
