//! The world's side of a distributed run: one [`RemoteRobot`] per robot
//! process stands where its controller would, behind the same
//! [`Controller`] trait, so the simulator runs unchanged.
//!
//! Lockstep: the world posts every robot its step (`post`), then collects
//! the answers in id order (`step`), so the robots compute side by side and
//! the world applies their commands in the same order as in-process.

use crate::frame::{Frame, FrameError};
use crate::keys;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use swarmform_control::{Controller, Inputs, Outputs, Phase, Status};
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// What the link saw, for `distributed.json`.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LinkStats {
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
    /// Answers to the current step that came before their robot's turn.
    pending: BTreeMap<u32, (Outputs, Status)>,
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
    pub fn new(session: Session, run: &str, timeout: Duration) -> Result<Link, String> {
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
            }) if robot == id && step == self.current => {
                if self.pending.insert(id, (outputs, status)).is_some() {
                    self.reject(format!("{key}: step {step} answered twice"));
                }
            }
            Ok(Frame::Reply { robot, step, .. }) => self.reject(format!(
                "{key}: answer of robot {robot} to step {step} during step {}",
                self.current
            )),
            Ok(other) => self.reject(format!("{key}: unexpected {other:?}")),
            Err(e @ (FrameError::Malformed(_) | FrameError::Version { .. })) => {
                self.reject(format!("{key}: {e}"))
            }
            Err(e @ FrameError::Foreign { .. }) => self.reject(format!("{key}: {e}")),
        }
    }

    /// Waits for robot `id`'s answer to the current step.
    fn wait_for(&mut self, id: u32) -> Option<(Outputs, Status)> {
        let deadline = Instant::now() + self.timeout;
        loop {
            if let Some(answer) = self.pending.remove(&id) {
                return Some(answer);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.replies.recv_timeout(left) {
                Ok(Some(sample)) => self.file(&sample),
                Ok(None) | Err(_) => return None,
            }
        }
    }

    /// Tells every robot process the run is over.
    pub fn stop_all(&self, reason: &str) {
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
    fn post(&mut self, inputs: &Inputs<'_>) -> bool {
        {
            let mut link = self.link();
            link.current = self.step;
            link.posted_at.get_or_insert_with(Instant::now);
        }
        if self.lost {
            return true;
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
        true
    }

    fn step(&mut self, _inputs: &Inputs<'_>) -> Outputs {
        let answer = if self.lost {
            None
        } else {
            let id = self.id;
            self.link().wait_for(id)
        };
        let out = match answer {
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

impl Drop for RemoteRobot {
    /// Replaced (a crash fault) or the run is over: the process stops.
    fn drop(&mut self) {
        let stop = Frame::Stop {
            reason: "crashed or run over".into(),
        };
        let _ = self.publisher.put(stop.encode(&self.run)).wait();
    }
}
