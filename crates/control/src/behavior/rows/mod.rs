//! The paper's distributed part of "Row-Based Formation with Distributed
//! Completion Tracking", run by each robot on its own, hardened against lost
//! messages and dead robots.
//!
//! A robot knows only its [`RowAssignment`] (from the centralised plan), what
//! its own sensors say and what it has received. Everything it learns of the
//! others comes through messages: ROW_ROBOT_DONE fills
//! `completed_robots[n]`, ROW_MOVING(n - 2) sets `can_my_row_move`, the last
//! robot of a row re-checks completion every second and sends ROW_MOVING once
//! (`row_start_broadcast`), CLAIM reserves a target and OCCUPIED announces a
//! parked robot. See `docs/protocol.md` for the mapping to the paper.
//!
//! Recovery (ours, `docs/protocol.md`, "Faults"): every robot repeats its
//! whole state in a HEARTBEAT every [`HEARTBEAT_PERIOD_S`], so a lost event
//! message is healed; a robot nobody has had news of for the failure
//! timeout is declared failed, and a robot declared failed stops for good
//! (eviction). The timeout is sized from the swarm's heartbeat-loss rate,
//! on which the robots agree with the paper's consensus update
//! ([`crate::consensus`]); failed and blocked robots count
//! as finished for their row; a robot whose way is blocked by a failed or
//! blocked robot gives up; parked robots move inward along their line into a
//! target a failed robot left; and every robot reports when, by what it
//! knows, nobody has anything left to do.

mod backoff;
mod detector;
mod hear;
mod heartbeat;
mod protocol;
mod recovery;
pub mod rules;
#[cfg(test)]
mod tests;
mod trim;

pub use backoff::{BACK_OFF_AFTER_S, BACK_OFF_M, BACK_OFF_MAX};
pub use detector::{
    fail_timeout, heartbeat_period, DETECTOR_WARMUP_S, FAIL_TIMEOUT_MIN_S, FALSE_SUSPICION_P,
    GOSSIP_WINDOW, HEARTBEAT_PERIOD_S, LOCAL_EVIDENCE_S, LOSS_MEMORY, PRIOR_LOSS,
    STRANDED_TIMEOUT_S, SWARM_HEARTBEATS_PER_S,
};
pub use protocol::{
    ALIGN_ALLOWANCE_S, DEPART_SLACK_S, DEPART_STAGGER_S, ROUTE_TOLERANCE_FACTOR,
    SETTLE_RADIUS_FACTOR, STAGE_SQUARE_UP_RAD, STAGE_TOLERANCE_FACTOR,
};
pub use recovery::{BLOCK_CLEARANCE_M, DETOUR_CELLS, GUARD_GIVE_UP_S, PROGRESS_TIMEOUT_S};
pub use trim::{TRIM_FIXES, TRIM_MAX, TRIM_TOLERANCE_FACTOR, TRIM_WITHIN_FACTOR};

use super::{Localizer, RobotConfig};
use crate::drive::guard::{guard, GUARD_AHEAD_M, GUARD_AHEAD_ROUTE_M};
use crate::drive::{AxisAligned, AxisOrder, Leg};
use crate::{Controller, Inputs, Outputs, Phase, Status, Twist};
use rules::Knows;
use std::cell::Cell;
use std::collections::{BTreeMap, BTreeSet};
use swarmform_core::paper::{COMPLETION_CHECK_PERIOD_S, DELAY_BASE_S, DELAY_STEP_S};
use swarmform_core::{
    Channel, Heartbeat, Message, Pose, Progress, RobotId, RowAssignment, Side, Vec2,
};

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Staging: stepping out of the target's lines, then waiting for every
    /// staged robot (ours).
    Staging {
        step: usize,
        arrived: bool,
        go_at: f64,
    },
    /// Waiting for `can_my_row_move`, then for the departure slot.
    Waiting { depart_at: Option<f64> },
    /// Phase 1, driving leg `leg` of the route.
    ToStart { leg: usize },
    /// Phase 2, at the starting point with arrival order `order`.
    AtStart { release_at: f64 },
    /// Phase 2, driving to the target (or, recovering, inward along its
    /// line to a target a failed robot left).
    ToTarget,
    /// Parked on the target.
    Done,
    /// Gave up: the way is blocked for good (ours).
    Blocked,
    /// Declared failed by the swarm: stopped and silent for good (ours).
    Evicted,
}

impl State {
    /// The phase it reports, in the one vocabulary of telemetry (and, via
    /// [`Phase::progress`], of heartbeats).
    fn phase(self) -> Phase {
        match self {
            State::Staging { .. } => Phase::Staging,
            State::Waiting { .. } => Phase::Waiting,
            State::ToStart { .. } => Phase::ToStart,
            State::AtStart { .. } => Phase::AtStart,
            State::ToTarget => Phase::ToTarget,
            State::Done => Phase::Done,
            State::Blocked => Phase::Blocked,
            State::Evicted => Phase::Evicted,
        }
    }
}

/// What the gossip of heartbeats knows of another robot, kept apart from
/// the rest of [`Peer`] and packed in four bytes, so that a heartbeat's
/// window of [`GOSSIP_WINDOW`] robots reads four cache lines: the newest
/// heartbeat number of it known to anyone this robot heard, plus one (0:
/// none; it goes up only when it has sent something new), and in the top
/// bit whether it is declared failed (by this robot or by anyone it
/// heard). No heartbeat number reaches the top bit: at two a second that
/// takes 34 years, and a larger one from the radio is ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Gossip(u32);

impl Gossip {
    const FAILED: u32 = 1 << 31;

    /// The newest heartbeat number known, plus one.
    fn seq(self) -> u32 {
        self.0 & !Self::FAILED
    }

    fn failed(self) -> bool {
        self.0 & Self::FAILED != 0
    }

    /// Whether `g` is newer than what is known of a live robot (a failed
    /// robot's word is above every heartbeat number).
    fn is_news(self, g: u32) -> bool {
        g < Self::FAILED && g > self.0
    }

    /// Takes `g` as the newest number known, if it is news.
    fn raise(&mut self, g: u32) {
        if self.is_news(g) {
            self.0 = g;
        }
    }

    /// Takes `g` as the newest number known if it is newer, failed or
    /// not.
    fn at_least(&mut self, g: u32) {
        let seq = self.seq().max(g.min(Self::FAILED - 1));
        self.0 = (self.0 & Self::FAILED) | seq;
    }

    fn fail(&mut self) {
        self.0 |= Self::FAILED;
    }
}

/// The facts a heartbeat carries that fill the robot's sets (claimed,
/// occupied, completed, staged, arrived; ROW_MOVING): phase, target,
/// staged step, row_moving. The sets only grow, so a heartbeat carrying
/// the same facts as the last one folded in adds nothing.
type Facts = (Progress, Option<u32>, Option<u32>, bool);

/// What a robot knows of another.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peer {
    /// Newest heartbeat number seen from it directly.
    seq: Option<u32>,
    /// The facts of the last heartbeat of it folded in.
    facts: Option<Facts>,
    /// Phase from its newest heartbeat.
    progress: Option<Progress>,
    /// Target from its newest heartbeat (its planned one until then).
    target: Option<u32>,
    /// Position from its newest heartbeat or OCCUPIED.
    pos: Option<Vec2>,
    /// Its newest heartbeat said it has nothing left to do.
    settled: bool,
    /// When it was last heard from, s: directly, or through gossip of a
    /// heartbeat number newer than any known.
    last_heard: f64,
    /// Its consensus value of the loss rate, from its newest heartbeat.
    loss: Option<f64>,
    /// A heartbeat of it came since the last consensus update.
    loss_fresh: bool,
}

/// One robot running the row protocol.
#[derive(Debug, Clone)]
pub struct RowRobot {
    cfg: RobotConfig,
    plan: RowAssignment,
    loc: Localizer,
    axis: AxisAligned,
    route_axis: AxisAligned,
    stage_axis: AxisAligned,
    estimate: Pose,
    state: State,
    started: bool,
    /// `completed_robots[n]`: robots known to have finished, by row.
    completed_robots: BTreeMap<u32, BTreeSet<RobotId>>,
    /// `can_my_row_move`.
    can_my_row_move: bool,
    /// `row_start_broadcast`.
    row_start_broadcast: bool,
    next_check: f64,
    /// Row-mates heard to have reached their starting points.
    arrived_before: BTreeSet<RobotId>,
    claimed: BTreeSet<u32>,
    occupied: BTreeSet<u32>,
    staged: BTreeMap<u32, BTreeSet<RobotId>>,
    /// Target held now (the plan's, until recovery moves the robot inward).
    target: u32,
    target_pos: Vec2,
    /// Every robot of the roster, by id (this one's own entry unused).
    peers: Vec<Peer>,
    /// What gossip knows of the same, by id.
    gossip: Vec<Gossip>,
    /// How many of `peers` are declared failed.
    failed_count: u32,
    /// How many of `peers` will not move again: failed, or blocked by
    /// their newest heartbeat.
    stopped_count: u32,
    /// No live peer was last heard before this, s: until the failure
    /// timeout has passed since, nobody can be silent for that long.
    oldest_heard: f64,
    /// The peer that last kept this robot from terminating, looked at
    /// first next time.
    blocker: Cell<usize>,
    /// The roster by row, for the coordination rules.
    rows: rules::Rows,
    /// The robots that take part in staging, by id.
    stagers: Vec<RobotId>,
    /// How many of `stagers`, in order, are known to have staged (or to
    /// never stage) the step in `.0`.
    staged_upto: (u32, usize),
    /// Every duration counted in heartbeats is this many times its
    /// nominal length: the heartbeat period over [`HEARTBEAT_PERIOD_S`]
    /// (1 in a swarm of up to 36).
    stretch: f64,
    /// Planned holder of each target.
    planned_holder: Vec<Option<RobotId>>,
    /// When the next heartbeat is due.
    beat: heartbeat::Beat,
    /// The progress watchdog and the guard's clock.
    watchdog: recovery::Watchdog,
    /// When each robot was first heard to have left its place.
    departed_seen: Vec<Option<f64>>,
    /// When anything last changed, by what this robot heard.
    last_news: f64,
    /// Time of the last step, s.
    now: f64,
    /// Settling: a small correction decided on a steady estimate is under
    /// way.
    correcting: bool,
    /// Settling: arrived along its target's line, squaring up on it.
    squaring: Option<Leg>,
    /// Settling: trimming on the target (rule 7).
    trim: trim::Trim,
    /// Trims made since it last arrived.
    trims: u32,
    /// Settling: backing off on the final approach (rule 8).
    backing: Option<backoff::Backing>,
    /// Back-offs made on this final approach.
    backoffs: u32,
    /// The way straight back was clear at the last step (rule 8).
    rear_clear: bool,
    /// At the last step the guard held it for robots beside its way
    /// alone (rule 8).
    held_beside: bool,
    /// Phase 1 waypoints still to drive (the plan's, until a detour).
    route: Vec<Vec2>,
    detours: u32,
    /// Heartbeat loss, measured and agreed.
    loss: detector::LossEstimate,
}

impl RowRobot {
    /// A robot with its share of the plan.
    pub fn new(cfg: RobotConfig, plan: RowAssignment) -> Self {
        let mut planned_holder = vec![None; plan.all_targets.len()];
        for (id, m) in plan.roster.iter().enumerate() {
            if let Some(h) = planned_holder.get_mut(m.target as usize) {
                *h = Some(id as RobotId);
            }
        }
        let period = heartbeat_period(plan.roster.len());
        let peers = plan
            .roster
            .iter()
            .map(|m| Peer {
                seq: None,
                facts: None,
                progress: None,
                target: Some(m.target),
                pos: None,
                settled: false,
                last_heard: 0.0,
                loss: None,
                loss_fresh: false,
            })
            .collect();
        let gossip = vec![Gossip(0); plan.roster.len()];
        RowRobot {
            loc: Localizer::new(&cfg),
            axis: axis_within(&cfg, 1.0, plan.cell),
            stage_axis: {
                let mut a = axis_within(&cfg, STAGE_TOLERANCE_FACTOR, plan.cell);
                if cfg.settle_fixes > 0 {
                    a.square_up = Some(STAGE_SQUARE_UP_RAD);
                }
                a
            },
            route_axis: axis_within(&cfg, ROUTE_TOLERANCE_FACTOR, plan.cell),
            estimate: cfg.initial,
            // Rows 1 and 2 have no row n - 2 to wait for.
            can_my_row_move: plan.row <= 2,
            state: if !plan.staging.is_empty() {
                State::Staging {
                    step: 0,
                    arrived: false,
                    go_at: 0.0,
                }
            } else {
                State::Waiting { depart_at: None }
            },
            started: false,
            completed_robots: BTreeMap::new(),
            row_start_broadcast: false,
            next_check: 0.0,
            arrived_before: BTreeSet::new(),
            claimed: BTreeSet::new(),
            occupied: BTreeSet::new(),
            staged: BTreeMap::new(),
            target: plan.target,
            target_pos: plan.target_pos,
            peers,
            gossip,
            failed_count: 0,
            stopped_count: 0,
            oldest_heard: 0.0,
            blocker: Cell::new(0),
            rows: rules::Rows::new(&plan.roster),
            stagers: (plan.roster.iter().enumerate())
                .filter(|(_, m)| m.stages)
                .map(|(j, _)| j as RobotId)
                .collect(),
            staged_upto: (0, 0),
            stretch: period / HEARTBEAT_PERIOD_S,
            planned_holder,
            beat: heartbeat::Beat::new(period),
            watchdog: recovery::Watchdog::default(),
            departed_seen: vec![None; plan.roster.len()],
            last_news: 0.0,
            now: 0.0,
            correcting: false,
            squaring: None,
            trim: trim::Trim::default(),
            trims: 0,
            backing: None,
            backoffs: 0,
            rear_clear: false,
            held_beside: false,
            route: plan.route.clone(),
            detours: 0,
            loss: detector::LossEstimate::prior(),
            cfg,
            plan,
        }
    }

    fn row_of(&self, id: RobotId) -> Option<u32> {
        self.plan.roster.get(id as usize).map(|m| m.row)
    }

    /// Declares robot `j` failed (final); returns whether that is news.
    fn declare_failed(&mut self, j: usize) -> bool {
        if self.gossip.get(j).is_none_or(|g| g.failed()) {
            return false;
        }
        let was = self.stopped(j);
        self.gossip[j].fail();
        self.failed_count += 1;
        self.stopped_count += u32::from(!was);
        true
    }

    /// Robot `j` will not move again: failed, or blocked by its newest
    /// heartbeat.
    fn stopped(&self, j: usize) -> bool {
        self.gossip.get(j).is_some_and(|g| g.failed())
            || self
                .peers
                .get(j)
                .is_some_and(|p| p.progress == Some(Progress::Blocked))
    }

    fn arrived(&self) -> bool {
        matches!(
            self.state,
            State::AtStart { .. } | State::ToTarget | State::Done
        )
    }
}

impl rules::Knows for RowRobot {
    fn done(&self, id: RobotId, row: u32) -> bool {
        self.completed_robots
            .get(&row)
            .is_some_and(|s| s.contains(&id))
    }

    fn failed(&self, id: RobotId) -> bool {
        self.gossip.get(id as usize).is_some_and(|g| g.failed())
    }

    fn blocked(&self, id: RobotId) -> bool {
        if id == self.cfg.id {
            return self.state == State::Blocked;
        }
        self.peers
            .get(id as usize)
            .is_some_and(|p| p.progress == Some(Progress::Blocked))
    }
}

/// The axis-aligned controller, Y first, to within `factor` epsilons;
/// with settling on, it holds its line aiming at most a cell ahead
/// (`docs/protocol.md`, settling rule 5).
fn axis_within(cfg: &RobotConfig, factor: f64, cell: f64) -> AxisAligned {
    let mut a = AxisAligned::new(&cfg.params, factor * cfg.epsilon, AxisOrder::YThenX);
    if cfg.settle_fixes > 0 {
        a.lookahead_cap = Some(cell);
    }
    a
}

impl Controller for RowRobot {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        if self.state == State::Evicted {
            return Outputs::default();
        }
        let now = inputs.now;
        self.now = now;
        self.estimate = self.loc.update(inputs);
        self.hear(inputs);
        self.detect_failures(now);
        if self.state == State::Evicted {
            return Outputs::default();
        }
        let mut out = Vec::new();
        if !self.started {
            self.started = true;
            // Phase 0, early check.
            if self.on_target() {
                self.finish(&mut out);
            }
        }
        // Row n - 2 can finish silently only with a failed robot.
        if !self.can_my_row_move && self.failed_count > 0 && self.row_before_finished_silently() {
            self.can_my_row_move = true;
        }
        self.recover(now);
        // Rule 8 looks only on the final approach.
        let approaching = self.state == State::ToTarget && self.loc.settling();
        self.rear_clear = approaching && backoff::rear_clear(self.estimate, inputs.neighbours);
        let cmd = self.advance(now, &mut out);
        // Legs that end in a corner, where the robot ahead may be turning in
        // place, keep a cell's distance; the last leg ends a cell behind the
        // robot ahead in a queue, and the final approach next to parked ones.
        let ahead = match self.state {
            State::ToStart { leg } if leg + 1 < self.route.len() => GUARD_AHEAD_ROUTE_M,
            _ => GUARD_AHEAD_M,
        };
        self.held_beside = self.state == State::ToTarget
            && self.loc.settling()
            && backoff::held_beside(self.estimate, cmd, inputs.neighbours);
        let (mut cmd, held) = guard(self.estimate, cmd, inputs.neighbours, ahead);
        if held && self.backing.is_some() {
            // Backing off beside a robot: never turn on the spot there.
            cmd = Twist::default();
        }
        self.watch(now, held);
        self.heartbeat(now, &mut out);
        Outputs {
            cmd: if self.state == State::Blocked {
                Twist::default()
            } else {
                cmd
            },
            outbox: out,
        }
    }

    fn status(&self) -> Status {
        Status {
            id: self.cfg.id,
            // A robot still trimming on its target has not finished.
            phase: match self.state {
                State::Done if !self.trimmed() => Phase::ToTarget,
                st => st.phase(),
            },
            estimate: self.estimate,
            target: Some(self.target_pos),
            row: Some(self.plan.row),
            avoid: Default::default(),
            terminated: self.terminated(),
            known_failed: self.failed_count,
            guard_holds: self.watchdog.guard_holds,
            detours: self.detours,
            agreed_loss: Some(self.loss.agreed),
            fail_timeout_s: Some(self.fail_timeout()),
        }
    }
}
