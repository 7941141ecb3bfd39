//! The heartbeat (ours): every robot repeats its whole state every
//! heartbeat period ([`heartbeat_period`]: [`HEARTBEAT_PERIOD_S`] in a swarm
//! of up to 36), and at once when its phase changes, so that a lost event
//! message is healed.

use super::*;

impl RowRobot {
    /// Sends a heartbeat when one is due, and at once when the phase
    /// changes.
    pub(super) fn heartbeat(&mut self, now: f64, out: &mut Vec<(Channel, Message)>) {
        let progress = self.state.phase().progress();
        let Some(period) = self.beat.due(now, progress) else {
            return;
        };
        if period {
            self.agree_on_loss();
        }
        let staged = match self.state {
            State::Staging { step, arrived, .. } => {
                if arrived {
                    Some(step as u32)
                } else {
                    step.checked_sub(1).map(|s| s as u32)
                }
            }
            _ if self.plan.staging.is_empty() => None,
            _ => Some(self.plan.staging.len() as u32 - 1),
        };
        let failed = (self.gossip.iter().enumerate())
            .filter(|(_, g)| g.failed())
            .map(|(j, _)| j as RobotId)
            .collect();
        let me = self.cfg.id as usize;
        let n = self.peers.len();
        // A window of the roster, a different one for each robot and each
        // heartbeat, so every robot's news goes round in every period.
        let window = n.min(GOSSIP_WINDOW);
        let heard_from = if window < n {
            (me + self.beat.seq as usize) % n.div_ceil(window) * window
        } else {
            0
        };
        let heard = (heard_from..heard_from + window)
            .map(|j| j % n)
            .map(|j| {
                if j == me {
                    self.beat.seq + 1
                } else {
                    self.gossip[j].seq()
                }
            })
            .collect();
        out.push((
            Channel::Global,
            Message::Heartbeat(std::sync::Arc::new(Heartbeat {
                robot: self.cfg.id,
                seq: self.beat.seq,
                progress,
                target: (self.state != State::Blocked).then_some(self.target),
                pos: self.estimate.p,
                staged,
                row_moving: self.row_start_broadcast,
                settled: self.settled(),
                failed,
                heard,
                heard_from: heard_from as u32,
                loss: self.loss.agreed,
            })),
        ));
        self.beat.seq += 1;
    }
}

/// When the next heartbeat is due, and its number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Beat {
    /// Number of the next heartbeat.
    pub seq: u32,
    /// When the next periodic one is due, s.
    next: f64,
    /// The phase the last one carried.
    last: Option<Progress>,
    /// Seconds between periodic ones ([`heartbeat_period`]).
    period: f64,
}

impl Beat {
    /// The first heartbeat due at once, then one every `period`.
    pub fn new(period: f64) -> Beat {
        Beat {
            seq: 0,
            next: 0.0,
            last: None,
            period,
        }
    }

    /// Seconds between periodic heartbeats.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Whether a heartbeat carrying `progress` goes out now: `None` if
    /// not, `Some(true)` when the period is up, `Some(false)` when only the
    /// phase changed. Either way the next one is due a period from now.
    pub fn due(&mut self, now: f64, progress: Progress) -> Option<bool> {
        let period = now + 1e-9 >= self.next;
        if !period && self.last == Some(progress) {
            return None;
        }
        self.next = now + self.period;
        self.last = Some(progress);
        Some(period)
    }
}
