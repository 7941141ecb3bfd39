//! What is true of the world: every robot's body, the radio medium, the
//! clock, the faults and what they do now, and the random streams of the
//! devices. No controller sees any of it.

use crate::body::Body;
use crate::fault::{Effects, Fault};
use crate::radio::{Burst, MediumModel, Radio};
use crate::rng::{stream, Purpose};
use crate::scenario::Scenario;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// The fixed-step clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clock {
    /// Steps taken so far.
    pub step: u64,
    /// Step length, s.
    pub dt: f64,
}

impl Clock {
    /// Simulated time, s.
    pub fn now(&self) -> f64 {
        // Rounded to the microsecond so logs read 6.64, not 6.640000000000001.
        (self.step as f64 * self.dt * 1e6).round() / 1e6
    }
}

/// One ChaCha8 stream per robot and purpose.
pub struct Streams {
    /// Wheel slip.
    pub slip: Vec<ChaCha8Rng>,
    /// GPS noise.
    pub gps: Vec<ChaCha8Rng>,
    /// Radio draws of each sender.
    pub radio: Vec<ChaCha8Rng>,
    /// Each receiver's burst state.
    pub link: Vec<ChaCha8Rng>,
}

/// The world's true state.
pub struct State {
    /// The clock.
    pub clock: Clock,
    /// True state of every robot.
    pub bodies: Vec<Body>,
    /// The radio medium.
    pub radio: Radio,
    /// Steps between GPS fixes.
    pub gps_period: u64,
    /// The faults of the run, resolved to robots and times.
    pub faults: Vec<Fault>,
    /// What the faults do now.
    pub effects: Effects,
    /// The devices' random streams.
    pub rng: Streams,
    /// Target index of each target lattice cell.
    pub target_index: BTreeMap<(i32, i32), usize>,
}

impl State {
    /// The state at time zero: every robot at its start pose.
    pub fn new(scenario: &Scenario) -> State {
        let n = scenario.start.len();
        let seed = scenario.seed;
        let per = |p: Purpose| {
            (0..n as u32)
                .map(|i| stream(seed, i, p))
                .collect::<Vec<_>>()
        };
        let gps_period = ((1.0 / (scenario.sensors.gps_rate * scenario.dt)).round() as u64).max(1);
        let steps = |s: f64| (s / scenario.dt - 1e-9).ceil().max(0.0) as u64;
        let r = &scenario.radio;
        let medium = MediumModel {
            local_range: r.local_range,
            loss_global: r.loss_global,
            loss_local: r.loss_local,
            latency_steps: steps(r.latency).max(1),
            jitter_steps: steps(r.jitter),
            reorder: r.reorder,
            reorder_steps: steps(r.reorder_delay).max(1),
            duplicate: r.duplicate,
            burst: r.burst.map(|b| Burst {
                p_enter: (b.enter_rate * scenario.dt).min(1.0),
                p_exit: (b.exit_rate * scenario.dt).min(1.0),
                loss_bad: b.loss_bad,
            }),
        };
        State {
            clock: Clock {
                step: 0,
                dt: scenario.dt,
            },
            bodies: scenario.start.iter().map(|&p| Body::at(p)).collect(),
            radio: Radio::new(medium, n),
            gps_period,
            faults: crate::fault::resolve(&scenario.faults, n, seed),
            effects: Effects::none(n),
            rng: Streams {
                slip: per(Purpose::Slip),
                gps: per(Purpose::Gps),
                radio: per(Purpose::Radio),
                link: per(Purpose::Link),
            },
            target_index: scenario
                .target
                .cells
                .iter()
                .enumerate()
                .map(|(i, &c)| (c, i))
                .collect(),
        }
    }

    /// Simulated time, s.
    pub fn now(&self) -> f64 {
        self.clock.now()
    }
}
