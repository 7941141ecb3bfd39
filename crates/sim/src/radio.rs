//! The radio medium: a global broadcast channel and a range-limited local
//! channel, with loss (independent per channel, or bursty), latency with
//! jitter, reordering and duplication.
//!
//! A message sent at step `k` is delivered at step `k + max(1, latency/dt)`
//! at the earliest, so no controller ever hears what another decided in the
//! same step (the two-phase update). Range is judged on true positions at
//! send time. Every random draw of one delivery (one message to one
//! receiver) comes from the sender's radio stream, receivers in id order;
//! the burst state of each receiver's link comes from its own stream.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::btree_map::Entry;
use std::collections::BTreeMap;
use swarmform_core::{Channel, Envelope, Message, RobotId, Vec2};

/// Counters of the medium.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RadioStats {
    /// Messages sent (one broadcast counts once).
    pub sent: u64,
    /// Deliveries made (one message to one receiver).
    pub delivered: u64,
    /// Deliveries lost.
    pub dropped: u64,
    /// Extra copies made by duplication.
    pub duplicated: u64,
}

/// The Gilbert-Elliott model of bursty loss: each receiver's link is good
/// or bad, and flips once per step with these probabilities.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Burst {
    /// Probability per step that a good link turns bad.
    pub p_enter: f64,
    /// Probability per step that a bad link turns good.
    pub p_exit: f64,
    /// Loss probability on a bad link (a good one loses at the channel's
    /// own rate).
    pub loss_bad: f64,
}

/// How the medium behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MediumModel {
    /// Range of the local channel, m.
    pub local_range: f64,
    /// Loss probability on the global channel.
    pub loss_global: f64,
    /// Loss probability on the local channel.
    pub loss_local: f64,
    /// Least delay, steps (at least 1).
    pub latency_steps: u64,
    /// Extra delay drawn uniformly from `0..=jitter_steps`, steps.
    pub jitter_steps: u64,
    /// Probability that a delivery is held back by `reorder_steps` more, so
    /// that later messages overtake it.
    pub reorder: f64,
    /// Steps a held-back delivery waits.
    pub reorder_steps: u64,
    /// Probability that a delivery arrives twice.
    pub duplicate: f64,
    /// Bursty loss, if any.
    pub burst: Option<Burst>,
}

impl MediumModel {
    /// A medium with one loss probability for both channels and a fixed
    /// latency: what the paper describes.
    pub fn simple(local_range: f64, loss: f64, latency_steps: u64) -> Self {
        MediumModel {
            local_range,
            loss_global: loss,
            loss_local: loss,
            latency_steps,
            jitter_steps: 0,
            reorder: 0.0,
            reorder_steps: 0,
            duplicate: 0.0,
            burst: None,
        }
    }
}

/// One message in flight to one receiver.
#[derive(Debug, Clone)]
struct InFlight {
    /// Queued before every message with a higher number.
    seq: u64,
    to: RobotId,
    id: u64,
    quiet: bool,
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
    model: MediumModel,
    /// Messages in flight by the step they are due: a step's deliveries
    /// cost only their own number, however many are queued behind them.
    in_flight: BTreeMap<u64, Vec<InFlight>>,
    queued: u64,
    next_id: u64,
    /// Whether each receiver's link is in the bad state.
    bad: Vec<bool>,
    /// Counters so far.
    pub stats: RadioStats,
}

impl Radio {
    /// A medium of this model for `n` robots.
    pub fn new(model: MediumModel, n: usize) -> Self {
        Radio {
            model: MediumModel {
                latency_steps: model.latency_steps.max(1),
                ..model
            },
            in_flight: BTreeMap::new(),
            queued: 0,
            next_id: 0,
            bad: vec![false; n],
            stats: RadioStats::default(),
        }
    }

    /// Advances every receiver's burst state by one step; `rngs[i]` is
    /// receiver `i`'s link stream.
    pub fn advance_links(&mut self, rngs: &mut [ChaCha8Rng]) {
        let Some(b) = self.model.burst else {
            return;
        };
        for (bad, rng) in self.bad.iter_mut().zip(rngs) {
            let flip = if *bad { b.p_exit } else { b.p_enter };
            if flip > 0.0 && rng.gen::<f64>() < flip {
                *bad = !*bad;
            }
        }
    }

    /// Sends `msg` from `from` at step `now`; `positions` are every robot's
    /// true positions. A `quiet` message is counted but its deliveries are
    /// not reported (heartbeats, which would swamp the event log).
    #[allow(clippy::too_many_arguments)]
    pub fn send(
        &mut self,
        now: u64,
        from: RobotId,
        channel: Channel,
        msg: Message,
        positions: &[Vec2],
        rng: &mut ChaCha8Rng,
        quiet: bool,
    ) -> SendRecord {
        let id = self.next_id;
        self.next_id += 1;
        self.stats.sent += 1;
        let env = Envelope { from, channel, msg };
        let origin = positions[from as usize];
        let m = self.model;
        let mut rec = SendRecord {
            id,
            env: env.clone(),
            queued: Vec::new(),
            dropped: Vec::new(),
        };
        let base_loss = match channel {
            Channel::Global => m.loss_global,
            Channel::Local => m.loss_local,
        };
        // Without jitter or reordering every copy is due at one step: they
        // are gathered and queued there at once, not one map lookup each
        // (a global message to 1,023 robots).
        let one_step = m.jitter_steps == 0 && m.reorder <= 0.0;
        let mut batch = Vec::new();
        for (j, &p) in positions.iter().enumerate() {
            let to = j as RobotId;
            if to == from {
                continue;
            }
            if channel == Channel::Local && origin.dist(p) > m.local_range {
                continue;
            }
            let loss = match (m.burst, self.bad.get(j)) {
                (Some(b), Some(true)) => b.loss_bad,
                _ => base_loss,
            };
            if loss > 0.0 && rng.gen::<f64>() < loss {
                self.stats.dropped += 1;
                rec.dropped.push(to);
                continue;
            }
            rec.queued.push(to);
            let copies = if m.duplicate > 0.0 && rng.gen::<f64>() < m.duplicate {
                self.stats.duplicated += 1;
                2
            } else {
                1
            };
            for _ in 0..copies {
                let mut delay = m.latency_steps;
                if m.jitter_steps > 0 {
                    delay += rng.gen_range(0..=m.jitter_steps);
                }
                if m.reorder > 0.0 && rng.gen::<f64>() < m.reorder {
                    delay += m.reorder_steps;
                }
                let f = InFlight {
                    seq: self.queued,
                    to,
                    id,
                    quiet,
                    env: env.clone(),
                };
                if one_step {
                    batch.push(f);
                } else {
                    self.in_flight.entry(now + delay).or_default().push(f);
                }
                self.queued += 1;
            }
        }
        if !batch.is_empty() {
            match self.in_flight.entry(now + m.latency_steps) {
                Entry::Vacant(e) => {
                    e.insert(batch);
                }
                Entry::Occupied(mut e) => e.get_mut().append(&mut batch),
            }
        }
        rec
    }

    /// Takes every delivery due at step `now` into one inbox per robot, in
    /// send order. Returns the ids of the (not quiet) messages delivered,
    /// with receivers.
    pub fn deliver(&mut self, now: u64, inboxes: &mut [Vec<Envelope>]) -> Vec<(u64, Vec<RobotId>)> {
        for inbox in inboxes.iter_mut() {
            inbox.clear();
        }
        let later = self.in_flight.split_off(&(now + 1));
        let mut parts = std::mem::replace(&mut self.in_flight, later);
        let mut due: Vec<InFlight> = match parts.len() {
            1 => parts.pop_first().map(|(_, v)| v).unwrap_or_default(),
            _ => parts.into_values().flatten().collect(),
        };
        // In send order; copies of one message in the order they were
        // queued (without jitter they were queued so).
        if !due.is_sorted_by_key(|f| (f.id, f.seq)) {
            due.sort_by_key(|f| (f.id, f.seq));
        }
        let mut log: Vec<(u64, Vec<RobotId>)> = Vec::new();
        for f in due {
            self.stats.delivered += 1;
            if !f.quiet {
                match log.last_mut() {
                    Some((id, to)) if *id == f.id => to.push(f.to),
                    _ => log.push((f.id, vec![f.to])),
                }
            }
            inboxes[f.to as usize].push(f.env);
        }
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
        let mut radio = Radio::new(MediumModel::simple(0.2, 0.0, 2), 3);
        let mut rng = stream(1, 0, Purpose::Radio);
        let mut inbox = vec![Vec::new(); 3];
        radio.send(
            10,
            0,
            Channel::Global,
            Message::RowMoving { row: 1 },
            &pos,
            &mut rng,
            false,
        );
        radio.send(
            10,
            0,
            Channel::Local,
            Message::RowMoving { row: 2 },
            &pos,
            &mut rng,
            false,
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
                dropped: 0,
                duplicated: 0,
            }
        );
    }

    #[test]
    fn loss_rate_is_as_configured() {
        let pos: Vec<Vec2> = (0..101).map(|i| Vec2::new(i as f64, 0.0)).collect();
        let mut radio = Radio::new(MediumModel::simple(0.2, 0.3, 1), 101);
        let mut rng = stream(5, 0, Purpose::Radio);
        for k in 0..100 {
            radio.send(
                k,
                0,
                Channel::Global,
                Message::RowMoving { row: 1 },
                &pos,
                &mut rng,
                false,
            );
        }
        let rate = radio.stats.dropped as f64 / 10_000.0;
        assert!((rate - 0.3).abs() < 0.02, "{rate}");
        assert_eq!(
            radio.stats.dropped + radio.in_flight.values().map(Vec::len).sum::<usize>() as u64,
            10_000
        );
    }

    fn sends(radio: &mut Radio, rng: &mut ChaCha8Rng, pos: &[Vec2], steps: u64) {
        for k in 0..steps {
            radio.send(
                k,
                0,
                Channel::Global,
                Message::RowMoving { row: k as u32 },
                pos,
                rng,
                false,
            );
        }
    }

    #[test]
    fn bursty_loss_comes_in_runs() {
        // Two receivers; a burst model with a 20 % long-run bad share.
        let pos = vec![Vec2::ZERO, Vec2::new(1.0, 0.0)];
        let model = MediumModel {
            burst: Some(Burst {
                p_enter: 0.01,
                p_exit: 0.04,
                loss_bad: 1.0,
            }),
            ..MediumModel::simple(0.2, 0.0, 1)
        };
        let mut radio = Radio::new(model, 2);
        let mut rng = stream(3, 0, Purpose::Radio);
        let mut links = vec![stream(3, 0, Purpose::Link), stream(3, 1, Purpose::Link)];
        let mut lost = Vec::new();
        for k in 0..20_000u64 {
            radio.advance_links(&mut links);
            let rec = radio.send(
                k,
                0,
                Channel::Global,
                Message::RowMoving { row: 1 },
                &pos,
                &mut rng,
                false,
            );
            lost.push(!rec.dropped.is_empty());
        }
        let rate = lost.iter().filter(|&&l| l).count() as f64 / lost.len() as f64;
        assert!((rate - 0.2).abs() < 0.05, "long-run loss {rate}");
        // Mean run of losses is 1 / p_exit = 25 steps, not 1.25 as
        // independent loss at the same rate would give.
        let runs = lost.windows(2).filter(|w| !w[0] && w[1]).count().max(1);
        let mean_run = lost.iter().filter(|&&l| l).count() as f64 / runs as f64;
        assert!(mean_run > 15.0, "mean burst {mean_run}");
    }

    #[test]
    fn jitter_reorders_and_duplicates_repeat() {
        let pos = vec![Vec2::ZERO, Vec2::new(1.0, 0.0)];
        let model = MediumModel {
            jitter_steps: 5,
            duplicate: 0.5,
            ..MediumModel::simple(0.2, 0.0, 1)
        };
        let mut radio = Radio::new(model, 2);
        let mut rng = stream(4, 0, Purpose::Radio);
        sends(&mut radio, &mut rng, &pos, 200);
        let mut inbox = vec![Vec::new(); 2];
        let mut order = Vec::new();
        for k in 0..300 {
            radio.deliver(k, &mut inbox);
            order.extend(inbox[1].iter().map(|e| match e.msg {
                Message::RowMoving { row } => row,
                _ => u32::MAX,
            }));
        }
        assert!(order.windows(2).any(|w| w[1] < w[0]), "never reordered");
        let copies = order.len() - 200;
        assert_eq!(copies as u64, radio.stats.duplicated);
        assert!((copies as f64 / 200.0 - 0.5).abs() < 0.1, "{copies}");
        let mut uniq = order.clone();
        uniq.sort_unstable();
        uniq.dedup();
        assert_eq!(uniq.len(), 200, "a message lost");
    }

    #[test]
    fn per_channel_loss() {
        let pos = vec![Vec2::ZERO, Vec2::new(0.1, 0.0)];
        let model = MediumModel {
            loss_global: 0.0,
            loss_local: 1.0,
            ..MediumModel::simple(0.2, 0.0, 1)
        };
        let mut radio = Radio::new(model, 2);
        let mut rng = stream(4, 0, Purpose::Radio);
        let g = radio.send(
            0,
            0,
            Channel::Global,
            Message::RowMoving { row: 1 },
            &pos,
            &mut rng,
            false,
        );
        let l = radio.send(
            0,
            0,
            Channel::Local,
            Message::RowMoving { row: 1 },
            &pos,
            &mut rng,
            false,
        );
        assert_eq!((g.queued.len(), l.dropped.len()), (1, 1));
    }
}
