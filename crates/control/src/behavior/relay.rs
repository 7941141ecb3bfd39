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
                (
                    Channel::Local,
                    Message::Relay {
                        origin: self.id,
                        seq,
                        ttl: self.ttl,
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
