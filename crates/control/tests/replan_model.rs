//! Exhaustive model check of agreeing on a new plan after crashes,
//! driving the real transition code ([`Agreement`], the state machine the
//! lattice controller re-plans with) in small swarms.
//!
//! Every interleaving of: a robot crashing (it stops moving and sending,
//! for good; what it sent may still arrive), a robot taking a crashed
//! robot for crashed (driving, only the live robot of least id taking
//! part, as if it alone waited on it: the rest must learn it from the
//! news; stopped, any robot it still lacks a report from, as the failure
//! timeout does), a stopped robot reporting where it stands or, stopped
//! between two cells, that it stays there for good, a robot moving a cell
//! under a new plan it drives (once per plan: where it stands then is
//! what its next report says), a robot repeating its newest HALTED, and
//! every message in flight being delivered, lost or delivered twice (a
//! copy kept in flight), in any order (up to a bound in flight per pair
//! of robots, past which the oldest is lost). A robot plans whenever its
//! state changes and [`Agreement::agreed`] says it may.
//!
//! The failure detector is taken to be right: only a crashed robot is ever
//! taken for crashed (the controller counts silence only while it hears
//! the rest of the swarm well, R1; docs/lattice.md says what is left).
//!
//! Checked in every reachable state: every set taken for crashed holds
//! crashed robots only; all the robots that planned for one set planned
//! from the same reports; two robots driving plans of one epoch drive
//! plans of one set; and every robot a plan was made from either stands
//! where its report says, or has driven that plan itself (so the new plan
//! starts from where the robots are). Checked from every reachable state:
//! delivering what is sent and taking crashed robots for crashed reaches
//! a state where every live robot that does not stay drives a plan made
//! without exactly the crashed robots (none waits forever for a report,
//! none is left behind).

mod common;

use rustc_hash::FxHashMap;
use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;
use swarmform_control::behavior::lattice::agree::{Agreement, Report, Taken};
use swarmform_core::{Halted, RobotId};

/// A set of robots as a bit mask.
fn mask(set: &BTreeSet<RobotId>) -> u8 {
    set.iter().fold(0, |m, &r| m | 1 << r)
}

#[derive(Clone, PartialEq, Eq, Hash)]
struct Robot {
    agree: Agreement,
    crashed: bool,
    /// Its newest HALTED (an index into [`Tables::msgs`]), repeated while
    /// it lives.
    last: Option<u16>,
    /// Cells moved so far: where it stands.
    pos: u8,
    /// It has moved under the plan it drives.
    moved: bool,
    /// The sets (as masks) it has driven plans for.
    adopted: BTreeSet<u8>,
    /// The set of the plan it drives (0: the first plan).
    driving: u8,
    /// It reported that it stays where it stopped: it never moves again.
    stays: bool,
}

#[derive(Clone, PartialEq, Eq, Hash)]
struct Model {
    robots: Vec<Robot>,
    /// Messages in flight: (receiver, message).
    flight: BTreeSet<(u8, u16)>,
    /// The reports each set's plan was made from (an index into
    /// [`Tables::requests`]).
    plans: BTreeMap<u8, u16>,
}

/// What states refer to by index.
#[derive(Default)]
struct Tables {
    msgs: Vec<Halted>,
    requests: Vec<Vec<(RobotId, Report)>>,
}

fn intern<T: PartialEq>(table: &mut Vec<T>, x: T) -> u16 {
    match table.iter().position(|y| *y == x) {
        Some(k) => k as u16,
        None => {
            table.push(x);
            (table.len() - 1) as u16
        }
    }
}

struct Swarm {
    n: usize,
    /// How many robots may crash.
    crashes: usize,
    /// How many messages from one robot to another may be in flight at
    /// once (more than one: they may overtake each other); past it the
    /// oldest is lost.
    in_flight: usize,
    /// A message delivered may stay in flight, to be delivered again.
    twice: bool,
    /// A robot may stop between two cells, and stay there.
    stays: bool,
}

impl Swarm {
    fn start(&self) -> Model {
        Model {
            robots: (0..self.n)
                .map(|i| Robot {
                    agree: Agreement::new(i as RobotId, self.n as u32),
                    crashed: false,
                    last: None,
                    pos: 0,
                    moved: false,
                    adopted: BTreeSet::new(),
                    driving: 0,
                    stays: false,
                })
                .collect(),
            flight: BTreeSet::new(),
            plans: BTreeMap::new(),
        }
    }

    /// The cell robot `i` stands on having moved `pos` cells (none is
    /// the cell of a HALTED that is not a report, (0, 0)).
    fn cell(i: usize, pos: u8) -> (i32, i32) {
        (i as i32 + 1, i32::from(pos))
    }

    fn send(&self, m: &mut Model, from: usize, msg: Halted, t: &mut Tables) {
        let id = intern(&mut t.msgs, msg);
        m.robots[from].last = Some(id);
        self.broadcast(m, from, id, t);
    }

    fn broadcast(&self, m: &mut Model, from: usize, id: u16, t: &Tables) {
        for to in 0..self.n {
            if to == from || m.robots[to].crashed || m.flight.contains(&(to as u8, id)) {
                continue;
            }
            let pair: Vec<(u8, u16)> = m
                .flight
                .iter()
                .copied()
                .filter(|&(r, k)| r as usize == to && t.msgs[k as usize].robot as usize == from)
                .collect();
            // Past the bound, the oldest of the pair is lost: a robot
            // sends for ever larger sets, and for each its announcement
            // before its report.
            if pair.len() >= self.in_flight {
                let age = |k: u16| {
                    let h = &t.msgs[k as usize];
                    (h.failed.len(), h.stopped)
                };
                if let Some(oldest) = pair.iter().min_by_key(|p| age(p.1)) {
                    m.flight.remove(oldest);
                }
            }
            m.flight.insert((to as u8, id));
        }
    }

    /// Robot `i` takes `crashed` for crashed (spreading the news if the
    /// set grew), then plans if it may.
    fn take(
        &self,
        m: &mut Model,
        i: usize,
        crashed: &[RobotId],
        t: &mut Tables,
    ) -> Result<(), String> {
        match m.robots[i].agree.take_for_crashed(crashed) {
            Taken::Itself => return Err(format!("live robot {i} taken for crashed")),
            Taken::Grew => {
                let msg = m.robots[i].agree.announce(None);
                self.send(m, i, msg, t);
            }
            Taken::Known => {}
        }
        self.plan_if_agreed(m, i, t)
    }

    /// Robot `i` plans if [`Agreement::agreed`] says so, checking that
    /// every robot that planned for the same set did so from the same
    /// reports, and that those are every robot not in the set.
    fn plan_if_agreed(&self, m: &mut Model, i: usize, t: &mut Tables) -> Result<(), String> {
        let Some(reports) = m.robots[i].agree.agreed() else {
            return Ok(());
        };
        let set = m.robots[i].agree.failed().clone();
        let ids: Vec<RobotId> = reports.iter().map(|r| r.0).collect();
        let others: Vec<RobotId> = (0..self.n as RobotId)
            .filter(|r| !set.contains(r))
            .collect();
        if ids != others {
            return Err(format!("robot {i} planned for {set:?} from {ids:?}"));
        }
        let req = intern(&mut t.requests, reports);
        let key = mask(&set);
        if let Some(&before) = m.plans.get(&key) {
            if before != req {
                return Err(format!(
                    "robot {i} planned for {set:?} from {:?}, another from {:?}",
                    t.requests[req as usize], t.requests[before as usize]
                ));
            }
        }
        m.plans.insert(key, req);
        let r = &mut m.robots[i];
        r.agree.adopt();
        r.adopted.insert(key);
        r.driving = key;
        r.moved = false;
        Ok(())
    }

    /// Every successor of `m`.
    fn next(&self, m: &Model, t: &mut Tables) -> Vec<Model> {
        let mut out = Vec::new();
        let crashed = m.robots.iter().filter(|r| r.crashed).count();
        for i in 0..self.n {
            let r = &m.robots[i];
            if r.crashed {
                continue;
            }
            if crashed < self.crashes {
                let mut s = m.clone();
                s.robots[i].crashed = true;
                s.flight.retain(|&(to, _)| to as usize != i);
                out.push(s);
            }
            // Taking a crashed robot for crashed: driving, only the live
            // robot of least id taking part does (the one that waits on
            // it; the rest learn it from the news); stopped, any robot it
            // lacks a report from (having said it stays, none).
            let awaiting = r.agree.awaiting();
            let watcher =
                (0..self.n).find(|&j| !m.robots[j].crashed && !m.robots[j].stays) == Some(i);
            for c in 0..self.n {
                let cid = c as RobotId;
                if !m.robots[c].crashed || r.agree.failed().contains(&cid) {
                    continue;
                }
                let may = if r.agree.halted() {
                    !r.agree.stays() && awaiting.contains(&cid)
                } else {
                    watcher
                };
                if !may {
                    continue;
                }
                let mut s = m.clone();
                self.take(&mut s, i, &[cid], t).unwrap();
                out.push(s);
            }
            // Reporting where it stands, or (stopped between two cells)
            // that it stays there, as it does from then on.
            let stays: &[bool] = match (self.stays, r.stays) {
                (_, true) => &[true],
                (true, false) => &[false, true],
                (false, false) => &[false],
            };
            for &stays in stays
                .iter()
                .filter(|_| r.agree.halted() && !r.agree.reported())
            {
                let mut s = m.clone();
                let report = Report {
                    cell: Self::cell(i, r.pos),
                    stays,
                    ..Report::default()
                };
                s.robots[i].stays = stays;
                if let Some(msg) = s.robots[i].agree.report(report) {
                    self.send(&mut s, i, msg, t);
                }
                self.plan_if_agreed(&mut s, i, t).unwrap();
                out.push(s);
            }
            if !r.agree.halted() && !r.moved && r.agree.epoch() > 0 {
                let mut s = m.clone();
                s.robots[i].pos += 1;
                s.robots[i].moved = true;
                out.push(s);
            }
            if let Some(id) = r.last {
                let mut s = m.clone();
                self.broadcast(&mut s, i, id, t);
                if s != *m {
                    out.push(s);
                }
            }
        }
        for &(to, id) in &m.flight {
            let mut delivered = m.clone();
            delivered.flight.remove(&(to, id));
            let lost = delivered.clone();
            let to = to as usize;
            if !delivered.robots[to].crashed {
                let msg = t.msgs[id as usize].clone();
                if delivered.robots[to].agree.news_in(&msg) {
                    self.take(&mut delivered, to, &msg.failed, t).unwrap();
                }
                delivered.robots[to].agree.hear(&msg);
                self.plan_if_agreed(&mut delivered, to, t).unwrap();
            }
            out.push(lost);
            if self.twice {
                let mut twice = delivered.clone();
                twice.flight.insert((to as u8, id));
                out.push(twice);
            }
            out.push(delivered);
        }
        out
    }

    fn safe(&self, m: &Model, t: &Tables) -> Result<(), String> {
        let crashed: BTreeSet<RobotId> = (0..self.n)
            .filter(|&i| m.robots[i].crashed)
            .map(|i| i as RobotId)
            .collect();
        // Its news (REACHED, under its epoch) is folded in by every robot
        // of the same epoch: a robot driving a plan hears only robots of
        // the same plan under its epoch.
        for (i, r) in m.robots.iter().enumerate() {
            if r.crashed || r.agree.halted() {
                continue;
            }
            for (j, q) in m.robots.iter().enumerate() {
                if !q.crashed && q.agree.epoch() == r.agree.epoch() && q.driving != r.driving {
                    return Err(format!(
                        "robots {i} and {j} of epoch {} drive the plans for {:#b} and {:#b}",
                        r.agree.epoch(),
                        r.driving,
                        q.driving
                    ));
                }
            }
        }
        let mut driving: BTreeMap<u32, BTreeSet<RobotId>> = BTreeMap::new();
        for (i, r) in m.robots.iter().enumerate() {
            let set = r.agree.failed();
            if !set.is_subset(&crashed) {
                return Err(format!("robot {i} takes {set:?} for crashed"));
            }
            if r.crashed || r.agree.halted() {
                continue;
            }
            if let Some(other) = driving.insert(r.agree.epoch(), set.clone()) {
                if other != *set {
                    return Err(format!(
                        "epoch {} driven for {other:?} and {set:?}",
                        r.agree.epoch()
                    ));
                }
            }
            if set.is_empty() {
                continue;
            }
            let key = mask(set);
            let Some(&req) = m.plans.get(&key) else {
                return Err(format!("robot {i} drives a plan for {set:?} nobody made"));
            };
            for (j, rep) in &t.requests[req as usize] {
                let rj = &m.robots[*j as usize];
                let stands = rep.cell == Self::cell(*j as usize, rj.pos);
                if !rj.crashed && !stands && !rj.adopted.contains(&key) {
                    return Err(format!(
                        "robot {i} drives a plan for {set:?} from robot {j} at {:?}, now at {}",
                        rep.cell, rj.pos
                    ));
                }
            }
        }
        Ok(())
    }

    fn show(&self, m: &Model, t: &Tables) -> String {
        let mut out = String::new();
        for (i, r) in m.robots.iter().enumerate() {
            out += &format!(
                "  r{i}{} failed {:?} epoch {} halted {} reported {} stays {} pos {} |",
                if r.crashed { " CRASHED" } else { "" },
                r.agree.failed(),
                r.agree.epoch(),
                r.agree.halted(),
                r.agree.reported(),
                r.stays,
                r.pos
            );
        }
        for &(to, id) in &m.flight {
            let h = &t.msgs[id as usize];
            out += &format!(
                " [{}->{to} {:?} stopped {} stays {}]",
                h.robot, h.failed, h.stopped, h.stays
            );
        }
        out
    }

    /// Every live robot drives a plan made without exactly the crashed
    /// robots.
    fn done(&self, m: &Model) -> bool {
        let crashed: BTreeSet<RobotId> = (0..self.n)
            .filter(|&i| m.robots[i].crashed)
            .map(|i| i as RobotId)
            .collect();
        m.robots
            .iter()
            .filter(|r| !r.crashed && !r.stays)
            .all(|r| !r.agree.halted() && *r.agree.failed() == crashed)
    }
}

/// Explores every state, checking safety in each and that each can reach
/// a done state; returns the number of states.
fn check(swarm: &Swarm) -> usize {
    let mut t = Tables::default();
    let first = Rc::new(swarm.start());
    let mut seen: FxHashMap<Rc<Model>, u32> = FxHashMap::default();
    seen.insert(first.clone(), 0);
    let mut order = vec![first];
    let mut back: Vec<Vec<u32>> = vec![Vec::new()];
    let mut parent: Vec<u32> = vec![0];
    let mut at = 0;
    while at < order.len() {
        let m = order[at].clone();
        if let Err(e) = swarm.safe(&m, &t) {
            panic!("state {at}: {e}");
        }
        for s in swarm.next(&m, &mut t) {
            let (id, new) = common::number(&mut seen, &mut order, s);
            if new {
                back.push(Vec::new());
                parent.push(at as u32);
            }
            back[id as usize].push(at as u32);
        }
        at += 1;
        if at % 1_000_000 == 0 {
            eprintln!("{at} of {} states", order.len());
        }
    }
    let live = common::reaching(&back, |i| swarm.done(&order[i]));
    let stuck = live.iter().filter(|&&l| !l).count();
    if let Some(first) = live.iter().position(|&l| !l) {
        let mut path = vec![first as u32];
        while *path.last().unwrap() != 0 {
            path.push(parent[*path.last().unwrap() as usize]);
        }
        for &k in path.iter().rev() {
            eprintln!("{}", swarm.show(&order[k as usize], &t));
        }
    }
    assert_eq!(
        stuck,
        0,
        "{stuck} of {} states cannot reach agreement",
        order.len()
    );
    order.len()
}

/// The swarms checked: (robots, crashes, messages in flight per pair,
/// duplicates, robots that stay).
const SWARMS: [(usize, usize, usize, bool, bool); 4] = [
    (3, 1, 2, true, true),
    (3, 2, 2, true, true),
    (4, 1, 1, false, true),
    (4, 2, 1, false, false),
];

#[test]
fn robots_agree_on_one_plan_from_where_they_stand_and_none_waits_forever() {
    for (n, crashes, in_flight, twice, stays) in SWARMS {
        let swarm = Swarm {
            n,
            crashes,
            in_flight,
            twice,
            stays,
        };
        let states = check(&swarm);
        println!(
            "{n} robots, up to {crashes} crashed, {in_flight} in flight per pair, \
             duplicates {twice}, staying robots {stays}: {states} states"
        );
        assert!(states > 1_000);
    }
}

/// Four robots, two crashes and robots that stay: 4.7 million states,
/// 2.8 to 3.3 minutes and 15.6 to 18.2 GB on this machine (run with
/// `--ignored`).
#[test]
#[ignore]
fn four_robots_two_crashes_and_robots_that_stay() {
    let states = check(&Swarm {
        n: 4,
        crashes: 2,
        in_flight: 1,
        twice: false,
        stays: true,
    });
    println!("{states} states");
}
