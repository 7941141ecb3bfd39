//! The world's side of a distributed run: one [`RemoteRobot`] per robot
//! process stands where its controller would, behind the same
//! [`Controller`] trait, so the simulator runs unchanged.
//!
//! Lockstep: the world posts every robot its step (`post`), then collects
//! the answers in id order (`step`), so the robots compute side by side and
//! the world applies their commands in the same order as in-process.
//!
//! Real time: the world paces its steps to the wall clock (times a speed
//! factor) and never waits. Each step a robot's proxy takes whatever
//! answers have come since the last one: the newest command (or the last
//! one again, if none came: a base keeps its last command), every message
//! of every answer in step order, the newest status. What the network
//! delays is delayed in the simulation too.

use crate::frame::Frame;
use crate::keys;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use swarmform_control::{Controller, Inputs, Outputs, Phase, Status, Twist};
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
    /// Frames dropped: malformed, foreign, replayed or out of step.
    pub rejected: u64,
    /// Why the first few were dropped.
    pub rejected_why: Vec<String>,
    /// Robots whose process stopped answering, with the step.
    pub lost: Vec<(u32, u64)>,
    /// Wall time from the first post of a step to its last answer, s, per
    /// step (its median and 95th percentile go to `distributed.json`).
    #[serde(skip)]
    pub exchange_s: Vec<f64>,
}

/// The world's end of the connection to every robot process.
pub struct Link {
    session: Session,
    run: String,
    replies: Subscriber<FifoChannelHandler<Sample>>,
    /// Answers not yet taken, by robot, in step order (lockstep: only the
    /// current step's).
    pending: BTreeMap<u32, Vec<(u64, Outputs, Status)>>,
    /// Real time: the newest step answered, by robot.
    answered: BTreeMap<u32, u64>,
    timing: Timing,
    started: Option<Instant>,
    lag_sum: f64,
    taken: u64,
    /// The step being exchanged.
    current: u64,
    posted_at: Option<Instant>,
    timeout: Duration,
    /// What it saw.
    pub stats: LinkStats,
}

impl Link {
    /// Subscribes to every robot's answers. `timeout` is how long an answer
    /// may take before its robot is taken for dead.
    pub fn new(
        session: Session,
        run: &str,
        timeout: Duration,
        timing: Timing,
    ) -> Result<Link, String> {
        let replies = session
            .declare_subscriber(keys::cmd_all(run))
            .with(zenoh::handlers::FifoChannel::new(1 << 16))
            .wait()
            .map_err(|e| format!("zenoh: subscribe {}: {e}", keys::cmd_all(run)))?;
        Ok(Link {
            session,
            run: run.to_string(),
            replies,
            pending: BTreeMap::new(),
            answered: BTreeMap::new(),
            timing,
            started: None,
            lag_sum: 0.0,
            taken: 0,
            current: 0,
            posted_at: None,
            timeout,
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
        let Some(id) = keys::robot_of(&key) else {
            return self.reject(format!("{key}: not a robot key"));
        };
        match Frame::decode(&sample.payload().to_bytes(), &self.run) {
            Ok(Frame::Reply {
                robot,
                step,
                outputs,
                status,
            }) if robot == id && step == self.current && self.timing == Timing::Lockstep => {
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
                && step <= self.current
                && !matches!(self.answered.get(&id), Some(&a) if step <= a)
                && matches!(self.timing, Timing::RealTime { .. }) =>
            {
                self.answered.insert(id, step);
                self.pending
                    .entry(id)
                    .or_default()
                    .push((step, outputs, status));
            }
            Ok(Frame::Reply { robot, step, .. }) => self.reject(format!(
                "{key}: answer of robot {robot} to step {step} during step {}",
                self.current
            )),
            Ok(other) => self.reject(format!("{key}: unexpected {other:?}")),
            // Malformed, another version, another run.
            Err(e) => self.reject(format!("{key}: {e}")),
        }
    }

    /// Waits for robot `id`'s answer to the current step.
    fn wait_for(&mut self, id: u32) -> Option<(Outputs, Status)> {
        let deadline = Instant::now() + self.timeout;
        loop {
            if let Some(mut q) = self.pending.remove(&id) {
                if let Some((_, outputs, status)) = q.pop() {
                    return Some((outputs, status));
                }
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.replies.recv_timeout(left) {
                Ok(Some(sample)) => self.file(&sample),
                Ok(None) | Err(_) => return None,
            }
        }
    }

    /// Real time: files every answer that has come, without waiting, and
    /// hands over robot `id`'s.
    fn take(&mut self, id: u32) -> Vec<(u64, Outputs, Status)> {
        while let Ok(Some(sample)) = self.replies.try_recv() {
            self.file(&sample);
        }
        let q = self.pending.remove(&id).unwrap_or_default();
        for (step, ..) in &q {
            let lag = self.current - step;
            if lag > 0 {
                self.stats.late_answers += 1;
            }
            self.lag_sum += lag as f64;
        }
        if q.is_empty() {
            self.stats.missing_answers += 1;
        }
        self.taken += q.len() as u64;
        q
    }

    /// Real time: sleeps until step `step`'s wall-clock slot.
    fn pace(&mut self, step: u64, dt: f64) {
        let Timing::RealTime { speed } = self.timing else {
            return;
        };
        let t0 = *self.started.get_or_insert_with(Instant::now);
        let due = t0 + Duration::from_secs_f64(step as f64 * dt / speed);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else if now - due > Duration::from_secs_f64(dt / speed) {
            self.stats.late_steps += 1;
        }
    }

    /// Tells every robot process the run is over.
    pub fn stop_all(&mut self, reason: &str) {
        if self.taken > 0 {
            self.stats.mean_lag_steps = self.lag_sum / self.taken as f64;
        }
        let f = Frame::Stop {
            reason: reason.to_string(),
        };
        let _ = self
            .session
            .put(keys::control(&self.run), f.encode(&self.run))
            .congestion_control(CongestionControl::Block)
            .wait();
    }
}

/// Stands in the world for the controller of one robot process.
pub struct RemoteRobot {
    id: u32,
    run: String,
    link: Arc<Mutex<Link>>,
    publisher: Publisher<'static>,
    status: Status,
    step: u64,
    lost: bool,
    /// Real time: the command held until the next answer, and when the
    /// last answer came.
    cmd: Twist,
    answered_at: Instant,
    /// The world posts to robots in id order and then steps them in id
    /// order: the first to post starts the step's clock, the last to step
    /// stops it.
    last: bool,
}

impl RemoteRobot {
    /// The proxy of robot `id`, starting from `status` (its planned
    /// controller's, which the robot process builds alike).
    pub fn new(
        link: &Arc<Mutex<Link>>,
        session: &Session,
        run: &str,
        id: u32,
        status: Status,
        last: bool,
    ) -> Result<RemoteRobot, String> {
        let publisher = session
            .declare_publisher(keys::sensors(run, id))
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| format!("zenoh: publish {}: {e}", keys::sensors(run, id)))?;
        Ok(RemoteRobot {
            id,
            run: run.to_string(),
            link: Arc::clone(link),
            publisher,
            status,
            step: 0,
            lost: false,
            cmd: Twist::default(),
            answered_at: Instant::now(),
            last,
        })
    }

    fn link(&self) -> std::sync::MutexGuard<'_, Link> {
        // A panic elsewhere cannot leave the link half-updated in a way
        // that matters here: take it as it is.
        self.link.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn lose(&mut self) {
        self.lost = true;
        self.status.phase = Phase::Crashed;
        self.status.terminated = true;
        let (id, step) = (self.id, self.step);
        self.link().stats.lost.push((id, step));
        eprintln!("robot {id}: its process did not answer step {step}; taken for crashed");
    }
}

impl Controller for RemoteRobot {
    fn post(&mut self, inputs: &Inputs<'_>) {
        {
            let mut link = self.link();
            if link.posted_at.is_none() {
                // The step's first post: wait for its wall-clock slot.
                link.pace(self.step, inputs.dt);
                link.posted_at = Some(Instant::now());
            }
            link.current = self.step;
        }
        if self.lost {
            return;
        }
        let frame = Frame::Step {
            step: self.step,
            now: inputs.now,
            dt: inputs.dt,
            sensors: inputs.sensors,
            inbox: inputs.inbox.to_vec(),
            neighbours: inputs.neighbours.to_vec(),
        };
        if self.publisher.put(frame.encode(&self.run)).wait().is_err() {
            self.lose();
        }
    }

    fn step(&mut self, _inputs: &Inputs<'_>) -> Outputs {
        let realtime = matches!(self.link().timing, Timing::RealTime { .. });
        let out = if realtime {
            self.take_answers()
        } else {
            self.await_answer()
        };
        self.step += 1;
        if self.last {
            let mut link = self.link();
            if let Some(t0) = link.posted_at.take() {
                link.stats.exchange_s.push(t0.elapsed().as_secs_f64());
            }
            link.stats.steps += 1;
        }
        out
    }

    fn status(&self) -> Status {
        self.status
    }
}

impl RemoteRobot {
    /// Lockstep: this step's answer, waited for.
    fn await_answer(&mut self) -> Outputs {
        let answer = if self.lost {
            None
        } else {
            let id = self.id;
            self.link().wait_for(id)
        };
        match answer {
            Some((outputs, status)) => {
                self.status = status;
                outputs
            }
            None => {
                if !self.lost {
                    self.lose();
                }
                Outputs::default()
            }
        }
    }

    /// Real time: whatever answers have come since the last step.
    fn take_answers(&mut self) -> Outputs {
        if self.lost {
            return Outputs::default();
        }
        let id = self.id;
        let answers = self.link().take(id);
        let Some((_, last, status)) = answers.last().cloned() else {
            let timeout = self.link().timeout;
            if self.answered_at.elapsed() > timeout {
                self.lose();
                return Outputs::default();
            }
            // A base keeps its last command until a new one comes.
            return Outputs {
                cmd: self.cmd,
                outbox: Vec::new(),
            };
        };
        self.answered_at = Instant::now();
        self.status = status;
        self.cmd = last.cmd;
        Outputs {
            cmd: last.cmd,
            outbox: answers.into_iter().flat_map(|(_, o, _)| o.outbox).collect(),
        }
    }
}

impl Drop for RemoteRobot {
    /// Replaced (a crash fault) or the run is over: the process stops.
    fn drop(&mut self) {
        let stop = Frame::Stop {
            reason: "crashed or run over".into(),
        };
        let _ = self.publisher.put(stop.encode(&self.run)).wait();
    }
}
