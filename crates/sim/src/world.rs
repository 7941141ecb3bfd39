//! The world: true state of every robot, their devices, the radio, and the
//! step that runs the pipeline.

use crate::body::Body;
use crate::event::Event;
use crate::fault::{Effects, Fault};
use crate::metrics::{ErrorStats, FaultMetrics, Messages, Metrics, Outcome};
use crate::radio::{Burst, MediumModel, Radio};
use crate::recorder::Recorder;
use crate::rng::{stream, Purpose};
use crate::scenario::Scenario;
use crate::stage;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use swarmform_control::fleet::Fleet;
use swarmform_control::{Outputs, Phase, Sensors, Status};
use swarmform_core::{Envelope, Vec2};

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

/// Everything the simulator owns. Fields are public to the stages of this
/// crate; other crates use the methods.
pub struct World {
    /// The scenario being run.
    pub scenario: Scenario,
    /// True state of every robot.
    pub bodies: Vec<Body>,
    /// The radio medium.
    pub radio: Radio,
    /// Steps taken so far.
    pub step_index: u64,
    /// Steps between GPS fixes.
    pub gps_period: u64,
    /// Contacts counted so far.
    pub collisions: u64,
    /// Closest centre distance of any pair so far, m.
    pub min_separation: f64,
    /// When the formation was completed, s.
    pub completed_at: Option<f64>,
    /// When every live robot reported nothing left to do short of
    /// completion, s, and why.
    pub ended: Option<(f64, String)>,
    /// The faults of the run, resolved to robots and times.
    pub faults: Vec<Fault>,
    /// What the faults do now.
    pub effects: Effects,
    /// Per-stage wall time.
    pub timers: StageTimers,
    /// The recorder, if outputs are written.
    pub recorder: Option<Recorder>,
    pub(crate) sensors: Vec<Sensors>,
    pub(crate) inboxes: Vec<Vec<Envelope>>,
    pub(crate) neighbours: Vec<Vec<swarmform_control::Neighbour>>,
    pub(crate) outputs: Vec<Outputs>,
    pub(crate) phases: Vec<Phase>,
    pub(crate) events: Vec<Event>,
    pub(crate) positions: Vec<Vec2>,
    pub(crate) slip_rng: Vec<ChaCha8Rng>,
    pub(crate) gps_rng: Vec<ChaCha8Rng>,
    pub(crate) radio_rng: Vec<ChaCha8Rng>,
    pub(crate) link_rng: Vec<ChaCha8Rng>,
    pub(crate) known_failed: Vec<u32>,
    /// Heartbeats sent, and relays handed on.
    pub(crate) heartbeats: u64,
    pub(crate) relayed: u64,
    pub(crate) touching: Vec<(u32, u32)>,
    pub(crate) touching_next: Vec<(u32, u32)>,
    pub(crate) scratch_cells: crate::spatial::CellHash,
    pub(crate) scratch_pairs: Vec<(u32, u32)>,
    target_index: BTreeMap<(i32, i32), usize>,
    held: Vec<u32>,
}

impl World {
    /// A world at time zero for the robots of `fleet` (one per start pose).
    pub fn new(scenario: Scenario, fleet: &dyn Fleet) -> World {
        let n = scenario.start.len();
        assert_eq!(fleet.len(), n, "one controller per robot");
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
        let faults = crate::fault::resolve(&scenario.faults, n, seed);
        let target_index = scenario
            .target
            .cells
            .iter()
            .enumerate()
            .map(|(i, &c)| (c, i))
            .collect();
        let phases = fleet.statuses().iter().map(|s| s.phase).collect();
        World {
            bodies: scenario.start.iter().map(|&p| Body::at(p)).collect(),
            radio: Radio::new(medium, n),
            step_index: 0,
            gps_period,
            collisions: 0,
            min_separation: f64::INFINITY,
            completed_at: None,
            ended: None,
            faults,
            effects: Effects::none(n),
            timers: StageTimers::default(),
            recorder: None,
            sensors: vec![Sensors::default(); n],
            inboxes: vec![Vec::new(); n],
            neighbours: vec![Vec::new(); n],
            outputs: vec![Outputs::default(); n],
            phases,
            events: Vec::new(),
            positions: Vec::with_capacity(n),
            slip_rng: per(Purpose::Slip),
            gps_rng: per(Purpose::Gps),
            radio_rng: per(Purpose::Radio),
            link_rng: per(Purpose::Link),
            known_failed: vec![0; n],
            heartbeats: 0,
            relayed: 0,
            touching: Vec::new(),
            touching_next: Vec::new(),
            scratch_cells: Default::default(),
            scratch_pairs: Vec::new(),
            target_index,
            held: vec![0; scenario.target.len()],
            scenario,
        }
    }

    /// Simulated time, s.
    pub fn now(&self) -> f64 {
        // Rounded to the microsecond so logs read 6.64, not 6.640000000000001.
        (self.step_index as f64 * self.scenario.dt * 1e6).round() / 1e6
    }

    /// Advances one fixed step through the pipeline, with `fleet` standing
    /// for the robots' controllers.
    pub fn step(&mut self, fleet: &mut dyn Fleet) {
        macro_rules! timed {
            ($field:ident, $e:expr) => {{
                let t0 = Instant::now();
                $e;
                self.timers.$field += t0.elapsed();
            }};
        }
        stage::faults::faults(self, fleet);
        timed!(sense, stage::sense::sense(self));
        timed!(deliver, stage::deliver::deliver(self));
        timed!(control, stage::control::control(self, fleet));
        timed!(transmit, stage::transmit::transmit(self));
        timed!(integrate, stage::integrate::integrate(self));
        // The clock moves once the bodies have: contacts and records are
        // of the new time.
        self.step_index += 1;
        timed!(collide, stage::collide::collide(self));
        timed!(record, stage::record::record(self, fleet.statuses()));
    }

    /// Runs until the formation is complete or `max_time` passes; calls
    /// `progress` with the simulated time now and then.
    pub fn run(&mut self, fleet: &mut dyn Fleet, progress: &mut dyn FnMut(f64)) {
        let max_steps = (self.scenario.max_time / self.scenario.dt).round() as u64;
        let every = (1.0 / self.scenario.dt).round().max(1.0) as u64;
        while self.completed_at.is_none() && self.ended.is_none() && self.step_index < max_steps {
            self.step(fleet);
            if self.step_index.is_multiple_of(every) {
                progress(self.now());
            }
        }
        progress(self.now());
    }

    /// For each robot, the target index of the lattice cell it stands within
    /// half a cell of, if any.
    pub fn holding(&self) -> Vec<Option<usize>> {
        let t = &self.scenario.target;
        self.bodies
            .iter()
            .map(|b| {
                let rel = (b.pose.p - t.origin) * (1.0 / t.cell);
                let cell = (rel.x.round() as i32, rel.y.round() as i32);
                let idx = *self.target_index.get(&cell)?;
                (b.pose.p.dist(t.cell_pos(cell)) <= 0.5 * t.cell).then_some(idx)
            })
            .collect()
    }

    /// Every target held by exactly one robot and every robot stopped.
    pub fn formation_complete(&mut self) -> bool {
        if !self.bodies.iter().all(Body::stopped) {
            return false;
        }
        self.held.iter_mut().for_each(|h| *h = 0);
        for idx in self.holding().into_iter().flatten() {
            self.held[idx] += 1;
        }
        self.held.iter().all(|&h| h == 1)
    }

    /// The run's metrics, from the robots' last `statuses`; `lower_bound_s`
    /// and `wall_s` come from the caller.
    pub fn metrics(&self, statuses: &[Status], lower_bound_s: f64, wall_s: f64) -> Metrics {
        let t = &self.scenario.target;
        let errors: Vec<f64> = self
            .bodies
            .iter()
            .map(|b| {
                t.cells
                    .iter()
                    .map(|&c| b.pose.p.dist(t.cell_pos(c)))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let holding = self.holding();
        let mut held = vec![0u32; t.len()];
        for idx in holding.into_iter().flatten() {
            held[idx] += 1;
        }
        let completed = self.completed_at.is_some();
        let (outcome, reason) = if completed {
            (Outcome::Completed, None)
        } else if let Some((_, why)) = &self.ended {
            (Outcome::Infeasible, Some(why.clone()))
        } else {
            (Outcome::Timeout, Some(self.timeout_reason(statuses)))
        };
        Metrics {
            name: self.scenario.name.clone(),
            seed: self.scenario.seed,
            planner: self.scenario.planner.kind.name().to_string(),
            estimator: format!("{:?}", self.scenario.sensors.estimator).to_lowercase(),
            robots: self.bodies.len(),
            targets: t.len(),
            completed,
            outcome,
            reason,
            makespan_s: self.completed_at,
            end_time_s: self.now(),
            collisions: self.collisions,
            min_separation_m: self.min_separation.is_finite().then_some(self.min_separation),
            final_error_m: ErrorStats::of(&errors),
            targets_filled: held.iter().filter(|&&h| h >= 1).count(),
            unfilled_targets: (0..held.len()).filter(|&i| held[i] == 0).collect(),
            messages: Messages {
                sent: self.radio.stats.sent,
                delivered: self.radio.stats.delivered,
                dropped: self.radio.stats.dropped,
                duplicated: self.radio.stats.duplicated,
                heartbeats: self.heartbeats,
                relayed: self.relayed,
            },
            faults: self.fault_metrics(statuses),
            guard_holds: statuses.iter().map(|s| s.guard_holds).sum(),
            detours: statuses.iter().map(|s| s.detours).sum(),
            failure_detector: Self::detector_metrics(statuses),
            avoidance: {
                use swarmform_control::behavior::AvoidKind;
                let sum = statuses.iter().map(|s| s.avoid).fold(
                    swarmform_control::AvoidStats::default(),
                    |a, b| swarmform_control::AvoidStats {
                        constraints: a.constraints + b.constraints,
                        relaxed: a.relaxed + b.relaxed,
                        overrides: a.overrides + b.overrides,
                    },
                );
                crate::metrics::AvoidanceMetrics {
                    kind: match self.scenario.avoidance.avoid.map(|a| a.kind) {
                        None => "none",
                        Some(AvoidKind::Vo) => "vo",
                        Some(AvoidKind::Orca(_)) => "orca",
                    }
                    .to_string(),
                    constraints: sum.constraints,
                    lp_fallbacks: sum.relaxed,
                    overrides: sum.overrides,
                    // Measured by the world around the control stage: a
                    // controller has no clock.
                    wall_s: match self.scenario.avoidance.avoid {
                        Some(_) => self.timers.control.as_secs_f64(),
                        None => 0.0,
                    },
                }
            },
            lower_bound_s,
            sim_steps: self.step_index,
            wall_s,
        }
    }

    /// Robots in each end phase, by id.
    fn in_phase(statuses: &[Status], phase: Phase) -> Vec<u32> {
        statuses
            .iter()
            .enumerate()
            .filter(|(_, s)| s.phase == phase)
            .map(|(i, _)| i as u32)
            .collect()
    }

    fn detector_metrics(statuses: &[Status]) -> Option<crate::metrics::DetectorMetrics> {
        let live: Vec<(f64, f64)> = statuses
            .iter()
            .filter(|s| !matches!(s.phase, Phase::Crashed | Phase::Evicted))
            .filter_map(|s| Some((s.agreed_loss?, s.fail_timeout_s?)))
            .collect();
        if live.is_empty() {
            return None;
        }
        let fold = |f: fn(f64, f64) -> f64, init: f64, pick: fn(&(f64, f64)) -> f64| {
            live.iter().map(pick).fold(init, f)
        };
        Some(crate::metrics::DetectorMetrics {
            agreed_loss_min: fold(f64::min, f64::INFINITY, |l| l.0),
            agreed_loss_max: fold(f64::max, f64::NEG_INFINITY, |l| l.0),
            timeout_s_max: fold(f64::max, f64::NEG_INFINITY, |l| l.1),
        })
    }

    fn fault_metrics(&self, statuses: &[Status]) -> FaultMetrics {
        FaultMetrics {
            injected: self.faults.len(),
            crashed: Self::in_phase(statuses, Phase::Crashed),
            evicted: Self::in_phase(statuses, Phase::Evicted),
            blocked: Self::in_phase(statuses, Phase::Blocked),
        }
    }

    /// Why the run is over short of completion, in numbers.
    pub fn end_reason(&self, statuses: &[Status]) -> String {
        let f = self.fault_metrics(statuses);
        let live = self.bodies.len() - f.crashed.len() - f.evicted.len();
        let unfilled = self.scenario.target.len()
            - self
                .holding()
                .into_iter()
                .flatten()
                .collect::<std::collections::BTreeSet<_>>()
                .len();
        let mut parts = Vec::new();
        for (name, ids) in [
            ("crashed", &f.crashed),
            ("evicted", &f.evicted),
            ("blocked", &f.blocked),
        ] {
            if !ids.is_empty() {
                parts.push(format!("{name} {}", id_list(ids)));
            }
        }
        // Robots standing further than half a cell from every target (an
        // estimate far off, or a push).
        let off: Vec<u32> = self
            .holding()
            .iter()
            .enumerate()
            .filter(|(i, h)| h.is_none() && !self.effects.crashed[*i])
            .map(|(i, _)| i as u32)
            .filter(|i| !f.blocked.contains(i) && !f.evicted.contains(i))
            .collect();
        if !off.is_empty() {
            parts.push(format!("off every target {}", id_list(&off)));
        }
        let mut count = vec![0u32; self.scenario.target.len()];
        for t in self.holding().into_iter().flatten() {
            count[t] += 1;
        }
        let shared: Vec<u32> = (0..count.len() as u32)
            .filter(|&t| count[t as usize] > 1)
            .collect();
        if !shared.is_empty() {
            parts.push(format!("targets held by two robots {}", id_list(&shared)));
        }
        let mut why = format!(
            "{live} live robots for {} targets ({}); {unfilled} targets unfilled",
            self.scenario.target.len(),
            if parts.is_empty() {
                "no faults".to_string()
            } else {
                parts.join("; ")
            }
        );
        if !self.scenario.radio.global {
            let k = self.radio_parts();
            if k > 1 {
                why.push_str(&format!(
                    "; the local radio graph of the live robots is split into {k} parts"
                ));
            }
        }
        why
    }

    /// Connected parts of the local radio graph among robots not crashed.
    fn radio_parts(&self) -> usize {
        let alive: Vec<usize> = (0..self.bodies.len())
            .filter(|&i| !self.effects.crashed[i])
            .collect();
        let r = self.scenario.radio.local_range;
        let mut part = vec![usize::MAX; self.bodies.len()];
        let mut parts = 0;
        for &s in &alive {
            if part[s] != usize::MAX {
                continue;
            }
            part[s] = parts;
            let mut stack = vec![s];
            while let Some(i) = stack.pop() {
                for &j in &alive {
                    if part[j] == usize::MAX
                        && self.bodies[i].pose.p.dist(self.bodies[j].pose.p) <= r
                    {
                        part[j] = parts;
                        stack.push(j);
                    }
                }
            }
            parts += 1;
        }
        parts
    }

    fn timeout_reason(&self, statuses: &[Status]) -> String {
        let busy: Vec<u32> = statuses
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.terminated)
            .map(|(i, _)| i as u32)
            .collect();
        format!(
            "max_time {} s passed with robots {} still busy; {}",
            self.scenario.max_time,
            id_list(&busy),
            self.end_reason(statuses)
        )
    }
}

/// `[1, 2, 3]`, or the first ten and a count.
fn id_list(ids: &[u32]) -> String {
    let shown: Vec<String> = ids.iter().take(10).map(u32::to_string).collect();
    if ids.len() > 10 {
        format!("[{}, ... {} in all]", shown.join(", "), ids.len())
    } else {
        format!("[{}]", shown.join(", "))
    }
}
