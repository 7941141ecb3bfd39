//! Buffers the stages fill and read within one step, kept from step to
//! step so that a step allocates nothing it does not have to. Nothing in
//! them outlives the step that wrote it, but the stage outputs of one step
//! that the next stage reads (sensors, inboxes, outputs), and the contact
//! stage's pair cache, which changes how fast a step is found, never what.

use crate::event::Event;
use crate::spatial::CellHash;
use crate::stage::pair_cache::PairCache;
use swarmform_control::{Neighbour, Outputs, Sensors};
use swarmform_core::{Envelope, Vec2};

/// The step's working buffers.
#[derive(Default)]
pub struct Scratch {
    /// What each robot's devices report this step.
    pub sensors: Vec<Sensors>,
    /// What the radio hands each robot this step.
    pub inboxes: Vec<Vec<Envelope>>,
    /// What each robot's range sensor sees.
    pub neighbours: Vec<Vec<Neighbour>>,
    /// What each controller answered.
    pub outputs: Vec<Outputs>,
    /// The step's events, until the recorder takes them.
    pub events: Vec<Event>,
    /// Every body's position, for range and contact queries.
    pub positions: Vec<Vec2>,
    /// Every body's velocity, world axes, for the range sensor.
    pub velocities: Vec<Vec2>,
    /// The spatial hash.
    pub cells: CellHash,
    /// Each robot's range readings, keyed by squared distance and the
    /// other robot's id, before they are put in that order.
    pub near: Vec<Vec<((f64, u32), Neighbour)>>,
    /// The contact stage's near pairs, kept while they hold.
    pub pair_cache: PairCache,
    /// Pairs touching now (swapped with the tally's of the step before).
    pub touching: Vec<(u32, u32)>,
    /// Robots holding each target, for the completion check.
    pub held: Vec<u32>,
}

impl Scratch {
    /// Buffers for `n` robots.
    pub fn new(n: usize) -> Scratch {
        Scratch {
            sensors: vec![Sensors::default(); n],
            inboxes: vec![Vec::new(); n],
            neighbours: vec![Vec::new(); n],
            near: vec![Vec::new(); n],
            outputs: vec![Outputs::default(); n],
            positions: Vec::with_capacity(n),
            velocities: Vec::with_capacity(n),
            ..Scratch::default()
        }
    }
}
