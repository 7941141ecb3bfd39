//! Stage 2: the radio hands over every message due this step.

use crate::event::Event;
use crate::scratch::Scratch;
use crate::state::State;

/// Fills the inboxes.
pub fn deliver(state: &mut State, scratch: &mut Scratch) {
    let t = state.now();
    for (id, to) in state.radio.deliver(state.clock.step, &mut scratch.inboxes) {
        scratch.events.push(Event::Delivered { t, id, to });
    }
}
