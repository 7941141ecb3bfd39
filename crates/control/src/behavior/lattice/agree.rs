//! Agreeing on a new plan after a crash, as a pure state machine: which
//! robots one robot takes for crashed, the HALTED reports it has heard, and
//! when every robot still taking part has said where it stopped, for the
//! same set (rules R1, R2, R4 and R5 of docs/lattice.md, "Crashes"). The
//! controller ([`super::LatticeRobot`], `replan.rs`) and the exhaustive
//! model check (`control/tests/replan_model.rs`) drive this same code;
//! where a robot stops, what it sees and the plan itself stay with the
//! controller.
//!
//! The set only grows. A robot that learns of a robot it did not take for
//! crashed stops for a new round, says so, and reports again once it
//! stands. It plans once it has a report for exactly its own set from
//! every robot not in the set (its own included), so every robot that
//! plans for one set plans from the same reports; the plan's epoch is the
//! set's size, and news of another epoch is never folded in.

use std::collections::{BTreeMap, BTreeSet};
use swarmform_core::{Halted, LatticeCell, RobotId};

/// One robot's HALTED report: where it stopped, for which set.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct Report {
    /// The robots it takes for crashed, sorted.
    pub failed: Vec<RobotId>,
    /// The cell it stands on.
    pub cell: LatticeCell,
    /// Where it sees robots, mm.
    pub seen: Vec<(i32, i32)>,
    /// It stays where it is, an obstacle.
    pub stays: bool,
    /// Where its entry conditions put crashed robots, mm.
    pub ahead: Vec<(i32, i32)>,
    /// Where it stands off the lattice, mm, and its heading, mrad.
    pub pose: Option<[i32; 3]>,
    /// The cell it backed off from to make room, mm.
    pub left: Option<(i32, i32)>,
    /// How far it heard each robot it takes for crashed get: the robot,
    /// the index, and whether it had left that point.
    pub heard: Vec<(RobotId, u32, bool)>,
    /// Of those not heard to have left that point, the robots heard to
    /// have turned there.
    pub turned: Vec<RobotId>,
    /// On its cell, taking part: its heading, mrad.
    pub facing: Option<i32>,
}

impl Report {
    fn of(msg: &Halted) -> Report {
        Report {
            failed: msg.failed.clone(),
            cell: msg.cell,
            seen: msg.seen.clone(),
            stays: msg.stays,
            ahead: msg.ahead.clone(),
            pose: msg.pose,
            left: msg.left,
            heard: msg.heard.clone(),
            turned: msg.turned.clone(),
            facing: msg.facing,
        }
    }
}

/// One round: stopped for the current set.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
struct Round {
    /// Its own report for the current set, once made.
    mine: Option<Report>,
    /// The newest report heard from each robot.
    heard: BTreeMap<RobotId, Report>,
    /// Something changed since the last look for agreement.
    dirty: bool,
}

/// What taking robots for crashed did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Taken {
    /// It is in the set itself: the others plan without it, and it must
    /// never move again.
    Itself,
    /// The set grew: it stops for a new round (and says so).
    Grew,
    /// It knew them all.
    Known,
}

/// One robot's side of agreeing on new plans.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Agreement {
    me: RobotId,
    swarm: u32,
    failed: BTreeSet<RobotId>,
    /// The epoch of the plan it drives: the size of the set it was made
    /// for (0: the first plan).
    epoch: u32,
    /// Stopped for a new plan.
    round: Option<Round>,
}

impl Agreement {
    /// Robot `me` of a swarm of `swarm`, driving the first plan.
    pub fn new(me: RobotId, swarm: u32) -> Agreement {
        Agreement {
            me,
            swarm,
            failed: BTreeSet::new(),
            epoch: 0,
            round: None,
        }
    }

    /// The robots it takes for crashed.
    pub fn failed(&self) -> &BTreeSet<RobotId> {
        &self.failed
    }

    /// The epoch of the plan it drives.
    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// Whether it is stopped for a new plan.
    pub fn halted(&self) -> bool {
        self.round.is_some()
    }

    /// Whether it has reported for the current set.
    pub fn reported(&self) -> bool {
        self.round.as_ref().is_some_and(|r| r.mine.is_some())
    }

    /// Whether it reported that it stays where it stopped.
    pub fn stays(&self) -> bool {
        self.round
            .as_ref()
            .and_then(|r| r.mine.as_ref())
            .is_some_and(|m| m.stays)
    }

    /// Takes `crashed` for crashed too.
    pub fn take_for_crashed(&mut self, crashed: &[RobotId]) -> Taken {
        let before = self.failed.len();
        self.failed.extend(crashed.iter().copied());
        if self.failed.contains(&self.me) {
            self.round = None;
            return Taken::Itself;
        }
        if self.failed.len() == before {
            return Taken::Known;
        }
        // A new round: it reports again, for the larger set; what it
        // heard for the smaller one stays until replaced.
        let round = self.round.get_or_insert_with(Round::default);
        round.mine = None;
        round.dirty = true;
        Taken::Grew
    }

    /// Whether `msg` takes robots for crashed that it does not.
    pub fn news_in(&self, msg: &Halted) -> bool {
        msg.failed.iter().any(|r| !self.failed.contains(r))
    }

    /// Folds in a HALTED (after [`Agreement::take_for_crashed`] of its
    /// set, where [`Agreement::news_in`]): a report, if it says where its
    /// robot stopped and this robot is stopped too.
    pub fn hear(&mut self, msg: &Halted) {
        if !msg.stopped {
            return;
        }
        if let Some(round) = &mut self.round {
            round.heard.insert(msg.robot, Report::of(msg));
            round.dirty = true;
        }
    }

    /// Its HALTED saying it stopped for the current set, spreading the set
    /// and, with `room`, asking the robot standing on that cell to leave it
    /// (not yet a report).
    pub fn announce(&self, room: Option<LatticeCell>) -> Halted {
        Halted {
            robot: self.me,
            failed: self.failed.iter().copied().collect(),
            cell: room.unwrap_or((0, 0)),
            seen: Vec::new(),
            stays: false,
            ahead: Vec::new(),
            pose: None,
            left: None,
            heard: Vec::new(),
            turned: Vec::new(),
            facing: None,
            stopped: false,
            room: room.is_some(),
            repeat: false,
        }
    }

    /// Reports where it stopped, for the current set (its `failed` is
    /// replaced by the set): the HALTED to send. Nothing while not stopped.
    pub fn report(&mut self, mut report: Report) -> Option<Halted> {
        let round = self.round.as_mut()?;
        report.failed = self.failed.iter().copied().collect();
        let msg = Halted {
            robot: self.me,
            failed: report.failed.clone(),
            cell: report.cell,
            seen: report.seen.clone(),
            stays: report.stays,
            ahead: report.ahead.clone(),
            pose: report.pose,
            left: report.left,
            heard: report.heard.clone(),
            turned: report.turned.clone(),
            facing: report.facing,
            stopped: true,
            room: false,
            repeat: false,
        };
        round.mine = Some(report);
        round.dirty = true;
        Some(msg)
    }

    /// Whether a report from `robot` for the current set is still missing.
    fn lacks(&self, round: &Round, robot: RobotId) -> bool {
        round
            .heard
            .get(&robot)
            .is_none_or(|rep| !rep.failed.iter().eq(self.failed.iter()))
    }

    /// The robots, not taken for crashed, it still lacks a report for the
    /// current set from (none while not stopped).
    pub fn awaiting(&self) -> Vec<RobotId> {
        let Some(round) = &self.round else {
            return Vec::new();
        };
        (0..self.swarm as RobotId)
            .filter(|&r| r != self.me && !self.failed.contains(&r))
            .filter(|&r| self.lacks(round, r))
            .collect()
    }

    /// Once it has reported, not staying, and holds a report for the
    /// current set from every robot not in it: those reports, its own
    /// included, by id. Looks only when something changed since the last
    /// look.
    pub fn agreed(&mut self) -> Option<Vec<(RobotId, Report)>> {
        let round = self.round.as_mut()?;
        if !std::mem::take(&mut round.dirty) {
            return None;
        }
        let round = self.round.as_ref()?;
        let mine = round.mine.as_ref().filter(|m| !m.stays)?;
        let mut out = Vec::new();
        for r in (0..self.swarm as RobotId).filter(|r| !self.failed.contains(r)) {
            let rep = if r == self.me {
                mine
            } else if self.lacks(round, r) {
                return None;
            } else {
                round.heard.get(&r)?
            };
            out.push((r, rep.clone()));
        }
        Some(out)
    }

    /// Drives the plan made for the current set from now on.
    pub fn adopt(&mut self) {
        self.epoch = self.failed.len() as u32;
        self.round = None;
    }
}
