//! Stage 7: phase changes, completion, trajectory rows and events go to the
//! recorder.

use crate::event::Event;
use crate::outcome::{end_reason, formation_complete};
use crate::recorder::Recorder;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;
use crate::tally::Tally;
use swarmform_control::Status;

/// Logs phase changes, checks completion and writes this step's records.
pub fn record(
    s: &Scenario,
    state: &State,
    statuses: &[Status],
    scratch: &mut Scratch,
    tally: &mut Tally,
    recorder: Option<&mut Recorder>,
) {
    let t = state.now();
    let events = &mut scratch.events;
    // One pass over the statuses in a step like most, where nobody has
    // declared anyone failed anew; the declarations, rare, follow the
    // phase changes in a second.
    let mut declared = false;
    for (i, st) in statuses.iter().enumerate() {
        let phase = st.phase;
        if phase != tally.phases[i] {
            events.push(Event::Phase {
                t,
                robot: i as u32,
                from: tally.phases[i],
                to: phase,
            });
            tally.phases[i] = phase;
        }
        declared |= st.known_failed > tally.known_failed[i];
    }
    if declared {
        for (i, st) in statuses.iter().enumerate() {
            let failed = st.known_failed;
            if failed > tally.known_failed[i] {
                tally.known_failed[i] = failed;
                events.push(Event::Declared {
                    t,
                    robot: i as u32,
                    failed,
                });
            }
        }
    }
    if tally.completed_at.is_none() && formation_complete(s, state, statuses, &mut scratch.held) {
        tally.completed_at = Some(t);
        events.push(Event::Completed { t });
    } else if tally.completed_at.is_none()
        && tally.ended.is_none()
        && statuses.iter().all(|st| st.terminated)
        && state.bodies.iter().all(crate::body::Body::stopped)
    {
        // Every robot still running says nobody has anything left to do
        // (a crashed robot's frozen status says so too).
        let reason = end_reason(s, state, statuses);
        events.push(Event::Ended {
            t,
            reason: reason.clone(),
        });
        tally.ended = Some((t, reason));
    }
    if let Some(rec) = recorder {
        rec.step(s, state, statuses, &scratch.outputs, events);
    }
    events.clear();
}
