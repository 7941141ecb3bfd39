//! The world: its true state, the run's tally and the step's buffers, and
//! the step that runs the pipeline over them. Each stage takes the parts
//! it uses, and the robots' controllers are borrowed for the step (a
//! [`Fleet`]), never owned.

use crate::recorder::Recorder;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::stage;
use crate::state::State;
use crate::tally::Tally;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};
use swarmform_control::fleet::Fleet;
use swarmform_control::Phase;

/// Wall time spent in each stage, for `swarmform bench`.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageTimers {
    /// sense
    pub sense: Duration,
    /// deliver
    pub deliver: Duration,
    /// control
    pub control: Duration,
    /// transmit
    pub transmit: Duration,
    /// integrate
    pub integrate: Duration,
    /// collide
    pub collide: Duration,
    /// record
    pub record: Duration,
}

/// The process's stop request: 0 while none, else the signal number that
/// asked for it. A handler (the CLI's, for SIGINT and SIGTERM) stores into
/// it; every running [`World::run`] stops at its next step boundary.
pub fn stop_signal() -> Arc<AtomicUsize> {
    static STOP: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
    STOP.get_or_init(|| Arc::new(AtomicUsize::new(0))).clone()
}

/// Everything the simulator owns.
pub struct World {
    /// The scenario being run.
    pub scenario: Scenario,
    /// What is true.
    pub state: State,
    /// What the run has counted.
    pub tally: Tally,
    /// The step's buffers.
    scratch: Scratch,
    /// Per-stage wall time.
    pub timers: StageTimers,
    /// The recorder, if outputs are written.
    pub recorder: Option<Recorder>,
}

impl World {
    /// A world at time zero for the robots of `fleet` (one per start pose).
    pub fn new(scenario: Scenario, fleet: &dyn Fleet) -> World {
        let n = scenario.start.len();
        assert_eq!(fleet.len(), n, "one controller per robot");
        let phases = fleet.statuses().iter().map(|s| s.phase).collect();
        World {
            state: State::new(&scenario),
            tally: Tally::new(phases),
            scratch: Scratch::new(n),
            timers: StageTimers::default(),
            recorder: None,
            scenario,
        }
    }

    /// Simulated time, s.
    pub fn now(&self) -> f64 {
        self.state.now()
    }

    /// Advances one fixed step through the pipeline, with `fleet` standing
    /// for the robots' controllers.
    pub fn step(&mut self, fleet: &mut dyn Fleet) {
        let (s, state, tally, scratch) = (
            &self.scenario,
            &mut self.state,
            &mut self.tally,
            &mut self.scratch,
        );
        let timers = &mut self.timers;
        macro_rules! timed {
            ($field:ident, $e:expr) => {{
                let t0 = Instant::now();
                $e;
                timers.$field += t0.elapsed();
            }};
        }
        stage::faults::faults(state, fleet, &mut scratch.events);
        timed!(sense, stage::sense::sense(s, state, scratch));
        timed!(deliver, stage::deliver::deliver(s, state, scratch));
        timed!(control, stage::control::control(state, fleet, scratch));
        timed!(
            transmit,
            stage::transmit::transmit(s, state, scratch, tally)
        );
        timed!(integrate, stage::integrate::integrate(s, state, scratch));
        // The clock moves once the bodies have: contacts and records are
        // of the new time.
        state.clock.step += 1;
        timed!(collide, stage::collide::collide(s, state, scratch, tally));
        timed!(
            record,
            stage::record::record(
                s,
                state,
                fleet.statuses(),
                scratch,
                tally,
                self.recorder.as_mut()
            )
        );
    }

    /// Runs until the formation is complete or `max_time` passes, or a
    /// stop is requested ([`stop_signal`]); calls `progress` once per
    /// simulated second and at the end.
    pub fn run(&mut self, fleet: &mut dyn Fleet, progress: &mut dyn FnMut(&Progress)) {
        let max_steps = (self.scenario.max_time / self.scenario.dt).round() as u64;
        let every = (1.0 / self.scenario.dt).round().max(1.0) as u64;
        let stop = stop_signal();
        while self.tally.completed_at.is_none()
            && self.tally.ended.is_none()
            && self.state.clock.step < max_steps
        {
            let signal = stop.load(Ordering::Relaxed);
            if signal != 0 {
                self.tally.interrupted = Some((self.now(), signal));
                break;
            }
            self.step(fleet);
            if self.state.clock.step.is_multiple_of(every) {
                progress(&self.progress());
            }
        }
        progress(&self.progress());
    }

    /// Where the run stands.
    pub fn progress(&self) -> Progress {
        let s = &self.scenario;
        let mut held = vec![false; s.target.len()];
        for idx in crate::outcome::holding(s, &self.state)
            .into_iter()
            .flatten()
        {
            held[idx] = true;
        }
        Progress {
            t: self.now(),
            max_time: s.max_time,
            targets_filled: held.iter().filter(|&&h| h).count(),
            targets: held.len(),
            robots_done: self
                .tally
                .phases
                .iter()
                .filter(|&&p| p == Phase::Done)
                .count(),
            robots: self.state.bodies.len(),
        }
    }
}

/// Where a run stands, reported while it runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Simulated time, s.
    pub t: f64,
    /// The scenario's `max_time`, s.
    pub max_time: f64,
    /// Targets a robot stands on (within half a cell of the centre), as
    /// `targets_filled` in the metrics counts them.
    pub targets_filled: usize,
    /// Targets in all.
    pub targets: usize,
    /// Robots that report themselves done.
    pub robots_done: usize,
    /// Robots in all.
    pub robots: usize,
}
