//! Stage 3: every controller turns its inputs into outputs. Controllers see
//! only their own sensors and inbox.

use crate::scratch::Scratch;
use crate::state::State;
use swarmform_control::fleet::{Batch, Fleet};

/// Fills the outputs: the fleet steps every robot on its own inputs.
pub fn control(state: &State, fleet: &mut dyn Fleet, scratch: &mut Scratch) {
    let batch = Batch {
        now: state.now(),
        dt: state.clock.dt,
        sensors: &scratch.sensors,
        inboxes: &scratch.inboxes,
        neighbours: &scratch.neighbours,
    };
    fleet.step_all(&batch, &mut scratch.outputs);
}
