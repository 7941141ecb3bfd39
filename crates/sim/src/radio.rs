//! The radio medium: a global broadcast channel and a range-limited local
//! channel, with loss and latency.
//!
//! A message sent at step `k` is delivered at step `k + max(1, latency/dt)`
//! at the earliest, so no controller ever hears what another decided in the
//! same step (the two-phase update). Range is judged on true positions at
//! send time. Loss is drawn per delivery (one message to one receiver) from
//! the sender's radio stream, receivers in id order.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use swarmform_core::{Channel, Envelope, Message, RobotId, Vec2};

/// Counters of the medium.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RadioStats {
    /// Messages sent (one broadcast counts once).
    pub sent: u64,
    /// Deliveries made (one message to one receiver).
    pub delivered: u64,
    /// Deliveries lost to the loss probability.
    pub dropped: u64,
}

/// One message in flight to one receiver.
#[derive(Debug, Clone)]
struct InFlight {
    due: u64,
    to: RobotId,
    id: u64,
    env: Envelope,
}

/// What happened to one sent message, for the event log.
#[derive(Debug, Clone, PartialEq)]
pub struct SendRecord {
    /// Message number, in send order from 0.
    pub id: u64,
    /// The envelope.
    pub env: Envelope,
    /// Receivers the message will reach.
    pub queued: Vec<RobotId>,
    /// Receivers in range that lost it.
    pub dropped: Vec<RobotId>,
}

/// The medium.
#[derive(Debug, Clone)]
pub struct Radio {
    local_range: f64,
    loss: f64,
    latency_steps: u64,
    in_flight: Vec<InFlight>,
    next_id: u64,
    /// Counters so far.
    pub stats: RadioStats,
}

impl Radio {
    /// A medium with this local range (m), loss probability and latency (in
    /// steps, at least 1).
    pub fn new(local_range: f64, loss: f64, latency_steps: u64) -> Self {
        Radio {
            local_range,
            loss,
            latency_steps: latency_steps.max(1),
            in_flight: Vec::new(),
            next_id: 0,
            stats: RadioStats::default(),
        }
    }

    /// Sends `msg` from `from` at step `now`; `positions` are every robot's
    /// true positions, `alive[i]` whether robot `i` can receive.
    pub fn send(
        &mut self,
        now: u64,
        from: RobotId,
        channel: Channel,
        msg: Message,
        positions: &[Vec2],
        rng: &mut ChaCha8Rng,
    ) -> SendRecord {
        let id = self.next_id;
        self.next_id += 1;
        self.stats.sent += 1;
        let env = Envelope { from, channel, msg };
        let origin = positions[from as usize];
        let mut rec = SendRecord {
            id,
            env: env.clone(),
            queued: Vec::new(),
            dropped: Vec::new(),
        };
        for (j, &p) in positions.iter().enumerate() {
            let to = j as RobotId;
            if to == from {
                continue;
            }
            if channel == Channel::Local && origin.dist(p) > self.local_range {
                continue;
            }
            if self.loss > 0.0 && rng.gen::<f64>() < self.loss {
                self.stats.dropped += 1;
                rec.dropped.push(to);
                continue;
            }
            rec.queued.push(to);
            self.in_flight.push(InFlight {
                due: now + self.latency_steps,
                to,
                id,
                env: env.clone(),
            });
        }
        rec
    }

    /// Takes every delivery due at step `now`, into one inbox per robot, in
    /// send order. Returns the ids of the messages delivered, with receivers.
    pub fn deliver(&mut self, now: u64, inboxes: &mut [Vec<Envelope>]) -> Vec<(u64, Vec<RobotId>)> {
        for inbox in inboxes.iter_mut() {
            inbox.clear();
        }
        let mut log: Vec<(u64, Vec<RobotId>)> = Vec::new();
        let mut keep = Vec::with_capacity(self.in_flight.len());
        for f in self.in_flight.drain(..) {
            if f.due <= now {
                self.stats.delivered += 1;
                match log.last_mut() {
                    Some((id, to)) if *id == f.id => to.push(f.to),
                    _ => log.push((f.id, vec![f.to])),
                }
                inboxes[f.to as usize].push(f.env);
            } else {
                keep.push(f);
            }
        }
        self.in_flight = keep;
        log
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};

    #[test]
    fn global_reaches_all_local_only_in_range_after_latency() {
        let pos = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.15, 0.0),
            Vec2::new(3.0, 0.0),
        ];
        let mut radio = Radio::new(0.2, 0.0, 2);
        let mut rng = stream(1, 0, Purpose::Radio);
        let mut inbox = vec![Vec::new(); 3];
        radio.send(
            10,
            0,
            Channel::Global,
            Message::RowMoving { row: 1 },
            &pos,
            &mut rng,
        );
        radio.send(
            10,
            0,
            Channel::Local,
            Message::RowMoving { row: 2 },
            &pos,
            &mut rng,
        );
        radio.deliver(11, &mut inbox);
        assert!(inbox.iter().all(Vec::is_empty), "latency not respected");
        radio.deliver(12, &mut inbox);
        assert!(inbox[0].is_empty());
        assert_eq!(inbox[1].len(), 2);
        assert_eq!(inbox[2].len(), 1);
        assert_eq!(
            radio.stats,
            RadioStats {
                sent: 2,
                delivered: 3,
                dropped: 0
            }
        );
    }

    #[test]
    fn loss_rate_is_as_configured() {
        let pos: Vec<Vec2> = (0..101).map(|i| Vec2::new(i as f64, 0.0)).collect();
        let mut radio = Radio::new(0.2, 0.3, 1);
        let mut rng = stream(5, 0, Purpose::Radio);
        for k in 0..100 {
            radio.send(
                k,
                0,
                Channel::Global,
                Message::RowMoving { row: 1 },
                &pos,
                &mut rng,
            );
        }
        let rate = radio.stats.dropped as f64 / 10_000.0;
        assert!((rate - 0.3).abs() < 0.02, "{rate}");
        assert_eq!(radio.stats.dropped + radio.in_flight.len() as u64, 10_000);
    }
}
