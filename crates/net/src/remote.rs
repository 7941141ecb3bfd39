//! The world's side of a distributed run: a [`RemoteFleet`] stands where
//! the in-process fleet would, behind the same [`Fleet`] interface, so the
//! simulator runs unchanged.
//!
//! Start: every robot process says hello; the fleet answers each with its
//! share of the plan ([`Frame::Assign`]), from which the process builds
//! its controller.
//!
//! Lockstep: each step the fleet hands every robot its inputs, then waits
//! for all answers at once (one deadline for the step, not one per robot),
//! and applies them in id order, as in-process.
//!
//! Real time: the fleet paces its steps to the wall clock (times a speed
//! factor) and never waits. Each step a robot takes whatever answers have
//! come since the last one: the newest command (or the last one again, if
//! none came: a base keeps its last command), every message of every
//! answer in step order, the newest status. What the network delays is
//! delayed in the simulation too.

use crate::frame::Frame;
use crate::keys;
use crate::seal::Link;
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};
use swarmform_control::fleet::{crashed, Batch, Fleet};
use swarmform_control::spec::RobotSpec;
use swarmform_control::{Outputs, Status, Twist};
use swarmform_plan::lattice::replan::ReplanSetup;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// How the world and the robots keep time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// The world waits for every answer each step: reproducible.
    Lockstep,
    /// The world steps every `dt / speed` of wall time and takes the
    /// answers that have come.
    RealTime {
        /// Simulated seconds per wall second.
        speed: f64,
    },
}

/// What the link saw, for `distributed.json`.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LinkStats {
    /// Real time: answers taken one step or more after the step they
    /// answer, and the mean of that lag, in steps.
    pub late_answers: u64,
    /// See `late_answers`.
    pub mean_lag_steps: f64,
    /// Real time: steps in which a robot's answer had not come yet.
    pub missing_answers: u64,
    /// Real time: steps the world itself ran late for its wall-clock slot.
    pub late_steps: u64,
    /// Steps exchanged.
    pub steps: u64,
    /// Frames dropped: malformed, foreign, forged, replayed or out of
    /// step.
    pub rejected: u64,
    /// Frames, answers and hellos alike, whose tag was wrong: not sealed
    /// with the run's secret for their key.
    pub forged: u64,
    /// Genuine frames sent again (their counter not above the last taken
    /// on their key).
    pub replayed: u64,
    /// Why the first few were dropped.
    pub rejected_why: Vec<String>,
    /// Robots whose process stopped answering, with the step.
    pub lost: Vec<(u32, u64)>,
    /// Wall time from the first post of a step to its last answer, s, per
    /// step (its median and 95th percentile go to `distributed.json`).
    #[serde(skip)]
    pub exchange_s: Vec<f64>,
}

/// Why a distributed run could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetError {
    /// A Zenoh call failed.
    #[error("zenoh: {what}: {err}")]
    Zenoh {
        /// What was being done.
        what: String,
        /// Zenoh's error.
        err: String,
    },
    /// Not every robot process came up in time.
    #[error("{up} of {n} robot processes up after {secs} s; missing {missing:?}")]
    Startup {
        /// Processes that said hello.
        up: usize,
        /// Processes expected.
        n: usize,
        /// The wait, s.
        secs: u64,
        /// Ids that never said hello.
        missing: Vec<u32>,
    },
}

fn zenoh_err(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> NetError {
    let what = what.into();
    move |e| NetError::Zenoh {
        what,
        err: e.to_string(),
    }
}

/// How long the fleet waits for its robots.
#[derive(Debug, Clone, Copy)]
pub struct FleetOptions {
    /// How long every robot process has to say hello.
    pub startup: Duration,
    /// How long a robot may take to answer one step before it is taken
    /// for crashed.
    pub answer: Duration,
    /// Lockstep or real time.
    pub timing: Timing,
}

impl Default for FleetOptions {
    fn default() -> Self {
        FleetOptions {
            startup: Duration::from_secs(120),
            answer: Duration::from_secs(10),
            timing: Timing::Lockstep,
        }
    }
}

/// One robot process, as the fleet sees it.
struct Robot {
    publisher: Publisher<'static>,
    lost: bool,
    /// Real time: the command held until the next answer, the newest step
    /// answered, and when the last answer came.
    cmd: Twist,
    answered: Option<u64>,
    answered_at: Instant,
}

/// Every robot process of a run, behind the [`Fleet`] interface.
pub struct RemoteFleet {
    session: Session,
    link: Link,
    replies: Subscriber<FifoChannelHandler<Sample>>,
    /// Hellos go on being read through the run, so that a process with an
    /// id the run does not have is told so whenever it comes.
    hellos: Subscriber<FifoChannelHandler<Sample>>,
    strangers: BTreeSet<u32>,
    robots: Vec<Robot>,
    statuses: Vec<Status>,
    /// Answers not yet taken, by robot, in step order (lockstep: only the
    /// current step's).
    pending: BTreeMap<u32, Vec<(u64, Outputs, Status)>>,
    timing: Timing,
    timeout: Duration,
    started: Option<Instant>,
    lag_sum: f64,
    taken: u64,
    /// The step being exchanged.
    step: u64,
    /// What it saw.
    pub stats: LinkStats,
}

impl RemoteFleet {
    /// Waits until the process of every robot in `specs` has said hello
    /// (reporting `k` of `n` to `up`), answers a hello from an id the run
    /// does not have with a Stop, and hands every robot its spec and what
    /// it re-plans with (`replan`).
    pub fn connect(
        session: &Session,
        mut link: Link,
        (specs, replan): (&[RobotSpec], Option<&ReplanSetup>),
        opts: FleetOptions,
        up: &mut dyn FnMut(usize, usize),
    ) -> Result<RemoteFleet, NetError> {
        let run = &link.run().to_string();
        let replies = session
            .declare_subscriber(keys::cmd_all(run))
            .with(zenoh::handlers::FifoChannel::new(1 << 16))
            .wait()
            .map_err(zenoh_err(format!("subscribe {}", keys::cmd_all(run))))?;
        let n = specs.len();
        let hellos = session
            .declare_subscriber(keys::hello_all(run))
            .wait()
            .map_err(zenoh_err("subscribe hello"))?;
        let mut strangers = BTreeSet::new();
        let mut up_ids = BTreeSet::new();
        let deadline = Instant::now() + opts.startup;
        while up_ids.len() < n {
            let left = deadline.saturating_duration_since(Instant::now());
            let Ok(Some(s)) = hellos.recv_timeout(left) else {
                return Err(NetError::Startup {
                    up: up_ids.len(),
                    n,
                    secs: opts.startup.as_secs(),
                    missing: (0..n as u32).filter(|i| !up_ids.contains(i)).collect(),
                });
            };
            match hello_of(&s, &mut link) {
                Some(id) if (id as usize) < n && up_ids.insert(id) => up(up_ids.len(), n),
                Some(id) if (id as usize) < n => {}
                Some(id) => refuse(session, &mut link, n, id, &mut strangers),
                None => {}
            }
        }
        let mut robots = Vec::with_capacity(n);
        for (i, spec) in specs.iter().enumerate() {
            let key = keys::sensors(run, i as u32);
            let publisher = session
                .declare_publisher(key.clone())
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(zenoh_err(format!("publish {key}")))?;
            let assign = Frame::Assign {
                robot: i as u32,
                spec: Box::new(spec.clone()),
                replan: replan.map(|r| Box::new(r.clone())),
            };
            publisher
                .put(link.seal(&key, &assign))
                .wait()
                .map_err(zenoh_err(format!("assign robot {i}")))?;
            robots.push(Robot {
                publisher,
                lost: false,
                cmd: Twist::default(),
                answered: None,
                answered_at: Instant::now(),
            });
        }
        // Each process builds the same controller from the same spec: its
        // status before the first step is this one.
        let statuses = specs.iter().map(|s| s.build().status()).collect();
        Ok(RemoteFleet {
            session: session.clone(),
            link,
            replies,
            hellos,
            strangers,
            robots,
            statuses,
            pending: BTreeMap::new(),
            timing: opts.timing,
            timeout: opts.answer,
            started: None,
            lag_sum: 0.0,
            taken: 0,
            step: 0,
            stats: LinkStats::default(),
        })
    }

    fn reject(&mut self, why: String) {
        self.stats.rejected += 1;
        if self.stats.rejected_why.len() < 10 {
            self.stats.rejected_why.push(why);
        }
    }

    /// Files one sample: an answer to the current step from the robot its
    /// key names, or a rejection.
    fn file(&mut self, sample: &Sample) {
        let key = sample.key_expr().as_str().to_string();
        let Some(id) = keys::robot_of(&key).filter(|&i| (i as usize) < self.robots.len()) else {
            return self.reject(format!("{key}: not a robot key of this run"));
        };
        let (current, lockstep) = (self.step, self.timing == Timing::Lockstep);
        match self.link.open(&key, &sample.payload().to_bytes()) {
            Ok(Frame::Reply {
                robot,
                step,
                outputs,
                status,
            }) if robot == id && lockstep && step == current => {
                let q = self.pending.entry(id).or_default();
                if q.is_empty() {
                    q.push((step, outputs, status));
                } else {
                    self.reject(format!("{key}: step {step} answered twice"));
                }
            }
            Ok(Frame::Reply {
                robot,
                step,
                outputs,
                status,
            }) if robot == id
                && !lockstep
                && step <= current
                && !matches!(self.robots[id as usize].answered, Some(a) if step <= a) =>
            {
                self.robots[id as usize].answered = Some(step);
                self.pending
                    .entry(id)
                    .or_default()
                    .push((step, outputs, status));
            }
            Ok(Frame::Reply { robot, step, .. }) => self.reject(format!(
                "{key}: answer of robot {robot} to step {step} during step {current}"
            )),
            Ok(other) => self.reject(format!("{key}: unexpected {other:?}")),
            // Forged, replayed, malformed, another version, another run.
            Err(e) => self.reject(format!("{key}: {e}")),
        }
    }

    /// Lockstep: waits, with one deadline, until every live robot has
    /// answered the current step; robots that have not by then are lost.
    fn await_all(&mut self) {
        let deadline = Instant::now() + self.timeout;
        loop {
            let waiting = (0..self.robots.len() as u32)
                .any(|i| !self.robots[i as usize].lost && !self.pending.contains_key(&i));
            if !waiting {
                return;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.replies.recv_timeout(left) {
                Ok(Some(sample)) => self.file(&sample),
                Ok(None) | Err(_) => return,
            }
        }
    }

    /// Real time: files every answer that has come, without waiting.
    fn drain(&mut self) {
        while let Ok(Some(sample)) = self.replies.try_recv() {
            self.file(&sample);
        }
    }

    /// Real time: sleeps until the current step's wall-clock slot.
    fn pace(&mut self, dt: f64) {
        let Timing::RealTime { speed } = self.timing else {
            return;
        };
        let t0 = *self.started.get_or_insert_with(Instant::now);
        let due = t0 + Duration::from_secs_f64(self.step as f64 * dt / speed);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else if now - due > Duration::from_secs_f64(dt / speed) {
            self.stats.late_steps += 1;
        }
    }

    /// Robot `id`'s process stopped answering: it is taken for crashed.
    fn lose(&mut self, id: usize) {
        self.robots[id].lost = true;
        self.statuses[id] = crashed(self.statuses[id]);
        self.stats.lost.push((id as u32, self.step));
        eprintln!(
            "robot {id}: its process did not answer step {}; taken for crashed",
            self.step
        );
    }

    /// Lockstep: robot `id`'s answer to this step.
    fn lockstep_answer(&mut self, id: usize) -> Outputs {
        if self.robots[id].lost {
            return Outputs::default();
        }
        match self.pending.remove(&(id as u32)).and_then(|mut q| q.pop()) {
            Some((_, outputs, status)) => {
                self.statuses[id] = status;
                outputs
            }
            None => {
                self.lose(id);
                Outputs::default()
            }
        }
    }

    /// Real time: whatever answers of robot `id` have come since the last
    /// step.
    fn realtime_answer(&mut self, id: usize) -> Outputs {
        if self.robots[id].lost {
            return Outputs::default();
        }
        let answers = self.pending.remove(&(id as u32)).unwrap_or_default();
        for (step, ..) in &answers {
            let lag = self.step - step;
            if lag > 0 {
                self.stats.late_answers += 1;
            }
            self.lag_sum += lag as f64;
        }
        self.taken += answers.len() as u64;
        let Some((_, last, status)) = answers.last().cloned() else {
            self.stats.missing_answers += 1;
            if self.robots[id].answered_at.elapsed() > self.timeout {
                self.lose(id);
                return Outputs::default();
            }
            // A base keeps its last command until a new one comes.
            return Outputs {
                cmd: self.robots[id].cmd,
                outbox: Vec::new(),
            };
        };
        let r = &mut self.robots[id];
        r.answered_at = Instant::now();
        r.cmd = last.cmd;
        self.statuses[id] = status;
        Outputs {
            cmd: last.cmd,
            outbox: answers.into_iter().flat_map(|(_, o, _)| o.outbox).collect(),
        }
    }

    /// Tells every robot process the run is over.
    pub fn stop_all(&mut self, reason: &str) {
        if self.taken > 0 {
            self.stats.mean_lag_steps = self.lag_sum / self.taken as f64;
        }
        stop_run(&self.session, &mut self.link, reason);
        self.stats.forged = self.link.dropped.forged;
        self.stats.replayed = self.link.dropped.replayed;
    }
}

impl Fleet for RemoteFleet {
    fn len(&self) -> usize {
        self.robots.len()
    }

    fn step_all(&mut self, batch: &Batch<'_>, outputs: &mut [Outputs]) {
        while let Ok(Some(s)) = self.hellos.try_recv() {
            if let Some(id) =
                hello_of(&s, &mut self.link).filter(|&i| i as usize >= self.robots.len())
            {
                refuse(
                    &self.session,
                    &mut self.link,
                    self.robots.len(),
                    id,
                    &mut self.strangers,
                );
            }
        }
        self.pace(batch.dt);
        let posted = Instant::now();
        for i in 0..self.robots.len() {
            if self.robots[i].lost {
                continue;
            }
            let inputs = batch.inputs(i);
            let frame = Frame::Step {
                step: self.step,
                now: inputs.now,
                dt: inputs.dt,
                sensors: inputs.sensors,
                inbox: inputs.inbox.to_vec(),
                neighbours: inputs.neighbours.to_vec(),
            };
            let bytes = self
                .link
                .seal(&keys::sensors(self.link.run(), i as u32), &frame);
            if self.robots[i].publisher.put(bytes).wait().is_err() {
                self.lose(i);
            }
        }
        match self.timing {
            Timing::Lockstep => self.await_all(),
            Timing::RealTime { .. } => self.drain(),
        }
        for (i, out) in outputs.iter_mut().enumerate() {
            *out = match self.timing {
                Timing::Lockstep => self.lockstep_answer(i),
                Timing::RealTime { .. } => self.realtime_answer(i),
            };
        }
        self.stats.exchange_s.push(posted.elapsed().as_secs_f64());
        self.stats.steps += 1;
        self.step += 1;
    }

    fn statuses(&self) -> &[Status] {
        &self.statuses
    }

    fn crash(&mut self, id: usize) {
        let Some(r) = self.robots.get_mut(id) else {
            return;
        };
        if !r.lost {
            r.lost = true;
            self.statuses[id] = crashed(self.statuses[id]);
            let stop = Frame::Stop {
                reason: "crashed".into(),
            };
            let key = keys::sensors(self.link.run(), id as u32);
            let _ = r.publisher.put(self.link.seal(&key, &stop)).wait();
        }
    }
}

/// Tells every robot process of the link's run that the run is over (also
/// when the fleet never came up).
pub fn stop_run(session: &Session, link: &mut Link, reason: &str) {
    let f = Frame::Stop {
        reason: reason.to_string(),
    };
    let key = keys::control(link.run());
    let _ = session
        .put(&key, link.seal(&key, &f))
        .congestion_control(CongestionControl::Block)
        .wait();
}

/// The id of a genuine, new hello of the link's run whose key names the
/// same id.
fn hello_of(sample: &Sample, link: &mut Link) -> Option<u32> {
    let key = sample.key_expr().as_str();
    let id = keys::robot_of(key)?;
    match link.open(key, &sample.payload().to_bytes()) {
        Ok(Frame::Hello { robot }) if robot == id => Some(robot),
        _ => None,
    }
}

/// Tells the process of robot `id`, which a run of `n` robots does not
/// have, to stop, once.
fn refuse(session: &Session, link: &mut Link, n: usize, id: u32, told: &mut BTreeSet<u32>) {
    if !told.insert(id) {
        return;
    }
    let stop = Frame::Stop {
        reason: format!(
            "--id {id}: this run has {n} robots (ids 0 to {})",
            n.saturating_sub(1)
        ),
    };
    let key = keys::sensors(link.run(), id);
    let _ = session.put(&key, link.seal(&key, &stop)).wait();
}
