//! Re-planning around crashed robots (ours, docs/lattice.md, "Crashes").
//!
//! A robot that its next moves depend on and that has been silent for the
//! failure timeout is taken for crashed, and the robot stops: on the cell
//! it stands on, or, driving on through cells it holds, on the first of
//! them it can stop on, so it never enters a cell it does not hold (or,
//! blocked ahead, back on the cell it reached). It says so at once
//! (HALTED), with the robots it takes for crashed; every robot that hears
//! of a crashed robot it did not know of stops in turn and adds it to its
//! own set (the set only grows). Standing on its cell, with every robot it
//! sees settled, it says where it stands and where it sees robots. A
//! robot that has heard that, for exactly its own set, from every robot
//! not in the set plans anew from those messages alone: the robots on
//! their cells, and as obstacles every robot seen away from all of their
//! cells (the crashed robots, and those that stay). Every robot that
//! plans builds the same request, so all get the same plan, and each
//! drives its part of it under the new epoch (the size of the set):
//! news of another epoch's plan is never mixed in. A robot silent while
//! the others wait for its HALTED is taken for crashed too, and the swarm
//! stops again for the larger set. A robot that stopped on its way onto
//! the lattice, where its path has it stand, says where it stands and
//! which way it faces, and the new plan moves it onto the lattice from
//! there; one that stopped between two points of its path takes no part:
//! it stays, and its cells are obstacles.

use super::agree::{Agreement, Report, Taken};
use super::hearing::{Hearing, Mark};
use super::track::Track;
use super::LatticeRobot;
use crate::drive::guard::GUARD_RANGE_M;
use crate::{Neighbour, Twist};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use swarmform_core::{
    metres, millimetres, Channel, Halted, LatticeAssignment, LatticeCell, Message, Replan,
    ReplanRequest, ReplanRobot, RobotId, Stage, Vec2,
};

/// A robot seen this close to the centre of the cell a robot taking part
/// stands on is that robot, m: parked robots stand within a centimetre
/// or two of their cells' centres, and two robots never closer than
/// 0.138 m.
pub const SAME_ROBOT_M: f64 = 0.06;

/// A robot still not standing on a cell this long after it stopped for a
/// new plan stays where it is and takes no part, s: one in a train behind
/// a robot that crashed between two cells may find neither the cell ahead
/// nor the one behind free. The swarm waits this long and
/// [`SETTLED_OFF_CELL_S`] for such robots before it plans (10 s and 15 s
/// until 2026-12-24: each crash row of docs/results.md ended 0.8 to 5 s
/// later on average). Shorter gives up sooner on a robot only stalled
/// between two cells: with 5 s, robot 4 of paper-faults.toml, stalled
/// from 10 s to 30 s, and the three robots held behind it stayed (seed 69
/// with TSWAP's paths).
pub const STOP_TIMEOUT_S: f64 = 7.0;

pub use crate::behavior::STANDING_SPEED;

/// A robot seen off every cell's centre is taken for one that will not
/// move again only once it has stood where it stands this long since the
/// robot seeing it stopped, s: longer than a robot takes to back off onto
/// its cell or to give up doing so ([`STOP_TIMEOUT_S`]), with room for the
/// news of the stop to reach it late. Before, it may be a robot still on
/// its way, and where it was seen would be out of date.
pub const SETTLED_OFF_CELL_S: f64 = STOP_TIMEOUT_S + 3.0;

/// How far a robot seen standing may seem to move and still count as
/// standing where it stood, m (the two estimates' noise).
pub const SAME_PLACE_M: f64 = 0.01;

/// How long a halted robot still between two points of its path, held
/// there short of the point it stops on, must not have moved a
/// centimetre to count as standing where it is, s.
pub const HELD_STILL_S: f64 = 2.0;

/// Stopped for a new plan.
#[derive(Debug, Clone)]
pub(super) struct Halt {
    /// The index of the path it stops on.
    pub(super) at: usize,
    /// When it stopped, s.
    since: f64,
    /// When it stopped, on both of its hearing's clocks.
    since_mark: Mark,
    /// When next to look for robots silent too long, s.
    next_check: f64,
    /// Where each robot it sees stands, and since when, s.
    pub(super) standing: Vec<(Vec2, f64)>,
    /// The cell it backed off from to make room, if it did.
    pub(super) left: Option<Vec2>,
    /// The cell it asked the robot standing there to leave for it
    /// (HALTED's `room`), if it did.
    pub(super) asks: Option<LatticeCell>,
    /// The robots heard asking for room, with the cell each asks for.
    pub(super) asked: BTreeMap<RobotId, LatticeCell>,
    /// Where it stood over the last [`HELD_STILL_S`].
    track: Track,
}

/// A lattice robot's re-planning state.
#[derive(Debug, Clone)]
pub(super) struct Replanning {
    /// The planner, if it was handed one; without it a robot that waits in
    /// vain gives up.
    pub planner: Option<Arc<dyn Replan>>,
    /// Robots taken for crashed, the epoch of the plan driven, and the
    /// reports heard while stopped.
    pub agree: Agreement,
    /// When each robot was last heard from, and how well it hears them.
    pub hearing: Hearing,
    /// Stopped for a new plan.
    pub halt: Option<Halt>,
    /// Its newest HALTED, repeated with its REACHED while it lives.
    pub last: Option<Message>,
    /// When next to look for silent robots on its way, s.
    pub next_check: f64,
    /// How far each robot was heard to have got in the plan it drives,
    /// by its REACHED: where a crashed robot no robot sees may be.
    pub furthest: BTreeMap<RobotId, (u32, Stage)>,
    /// The plan it drives, once it has re-planned: every robot's share,
    /// with the robots in its order (before: the first plan, whose paths
    /// the planner holds).
    pub plans: Option<(Vec<RobotId>, Arc<Vec<LatticeAssignment>>)>,
}

impl Replanning {
    /// Re-planning with `planner` in a swarm of `swarm` robots.
    pub fn new(planner: Option<Arc<dyn Replan>>, me: RobotId, swarm: u32) -> Replanning {
        Replanning {
            planner: planner.filter(|_| swarm > 0),
            agree: Agreement::new(me, swarm),
            hearing: Hearing::new(swarm),
            halt: None,
            last: None,
            next_check: 0.0,
            furthest: BTreeMap::new(),
            plans: None,
        }
    }

    /// Whether it stays where it stopped, taking no part in the plan.
    pub fn stays(&self) -> bool {
        self.agree.stays()
    }

    /// The robots it takes for crashed.
    pub fn failed(&self) -> &BTreeSet<RobotId> {
        self.agree.failed()
    }

    /// The epoch of the plan it drives.
    pub fn epoch(&self) -> u32 {
        self.agree.epoch()
    }

    /// `robot` was heard from at `now`.
    pub fn heard_from(&mut self, robot: RobotId, now: f64) {
        self.hearing.heard_from(robot, now);
    }

    /// Advances its hearing's clocks to `now`: robot `me`, repeating
    /// every `every` seconds, judges how well it hears only with a
    /// planner (on the global channel, where every robot is heard).
    pub fn tick(&mut self, now: f64, every: f64, me: RobotId) {
        let judge = self.planner.is_some();
        self.hearing
            .tick(now, every, me, self.agree.failed(), judge);
    }
}

impl LatticeRobot {
    /// Takes `crashed` for crashed: stops for a new plan (or, taken for
    /// crashed itself, gives up). Nothing changes if it knew them all and
    /// is stopped already.
    pub(super) fn halt_for(&mut self, now: f64, crashed: &[RobotId]) {
        match self.rp.agree.take_for_crashed(crashed) {
            Taken::Itself => {
                // The others plan without it: it must not move again.
                self.rp.halt = None;
                self.stuck = true;
            }
            Taken::Known => {}
            Taken::Grew => {
                self.failed = self.rp.failed().len() as u32;
                // Spread the news at once: robots that wait on none of the
                // crashed robots stop only when told.
                self.announce_halt(None);
                match &mut self.rp.halt {
                    // It reports again, for the larger set, and asks again
                    // for room if it needs it.
                    Some(h) => h.asks = None,
                    None => {
                        let at = self.stop_index();
                        self.rp.halt = Some(Halt {
                            at,
                            since: now,
                            since_mark: self.rp.hearing.mark(),
                            next_check: now,
                            standing: Vec::new(),
                            left: None,
                            asks: None,
                            asked: BTreeMap::new(),
                            track: Track::default(),
                        });
                    }
                }
            }
        }
    }

    /// Sends, at once and then with every repeat, a HALTED that is not
    /// yet `stopped`: the robots it takes for crashed, and with `room` the
    /// cell behind it that it asks the robot standing there to leave.
    pub(super) fn announce_halt(&mut self, room: Option<LatticeCell>) {
        self.rp.last = Some(Message::Halted(Arc::new(self.rp.agree.announce(room))));
        self.halt_news = true;
    }

    /// With a planner: every robot its next moves depend on (the robots
    /// named in the conditions of the cells it holds and the next one, and
    /// of turning where it stands) that has been silent for the failure
    /// timeout, checked once a repeat period. A robot it follows into a
    /// cell may have crashed between two cells, in its way, with every
    /// condition met: silence, not a wait, tells it so.
    pub(super) fn silent_on_the_way(&mut self, now: f64) -> Vec<RobotId> {
        if self.rp.planner.is_none() || now < self.rp.next_check {
            return Vec::new();
        }
        self.rp.next_check = now + self.repeat_every;
        let timeout = self.fail_timeout();
        let from = self.hold.reached() as usize;
        let to = (self.hold.holds_to() as usize + 1).min(self.plan.after.len().saturating_sub(1));
        let mut out: Vec<RobotId> = self
            .plan
            .after
            .get(from.min(to)..=to)
            .unwrap_or_default()
            .iter()
            .chain(self.plan.turn_after.get(from))
            .flatten()
            .map(|w| w.robot)
            .filter(|&r| r != self.cfg.id)
            .filter(|&r| self.rp.hearing.silent(r, now, timeout, None))
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Folds in a HALTED.
    pub(super) fn hear_halted(&mut self, now: f64, msg: &Halted) {
        if self.rp.planner.is_none() {
            return;
        }
        self.rp.heard_from(msg.robot, now);
        if self.rp.agree.news_in(msg) {
            self.halt_for(now, &msg.failed);
        }
        if !msg.stopped {
            if let Some(h) = &mut self.rp.halt {
                if msg.room && msg.failed.iter().eq(self.rp.agree.failed().iter()) {
                    h.asked.insert(msg.robot, msg.cell);
                }
            }
            return;
        }
        self.rp.agree.hear(msg);
    }

    /// One step stopped for a new plan: the command, and whether there is
    /// news to announce. Called only while halted.
    pub(super) fn halted_step(&mut self, now: f64, neighbours: &[Neighbour]) -> (Twist, bool) {
        let Some(at) = self.rp.halt.as_ref().map(|h| h.at) else {
            return (Twist::default(), false);
        };
        let mut news = false;
        loop {
            let k = self.hold.reached() as usize + 1;
            if k > at || !self.hold.may_enter(k) || !self.passed(k) {
                break;
            }
            news |= self.hold.arrive().is_some();
        }
        let at = self.make_room(now, neighbours).unwrap_or(at);
        let cmd = self.stop_on(at, neighbours);
        let standing = self.parked && self.run.is_none();
        let still = self.neighbours_settled(now, neighbours);
        let (reported, since) = self
            .rp
            .halt
            .as_ref()
            .map_or((true, now), |h| (self.rp.agree.reported(), h.since));
        let stuck_between = now - since > STOP_TIMEOUT_S;
        // Held where it is (short of its point behind a robot it keeps its
        // gap from), it stands there.
        let p = self.estimate.p;
        let held = self.rp.halt.as_mut().is_some_and(|h| h.track.held(now, p));
        if (standing || stuck_between) && still && !reported {
            self.report(neighbours, !standing, held);
        }
        if self.rp.stays() {
            return (Twist::default(), news);
        }
        self.time_out_silent(now);
        if self.rp.halt.is_some() {
            self.replan_if_agreed(now);
        }
        (cmd, news)
    }

    /// One step of a robot that gave up held short for good (G2) while
    /// the swarm stops for a new plan: once every robot it sees stands, it
    /// says it stays where it is (the others wait for its report, as for
    /// every robot they do not take for crashed), and takes no part.
    pub(super) fn stuck_step(&mut self, now: f64, neighbours: &[Neighbour]) {
        if self.rp.halt.is_none() || self.rp.agree.reported() {
            return;
        }
        if self.neighbours_settled(now, neighbours) {
            self.report(neighbours, true, false);
        }
    }

    /// Says it has stopped (HALTED), for its current set; `between`: not
    /// on a cell, so it stays, unless `held` there, still, within
    /// `SAME_ROBOT_M` of the point of its path it stops on.
    fn report(&mut self, neighbours: &[Neighbour], between: bool, held: bool) {
        let Some(planner) = self.rp.planner.clone() else {
            return;
        };
        let Some(at) = self.rp.halt.as_ref().map(|h| h.at) else {
            return;
        };
        let spot = self.plan.path[at];
        let cell = planner.cell_of(spot);
        let here = self.estimate.p;
        let on_spot = spot.dist(here) <= 0.5 * SAME_ROBOT_M;
        // That near, it stands on it, even while it still settles there
        // (after a report for a smaller set, an estimate that wandered
        // while it stood may start a correction of a centimetre or two).
        let between = between && !on_spot;
        // Standing where its path has it stop on its way onto the lattice
        // (off every cell's centre), it takes part from where it stands;
        // so does one standing off the point it stops on by more than that
        // but within SAME_ROBOT_M (its line shifted from a robot beside it,
        // which crashed there): the new plan moves it onto the lattice.
        let near_spot = !on_spot && spot.dist(here) <= SAME_ROBOT_M;
        let onto = !self.stuck
            && ((!between && (near_spot || (on_spot && planner.centre(cell).dist(spot) > 1e-6)))
                || (between && held));
        // Held still between two points of its path, far from both (the
        // robot ahead of it crashed, and so did the one behind it): it
        // takes part from where it stands, on the cell nearest it.
        let cell = if between && !near_spot {
            planner.cell_of(here)
        } else {
            cell
        };
        // Between two points of its path, or not on its cell after all
        // (stopped short behind a robot): it stays. One that stays says
        // where it stands too: an obstacle wherever it is, even where a
        // robot that made room stood before (`left`).
        // One that gave up held short for good (G2) stays wherever it is.
        let stays = self.stuck
            || (!onto && (between || !on_spot || planner.centre(cell).dist(spot) > 1e-6));
        let pose = (onto || stays).then(|| {
            let (x, y) = millimetres(here);
            [x, y, (self.estimate.theta * 1e3).round() as i32]
        });
        let facing = (pose.is_none()).then(|| (self.estimate.theta * 1e3).round() as i32);
        let mut seen: Vec<(i32, i32)> = neighbours
            .iter()
            .map(|n| millimetres(here + n.rel_pos))
            .collect();
        if stays {
            seen.push(millimetres(here));
        }
        seen.sort_unstable();
        seen.dedup();
        let mut ahead: Vec<(i32, i32)> =
            self.crashed_ahead().into_iter().map(millimetres).collect();
        ahead.sort_unstable();
        ahead.dedup();
        let left = self.rp.halt.as_ref().and_then(|h| h.left).map(millimetres);
        let failed = self.rp.failed();
        let heard = (self.rp.furthest.iter())
            .filter(|(r, _)| failed.contains(r))
            .map(|(&r, &(index, stage))| (r, index, stage == Stage::Left))
            .collect();
        let turned = (self.rp.furthest.iter())
            .filter(|(r, &(_, stage))| failed.contains(r) && stage == Stage::Turned)
            .map(|(&r, _)| r)
            .collect();
        let report = Report {
            failed: Vec::new(),
            cell,
            seen,
            stays,
            ahead,
            pose,
            left,
            heard,
            turned,
            facing,
        };
        if let Some(msg) = self.rp.agree.report(report) {
            self.rp.last = Some(Message::Halted(Arc::new(msg)));
            self.halt_news = true;
        }
    }

    /// Takes for crashed every robot it still lacks a HALTED from that
    /// has been silent for the failure timeout since it stopped.
    fn time_out_silent(&mut self, now: f64) {
        let timeout = self.fail_timeout();
        let every = self.repeat_every;
        let Some(h) = &mut self.rp.halt else {
            return;
        };
        if now < h.next_check {
            return;
        }
        h.next_check = now + every;
        let since = h.since_mark;
        let hearing = &self.rp.hearing;
        let silent: Vec<RobotId> = self
            .rp
            .agree
            .awaiting()
            .into_iter()
            .filter(|&r| hearing.silent(r, now, timeout, Some(since)))
            .collect();
        if !silent.is_empty() {
            self.halt_for(now, &silent);
        }
    }

    /// Plans anew once every robot not taken for crashed has said it has
    /// stopped for the same set; drives its part from then on.
    fn replan_if_agreed(&mut self, now: f64) {
        let Some(reports) = self.rp.agree.agreed() else {
            return;
        };
        let Some(planner) = self.rp.planner.clone() else {
            return;
        };
        let mut robots = Vec::new();
        let mut others = Vec::new();
        let mut left = Vec::new();
        let mut ahead = Vec::new();
        // The furthest any robot heard each crashed robot get.
        let mut heard: BTreeMap<RobotId, (u32, Stage)> = BTreeMap::new();
        // Where each robot taking part stands, and the robots it sees.
        let mut lookouts: Vec<(Vec2, Vec<Vec2>)> = Vec::new();
        // Where the robots that stay stand, in their own words.
        let mut staying = Vec::new();
        for (r, rep) in reports {
            if rep.stays {
                staying.extend(rep.pose.map(|[x, y, _]| (x, y)));
            } else {
                let robot = ReplanRobot {
                    robot: r,
                    cell: rep.cell,
                    pose: rep.pose,
                    facing: rep.facing,
                };
                let seen = rep.seen.iter().map(|&q| metres(q)).collect();
                lookouts.push((robot.at(|c| planner.centre(c)), seen));
                robots.push(robot);
            }
            left.extend(rep.left);
            ahead.extend(rep.ahead);
            for &(robot, index, gone) in &rep.heard {
                let stage = if gone {
                    Stage::Left
                } else if rep.turned.contains(&robot) {
                    Stage::Turned
                } else {
                    Stage::Reached
                };
                let e = heard.entry(robot).or_insert((index, stage));
                *e = (*e).max((index, stage));
            }
            others.extend(rep.seen);
        }
        let ahead = seen_ahead(ahead, &lookouts, self.plan.cell);
        others.extend(ahead);
        let driving = self.crashed_driving(&heard);
        let heard = self.crashed_as_heard(&heard);
        let heard = unseen(heard, &lookouts, self.plan.cell);
        others.extend(heard);
        // Robots seen where robots taking part stand, or stood before they
        // made room, are those robots.
        let mut centres: Vec<Vec2> = robots.iter().map(|r| r.at(|c| planner.centre(c))).collect();
        centres.extend(left.iter().map(|&q| metres(q)));
        others.retain(|&q| centres.iter().all(|c| c.dist(metres(q)) >= SAME_ROBOT_M));
        others.extend(staying);
        others.sort_unstable();
        others.dedup();
        let request = ReplanRequest {
            robots,
            others,
            driving,
        };
        let me = request.robots.iter().position(|r| r.robot == self.cfg.id);
        match (planner.replan(&request), me) {
            (Ok(plans), Some(i)) => match plans.get(i) {
                Some(a) => {
                    let a = a.clone();
                    let ids = request.robots.iter().map(|r| r.robot).collect();
                    self.rp.plans = Some((ids, plans));
                    self.adopt(now, a)
                }
                None => self.stuck = true,
            },
            // No plan (a robot seen standing where targets are, leaving
            // too few of them): it gives up, as every robot does.
            // No plan (a robot that will not move again stands on two
            // targets, leaving fewer than robots): it gives up, as every
            // robot does.
            _ => self.stuck = true,
        }
    }

    /// Drives `plan` from now on, under the current epoch.
    fn adopt(&mut self, now: f64, plan: swarmform_core::LatticeAssignment) {
        self.hold =
            super::hold::Holding::new(self.cfg.id, plan.after.clone(), plan.turn_after.clone());
        self.plan = plan;
        self.rp.agree.adopt();
        self.rp.furthest.clear();
        self.rp.halt = None;
        self.heard.clear();
        self.run = None;
        self.parked = false;
        self.held_short.clear();
        self.axis.reset();
        self.next_repeat = now;
    }

    /// Its newest HALTED as a repeat, if it has sent one.
    pub(super) fn halted_repeat(&self) -> Option<(Channel, Message)> {
        match &self.rp.last {
            Some(Message::Halted(h)) => Some((
                Channel::Global,
                Message::Halted(Arc::new(Halted {
                    repeat: true,
                    ..(**h).clone()
                })),
            )),
            _ => None,
        }
    }
}

/// Of the points where crashed robots may stand by the news heard of them
/// ([`LatticeRobot::crashed_as_heard`]), mm, those no robot taking part
/// stands within a `cell` of: nearer, no robot fits between them, and it
/// sees any robot standing there, which it reports where it sees it.
pub(super) fn unseen(
    points: Vec<Vec2>,
    lookouts: &[(Vec2, Vec<Vec2>)],
    cell: f64,
) -> Vec<(i32, i32)> {
    (points.into_iter())
        .filter(|&q| lookouts.iter().all(|(at, _)| at.dist(q) > cell))
        .map(millimetres)
        .collect()
}

/// Of the points where robots' entry conditions put crashed robots (HALTED's
/// `ahead`), those no robot taking part contradicts. A crashed robot put on
/// a cell ahead is on its way there, within a `cell` of it; a robot taking
/// part that stands near enough the point to see all round it (its range
/// sensor's reach, less the estimates' noise and that cell), and sees no
/// robot on it, tells that the crashed robot is not there: it stands
/// elsewhere on its way, where that robot sees it, and reports it.
/// `lookouts`: where each robot taking part stands, and where it sees
/// robots, m.
pub(super) fn seen_ahead(
    ahead: Vec<(i32, i32)>,
    lookouts: &[(Vec2, Vec<Vec2>)],
    cell: f64,
) -> Vec<(i32, i32)> {
    let all_round = GUARD_RANGE_M - SAME_ROBOT_M - cell;
    ahead
        .into_iter()
        .filter(|&q| {
            let q = metres(q);
            !lookouts.iter().any(|(at, seen)| {
                at.dist(q) <= all_round && seen.iter().all(|s| s.dist(q) >= SAME_ROBOT_M)
            })
        })
        .collect()
}
