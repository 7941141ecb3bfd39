//! The failure detector (ours, `docs/protocol.md`, "Faults"): who has been
//! silent too long, the failure timeout sized from the swarm's agreed
//! heartbeat-loss rate (the paper's consensus update), and whether, by what
//! this robot knows, nobody has anything left to do.

use super::*;

/// Seconds between heartbeats (ours), in a swarm of up to 36 robots.
pub const HEARTBEAT_PERIOD_S: f64 = 0.5;

/// The most heartbeats a second the whole swarm sends (ours): those of the
/// paper's 36 robots at 2 Hz. A larger swarm stretches the heartbeat
/// period so that the channel carries, and each robot listens to, no more
/// than that whatever the swarm's size. Every duration counted in
/// heartbeats (the warm-up, the failure timeout, the local evidence
/// window) stretches with it.
pub const SWARM_HEARTBEATS_PER_S: f64 = 72.0;

/// A heartbeat's gossip covers at most this many robots (ours): all of a
/// swarm of up to 64, a window that moves on at each heartbeat in a larger
/// one.
pub const GOSSIP_WINDOW: usize = 64;

/// The heartbeat period of a roster of `n` robots, s:
/// [`HEARTBEAT_PERIOD_S`], or `n / SWARM_HEARTBEATS_PER_S` where that is
/// longer.
pub fn heartbeat_period(n: usize) -> f64 {
    HEARTBEAT_PERIOD_S.max(n as f64 / SWARM_HEARTBEATS_PER_S)
}

/// No robot is declared failed before this time, s (ours): the detector
/// needs the others' first heartbeats and a settled loss estimate.
pub const DETECTOR_WARMUP_S: f64 = 15.0;

/// The failure timeout is never shorter than this, s (ours): 10
/// heartbeats, room for the radio's latency and jitter.
pub const FAIL_TIMEOUT_MIN_S: f64 = 5.0;

/// The failure timeout is sized so that a live robot's heartbeats are all
/// lost for that long with at most this probability, at the swarm's agreed
/// loss rate (ours): at 50 % loss that is 30 heartbeats, 15 s.
pub const FALSE_SUSPICION_P: f64 = 1e-9;

/// The loss rate every robot assumes before it has measured any (ours):
/// the failure timeout starts at 15.5 s and shortens as the swarm agrees
/// on less loss.
pub const PRIOR_LOSS: f64 = 0.5;

/// Weight of the newest heartbeat-loss sample in a robot's own loss
/// measurement, per heartbeat period (ours): a memory of about 10 s.
pub const LOSS_MEMORY: f64 = 0.95;

/// The failure timeout at an agreed heartbeat-loss rate `loss`: the time in
/// which `m` heartbeats in a row are lost with probability
/// [`FALSE_SUSPICION_P`], and at least [`FAIL_TIMEOUT_MIN_S`].
pub fn fail_timeout(loss: f64) -> f64 {
    let loss = loss.clamp(0.0, 0.99);
    let beats = if loss > 0.0 {
        (FALSE_SUSPICION_P.ln() / loss.ln()).ceil() + 1.0
    } else {
        0.0
    };
    (beats * HEARTBEAT_PERIOD_S).max(FAIL_TIMEOUT_MIN_S)
}

/// A robot waiting on others that has heard no news from anyone for this
/// long gives up as stranded, s (ours): nothing in its part of the swarm
/// moves, so nothing it waits for can come (a partitioned local radio).
pub const STRANDED_TIMEOUT_S: f64 = 60.0;

/// With only the local channel, a robot heard this recently vouches for
/// the radio reaching where it stands, s (ours).
pub const LOCAL_EVIDENCE_S: f64 = 2.0;

impl RowRobot {
    /// The failure detector: declares failed a robot nobody has had news of
    /// for the failure timeout ([`RowRobot::fail_timeout`]) whose silence
    /// cannot be a partition. With a global channel that is any robot, as
    /// long as this one still hears someone.
    /// With only the local channel it is a robot last known to be parked or
    /// blocked within radio range of this robot or of a robot heard in the
    /// last [`LOCAL_EVIDENCE_S`]: that robot would relay it if it were
    /// alive. Any other robot may have moved on out of range since it was
    /// last heard; one that died in the way is found by the proximity guard
    /// instead ([`GUARD_GIVE_UP_S`]), and a row it leaves unfinished by
    /// quiescence ([`STRANDED_TIMEOUT_S`]).
    pub(super) fn detect_failures(&mut self, now: f64) {
        if now < DETECTOR_WARMUP_S * self.stretch {
            return;
        }
        let timeout = self.fail_timeout();
        if now - self.oldest_heard <= timeout {
            // Nobody live has been silent for the timeout.
            return;
        }
        let me = self.cfg.id as usize;
        let range = self.cfg.radio_range;
        let evidence = LOCAL_EVIDENCE_S * self.stretch;
        let recent = if range.is_some() { evidence } else { timeout };
        let pos = |j: usize, p: &Peer| p.pos.unwrap_or(self.plan.roster[j].start);
        let lively: Vec<Vec2> = (self.peers.iter().zip(&self.gossip))
            .enumerate()
            .filter(|&(j, (p, g))| j != me && !g.failed() && now - p.last_heard <= recent)
            .map(|(j, (p, _))| pos(j, p))
            .collect();
        let mine = self.estimate.p;
        let silent: Vec<usize> = (self.peers.iter().zip(&self.gossip))
            .enumerate()
            .filter(|&(j, (p, g))| j != me && !g.failed() && now - p.last_heard > timeout)
            .filter(|&(j, (p, _))| match range {
                None => !lively.is_empty(),
                Some(r) => {
                    // Only a parked or blocked robot cannot have moved on
                    // since it was last heard.
                    let still = matches!(p.progress, Some(Progress::Done | Progress::Blocked));
                    // A robot heard lately may have driven on since its
                    // last heartbeat: its reach is cut by how far it can go.
                    let reach = r - self.cfg.params.v_max * evidence;
                    let at = pos(j, p);
                    still
                        && (mine.dist(at) <= 0.9 * r || lively.iter().any(|&q| q.dist(at) <= reach))
                }
            })
            .map(|(j, _)| j)
            .collect();
        for j in silent {
            self.declare_failed(j);
            self.last_news = now;
        }
        self.oldest_heard = (self.peers.iter().zip(&self.gossip).enumerate())
            .filter(|&(j, (_, g))| j != me && !g.failed())
            .map(|(_, (p, _))| p.last_heard)
            .fold(f64::INFINITY, f64::min);
    }

    /// Nothing left to do, by what this robot knows.
    pub(super) fn settled(&self) -> bool {
        match self.state {
            State::Evicted => true,
            State::Done | State::Blocked => {
                // The last robot's duty stays open while news may come;
                // once nothing has changed for the stranding timeout it
                // cannot complete (its row is cut off).
                let duty = self.plan.is_last
                    && !self.row_start_broadcast
                    && self.now - self.last_news <= STRANDED_TIMEOUT_S;
                !duty
                    && (self.state == State::Blocked
                        || (self.trimmed() && self.hole_inward().is_none()))
            }
            _ => false,
        }
    }

    /// Settled, and every other robot failed, settled, or out of reach
    /// (unheard for longer than the failure timeout without being
    /// declarable: a partition it cannot learn anything from).
    pub(super) fn terminated(&self) -> bool {
        if self.state == State::Evicted {
            return true;
        }
        if !self.settled() {
            return false;
        }
        let timeout = self.fail_timeout();
        let clear = |j: usize, (p, g): (&Peer, &Gossip)| {
            j == self.cfg.id as usize
                || g.failed()
                || p.settled
                || self.now - p.last_heard > timeout
        };
        // The robot that kept it from terminating last time most likely
        // still does; only once it is clear are the others looked at.
        let last = self.blocker.get();
        let both = |j: usize| self.peers.get(j).zip(self.gossip.get(j));
        if both(last).is_some_and(|pl| !clear(last, pl)) {
            return false;
        }
        match (self.peers.iter().zip(&self.gossip).enumerate()).position(|(j, pl)| !clear(j, pl)) {
            Some(j) => {
                self.blocker.set(j);
                false
            }
            None => true,
        }
    }

    /// The failure timeout: at the swarm's agreed loss rate, or at the
    /// loss this robot measures itself where that is higher (a robot in a
    /// bad spell of its own waits longer).
    pub(super) fn fail_timeout(&self) -> f64 {
        self.loss.timeout() * self.stretch
    }

    /// Step size of the loss consensus: the roster has `n` robots, so a
    /// robot has at most `n - 1` neighbours, one more term for its own
    /// measurement, and `1 / (n + 1)` is below the paper's `1 / d_max`.
    pub(super) fn consensus_eps(&self) -> f64 {
        1.0 / (self.plan.roster.len() as f64 + 1.0)
    }

    /// One round of the paper's consensus update on the heartbeat-loss
    /// rate, once per heartbeat period: `x_i += eps * sum_j (x_j - x_i)`
    /// over the robots heard since the last round, with the robot's own
    /// measurement as one more neighbour, so every value stays a convex
    /// combination of measurements (in [0, 1]). Agreement matters because
    /// the first robot to time out declares for everyone.
    pub(super) fn agree_on_loss(&mut self) {
        let eps = self.consensus_eps();
        let fresh = self.peers.iter_mut().filter(|p| p.loss_fresh).map(|p| {
            p.loss_fresh = false;
            p.loss
        });
        self.loss.round(eps, fresh);
    }
}

/// A robot's own measurement of heartbeat loss, and its consensus value of
/// the swarm's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LossEstimate {
    /// Heartbeats found skipped, with memory [`LOSS_MEMORY`] per period.
    missed: f64,
    /// Heartbeats received, with the same memory.
    received: f64,
    /// The measurement folded into the consensus at the last round.
    measured: f64,
    /// This robot's consensus value of the swarm's loss rate.
    pub agreed: f64,
}

impl LossEstimate {
    /// Before any measurement: [`PRIOR_LOSS`].
    pub fn prior() -> LossEstimate {
        LossEstimate {
            missed: 0.0,
            received: 0.0,
            measured: PRIOR_LOSS,
            agreed: PRIOR_LOSS,
        }
    }

    /// A heartbeat came after `skipped` were lost; an `absence` (a silence
    /// longer than the failure timeout) is not loss and is left out.
    pub fn heard(&mut self, skipped: u32, absence: bool) {
        if !absence {
            self.missed += f64::from(skipped);
        }
        self.received += 1.0;
    }

    /// The failure timeout: at the agreed rate, or at the measured one
    /// where that is higher.
    pub fn timeout(&self) -> f64 {
        fail_timeout(self.agreed.max(self.measured))
    }

    /// One consensus round with step `eps`, over the values of the robots
    /// heard since the last round (`None`: one that sent none) and this
    /// robot's own new measurement.
    pub fn round(&mut self, eps: f64, fresh: impl Iterator<Item = Option<f64>>) {
        let total = self.missed + self.received;
        if total > 0.0 {
            self.measured = self.missed / total;
        }
        self.missed *= LOSS_MEMORY;
        self.received *= LOSS_MEMORY;
        let x = self.agreed;
        let mut pull = self.measured - x;
        for loss in fresh {
            pull += loss.unwrap_or(x) - x;
        }
        self.agreed = (x + eps * pull).clamp(0.0, 1.0);
    }
}
