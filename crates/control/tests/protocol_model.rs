//! An exhaustive check of the row protocol's coordination, on a small model:
//! 2 sides x 2 rows x 2 robots (rows 1 and 3 fill the right side, 2 and 4
//! the left; each side has one line of four cells, filled inside-out).
//!
//! The two sides never read each other's messages (row n waits only on row
//! n - 2, which fills the same side; a line's cells belong to one side), so
//! the product of the sides is exactly one side explored with the run's one
//! crash and the other without: the explorer takes one side, rows n and
//! n + 2, with the crash optional, which covers every interleaving of both.
//!
//! The rules that decide who may do what are the robots' own: the model
//! calls `behavior::rows::rules` (when a row may move, when the last robot
//! may send ROW_MOVING, when a robot may leave after the one of the slot
//! before) on what each model robot knows, through the same `Knows` trait
//! `RowRobot` implements. Motion is abstracted away:
//!
//! - Messages are facts (DONE(j, cell), FAILED(j), BLOCKED(j), MOVING(r)).
//!   Every heartbeat repeats what its sender knows of itself, so a fact can
//!   be delivered to any robot at any later time, any number of times, in
//!   any order: every pattern of loss, duplication and reordering is one of
//!   the interleavings explored. A robot that crashes may take with it the
//!   facts of its last step that nobody had received yet.
//! - A robot receives only the facts its rules read (about robots earlier
//!   in the side's order: its row-mate of the slot before, the row before;
//!   MOVING(n) for row n + 2): the others change nothing it does, so
//!   leaving them out removes only states that differ in what nobody reads.
//!   CLAIM is left out for the same reason: only a hole's outer neighbour
//!   may move into it.
//! - At most one robot crashes, at any moment. A crashed robot is declared
//!   FAILED only after it has crashed (the failure detector's timeout is
//!   long enough that it is never wrong; see docs/protocol.md).
//! - A robot that died on its way blocks the robots that left after it on
//!   its side; one that died before leaving blocks the robot of its row
//!   that leaves after it (it stands between it and the lane); a robot
//!   driving into a cell someone is parked on is held by the proximity
//!   guard. A held robot can only give up (BLOCKED).
//!
//! Checked in every reachable state: no two robots parked on one cell; on
//! every departure, no robot of row n + 2 leaves before every robot of row n
//! has parked (it may be moving inward since, to fill a dead robot's cell,
//! away from the lanes), given up, or died and been declared failed. In every final state (nothing
//! enabled, so every message that can arrive has): every live robot is
//! parked or has given up (no deadlock), and without a crash every cell is
//! filled. The same explorer, run on the paper's protocol without
//! recovery, must find the deadlock the paper has.

use std::collections::{HashSet, VecDeque};
use swarmform_control::behavior::rows::rules::{self, Knows};
use swarmform_core::{Member, RobotId, Vec2};

/// One side: row n (robots 0, 1) and row n + 2 (robots 2, 3).
const ROBOTS: usize = 4;
const CELLS: usize = 4;

#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
enum Phase {
    Waiting,
    Moving,
    Done,
    Blocked,
}

#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
struct Robot {
    phase: Phase,
    dead: bool,
    cell: u8,
    /// Departure order on its side, from 1; 0 before leaving.
    dep: u8,
    /// Facts it knows.
    knows: u128,
    /// Facts its last step created.
    last: u128,
    /// It has parked at least once (a recovery move inward may follow).
    parked: bool,
}

#[derive(Clone, PartialEq, Eq, Hash, Debug)]
struct State {
    robots: [Robot; ROBOTS],
    /// Published facts.
    facts: u128,
    crashed: bool,
    departures: [u8; 1],
}

// Fact ids.
fn done(j: usize, c: usize) -> u128 {
    1 << (j * CELLS + c)
}
fn failed(j: usize) -> u128 {
    1 << (16 + j)
}
fn blocked(j: usize) -> u128 {
    1 << (20 + j)
}
fn moving(row: usize) -> u128 {
    1 << (24 + row)
}
/// The facts robot `i`'s rules read.
fn relevant(i: usize) -> u128 {
    let mut m = 0;
    for j in 0..i {
        m |= failed(j) | blocked(j) | any_done(j);
    }
    if row(i) == 3 {
        m |= moving(1);
    }
    m
}
fn any_done(j: usize) -> u128 {
    (0..CELLS).fold(0, |m, c| m | done(j, c))
}

/// Row 1 is the side's first row (the paper's n), row 3 its second (n + 2).
fn row(i: usize) -> usize {
    if i < 2 {
        1
    } else {
        3
    }
}
fn side(_: usize) -> usize {
    0
}
fn slot(i: usize) -> usize {
    i % 2
}
fn is_last(i: usize) -> bool {
    slot(i) == 1
}
fn members(r: usize) -> [usize; 2] {
    if r == 1 {
        [0, 1]
    } else {
        [2, 3]
    }
}
/// Row n takes the inner cells, row n + 2 the outer.
fn planned_cell(i: usize) -> usize {
    i
}
fn planned_holder(s: usize, c: usize) -> usize {
    (0..ROBOTS)
        .find(|&i| side(i) == s && planned_cell(i) == c)
        .expect("one robot per cell")
}

/// The plan's roster of the side, as every robot holds it.
fn roster() -> Vec<Member> {
    (0..ROBOTS)
        .map(|i| Member {
            row: row(i) as u32,
            target: planned_cell(i) as u32,
            stages: false,
            is_last: is_last(i),
            slot: slot(i),
            start: Vec2::new(i as f64, 0.0),
        })
        .collect()
}

/// What a model robot knows, as the protocol's rules read it.
struct View<'a>(&'a Robot);

impl Knows for View<'_> {
    fn done(&self, j: RobotId, _row: u32) -> bool {
        self.0.knows & any_done(j as usize) != 0
    }

    fn failed(&self, j: RobotId) -> bool {
        self.0.knows & failed(j as usize) != 0
    }

    fn blocked(&self, j: RobotId) -> bool {
        self.0.knows & blocked(j as usize) != 0
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Variant {
    /// The protocol of `behavior/rows.rs`.
    Recovering,
    /// The paper's: no failure detector, no recovery; a message can be lost
    /// for good (no heartbeats repeat it).
    Paper,
}

struct Explorer {
    variant: Variant,
    roster: rules::Rows,
    seen: HashSet<State>,
    queue: VecDeque<State>,
    finals: usize,
    violations: Vec<String>,
}

impl Explorer {
    fn new(variant: Variant) -> Self {
        Explorer {
            variant,
            roster: rules::Rows::new(&roster()),
            seen: HashSet::new(),
            queue: VecDeque::new(),
            finals: 0,
            violations: Vec::new(),
        }
    }

    fn violation(&mut self, what: String) {
        if self.violations.len() < 5 {
            self.violations.push(what);
        }
    }

    fn can_move(&self, s: &State, i: usize) -> bool {
        let r = &s.robots[i];
        if row(i) <= 2 || r.knows & moving(row(i) - 2) != 0 {
            return true;
        }
        // The last robot of row n - 2 failed: everyone accounted for.
        self.variant == Variant::Recovering
            && rules::row_before_finished_silently(&View(r), &self.roster, row(i) as u32)
    }

    /// The robot of the slot before has been heard to leave, or is
    /// accounted for (`predecessor_clear`). Leaving is heard through its
    /// CLAIM, AT_START or a heartbeat; in the model, through knowing it is
    /// done, failed or blocked, or seeing it gone from the start formation.
    fn predecessor_clear(&self, s: &State, i: usize) -> bool {
        self.variant == Variant::Paper
            || rules::predecessor_clear(
                &View(&s.robots[i]),
                &self.roster,
                row(i) as u32,
                slot(i),
                |j| s.robots[j as usize].dep > 0,
            )
    }

    /// A dead robot stands in `i`'s way (the truth, whatever `i` knows).
    fn in_the_way(&self, s: &State, i: usize) -> Option<usize> {
        (0..ROBOTS).find(|&k| {
            let d = &s.robots[k];
            d.dead
                && side(k) == side(i)
                && match d.phase {
                    // On the way, ahead of i.
                    Phase::Moving => d.dep > 0 && (s.robots[i].dep == 0 || d.dep < s.robots[i].dep),
                    // In the start formation, between i and the lane.
                    Phase::Waiting => row(k) == row(i) && slot(k) < slot(i),
                    _ => false,
                }
        })
    }

    /// The cell `i` drives to is already taken by a parked robot.
    fn cell_taken(&self, s: &State, i: usize) -> bool {
        let me = &s.robots[i];
        (0..ROBOTS).any(|k| {
            k != i
                && side(k) == side(i)
                && s.robots[k].phase == Phase::Done
                && s.robots[k].cell == me.cell
        })
    }

    /// What `i` may move inward into, by what it knows.
    fn hole_inward(&self, s: &State, i: usize) -> Option<usize> {
        let r = &s.robots[i];
        let c = r.cell as usize;
        if self.variant == Variant::Paper || r.phase != Phase::Done || c == 0 {
            return None;
        }
        let h = planned_holder(side(i), c - 1);
        let hole = c - 1;
        let free = r.knows & failed(h) != 0 && r.knows & done(h, hole) == 0;
        free.then_some(hole)
    }

    /// Robot `i` creates `fact` and sends it: published at once, repeated
    /// by every heartbeat after.
    fn create(s: &mut State, i: usize, fact: u128) {
        let r = &mut s.robots[i];
        r.knows |= fact;
        r.last = fact;
        s.facts |= fact;
    }

    /// Every successor of `s`.
    fn successors(&mut self, s: &State) -> Vec<State> {
        let mut out = Vec::new();
        for i in 0..ROBOTS {
            let r = s.robots[i];
            if r.dead {
                continue;
            }
            // Learn a fact it reads.
            let mut new = s.facts & relevant(i) & !r.knows;
            while new != 0 {
                let f = new & new.wrapping_neg();
                new &= new - 1;
                let mut t = s.clone();
                t.robots[i].knows |= f;
                t.robots[i].last = 0;
                out.push(t);
            }
            // Crash, with or without the facts of its last step that no one
            // has received.
            if !s.crashed {
                let heard = (0..ROBOTS)
                    .filter(|&k| k != i)
                    .fold(0, |m, k| m | s.robots[k].knows);
                for take_back in [false, true] {
                    let lost = if take_back { r.last & !heard } else { 0 };
                    if take_back && lost == 0 {
                        continue;
                    }
                    let mut t = s.clone();
                    t.crashed = true;
                    t.robots[i].dead = true;
                    t.facts &= !lost;
                    out.push(t);
                }
            }
            // Declare a crashed robot failed.
            if self.variant == Variant::Recovering {
                for j in 0..i {
                    if s.robots[j].dead && r.knows & failed(j) == 0 {
                        let mut t = s.clone();
                        Self::create(&mut t, i, failed(j));
                        out.push(t);
                    }
                }
            }
            let way_known_blocked = self.variant == Variant::Recovering
                && self
                    .in_the_way(s, i)
                    .is_some_and(|k| r.knows & failed(k) != 0);
            match r.phase {
                Phase::Waiting => {
                    if way_known_blocked {
                        let mut t = s.clone();
                        t.robots[i].phase = Phase::Blocked;
                        Self::create(&mut t, i, blocked(i));
                        out.push(t);
                    } else if self.can_move(s, i) && self.predecessor_clear(s, i) {
                        self.check_departure(s, i);
                        let mut t = s.clone();
                        t.departures[side(i)] += 1;
                        t.robots[i].dep = t.departures[side(i)];
                        t.robots[i].phase = Phase::Moving;
                        out.push(t);
                    }
                }
                Phase::Moving => {
                    let held = self.in_the_way(s, i).is_some() || self.cell_taken(s, i);
                    let mut t = s.clone();
                    if held {
                        // Held by the guard: it can only give up.
                        if self.variant == Variant::Recovering {
                            t.robots[i].phase = Phase::Blocked;
                            Self::create(&mut t, i, blocked(i));
                            out.push(t);
                        }
                    } else {
                        t.robots[i].phase = Phase::Done;
                        t.robots[i].parked = true;
                        Self::create(&mut t, i, done(i, r.cell as usize));
                        out.push(t);
                    }
                }
                Phase::Done | Phase::Blocked => {
                    if let Some(hole) = self.hole_inward(s, i) {
                        let mut t = s.clone();
                        t.robots[i].cell = hole as u8;
                        t.robots[i].phase = Phase::Moving;
                        t.robots[i].last = 0;
                        out.push(t);
                    }
                    let row_n = row(i);
                    if is_last(i) && r.knows & moving(row_n) == 0 {
                        let all = match self.variant {
                            Variant::Recovering => {
                                rules::row_complete(&View(&r), &self.roster, row_n as u32, 2)
                            }
                            Variant::Paper => {
                                members(row_n).iter().all(|&j| r.knows & any_done(j) != 0)
                            }
                        };
                        if all {
                            let mut t = s.clone();
                            Self::create(&mut t, i, moving(row_n));
                            out.push(t);
                        }
                    }
                }
            }
        }
        // The paper's protocol has no heartbeats: a published fact can be
        // lost for good to one robot (once, to keep the space small).
        if self.variant == Variant::Paper && !s.crashed {
            for i in 0..ROBOTS {
                let mut new = s.facts & relevant(i) & !s.robots[i].knows;
                while new != 0 {
                    let f = new & new.wrapping_neg();
                    new &= new - 1;
                    // Lost for good to everyone who has not heard it yet
                    // (the one fault of the run); those who have keep it.
                    let mut t = s.clone();
                    t.crashed = true;
                    t.facts &= !f;
                    out.push(t);
                }
            }
        }
        out
    }

    fn check_departure(&mut self, s: &State, i: usize) {
        if row(i) <= 2 {
            return;
        }
        for j in members(row(i) - 2) {
            let d = &s.robots[j];
            // Parked (it may be moving inward since, away from the lanes),
            // given up, or dead and declared so.
            let declared =
                (s.facts | (0..ROBOTS).fold(0, |m, k| m | s.robots[k].knows)) & failed(j) != 0;
            let ok = d.parked || d.phase == Phase::Blocked || d.dead && declared;
            if !ok {
                self.violation(format!(
                    "robot {i} of row {} left while robot {j} of row {} was {:?} (dead: {})",
                    row(i),
                    row(j),
                    d.phase,
                    d.dead
                ));
            }
        }
    }

    fn check_state(&mut self, s: &State) {
        for a in 0..ROBOTS {
            for b in a + 1..ROBOTS {
                let (ra, rb) = (&s.robots[a], &s.robots[b]);
                if side(a) == side(b)
                    && ra.phase == Phase::Done
                    && rb.phase == Phase::Done
                    && ra.cell == rb.cell
                {
                    self.violation(format!(
                        "robots {a} and {b} both parked on cell {}",
                        ra.cell
                    ));
                }
            }
        }
    }

    fn check_final(&mut self, s: &State) {
        self.finals += 1;
        for (i, r) in s.robots.iter().enumerate() {
            if !r.dead && matches!(r.phase, Phase::Waiting | Phase::Moving) {
                self.violation(format!(
                    "deadlock: robot {i} of row {} stuck {:?} with nothing left to happen",
                    row(i),
                    r.phase
                ));
                return;
            }
        }
        if !s.crashed && s.robots.iter().any(|r| r.phase != Phase::Done) {
            self.violation("no crash, yet not every cell filled".into());
        }
    }

    fn run(&mut self, limit: usize) {
        let start = State {
            robots: std::array::from_fn(|i| Robot {
                phase: Phase::Waiting,
                dead: false,
                cell: planned_cell(i) as u8,
                dep: 0,
                knows: 0,
                last: 0,
                parked: false,
            }),
            facts: 0,
            crashed: false,
            departures: [0; 1],
        };
        self.seen.insert(start.clone());
        self.queue.push_back(start);
        while let Some(s) = self.queue.pop_front() {
            self.check_state(&s);
            let next = self.successors(&s);
            if next.is_empty() {
                self.check_final(&s);
            }
            for t in next {
                if self.seen.len() >= limit {
                    panic!("state space beyond {limit} states");
                }
                if self.seen.insert(t.clone()) {
                    self.queue.push_back(t);
                }
            }
        }
    }
}

#[test]
fn recovering_protocol_is_safe_and_never_deadlocks() {
    let mut e = Explorer::new(Variant::Recovering);
    e.run(40_000_000);
    println!("{} states, {} final", e.seen.len(), e.finals);
    assert!(e.violations.is_empty(), "{:#?}", e.violations);
    assert!(e.finals > 0);
}

#[test]
fn the_papers_protocol_deadlocks_on_a_lost_message_or_a_death() {
    let mut e = Explorer::new(Variant::Paper);
    e.run(40_000_000);
    println!("{} states, {} final", e.seen.len(), e.finals);
    assert!(
        e.violations.iter().any(|v| v.starts_with("deadlock")),
        "the checker found no deadlock in the paper's protocol: {:?}",
        e.violations
    );
}
