//! The messages robots exchange, and their one codec.
//!
//! The names are the paper's (ROW_ROBOT_DONE, ROW_MOVING, CLAIM, OCCUPIED).
//! Every message crosses the radio inside an [`Envelope`]; [`Envelope::encode`]
//! and [`Envelope::decode`] are the only wire format, versioned by
//! [`PROTOCOL_VERSION`], and decoding is strict (unknown fields are errors).

use crate::geom::Vec2;
use serde::{Deserialize, Serialize};

/// Version of the wire format written by [`Envelope::encode`].
pub const PROTOCOL_VERSION: u32 = 15;

/// A robot's id: its index in reading order of the start grid.
pub type RobotId = u32;

/// Which side of the target area a row fills from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Rows with an odd number fill from the right (+x).
    Right,
    /// Rows with an even number fill from the left (-x).
    Left,
}

impl Side {
    /// The paper's rule: odd rows RIGHT, even rows LEFT (rows are 1-based).
    pub fn of_row(row: u32) -> Side {
        if row % 2 == 1 {
            Side::Right
        } else {
            Side::Left
        }
    }

    /// +1 for RIGHT, -1 for LEFT: the direction of "outward" along x.
    pub fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }
}

/// A radio channel (the paper: a global channel of unlimited range and a
/// local channel of limited range).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Channel {
    /// Reaches every robot.
    Global,
    /// Reaches robots within the local range.
    Local,
}

/// A protocol message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "SCREAMING_SNAKE_CASE", deny_unknown_fields)]
pub enum Message {
    /// Robot `robot` of row `row` has reached its target.
    RowRobotDone {
        /// 1-based row number.
        row: u32,
        /// The robot's id ("name" in the paper).
        robot: RobotId,
    },
    /// Every robot of row `row` is done: row `row + 2` may start.
    RowMoving {
        /// 1-based row number.
        row: u32,
    },
    /// `robot` reserves target `target` (an index into the target list).
    Claim {
        /// Claiming robot.
        robot: RobotId,
        /// Target index.
        target: u32,
    },
    /// `robot` of row `row` has reached its starting point (ours: the paper
    /// orders Phase 2 by arrival at the starting line but names no message
    /// for it; each robot counts these to learn its arrival order `o`).
    AtStart {
        /// 1-based row number.
        row: u32,
        /// The arriving robot.
        robot: RobotId,
    },
    /// `robot` has reached its staging point (ours; see RowAssignment::staging).
    Staged {
        /// The staged robot.
        robot: RobotId,
        /// Staging step reached, from 0.
        step: u32,
    },
    /// `robot` holds target `target`, standing at `pos`.
    Occupied {
        /// Holding robot.
        robot: RobotId,
        /// Target index.
        target: u32,
        /// The robot's estimate of where it stands, m.
        pos: Vec2,
    },
    /// A robot's whole protocol state, sent periodically (ours): it repeats
    /// everything the robot's event messages said, so a lost message is
    /// healed by the next heartbeat, and it feeds the failure detector.
    Heartbeat(std::sync::Arc<Heartbeat>),
    /// The lattice planner's one message (ours): `robot` has reached cell
    /// `index` of its path, so it has left every cell before it. Sent when
    /// it happens and repeated while the robot lives; newer facts about a
    /// robot supersede older ones, so loss and duplication are harmless.
    Reached {
        /// The robot.
        robot: RobotId,
        /// Index into its path.
        index: u32,
        /// A periodic repeat (counted as a heartbeat, not logged as an
        /// event) rather than the news itself.
        repeat: bool,
        /// It has given up: it will not move again (it waits on a robot
        /// that failed, or on one that gave up).
        stuck: bool,
        /// It will not turn on the spot again where it stands (it has
        /// turned toward its next leg, or needs no turn there).
        turned: bool,
        /// It has left cell `index`, driving straight on toward the next
        /// one (further along than `turned`): a robot following it along
        /// the same line may enter the cell behind it.
        #[serde(default)]
        left: bool,
        /// The plan the index is in: the number of robots the swarm had
        /// taken for crashed when it made that plan (0: the first plan,
        /// and then left out of the encoding).
        #[serde(default, skip_serializing_if = "is_zero")]
        epoch: u32,
    },
    /// The lattice planner's re-planning message (ours, [`Halted`]),
    /// boxed so that it does not make every message larger.
    Halted(std::sync::Arc<Halted>),
    /// What a lattice robot on a local-only radio has heard of others
    /// (ours, [`News`]): repeated with its REACHED, so that news travels
    /// on with the robots that heard it, not only while a chain of robots
    /// in range carries the message itself.
    News(std::sync::Arc<News>),
    /// A message flooded over the local channel (ours): `origin` sent it with
    /// its own sequence number `seq`; every robot hearing it for the first
    /// time hands it on while `ttl` lasts.
    Relay {
        /// The robot that first sent `msg`.
        origin: RobotId,
        /// `origin`'s sequence number for it.
        seq: u32,
        /// Hops left.
        ttl: u16,
        /// The message.
        msg: Box<Message>,
    },
}

/// Where a robot is in the protocol, as its heartbeat reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Progress {
    /// Stepping out of the target's lines.
    Staging,
    /// Waiting for its row's turn or its departure slot.
    Waiting,
    /// Driving to its starting point.
    ToStart,
    /// At its starting point.
    AtStart,
    /// Driving to its target (it has claimed it).
    ToTarget,
    /// Parked on its target.
    Done,
    /// Alive, but gave up: its way is blocked for good.
    Blocked,
}

/// The body of [`Message::Heartbeat`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heartbeat {
    /// Sender.
    pub robot: RobotId,
    /// Heartbeat number, from 0; a receiver ignores one older than the
    /// newest it has.
    pub seq: u32,
    /// Protocol phase.
    pub progress: Progress,
    /// Target it holds or drives to; `None` once blocked.
    pub target: Option<u32>,
    /// Its position estimate, m.
    pub pos: Vec2,
    /// Highest staging step reached, if any.
    pub staged: Option<u32>,
    /// It has sent ROW_MOVING for its row.
    pub row_moving: bool,
    /// It has nothing left to do by what it knows.
    pub settled: bool,
    /// Robots it has declared failed, ascending.
    pub failed: Vec<RobotId>,
    /// Gossip for the failure detector, so that a robot is suspected only
    /// when nobody has heard from it: for robots `heard_from`,
    /// `heard_from + 1`, ... (by id, modulo the roster's size), the newest
    /// heartbeat number it has of each, plus one (0: none yet). A small
    /// swarm's heartbeat carries every robot; a large one's a window of
    /// them that moves on with every heartbeat, so that a heartbeat's size
    /// does not grow with the swarm.
    pub heard: Vec<u32>,
    /// The id of the robot `heard[0]` is about.
    #[serde(default)]
    pub heard_from: u32,
    /// Its value of the swarm's agreed heartbeat-loss rate, in [0, 1]: the
    /// paper's consensus variable, from which the failure timeout is sized.
    pub loss: f64,
}

/// NEWS (ours): the furthest each of some robots was heard to have got
/// in plan `epoch`, as a REACHED of its own would say it (`Reached`: the
/// robot, its index, and whether it had turned or left there). Every
/// entry is something that robot announced, so a robot folds it in as if
/// it had heard it (H2: news only grows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct News {
    /// The plan the indices are in (REACHED's `epoch`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub epoch: u32,
    /// The robots heard of, by id.
    pub of: Vec<crate::lattice::Reached>,
}

/// The lattice planner's re-planning message (ours): `robot` stops
/// for a new plan that leaves out the robots in `failed` (sorted);
/// once `stopped`, it stands on lattice cell `cell` and sees robots at
/// `seen`. With `stays` it takes no part (it stopped between two
/// points of its path) and is an obstacle; with `pose` it stopped on its
/// way onto the lattice and takes part from there. Repeated while the
/// robot lives, like REACHED.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Halted {
    /// The robot.
    pub robot: RobotId,
    /// The robots the new plan leaves out, sorted.
    pub failed: Vec<RobotId>,
    /// The lattice cell it stands on; not yet `stopped`, with `room`,
    /// the cell it asks the robot standing there to leave for it.
    pub cell: (i32, i32),
    /// Where the robots it sees stand (itself too, when it stays),
    /// mm, sorted.
    pub seen: Vec<(i32, i32)>,
    /// It stays where it is: an obstacle, not a robot to plan for.
    pub stays: bool,
    /// Where its entry conditions put robots it takes for crashed, on
    /// cells of its path ahead, as if seen there, mm, sorted: a robot
    /// that sees all round such a point and no robot on it tells the
    /// planner it is none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ahead: Vec<(i32, i32)>,
    /// Stopped on its way onto the lattice, off every cell, or 3 to 6 cm
    /// off the point of its path it stopped on: where it stands, mm, and
    /// its heading, mrad. The new plan moves it onto the lattice from
    /// there. With `stays`: where it stands, an obstacle (since version
    /// 12).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<[i32; 3]>,
    /// Where it stood, on a cell's centre, before it backed off to make
    /// room for the robot ahead of it, mm: robots seen there before it
    /// left were this robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<(i32, i32)>,
    /// How far it heard each robot it takes for crashed get in the plan it
    /// drove, by that robot's REACHED: the robot, the index, and whether
    /// it had left the point of that index, sorted (since version 13).
    /// The robots that plan take the furthest any report has, and keep
    /// clear of that point, or of that leg, where no robot taking part
    /// sees it empty: a robot that crashed on its way onto the lattice may
    /// be seen by none, and be in no robot's entry conditions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heard: Vec<(RobotId, u32, bool)>,
    /// Of the robots of `heard` not heard to have left that point, those
    /// heard to have turned there toward their next leg, sorted (since
    /// version 14): they face along it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub turned: Vec<RobotId>,
    /// Stopped on its cell's centre, taking part: its heading, mrad (since
    /// version 15). Beside a robot that will not move again, too near it
    /// to turn there, it may leave only straight along that heading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub facing: Option<i32>,
    /// It stands still, and so does every robot it sees: `cell` and
    /// `seen` are final. Before, it only spreads `failed`.
    pub stopped: bool,
    /// Not yet stopped: it would back off onto `cell`, behind it (to make
    /// room for the robot ahead of it, or blocked ahead between two
    /// cells), but a robot stands there; the robot there that followed it
    /// makes room in turn (rule R2).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub room: bool,
    /// A periodic repeat rather than the news itself.
    pub repeat: bool,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

impl Message {
    /// The paper's name of the message kind.
    pub fn kind(&self) -> &'static str {
        match self {
            Message::RowRobotDone { .. } => "ROW_ROBOT_DONE",
            Message::RowMoving { .. } => "ROW_MOVING",
            Message::Claim { .. } => "CLAIM",
            Message::AtStart { .. } => "AT_START",
            Message::Staged { .. } => "STAGED",
            Message::Occupied { .. } => "OCCUPIED",
            Message::Heartbeat(_) => "HEARTBEAT",
            Message::Reached { .. } => "REACHED",
            Message::Halted(_) => "HALTED",
            Message::News(_) => "NEWS",
            Message::Relay { msg, .. } => msg.kind(),
        }
    }
}

/// A message with its sender and channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// Sender.
    pub from: RobotId,
    /// Channel it was sent on.
    pub channel: Channel,
    /// The message.
    pub msg: Message,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire {
    v: u32,
    #[serde(flatten)]
    env: WireEnv,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WireEnv {
    from: RobotId,
    channel: Channel,
    msg: Message,
}

/// Why bytes could not be decoded into an [`Envelope`].
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// Not a well-formed envelope.
    #[error("malformed envelope: {0}")]
    Malformed(String),
    /// Written by another protocol version.
    #[error("protocol version {got}, expected {PROTOCOL_VERSION}")]
    Version {
        /// Version found.
        got: u32,
    },
}

impl Envelope {
    /// Encodes as versioned JSON bytes.
    pub fn encode(&self) -> Vec<u8> {
        let w = Wire {
            v: PROTOCOL_VERSION,
            env: WireEnv {
                from: self.from,
                channel: self.channel,
                msg: self.msg.clone(),
            },
        };
        // Serialising plain data with no maps keyed by non-strings cannot fail.
        serde_json::to_vec(&w).unwrap_or_default()
    }

    /// Decodes bytes written by [`Envelope::encode`], rejecting anything else.
    pub fn decode(bytes: &[u8]) -> Result<Envelope, DecodeError> {
        #[derive(Deserialize)]
        struct Version {
            v: u32,
        }
        let v: Version =
            serde_json::from_slice(bytes).map_err(|e| DecodeError::Malformed(e.to_string()))?;
        if v.v != PROTOCOL_VERSION {
            return Err(DecodeError::Version { got: v.v });
        }
        let w: Wire =
            serde_json::from_slice(bytes).map_err(|e| DecodeError::Malformed(e.to_string()))?;
        Ok(Envelope {
            from: w.env.from,
            channel: w.env.channel,
            msg: w.env.msg,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_every_kind() {
        let msgs = [
            Message::RowRobotDone { row: 3, robot: 7 },
            Message::RowMoving { row: 1 },
            Message::Claim {
                robot: 2,
                target: 9,
            },
            Message::Occupied {
                robot: 2,
                target: 9,
                pos: Vec2::new(0.5, -1.25),
            },
            Message::AtStart { row: 2, robot: 5 },
            Message::Staged { robot: 5, step: 1 },
            Message::Heartbeat(std::sync::Arc::new(Heartbeat {
                robot: 3,
                seq: 17,
                progress: Progress::ToTarget,
                target: Some(4),
                pos: Vec2::new(1.0, 2.0),
                staged: None,
                row_moving: false,
                settled: false,
                failed: vec![1, 8],
                heard: vec![0, 4, 18],
                heard_from: 2,
                loss: 0.125,
            })),
            Message::Relay {
                origin: 7,
                seq: 3,
                ttl: 30,
                msg: Box::new(Message::RowMoving { row: 2 }),
            },
            Message::Reached {
                robot: 3,
                index: 5,
                repeat: false,
                stuck: false,
                turned: true,
                left: false,
                epoch: 2,
            },
            Message::Halted(std::sync::Arc::new(Halted {
                robot: 6,
                failed: vec![2, 9],
                cell: (3, -4),
                seen: vec![(-70, -1408), (250, 0)],
                stays: false,
                ahead: vec![(-69, -2500)],
                pose: None,
                left: None,
                heard: vec![(2, 1, true), (9, 4, false)],
                turned: vec![9],
                facing: Some(3139),
                stopped: true,
                room: false,
                repeat: true,
            })),
            Message::Halted(std::sync::Arc::new(Halted {
                robot: 12,
                failed: vec![0],
                cell: (1, -4),
                seen: vec![(-630, -1372)],
                stays: false,
                ahead: Vec::new(),
                pose: Some([-573, -1880, -1570]),
                left: Some((-570, -1625)),
                heard: Vec::new(),
                turned: Vec::new(),
                facing: None,
                stopped: true,
                room: false,
                repeat: false,
            })),
        ];
        for m in msgs {
            let e = Envelope {
                from: 4,
                channel: Channel::Global,
                msg: m,
            };
            assert_eq!(Envelope::decode(&e.encode()).unwrap(), e);
        }
    }

    #[test]
    fn strict_decode() {
        assert!(Envelope::decode(b"not json").is_err());
        assert!(matches!(
            Envelope::decode(
                br#"{"v":1,"from":1,"channel":"global","msg":{"type":"ROW_MOVING","row":1}}"#
            ),
            Err(DecodeError::Version { got: 1 })
        ));
        let v = PROTOCOL_VERSION;
        let with = |msg: &str| {
            format!(r#"{{"v":{v},"from":1,"channel":"global","msg":{msg}}}"#).into_bytes()
        };
        assert!(Envelope::decode(&with(r#"{"type":"ROW_MOVING","row":1,"x":0}"#)).is_err());
        assert!(Envelope::decode(&with(r#"{"type":"HELLO"}"#)).is_err());
        assert!(Envelope::decode(&with(r#"{"type":"ROW_MOVING","row":1}"#)).is_ok());
    }
}
