//! What a run has counted so far: contacts, the closest approach, how it
//! ended, traffic the event log leaves out, and what the recorder compares
//! each step with the step before.

use swarmform_control::Phase;

/// The run's counters.
pub struct Tally {
    /// Contacts counted so far.
    pub collisions: u64,
    /// Closest centre distance of any pair so far, m.
    pub min_separation: f64,
    /// When the formation was completed, s.
    pub completed_at: Option<f64>,
    /// When every live robot reported nothing left to do short of
    /// completion, s, and why.
    pub ended: Option<(f64, String)>,
    /// When a stop request ended the run, and the signal that asked.
    pub interrupted: Option<(f64, usize)>,
    /// Heartbeats sent.
    pub heartbeats: u64,
    /// Relays handed on.
    pub relayed: u64,
    /// Each robot's phase at the last record.
    pub phases: Vec<Phase>,
    /// How many robots each robot had declared failed at the last record.
    pub known_failed: Vec<u32>,
    /// Pairs in contact at the last step, sorted.
    pub touching: Vec<(u32, u32)>,
}

impl Tally {
    /// Nothing counted yet; the robots start in these phases.
    pub fn new(phases: Vec<Phase>) -> Tally {
        Tally {
            collisions: 0,
            min_separation: f64::INFINITY,
            completed_at: None,
            ended: None,
            interrupted: None,
            heartbeats: 0,
            relayed: 0,
            known_failed: vec![0; phases.len()],
            phases,
            touching: Vec::new(),
        }
    }
}
