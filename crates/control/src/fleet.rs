//! The world's view of its robots: one batch interface, whether every
//! controller runs in this process or each in a process of its own.
//!
//! A [`Fleet`] steps all robots at once, so a fleet of remote robots can
//! hand every robot its inputs before it waits for any answer, and it keeps
//! each robot's [`Status`] from the last step, so the world reads it once
//! per step, not once per use.

use crate::{Controller, Inputs, Neighbour, Outputs, Phase, Sensors, Status};
use swarmform_core::Envelope;

/// Every robot's inputs for one step, as slices indexed by robot id.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    /// Time since the run started, s.
    pub now: f64,
    /// Length of this step, s.
    pub dt: f64,
    /// Sensor readings, by robot.
    pub sensors: &'a [Sensors],
    /// Messages received, by robot.
    pub inboxes: &'a [Vec<Envelope>],
    /// What each range sensor sees, by robot.
    pub neighbours: &'a [Vec<Neighbour>],
}

impl<'a> Batch<'a> {
    /// Robot `i`'s inputs.
    pub fn inputs(&self, i: usize) -> Inputs<'a> {
        Inputs {
            now: self.now,
            dt: self.dt,
            sensors: self.sensors[i],
            inbox: &self.inboxes[i],
            neighbours: &self.neighbours[i],
        }
    }
}

/// The robots of a run, stepped together.
pub trait Fleet: Send {
    /// How many robots.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Steps every live robot on its inputs and writes its outputs (a
    /// crashed robot's are empty).
    fn step_all(&mut self, batch: &Batch<'_>, outputs: &mut [Outputs]);
    /// Every robot's status after the last step, by id.
    fn statuses(&self) -> &[Status];
    /// Robot `id` has crashed: from now on it commands nothing, sends
    /// nothing, and its status stays as it was, marked crashed.
    fn crash(&mut self, id: usize);
}

/// Marks a status as that of a crashed robot: its last telemetry, frozen.
pub fn crashed(mut last: Status) -> Status {
    last.phase = Phase::Crashed;
    last.terminated = true;
    last
}

/// Robots per chunk when a large in-process fleet is stepped on several
/// threads (only from two chunks up).
pub const PARALLEL_CHUNK: usize = 2048;

/// Every controller in this process, stepped in id order (large fleets in
/// chunks of [`PARALLEL_CHUNK`] across threads, with the same results).
pub struct InProcess {
    controllers: Vec<Option<Box<dyn Controller>>>,
    statuses: Vec<Status>,
}

impl InProcess {
    /// A fleet of these controllers, one per robot in id order.
    pub fn new(controllers: Vec<Box<dyn Controller>>) -> InProcess {
        let statuses = controllers.iter().map(|c| c.status()).collect();
        InProcess {
            controllers: controllers.into_iter().map(Some).collect(),
            statuses,
        }
    }
}

impl Fleet for InProcess {
    fn len(&self) -> usize {
        self.controllers.len()
    }

    fn step_all(&mut self, batch: &Batch<'_>, outputs: &mut [Outputs]) {
        use rayon::prelude::*;
        let one = |i: usize, slot: &mut Option<Box<dyn Controller>>, status: &mut Status| match slot
        {
            Some(c) => {
                let out = c.step(&batch.inputs(i));
                *status = c.status();
                out
            }
            None => Outputs::default(),
        };
        let n = self.controllers.len();
        if n < 2 * PARALLEL_CHUNK {
            for (i, (slot, status)) in self
                .controllers
                .iter_mut()
                .zip(self.statuses.iter_mut())
                .enumerate()
            {
                outputs[i] = one(i, slot, status);
            }
            return;
        }
        // Each robot's step reads only its own inputs and state: chunks of
        // robots run on the threads of the current rayon pool, with the
        // same results as one after another.
        self.controllers
            .par_chunks_mut(PARALLEL_CHUNK)
            .zip(self.statuses.par_chunks_mut(PARALLEL_CHUNK))
            .zip(outputs.par_chunks_mut(PARALLEL_CHUNK))
            .enumerate()
            .for_each(|(c, ((slots, statuses), outs))| {
                for (k, ((slot, status), out)) in
                    slots.iter_mut().zip(statuses).zip(outs).enumerate()
                {
                    *out = one(c * PARALLEL_CHUNK + k, slot, status);
                }
            });
    }

    fn statuses(&self) -> &[Status] {
        &self.statuses
    }

    fn crash(&mut self, id: usize) {
        if let Some(slot) = self.controllers.get_mut(id) {
            *slot = None;
            self.statuses[id] = crashed(self.statuses[id]);
        }
    }
}
