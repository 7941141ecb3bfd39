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

use super::{Localizer, RobotConfig};
use crate::drive::guard::{guard, GUARD_AHEAD_M, GUARD_AHEAD_ROUTE_M};
use crate::drive::{AxisAligned, AxisOrder, Leg};
use crate::{Controller, Inputs, Outputs, Phase, Status, Twist};
use std::collections::{BTreeMap, BTreeSet};
use swarmform_core::paper::{COMPLETION_CHECK_PERIOD_S, DELAY_BASE_S, DELAY_STEP_S};
use swarmform_core::{
    Channel, Heartbeat, Message, Pose, Progress, RobotId, RowAssignment, Side, Vec2,
};

/// Seconds between departures of consecutive robots of one row (ours). The
/// paper staggers only the final approach (Phase 2); robots that leave the
/// start formation together along one line and turn the same corner need the
/// same: at 0.25 m spacing the next robot reaches the corner while the one
/// ahead is still turning. We reuse the paper's 3 s.
pub const DEPART_STAGGER_S: f64 = DELAY_STEP_S;

/// Waypoints of Phase 1 are reached within this many epsilons (ours). Only
/// the target needs the paper's epsilon; holding a corner to epsilon / 2 with
/// the complementary filter's 3.7 cm jitter made robots dither there for
/// seconds while the next robot caught up.
pub const ROUTE_TOLERANCE_FACTOR: f64 = 2.0;

/// Time a departing robot is given to turn along its first leg, s (ours):
/// a quarter turn under the Burger's limits takes about 1.2 s.
pub const ALIGN_ALLOWANCE_S: f64 = 1.5;

/// Staging waypoints are reached within this many epsilons (ours): 0.4
/// epsilon leaves each axis within 1 cm.
pub const STAGE_TOLERANCE_FACTOR: f64 = 0.4;

/// Seconds between heartbeats (ours).
pub const HEARTBEAT_PERIOD_S: f64 = 0.5;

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

/// A robot held by the proximity guard this long without a break gives up
/// as blocked, s (ours): twice the failure timeout at 50 % loss, so a robot
/// held by one that died is normally told first.
pub const GUARD_GIVE_UP_S: f64 = 30.0;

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

/// A robot whose lane is blocked by a failed or blocked robot takes a lane
/// this many cells further out (ours): two cells clear the guard's 0.30 m.
pub const DETOUR_CELLS: f64 = 2.0;

/// A driving robot that has come no closer to its goal (by a cm) for this
/// long gives up, s (ours): nothing else ends a robot pinned against
/// another or dithering short of its target.
pub const PROGRESS_TIMEOUT_S: f64 = 30.0;

/// With only the local channel, a robot heard this recently vouches for
/// the radio reaching where it stands, s (ours).
pub const LOCAL_EVIDENCE_S: f64 = 2.0;

/// Slack on the departure spacing, s (ours): a robot may start turning
/// to leave once the robot of the slot before has been heard to leave at
/// least `DEPART_STAGGER_S - ALIGN_ALLOWANCE_S - DEPART_SLACK_S` ago, so it
/// drives off at least 2.9 s after it, however late the news came.
pub const DEPART_SLACK_S: f64 = 0.1;

/// A failed or blocked robot closer than this to what is left of a robot's
/// route blocks it, m (ours): the proximity guard's corridor, less a cm for
/// the estimates.
pub const BLOCK_CLEARANCE_M: f64 = 0.19;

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

/// What a robot knows of another.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peer {
    /// When it was last heard from, s.
    last_heard: f64,
    /// Newest heartbeat number seen from it directly.
    seq: Option<u32>,
    /// Newest heartbeat number of it known to anyone this robot heard, plus
    /// one (0: none): it goes up only when it has sent something new.
    gossip: u32,
    /// Phase from its newest heartbeat.
    progress: Option<Progress>,
    /// Target from its newest heartbeat (its planned one until then).
    target: Option<u32>,
    /// Position from its newest heartbeat or OCCUPIED.
    pos: Option<Vec2>,
    /// Its newest heartbeat said it has nothing left to do.
    settled: bool,
    /// Declared failed (by this robot or by anyone it heard).
    failed: bool,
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
    /// The others, by id (empty without a roster).
    peers: Vec<Peer>,
    /// Planned holder of each target.
    planned_holder: Vec<Option<RobotId>>,
    heartbeat_seq: u32,
    next_heartbeat: f64,
    /// Since when the proximity guard has held the robot without a break.
    held_since: Option<f64>,
    guard_holds: u64,
    /// When each robot was first heard to have left its place.
    departed_seen: Vec<Option<f64>>,
    /// Phase in the last heartbeat sent.
    last_progress: Option<Progress>,
    /// When anything last changed, by what this robot heard.
    last_news: f64,
    /// Time of the last step, s.
    now: f64,
    /// The goal being driven to, the closest it has come, and when.
    progress: Option<(Vec2, f64, f64)>,
    /// Phase 1 waypoints still to drive (the plan's, until a detour).
    route: Vec<Vec2>,
    detours: u32,
    /// Own measurement of heartbeat loss: heartbeats missed and received,
    /// each with memory [`LOSS_MEMORY`] per period.
    missed: f64,
    received: f64,
    /// The measurement folded into the consensus at the last update.
    measured_loss: f64,
    /// This robot's consensus value of the swarm's heartbeat-loss rate.
    agreed_loss: f64,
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
        let peers = plan
            .roster
            .iter()
            .map(|m| Peer {
                last_heard: 0.0,
                seq: None,
                gossip: 0,
                progress: None,
                target: Some(m.target),
                pos: None,
                settled: false,
                failed: false,
                loss: None,
                loss_fresh: false,
            })
            .collect();
        RowRobot {
            loc: Localizer::new(&cfg),
            axis: AxisAligned::new(&cfg.params, cfg.epsilon, AxisOrder::YThenX),
            stage_axis: AxisAligned::new(
                &cfg.params,
                STAGE_TOLERANCE_FACTOR * cfg.epsilon,
                AxisOrder::YThenX,
            ),
            route_axis: AxisAligned::new(
                &cfg.params,
                ROUTE_TOLERANCE_FACTOR * cfg.epsilon,
                AxisOrder::YThenX,
            ),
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
            planned_holder,
            heartbeat_seq: 0,
            next_heartbeat: 0.0,
            held_since: None,
            guard_holds: 0,
            departed_seen: vec![None; plan.roster.len()],
            last_progress: None,
            last_news: 0.0,
            now: 0.0,
            progress: None,
            route: plan.route.clone(),
            detours: 0,
            missed: 0.0,
            received: 0.0,
            measured_loss: PRIOR_LOSS,
            agreed_loss: PRIOR_LOSS,
            cfg,
            plan,
        }
    }

    fn row_of(&self, id: RobotId) -> Option<u32> {
        self.plan.roster.get(id as usize).map(|m| m.row)
    }

    fn hear(&mut self, inputs: &Inputs<'_>) {
        let now = inputs.now;
        for env in inputs.inbox {
            if let Some(p) = self.peers.get_mut(env.from as usize) {
                if p.failed {
                    // Failure is final: a robot declared failed is ignored.
                    continue;
                }
                p.last_heard = now;
            }
            let left = match &env.msg {
                Message::AtStart { robot, .. } | Message::Claim { robot, .. } => Some(*robot),
                Message::Heartbeat(hb)
                    if matches!(
                        hb.progress,
                        Progress::ToStart | Progress::AtStart | Progress::ToTarget
                    ) =>
                {
                    Some(hb.robot)
                }
                _ => None,
            };
            if let Some(d) = left.and_then(|r| self.departed_seen.get_mut(r as usize)) {
                d.get_or_insert(now);
            }
            if !matches!(env.msg, Message::Heartbeat(_)) {
                self.last_news = now;
            }
            match &env.msg {
                Message::RowRobotDone { row, robot } => {
                    self.completed_robots
                        .entry(*row)
                        .or_default()
                        .insert(*robot);
                }
                Message::RowMoving { row } => {
                    if row + 2 == self.plan.row {
                        self.can_my_row_move = true;
                    }
                }
                Message::AtStart { row, robot } => {
                    if *row == self.plan.row && !self.arrived() {
                        self.arrived_before.insert(*robot);
                    }
                }
                Message::Claim { target, .. } => {
                    self.claimed.insert(*target);
                }
                Message::Occupied { robot, target, pos } => {
                    self.occupied.insert(*target);
                    if let Some(p) = self.peers.get_mut(*robot as usize) {
                        p.pos = Some(*pos);
                    }
                }
                Message::Staged { robot, step } => {
                    self.staged.entry(*step).or_default().insert(*robot);
                }
                Message::Heartbeat(hb) => {
                    if self.hear_heartbeat(hb) {
                        self.last_news = now;
                    }
                }
                // Relays are unwrapped by `Relaying` before they get here.
                Message::Relay { .. } => {}
            }
        }
    }

    /// Folds a heartbeat in: everything its sender's event messages said,
    /// and what it knows of failures. Returns whether it told anything new.
    fn hear_heartbeat(&mut self, hb: &Heartbeat) -> bool {
        let me = self.cfg.id;
        let timeout = self.fail_timeout();
        let mut news = false;
        for &f in &hb.failed {
            if f == me {
                self.state = State::Evicted;
            } else if let Some(p) = self.peers.get_mut(f as usize) {
                news |= !p.failed;
                p.failed = true;
            }
        }
        // Gossip: a heartbeat number newer than any known proves its robot
        // alive since this robot last had news of it.
        for (j, &g) in hb.heard.iter().enumerate() {
            if j == me as usize {
                continue;
            }
            if let Some(p) = self.peers.get_mut(j) {
                if !p.failed && g > p.gossip {
                    p.gossip = g;
                    p.last_heard = self.now;
                }
            }
        }
        let Some(row) = self.row_of(hb.robot) else {
            return news;
        };
        let Some(p) = self.peers.get_mut(hb.robot as usize) else {
            return news;
        };
        if p.seq.is_some_and(|s| s >= hb.seq) {
            return news;
        }
        // Heartbeat numbers skipped since the newest one were lost (or are
        // late, which counts the same for the detector). A silence longer
        // than the failure timeout is an absence (out of reach, a split
        // local radio), not loss: at the loss rate that sized the timeout
        // it has probability below FALSE_SUSPICION_P, so leaving it out
        // does not bias the estimate, and counting it would stretch the
        // timeout without end.
        let skipped = p.seq.map_or(0, |s| hb.seq - s - 1);
        let absence = f64::from(skipped) * HEARTBEAT_PERIOD_S > timeout;
        if !absence {
            self.missed += f64::from(skipped);
        }
        self.received += 1.0;
        if hb.loss.is_finite() {
            p.loss = Some(hb.loss.clamp(0.0, 1.0));
            p.loss_fresh = true;
        }
        news |= p.progress != Some(hb.progress) || p.target != hb.target;
        p.seq = Some(hb.seq);
        p.gossip = p.gossip.max(hb.seq + 1);
        p.progress = Some(hb.progress);
        p.target = hb.target;
        p.pos = Some(hb.pos);
        p.settled = hb.settled;
        if let Some(s) = hb.staged {
            for step in 0..=s {
                self.staged.entry(step).or_default().insert(hb.robot);
            }
        }
        let beyond = |q: Progress| hb.progress >= q && hb.progress != Progress::Blocked;
        if row == self.plan.row && beyond(Progress::AtStart) && !self.arrived() {
            self.arrived_before.insert(hb.robot);
        }
        if let (true, Some(t)) = (beyond(Progress::ToTarget), hb.target) {
            self.claimed.insert(t);
        }
        if hb.progress == Progress::Done {
            self.completed_robots
                .entry(row)
                .or_default()
                .insert(hb.robot);
            if let Some(t) = hb.target {
                self.occupied.insert(t);
            }
        }
        if hb.row_moving && row + 2 == self.plan.row {
            self.can_my_row_move = true;
        }
        news
    }

    fn arrived(&self) -> bool {
        matches!(
            self.state,
            State::AtStart { .. } | State::ToTarget | State::Done
        )
    }

    fn failed(&self, id: RobotId) -> bool {
        self.peers.get(id as usize).is_some_and(|p| p.failed)
    }

    fn blocked(&self, id: RobotId) -> bool {
        if id == self.cfg.id {
            return self.state == State::Blocked;
        }
        self.peers
            .get(id as usize)
            .is_some_and(|p| p.progress == Some(Progress::Blocked))
    }

    fn done(&self, id: RobotId, row: u32) -> bool {
        self.completed_robots
            .get(&row)
            .is_some_and(|s| s.contains(&id))
    }

    /// Done, failed or blocked: nothing more will come of it for its row.
    fn accounted(&self, id: RobotId, row: u32) -> bool {
        self.done(id, row) || self.failed(id) || self.blocked(id)
    }

    fn members(&self, row: u32) -> impl Iterator<Item = RobotId> + '_ {
        self.plan
            .roster
            .iter()
            .enumerate()
            .filter(move |(_, m)| m.row == row)
            .map(|(i, _)| i as RobotId)
    }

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
    fn detect_failures(&mut self, now: f64) {
        if self.peers.is_empty() || now < DETECTOR_WARMUP_S {
            return;
        }
        let timeout = self.fail_timeout();
        let me = self.cfg.id as usize;
        let range = self.cfg.radio_range;
        let recent = if range.is_some() {
            LOCAL_EVIDENCE_S
        } else {
            timeout
        };
        let pos = |j: usize, p: &Peer| p.pos.unwrap_or(self.plan.roster[j].start);
        let lively: Vec<Vec2> = self
            .peers
            .iter()
            .enumerate()
            .filter(|&(j, p)| j != me && !p.failed && now - p.last_heard <= recent)
            .map(|(j, p)| pos(j, p))
            .collect();
        let mine = self.estimate.p;
        let silent: Vec<usize> = self
            .peers
            .iter()
            .enumerate()
            .filter(|&(j, p)| j != me && !p.failed && now - p.last_heard > timeout)
            .filter(|&(j, p)| match range {
                None => !lively.is_empty(),
                Some(r) => {
                    // Only a parked or blocked robot cannot have moved on
                    // since it was last heard.
                    let still = matches!(p.progress, Some(Progress::Done | Progress::Blocked));
                    // A robot heard lately may have driven on since its
                    // last heartbeat: its reach is cut by how far it can go.
                    let reach = r - self.cfg.params.v_max * LOCAL_EVIDENCE_S;
                    let at = pos(j, p);
                    still
                        && (mine.dist(at) <= 0.9 * r || lively.iter().any(|&q| q.dist(at) <= reach))
                }
            })
            .map(|(j, _)| j)
            .collect();
        for j in silent {
            self.peers[j].failed = true;
            self.last_news = now;
        }
    }

    /// Positions of robots that will not move again and are not parked on
    /// targets out of everyone's way: failed ones and blocked ones.
    fn obstacles(&self) -> Vec<Vec2> {
        self.peers
            .iter()
            .enumerate()
            .filter(|&(j, p)| {
                j != self.cfg.id as usize && (p.failed || p.progress == Some(Progress::Blocked))
            })
            .filter_map(|(_, p)| p.pos)
            .collect()
    }

    /// What is left of the robot's way: from where it is through the
    /// remaining waypoints to its target.
    fn remaining_way(&self) -> Vec<Vec2> {
        let mut way = vec![self.estimate.p];
        match self.state {
            State::Waiting { .. } => way.extend(self.route.iter().copied()),
            State::ToStart { leg } => way.extend(self.route.iter().skip(leg).copied()),
            State::AtStart { .. } | State::ToTarget => {}
            _ => return Vec::new(),
        }
        way.push(self.target_pos);
        way
    }

    /// Whether a failed or blocked robot stands on what is left of the way.
    fn way_blocked(&self) -> bool {
        if !self
            .peers
            .iter()
            .any(|p| p.failed || p.progress == Some(Progress::Blocked))
        {
            return false;
        }
        let way = self.remaining_way();
        if way.len() < 2 {
            return false;
        }
        let obstacles = self.obstacles();
        way.windows(2).any(|seg| {
            obstacles
                .iter()
                .any(|&o| dist_to_segment(o, seg[0], seg[1]) < BLOCK_CLEARANCE_M)
        })
    }

    /// (ours) A way round a failed or blocked robot standing on the lane:
    /// the lane leg moved `DETOUR_CELLS` further out (with a side step onto
    /// it if the robot is on the lane already), if that way is clear.
    /// Returns the new remaining waypoints.
    fn detour(&self) -> Option<Vec<Vec2>> {
        let leg = match self.state {
            State::Waiting { .. } => 0,
            State::ToStart { leg } => leg,
            _ => return None,
        };
        // The lane leg: the vertical leg ending at waypoint k.
        let k = (1..self.route.len()).find(|&k| {
            (self.route[k].x - self.route[k - 1].x).abs() < 1e-9
                && (self.route[k].y - self.route[k - 1].y).abs() > 1e-9
        })?;
        if leg > k {
            return None;
        }
        let shift = Side::of_row(self.plan.row).sign() * DETOUR_CELLS * self.plan.cell;
        let lane = self.route[k].x + shift;
        let mut way: Vec<Vec2> = Vec::new();
        if leg == k {
            // On the lane: step sideways onto the new one first.
            way.push(Vec2::new(lane, self.estimate.p.y));
        }
        for (i, &w) in self.route.iter().enumerate().skip(leg) {
            way.push(if i == k || i + 1 == k {
                Vec2::new(lane, w.y)
            } else {
                w
            });
        }
        let obstacles = self.obstacles();
        let mut from = self.estimate.p;
        for &w in way.iter().chain(std::iter::once(&self.target_pos)) {
            if obstacles
                .iter()
                .any(|&o| dist_to_segment(o, from, w) < BLOCK_CLEARANCE_M)
            {
                return None;
            }
            from = w;
        }
        Some(way)
    }

    /// The target a robot holds now, by what this robot knows.
    fn holder_target(&self, id: RobotId) -> Option<u32> {
        if id == self.cfg.id {
            return (self.state != State::Blocked).then_some(self.target);
        }
        self.peers.get(id as usize).and_then(|p| p.target)
    }

    /// A target nobody holds: its robots are failed before reaching it,
    /// blocked, or have moved on.
    fn free(&self, t: u32) -> bool {
        (0..self.peers.len() as RobotId).all(|j| {
            if self.holder_target(j) != Some(t) {
                return true;
            }
            let parked = self
                .peers
                .get(j as usize)
                .is_some_and(|p| p.progress == Some(Progress::Done))
                || self.row_of(j).is_some_and(|r| self.done(j, r));
            j != self.cfg.id && self.failed(j) && !parked
        })
    }

    /// Recovery: the target next inward on this robot's line, if a failed
    /// robot left it and it belongs to the same side, with the way clear.
    fn hole_inward(&self) -> Option<u32> {
        if !self.peers.iter().any(|p| p.failed) {
            return None;
        }
        let side = Side::of_row(self.plan.row);
        let want = self.target_pos - Vec2::new(side.sign() * self.plan.cell, 0.0);
        let h = self
            .plan
            .all_targets
            .iter()
            .position(|&p| p.dist(want) < 1e-6 * self.plan.cell.max(1.0))? as u32;
        let planned = self.planned_holder.get(h as usize).copied().flatten()?;
        let planned_side = Side::of_row(self.row_of(planned)?);
        if planned_side != side || !self.free(h) {
            return None;
        }
        let to = self.plan.all_targets[h as usize];
        let clear = self
            .obstacles()
            .iter()
            .all(|&o| dist_to_segment(o, self.estimate.p, to) >= BLOCK_CLEARANCE_M);
        clear.then_some(h)
    }

    /// Nothing left to do, by what this robot knows.
    fn settled(&self) -> bool {
        match self.state {
            State::Evicted => true,
            State::Done | State::Blocked => {
                // The last robot's duty stays open while news may come;
                // once nothing has changed for the stranding timeout it
                // cannot complete (its row is cut off).
                let duty = self.plan.is_last
                    && !self.row_start_broadcast
                    && self.now - self.last_news <= STRANDED_TIMEOUT_S;
                !duty && (self.state == State::Blocked || self.hole_inward().is_none())
            }
            _ => false,
        }
    }

    /// Settled, and every other robot failed, settled, or out of reach
    /// (unheard for longer than the failure timeout without being
    /// declarable: a partition it cannot learn anything from).
    fn terminated(&self) -> bool {
        if self.state == State::Evicted {
            return true;
        }
        let timeout = self.fail_timeout();
        self.settled()
            && self.peers.iter().enumerate().all(|(j, p)| {
                j == self.cfg.id as usize
                    || p.failed
                    || p.settled
                    || self.now - p.last_heard > timeout
            })
    }

    /// The failure timeout: at the swarm's agreed loss rate, or at the
    /// loss this robot measures itself where that is higher (a robot in a
    /// bad spell of its own waits longer).
    fn fail_timeout(&self) -> f64 {
        fail_timeout(self.agreed_loss.max(self.measured_loss))
    }

    /// Step size of the loss consensus: the roster has `n` robots, so a
    /// robot has at most `n - 1` neighbours, one more term for its own
    /// measurement, and `1 / (n + 1)` is below the paper's `1 / d_max`.
    fn consensus_eps(&self) -> f64 {
        1.0 / (self.plan.roster.len() as f64 + 1.0)
    }

    /// One round of the paper's consensus update on the heartbeat-loss
    /// rate, once per heartbeat period: `x_i += eps * sum_j (x_j - x_i)`
    /// over the robots heard since the last round, with the robot's own
    /// measurement as one more neighbour, so every value stays a convex
    /// combination of measurements (in [0, 1]). Agreement matters because
    /// the first robot to time out declares for everyone.
    fn agree_on_loss(&mut self) {
        let total = self.missed + self.received;
        if total > 0.0 {
            self.measured_loss = self.missed / total;
        }
        self.missed *= LOSS_MEMORY;
        self.received *= LOSS_MEMORY;
        let eps = self.consensus_eps();
        let x = self.agreed_loss;
        let mut pull = self.measured_loss - x;
        for p in self.peers.iter_mut().filter(|p| p.loss_fresh) {
            p.loss_fresh = false;
            pull += p.loss.unwrap_or(x) - x;
        }
        self.agreed_loss = (x + eps * pull).clamp(0.0, 1.0);
    }

    /// Sends a heartbeat when one is due, and at once when the phase
    /// changes.
    fn heartbeat(&mut self, now: f64, out: &mut Vec<(Channel, Message)>) {
        let progress = match self.state {
            State::Staging { .. } => Progress::Staging,
            State::Waiting { .. } => Progress::Waiting,
            State::ToStart { .. } => Progress::ToStart,
            State::AtStart { .. } => Progress::AtStart,
            State::ToTarget => Progress::ToTarget,
            State::Done => Progress::Done,
            State::Blocked | State::Evicted => Progress::Blocked,
        };
        if now + 1e-9 < self.next_heartbeat && self.last_progress == Some(progress) {
            return;
        }
        if now + 1e-9 >= self.next_heartbeat {
            self.agree_on_loss();
        }
        self.next_heartbeat = now + HEARTBEAT_PERIOD_S;
        self.last_progress = Some(progress);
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
        let failed = self
            .peers
            .iter()
            .enumerate()
            .filter(|(_, p)| p.failed)
            .map(|(j, _)| j as RobotId)
            .collect();
        let me = self.cfg.id as usize;
        let heard = self
            .peers
            .iter()
            .enumerate()
            .map(|(j, p)| {
                if j == me {
                    self.heartbeat_seq + 1
                } else {
                    p.gossip
                }
            })
            .collect();
        out.push((
            Channel::Global,
            Message::Heartbeat(Box::new(Heartbeat {
                robot: self.cfg.id,
                seq: self.heartbeat_seq,
                progress,
                target: (self.state != State::Blocked).then_some(self.target),
                pos: self.estimate.p,
                staged,
                row_moving: self.row_start_broadcast,
                settled: self.settled(),
                failed,
                heard,
                loss: self.agreed_loss,
            })),
        ));
        self.heartbeat_seq += 1;
    }

    /// Phase 0: within epsilon of the assigned target already.
    fn on_target(&self) -> bool {
        self.estimate.p.dist(self.target_pos) <= self.cfg.epsilon
    }

    fn finish(&mut self, out: &mut Vec<(Channel, Message)>) {
        let id = self.cfg.id;
        out.push((
            Channel::Global,
            Message::Occupied {
                robot: id,
                target: self.target,
                pos: self.estimate.p,
            },
        ));
        out.push((
            Channel::Global,
            Message::RowRobotDone {
                row: self.plan.row,
                robot: id,
            },
        ));
        self.completed_robots
            .entry(self.plan.row)
            .or_default()
            .insert(id);
        self.occupied.insert(self.target);
        self.state = State::Done;
    }

    /// The last robot's periodic verification: every second after it is
    /// done, ROW_MOVING once the whole row is known to be done (a failed or
    /// blocked robot counts as finished, ours).
    fn verify_row(&mut self, now: f64, out: &mut Vec<(Channel, Message)>) {
        if !self.plan.is_last || self.row_start_broadcast || now + 1e-9 < self.next_check {
            return;
        }
        self.next_check = now + COMPLETION_CHECK_PERIOD_S;
        let row = self.plan.row;
        let done = if self.plan.roster.is_empty() {
            self.completed_robots.get(&row).map_or(0, BTreeSet::len)
        } else {
            self.members(row)
                .filter(|&j| self.accounted(j, row))
                .count()
        };
        if done >= self.plan.row_size {
            out.push((Channel::Global, Message::RowMoving { row }));
            self.row_start_broadcast = true;
        }
    }

    /// (ours) Row n - 2 finished without its last robot to say so: every
    /// robot of it is accounted for and the last one has failed.
    fn row_before_finished_silently(&self) -> bool {
        let Some(r) = self.plan.row.checked_sub(2).filter(|&r| r >= 1) else {
            return false;
        };
        let mut members = self.members(r).peekable();
        if members.peek().is_none() {
            return false;
        }
        let last_failed = self
            .plan
            .roster
            .iter()
            .enumerate()
            .any(|(j, m)| m.row == r && m.is_last && self.failed(j as RobotId));
        last_failed && self.members(r).all(|j| self.accounted(j, r))
    }

    /// (ours) The robot of the slot before in this row has been heard to
    /// leave long enough ago (or never will), so leaving now keeps the
    /// stagger however late the news of the row's release came.
    fn predecessor_clear(&self, now: f64) -> bool {
        let Some(slot) = self.plan.slot.checked_sub(1) else {
            return true;
        };
        let row = self.plan.row;
        let Some(j) = self
            .plan
            .roster
            .iter()
            .position(|m| m.row == row && m.slot == slot)
        else {
            return true;
        };
        let j = j as RobotId;
        if self.accounted(j, row) {
            return true;
        }
        self.departed_seen[j as usize].is_some_and(|t| {
            now + 1e-9 >= t + DEPART_STAGGER_S - ALIGN_ALLOWANCE_S - DEPART_SLACK_S
        })
    }

    /// The progress watchdog: whether the goal being driven to has come no
    /// closer for [`PROGRESS_TIMEOUT_S`].
    fn stuck(&mut self, now: f64) -> bool {
        let goal = match self.state {
            State::Staging {
                step,
                arrived: false,
                go_at,
            } if now >= go_at => self.plan.staging.get(step).copied(),
            State::ToStart { leg } => self.route.get(leg).copied(),
            State::ToTarget => Some(self.target_pos),
            _ => None,
        };
        let Some(goal) = goal else {
            self.progress = None;
            return false;
        };
        let d = self.estimate.p.dist(goal);
        match &mut self.progress {
            Some((g, best, since)) if *g == goal => {
                if d < *best - 0.01 {
                    *best = d;
                    *since = now;
                }
                now - *since > PROGRESS_TIMEOUT_S
            }
            _ => {
                self.progress = Some((goal, d, now));
                false
            }
        }
    }

    /// Everyone who stages has staged `step`, or failed or gave up.
    fn all_staged(&self, step: u32) -> bool {
        let heard = self.staged.get(&step);
        if self.plan.roster.is_empty() {
            return heard.map_or(0, BTreeSet::len) >= self.plan.stagers;
        }
        self.plan.roster.iter().enumerate().all(|(j, m)| {
            let j = j as RobotId;
            !m.stages || heard.is_some_and(|s| s.contains(&j)) || self.failed(j) || self.blocked(j)
        })
    }
}

/// Distance from `p` to the segment `a`-`b`.
fn dist_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let len_sq = ab.norm_sq();
    if len_sq == 0.0 {
        return p.dist(a);
    }
    let t = ((p - a).dot(ab) / len_sq).clamp(0.0, 1.0);
    p.dist(a + ab * t)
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
        if !self.can_my_row_move && self.row_before_finished_silently() {
            self.can_my_row_move = true;
        }
        if matches!(
            self.state,
            State::Waiting { .. } | State::ToStart { .. } | State::AtStart { .. } | State::ToTarget
        ) && self.way_blocked()
        {
            match self.detour() {
                Some(way) => {
                    self.detours += 1;
                    self.route = way;
                    self.route_axis.reset();
                    if let State::ToStart { .. } = self.state {
                        self.state = State::ToStart { leg: 0 };
                    }
                }
                None => self.state = State::Blocked,
            }
        }
        let waiting_on_news = matches!(
            self.state,
            State::Staging { arrived: true, .. }
                | State::Waiting { depart_at: None }
                | State::AtStart { .. }
        );
        if waiting_on_news && now - self.last_news > STRANDED_TIMEOUT_S {
            // (ours) Stranded: treated as blocked by everyone.
            self.state = State::Blocked;
        }
        let mut cmd = Twist::default();
        loop {
            match self.state {
                State::Staging {
                    step,
                    arrived: false,
                    go_at,
                } => {
                    if now + 1e-9 < go_at {
                        break;
                    }
                    // Staged robots stand 0.25 m apart and turn in place
                    // next; two turning footprints need 0.225 m, so the
                    // staged lattice is held tighter than the paper's epsilon.
                    let goal = self.plan.staging[step];
                    let (c, arrived) = self.stage_axis.command(self.estimate, goal);
                    if arrived {
                        let id = self.cfg.id;
                        out.push((
                            Channel::Global,
                            Message::Staged {
                                robot: id,
                                step: step as u32,
                            },
                        ));
                        self.staged.entry(step as u32).or_default().insert(id);
                        self.state = State::Staging {
                            step,
                            arrived: true,
                            go_at,
                        };
                        continue;
                    }
                    cmd = c;
                }
                State::Staging {
                    step,
                    arrived: true,
                    ..
                } => {
                    if self.all_staged(step as u32) {
                        self.stage_axis.reset();
                        self.state = if step + 1 < self.plan.staging.len() {
                            State::Staging {
                                step: step + 1,
                                arrived: false,
                                go_at: now
                                    + self
                                        .plan
                                        .staging_delays
                                        .get(step + 1)
                                        .copied()
                                        .unwrap_or(0.0),
                            }
                        } else {
                            State::Waiting { depart_at: None }
                        };
                        continue;
                    }
                }
                State::Waiting { depart_at: None } => {
                    if self.can_my_row_move {
                        self.state = State::Waiting {
                            depart_at: Some(now + self.plan.slot as f64 * DEPART_STAGGER_S),
                        };
                        continue;
                    }
                }
                State::Waiting { depart_at: Some(t) } => {
                    if now + 1e-9 < t || !self.predecessor_clear(now) {
                        break;
                    }
                    // (ours) At its departure time a robot first turns along
                    // its first leg, then leaves at `t + ALIGN_ALLOWANCE_S`
                    // whatever turn it needed, so the 3 s between departures
                    // stay 3 s on the way. Its neighbours stand still then.
                    let aligned = match self.route.first() {
                        Some(&first) => {
                            let leg = if (first.x - self.estimate.p.x).abs()
                                >= (first.y - self.estimate.p.y).abs()
                            {
                                Leg::X
                            } else {
                                Leg::Y
                            };
                            let (c, done) = self.route_axis.align(self.estimate, leg);
                            cmd = c;
                            done
                        }
                        None => true,
                    };
                    if aligned && now + 1e-9 >= t + ALIGN_ALLOWANCE_S {
                        self.route_axis.reset();
                        self.state = State::ToStart { leg: 0 };
                        continue;
                    }
                }
                State::ToStart { leg } => {
                    let Some(&goal) = self.route.get(leg) else {
                        // Reached the starting point: arrival order is the
                        // number of row-mates heard arriving before.
                        let order = self.arrived_before.len();
                        out.push((
                            Channel::Global,
                            Message::AtStart {
                                row: self.plan.row,
                                robot: self.cfg.id,
                            },
                        ));
                        self.state = State::AtStart {
                            release_at: now + DELAY_BASE_S + DELAY_STEP_S * order as f64,
                        };
                        continue;
                    };
                    let (c, arrived) = self.route_axis.command(self.estimate, goal);
                    if arrived {
                        self.state = State::ToStart { leg: leg + 1 };
                        continue;
                    }
                    cmd = c;
                }
                State::AtStart { release_at } => {
                    // The robot ahead in the queue has claimed its target,
                    // or it will never move again (ours).
                    let leader_gone = self.plan.leader_target.is_none_or(|t| {
                        self.claimed.contains(&t)
                            || self
                                .planned_holder
                                .get(t as usize)
                                .copied()
                                .flatten()
                                .is_some_and(|j| self.failed(j) || self.blocked(j))
                    });
                    if now + 1e-9 >= release_at && leader_gone {
                        // Phase 0, late check.
                        if self.on_target() {
                            self.finish(&mut out);
                            continue;
                        }
                        out.push((
                            Channel::Global,
                            Message::Claim {
                                robot: self.cfg.id,
                                target: self.target,
                            },
                        ));
                        self.claimed.insert(self.target);
                        self.axis.reset();
                        self.state = State::ToTarget;
                        continue;
                    }
                }
                State::ToTarget => {
                    let (c, arrived) = self.axis.command(self.estimate, self.target_pos);
                    if arrived {
                        self.finish(&mut out);
                        continue;
                    }
                    cmd = c;
                }
                State::Done => {
                    self.verify_row(now, &mut out);
                    if let Some(h) = self.hole_inward() {
                        // (ours) Move inward along the line into the target
                        // a failed robot left, and announce it.
                        self.target = h;
                        self.target_pos = self.plan.all_targets[h as usize];
                        out.push((
                            Channel::Global,
                            Message::Claim {
                                robot: self.cfg.id,
                                target: h,
                            },
                        ));
                        self.claimed.insert(h);
                        self.axis.reset();
                        self.state = State::ToTarget;
                        continue;
                    }
                }
                State::Blocked => self.verify_row(now, &mut out),
                State::Evicted => {}
            }
            break;
        }
        // Legs that end in a corner, where the robot ahead may be turning in
        // place, keep a cell's distance; the last leg ends a cell behind the
        // robot ahead in a queue, and the final approach next to parked ones.
        let ahead = match self.state {
            State::ToStart { leg } if leg + 1 < self.route.len() => GUARD_AHEAD_ROUTE_M,
            _ => GUARD_AHEAD_M,
        };
        let (cmd, held) = guard(self.estimate, cmd, inputs.neighbours, ahead);
        if self.stuck(now) {
            self.state = State::Blocked;
        }
        if held {
            self.guard_holds += 1;
            let since = *self.held_since.get_or_insert(now);
            if now - since >= GUARD_GIVE_UP_S {
                self.state = State::Blocked;
            }
        } else {
            self.held_since = None;
        }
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
            phase: match self.state {
                State::Staging { .. } => Phase::Staging,
                State::Waiting { .. } => Phase::Waiting,
                State::ToStart { .. } => Phase::ToStart,
                State::AtStart { .. } => Phase::AtStart,
                State::ToTarget => Phase::ToTarget,
                State::Done => Phase::Done,
                State::Blocked => Phase::Blocked,
                State::Evicted => Phase::Evicted,
            },
            estimate: self.estimate,
            target: Some(self.target_pos),
            row: Some(self.plan.row),
            avoid: Default::default(),
            terminated: self.terminated(),
            known_failed: self.peers.iter().filter(|p| p.failed).count() as u32,
            guard_holds: self.guard_holds,
            detours: self.detours,
            agreed_loss: Some(self.agreed_loss),
            fail_timeout_s: Some(self.fail_timeout()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::DriveKind;
    use crate::estimation::{EkfNoise, EstimatorKind};
    use crate::Sensors;
    use swarmform_core::{Envelope, Member, RobotParams, Side, Vec2};

    fn cfg(id: RobotId, at: Vec2) -> RobotConfig {
        RobotConfig {
            id,
            params: RobotParams::turtlebot3_burger(),
            initial: Pose::new(at.x, at.y, 0.0),
            estimator: EstimatorKind::Odometry,
            alpha: 0.7,
            noise: EkfNoise {
                gps_sigma: 0.05,
                k1: 0.0,
                k2: 0.0,
                floor: 0.0,
            },
            initial_sigma: 0.01,
            epsilon: 0.05,
            drive: DriveKind::Axis,
            radio_range: None,
        }
    }

    fn plan(
        row: u32,
        target: Vec2,
        route: Vec<Vec2>,
        is_last: bool,
        row_size: usize,
    ) -> RowAssignment {
        RowAssignment {
            row,
            side: Side::of_row(row),
            row_size,
            target: 0,
            target_pos: target,
            all_targets: vec![target],
            cell: 0.25,
            slot: 0,
            is_last,
            route,
            leader_target: None,
            staging: Vec::new(),
            staging_delays: Vec::new(),
            stagers: 0,
            roster: Vec::new(),
        }
    }

    fn step(r: &mut RowRobot, now: f64, inbox: &[Envelope]) -> Outputs {
        r.step(&Inputs {
            now,
            dt: 0.02,
            sensors: Sensors::default(),
            inbox,
            neighbours: &[],
        })
    }

    /// The kinds of the event messages sent (heartbeats left out).
    fn kinds(o: &Outputs) -> Vec<&'static str> {
        o.outbox
            .iter()
            .map(|(_, m)| m.kind())
            .filter(|&k| k != "HEARTBEAT")
            .collect()
    }

    fn env(msg: Message) -> Envelope {
        Envelope {
            from: 99,
            channel: Channel::Global,
            msg,
        }
    }

    #[test]
    fn failure_timeout_grows_with_loss_from_its_floor() {
        assert_eq!(fail_timeout(0.0), FAIL_TIMEOUT_MIN_S);
        assert_eq!(fail_timeout(-1.0), FAIL_TIMEOUT_MIN_S);
        // 0.5^31 < 1e-9 <= 0.5^30: 31 periods.
        assert_eq!(fail_timeout(0.5), 15.5);
        let mut last = 0.0;
        for k in 0..=100 {
            let t = fail_timeout(k as f64 / 100.0);
            assert!(t >= last && t.is_finite(), "{k}: {t}");
            last = t;
        }
    }

    #[test]
    fn loss_consensus_step_meets_the_papers_condition() {
        // Every robot may hear all n - 1 others and folds in its own
        // measurement as one more neighbour.
        for n in [1, 2, 36, 1000] {
            let mut p = plan(1, Vec2::new(0.0, 0.0), Vec::new(), false, 1);
            p.roster = vec![
                Member {
                    row: 1,
                    target: 0,
                    stages: false,
                    is_last: false,
                    slot: 0,
                    start: Vec2::new(0.0, 0.0),
                };
                n
            ];
            let r = RowRobot::new(cfg(0, Vec2::new(0.0, 0.0)), p);
            assert!(crate::consensus::step_size_is_stable(r.consensus_eps(), n));
        }
    }

    #[test]
    fn phase0_robot_announces_and_is_done() {
        let p = Vec2::new(1.0, 1.0);
        let mut r = RowRobot::new(cfg(0, p), plan(1, p, Vec::new(), false, 6));
        let o = step(&mut r, 0.0, &[]);
        assert_eq!(kinds(&o), ["OCCUPIED", "ROW_ROBOT_DONE"]);
        assert_eq!(r.status().phase, Phase::Done);
        assert_eq!(o.cmd, Twist::default());
    }

    #[test]
    fn row_three_waits_for_row_moving_of_row_one() {
        let p = Vec2::new(0.0, 0.0);
        let far = Vec2::new(5.0, 0.0);
        let mut r = RowRobot::new(
            cfg(12, p),
            plan(3, far, vec![Vec2::new(2.0, 0.0)], false, 6),
        );
        for k in 0..100 {
            let o = step(&mut r, k as f64 * 0.02, &[]);
            assert_eq!(o.cmd, Twist::default());
            assert_eq!(r.status().phase, Phase::Waiting);
        }
        // ROW_MOVING of row 2 is not for row 3.
        step(&mut r, 2.0, &[env(Message::RowMoving { row: 2 })]);
        step(&mut r, 2.02, &[]);
        assert_eq!(r.status().phase, Phase::Waiting);
        step(&mut r, 2.04, &[env(Message::RowMoving { row: 1 })]);
        // Slot 0: it aligns with its first leg, then leaves within the allowance.
        let mut t = 2.06;
        while r.status().phase == Phase::Waiting && t < 2.04 + ALIGN_ALLOWANCE_S + 0.1 {
            step(&mut r, t, &[]);
            t += 0.02;
        }
        assert_eq!(r.status().phase, Phase::ToStart);
        assert!(t >= 2.04 + ALIGN_ALLOWANCE_S - 1e-9);
    }

    #[test]
    fn last_robot_sends_row_moving_once_the_row_is_done_rechecking_each_second() {
        let p = Vec2::new(1.0, 1.0);
        let mut r = RowRobot::new(cfg(5, p), plan(1, p, Vec::new(), true, 3));
        // Done at once (Phase 0): one of three.
        let o = step(&mut r, 0.0, &[]);
        assert!(!kinds(&o).contains(&"ROW_MOVING"));
        let done = |robot| env(Message::RowRobotDone { row: 1, robot });
        let o = step(&mut r, 0.5, &[done(3)]);
        assert!(kinds(&o).is_empty());
        // The third arrives at 0.6 s; the next check is at 1.0 s.
        let o = step(&mut r, 0.6, &[done(4)]);
        assert!(kinds(&o).is_empty(), "checked before its period");
        let o = step(&mut r, 1.0, &[]);
        assert_eq!(kinds(&o), ["ROW_MOVING"]);
        let o = step(&mut r, 2.0, &[]);
        assert!(kinds(&o).is_empty(), "ROW_MOVING twice");
    }

    #[test]
    fn arrival_order_sets_the_staggered_delay() {
        // Already at its starting point: arrives at once, after hearing two
        // row-mates arrive, so o = 2 and it waits 1 + 3 * 2 = 7 s.
        let p = Vec2::new(0.0, 0.0);
        let target = Vec2::new(-1.0, 0.0);
        let mut r = RowRobot::new(cfg(1, p), plan(1, target, vec![p], false, 6));
        let at = |robot| env(Message::AtStart { row: 1, robot });
        step(&mut r, 0.0, &[at(2), at(3)]);
        let mut t = 0.02;
        let mut arrived_at = None;
        let mut claimed_at = None;
        while t < 20.0 && claimed_at.is_none() {
            let o = step(&mut r, t, &[]);
            if kinds(&o).contains(&"AT_START") {
                arrived_at = Some(t);
            }
            if kinds(&o).contains(&"CLAIM") {
                claimed_at = Some(t);
            }
            t += 0.02;
        }
        let (a, c) = (arrived_at.unwrap(), claimed_at.unwrap());
        assert!((c - a - 7.0).abs() < 0.03, "delay {}", c - a);
        assert_eq!(r.status().phase, Phase::ToTarget);
    }
}
