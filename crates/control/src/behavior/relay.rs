//! Multi-hop relay over the local channel (ours), for `radio.global = false`.
//!
//! Every message the wrapped behaviour sends goes out on the local channel
//! as a [`Message::Relay`] with the sender as origin and its own sequence
//! number. A robot hearing a relay for the first time hands the inner
//! message to its behaviour (as if the origin had sent it) and floods it on
//! while hops are left; copies it has already seen are dropped. The
//! behaviour under it is unchanged: it still "broadcasts", and reads its
//! inbox as before.

use crate::{Controller, Inputs, Outputs, Status};
use std::collections::BTreeMap;
use swarmform_core::{Channel, Envelope, Message, RobotId};

/// How many sequence numbers behind the newest one of an origin are still
/// told apart; anything older counts as seen (a flood is over by then).
const WINDOW: u32 = 128;

/// Hops a NEWS takes (lattice rule N): every robot that hears one hands
/// what it says on in its own, so flooding it as far as the other messages
/// would only multiply it. On lattice.toml at 0.3 m, 100 seeds: one hop,
/// 86 runs complete; two, 91; four, 90; flooded (64), 90, with 1.4 times
/// the messages and 1.5 times the wall time of two hops at 0.5 m.
pub const NEWS_TTL: u16 = 2;

/// Which of one origin's sequence numbers have been seen.
#[derive(Debug, Clone, Default)]
struct Seen {
    newest: Option<u32>,
    /// Bit k: `newest - k` has been seen.
    bits: u128,
}

impl Seen {
    /// Marks `seq`; returns whether it is new.
    fn insert(&mut self, seq: u32) -> bool {
        match self.newest {
            None => {
                self.newest = Some(seq);
                self.bits = 1;
                true
            }
            Some(n) if seq > n => {
                let shift = seq - n;
                self.bits = if shift >= WINDOW {
                    0
                } else {
                    self.bits << shift
                };
                self.bits |= 1;
                self.newest = Some(seq);
                true
            }
            Some(n) => {
                let k = n - seq;
                if k >= WINDOW || self.bits & (1u128 << k) != 0 {
                    false
                } else {
                    self.bits |= 1u128 << k;
                    true
                }
            }
        }
    }
}

/// A behaviour whose messages are flooded over the local channel.
pub struct Relaying {
    inner: Box<dyn Controller>,
    id: RobotId,
    ttl: u16,
    next_seq: u32,
    seen: BTreeMap<RobotId, Seen>,
    inbox: Vec<Envelope>,
    /// Relays handed on so far.
    pub forwarded: u64,
    /// Copies dropped as already seen.
    pub duplicates: u64,
}

impl Relaying {
    /// Wraps `inner` (robot `id`); floods last `ttl` hops.
    pub fn new(inner: Box<dyn Controller>, id: RobotId, ttl: u16) -> Self {
        Relaying {
            inner,
            id,
            ttl: ttl.max(1),
            next_seq: 0,
            seen: BTreeMap::new(),
            inbox: Vec::new(),
            forwarded: 0,
            duplicates: 0,
        }
    }
}

impl Controller for Relaying {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        self.inbox.clear();
        let mut forward = Vec::new();
        for env in inputs.inbox {
            match &env.msg {
                Message::Relay {
                    origin,
                    seq,
                    ttl,
                    msg,
                } => {
                    if *origin == self.id || !self.seen.entry(*origin).or_default().insert(*seq) {
                        self.duplicates += 1;
                        continue;
                    }
                    self.inbox.push(Envelope {
                        from: *origin,
                        channel: Channel::Local,
                        msg: (**msg).clone(),
                    });
                    if *ttl > 1 {
                        self.forwarded += 1;
                        forward.push((
                            Channel::Local,
                            Message::Relay {
                                origin: *origin,
                                seq: *seq,
                                ttl: ttl - 1,
                                msg: msg.clone(),
                            },
                        ));
                    }
                }
                _ => self.inbox.push(env.clone()),
            }
        }
        let mut out = self.inner.step(&Inputs {
            inbox: &self.inbox,
            ..*inputs
        });
        let own = std::mem::take(&mut out.outbox);
        out.outbox = own
            .into_iter()
            .map(|(_, msg)| {
                let seq = self.next_seq;
                self.next_seq += 1;
                let ttl = if matches!(msg, Message::News(_)) {
                    NEWS_TTL.min(self.ttl)
                } else {
                    self.ttl
                };
                (
                    Channel::Local,
                    Message::Relay {
                        origin: self.id,
                        seq,
                        ttl,
                        msg: Box::new(msg),
                    },
                )
            })
            .chain(forward)
            .collect();
        out
    }

    fn status(&self) -> Status {
        self.inner.status()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Phase, Sensors};
    use swarmform_core::Pose;

    /// Sends one ROW_MOVING at its first step; remembers what it hears.
    struct Talker {
        id: RobotId,
        sent: bool,
        heard: Vec<(RobotId, Message)>,
    }

    impl Controller for Talker {
        fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
            self.heard
                .extend(inputs.inbox.iter().map(|e| (e.from, e.msg.clone())));
            let mut out = Outputs::default();
            if !self.sent {
                self.sent = true;
                out.outbox
                    .push((Channel::Global, Message::RowMoving { row: self.id }));
            }
            out
        }

        fn status(&self) -> Status {
            Status {
                id: self.id,
                phase: Phase::Waiting,
                estimate: Pose::default(),
                target: None,
                row: Some(self.heard.len() as u32),
                avoid: Default::default(),
                terminated: false,
                known_failed: 0,
                guard_holds: 0,
                detours: 0,
                agreed_loss: None,
                fail_timeout_s: None,
            }
        }
    }

    #[test]
    fn floods_along_a_chain_once_each() {
        // 0 - 1 - 2 in a line: 0 and 2 are out of each other's range.
        let mut robots: Vec<Relaying> = (0..3)
            .map(|id| {
                Relaying::new(
                    Box::new(Talker {
                        id,
                        sent: false,
                        heard: Vec::new(),
                    }),
                    id,
                    8,
                )
            })
            .collect();
        let links = [vec![1usize], vec![0, 2], vec![1]];
        let mut inboxes: Vec<Vec<Envelope>> = vec![Vec::new(); 3];
        for step in 0..6 {
            let mut next: Vec<Vec<Envelope>> = vec![Vec::new(); 3];
            for (i, r) in robots.iter_mut().enumerate() {
                let out = r.step(&Inputs {
                    now: step as f64 * 0.02,
                    dt: 0.02,
                    sensors: Sensors::default(),
                    inbox: &inboxes[i],
                    neighbours: &[],
                });
                for (channel, msg) in out.outbox {
                    assert_eq!(channel, Channel::Local);
                    for &j in &links[i] {
                        // Every delivery twice: duplicates must be dropped.
                        for _ in 0..2 {
                            next[j].push(Envelope {
                                from: i as RobotId,
                                channel,
                                msg: msg.clone(),
                            });
                        }
                    }
                }
            }
            inboxes = next;
        }
        // Each robot heard each of the other two exactly once, as from its
        // origin, unwrapped.
        for (i, r) in robots.iter().enumerate() {
            assert_eq!(r.status().row, Some(2), "robot {i}");
            assert!(r.duplicates > 0);
        }
        assert!(
            robots[1].forwarded >= 2,
            "the middle robot relays both ends"
        );
    }

    /// Sends what it is given, once.
    struct Sends(Vec<Message>, Talker);

    impl Controller for Sends {
        fn step(&mut self, _: &Inputs<'_>) -> Outputs {
            Outputs {
                outbox: self.0.drain(..).map(|m| (Channel::Global, m)).collect(),
                ..Outputs::default()
            }
        }

        fn status(&self) -> Status {
            self.1.status()
        }
    }

    #[test]
    fn news_goes_two_hops_and_everything_else_as_far_as_the_scenario_says() {
        let news = Message::News(std::sync::Arc::new(swarmform_core::News {
            epoch: 0,
            of: Vec::new(),
        }));
        let talker = Talker {
            id: 0,
            sent: true,
            heard: Vec::new(),
        };
        let inner = Sends(vec![news, Message::RowMoving { row: 1 }], talker);
        let mut r = Relaying::new(Box::new(inner), 0, 64);
        let out = r.step(&Inputs {
            now: 0.0,
            dt: 0.02,
            sensors: Sensors::default(),
            inbox: &[],
            neighbours: &[],
        });
        let ttls: Vec<(&str, u16)> = out
            .outbox
            .iter()
            .filter_map(|(_, m)| match m {
                Message::Relay { ttl, msg, .. } => Some((msg.kind(), *ttl)),
                _ => None,
            })
            .collect();
        assert_eq!(ttls, [("NEWS", NEWS_TTL), ("ROW_MOVING", 64)]);
    }

    #[test]
    fn seen_window_tells_new_from_repeated() {
        let mut s = Seen::default();
        assert!(s.insert(5));
        assert!(!s.insert(5));
        assert!(s.insert(3), "older but unseen");
        assert!(!s.insert(3));
        assert!(s.insert(200));
        assert!(!s.insert(5), "beyond the window counts as seen");
        assert!(s.insert(199));
        assert!(!s.insert(200));
    }
}
