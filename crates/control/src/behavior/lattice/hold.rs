//! The holding protocol of the lattice planner, as a pure state machine:
//! what one robot knows, and which cells it holds. The controller
//! ([`super::LatticeRobot`]) and the exhaustive model check
//! (`control/tests/holding_model.rs`) drive this same code.
//!
//! A robot holds the cell it has reached and every further cell of its
//! path it may enter, up to the first it may not. It may enter cell `k`
//! once every robot named in `after[k]` is known to have got as far as
//! given there (rule H1): to have reached its next cell, so left this
//! one; or, for the robot just ahead on the same line, driving the same
//! way, only to have left it (H5: the two share the cell while one drives
//! out of it and the other in behind it). What it knows grows only: news
//! of a robot's progress replaces older news only if it is further along
//! (H2; at one index, having turned on the spot is further along than
//! only having reached it, and having left further still), so a lost,
//! late or repeated message can delay a robot but never let it in early.
//! It announces each cell it reaches, each turn and each cell it leaves,
//! and repeats its newest state while it lives (H3).

use std::collections::BTreeMap;
use std::hash::{Hash, Hasher};
use std::sync::Arc;
use swarmform_core::{Reached, RobotId, Stage};

/// One robot's side of the holding protocol.
///
/// The plan's conditions never change once made, so they are shared: a
/// clone copies only what the robot knows and how far it got (the model
/// check clones millions of these).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holding {
    id: RobotId,
    after: Arc<[Vec<Reached>]>,
    turn_after: Arc<[Vec<Reached>]>,
    reached: u32,
    /// The furthest index known of every robot this one ever waits for,
    /// and how far it is known to have got there.
    known: BTreeMap<RobotId, (u32, Stage)>,
    /// How far this robot has got at the index it reached.
    stage: Stage,
}

/// Hashes what changes as the robot goes (equal holdings of one plan hash
/// alike, which is all `Hash` must give; the plan's conditions are left
/// to `Eq`).
impl Hash for Holding {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.id.hash(state);
        self.reached.hash(state);
        self.stage.hash(state);
        self.known.hash(state);
    }
}

impl Holding {
    /// A robot at index 0 of a path whose entry conditions are `after`
    /// and whose conditions for turning on the spot are `turn_after`.
    pub fn new(id: RobotId, after: Vec<Vec<Reached>>, turn_after: Vec<Vec<Reached>>) -> Holding {
        let known = after
            .iter()
            .chain(&turn_after)
            .flatten()
            .filter(|w| w.robot != id)
            .map(|w| (w.robot, (0, Stage::Reached)))
            .collect();
        Holding {
            id,
            after: after.into(),
            turn_after: turn_after.into(),
            reached: 0,
            stage: Stage::Reached,
            known,
        }
    }

    /// The index of the last cell reached.
    pub fn reached(&self) -> u32 {
        self.reached
    }

    /// Number of cells on the path (at least one).
    pub fn len(&self) -> usize {
        self.after.len().max(1)
    }

    /// Whether the path has only its first cell.
    pub fn is_empty(&self) -> bool {
        self.len() <= 1
    }

    /// Whether the robot stands on its last cell.
    pub fn done(&self) -> bool {
        self.reached as usize + 1 >= self.len()
    }

    /// H2: folds in news that `robot` has got to `stage` at `index`.
    /// Returns whether it changed anything this robot waits on.
    pub fn hear(&mut self, robot: RobotId, index: u32, stage: Stage) -> bool {
        match self.known.get_mut(&robot) {
            Some(k) if (index, stage) > *k => {
                *k = (index, stage);
                true
            }
            _ => false,
        }
    }

    /// The furthest index `robot` is known to have reached (`None`: it
    /// never waits for it).
    pub fn known_index(&self, robot: RobotId) -> Option<u32> {
        self.known.get(&robot).map(|k| k.0)
    }

    /// The furthest index `robot` is known to have reached and how far
    /// it got there (`None`: it never waits for it).
    pub fn known(&self, robot: RobotId) -> Option<(u32, Stage)> {
        self.known.get(&robot).copied()
    }

    /// Whether it ever waits for `robot`.
    pub fn waits_on(&self, robot: RobotId) -> bool {
        self.known.contains_key(&robot)
    }

    /// How far it has got at the index it reached.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Whether it has turned where it stands (it will not turn there
    /// again).
    pub fn turned(&self) -> bool {
        self.stage >= Stage::Turned
    }

    /// It has turned where it stands, toward its next leg (or needs no
    /// turn there).
    pub fn turn_done(&mut self) {
        self.stage = self.stage.max(Stage::Turned);
    }

    /// It has left the cell it reached, driving straight on into the next
    /// one, which it holds. Returns whether that is news (then it
    /// announces it, H3).
    pub fn leave(&mut self) -> bool {
        let next = self.reached as usize + 1;
        if self.stage < Stage::Left && next < self.len() && self.may_enter(next) {
            self.stage = Stage::Left;
            true
        } else {
            false
        }
    }

    /// H1: whether every condition for entering cell `k` is known to hold.
    pub fn may_enter(&self, k: usize) -> bool {
        self.after.get(k).is_some_and(|c| self.met(c))
    }

    /// H1 for turning: whether the robot may turn on the spot where it
    /// stands, at `path[k]` (no condition recorded: it may).
    pub fn may_turn(&self, k: usize) -> bool {
        self.turn_after.get(k).is_none_or(|c| self.met(c))
    }

    /// The robots whose news the robot lacks to enter cell `k` and, if it
    /// must turn first, to turn at `k - 1`.
    pub fn missing(&self, k: usize, turn: bool) -> Vec<RobotId> {
        let empty = Vec::new();
        let enter = self.after.get(k).unwrap_or(&empty);
        let turning = if turn {
            k.checked_sub(1)
                .and_then(|j| self.turn_after.get(j))
                .unwrap_or(&empty)
        } else {
            &empty
        };
        let mut out: Vec<RobotId> = enter
            .iter()
            .chain(turning)
            .filter(|w| !self.met(std::slice::from_ref(w)))
            .map(|w| w.robot)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    fn met(&self, conds: &[Reached]) -> bool {
        conds.iter().all(|w| {
            let at = if w.robot == self.id {
                (self.reached, self.stage)
            } else {
                self.known
                    .get(&w.robot)
                    .copied()
                    .unwrap_or((0, Stage::Reached))
            };
            at >= w.progress()
        })
    }

    /// The last index of the cells it holds: the cell reached and every
    /// further one it may enter, without a gap.
    pub fn holds_to(&self) -> u32 {
        let mut k = self.reached as usize;
        while k + 1 < self.len() && self.may_enter(k + 1) {
            k += 1;
        }
        k as u32
    }

    /// The robot has reached its next cell, which it must hold. Returns the
    /// index to announce (H3), or `None` if it held no next cell (then
    /// nothing changes).
    pub fn arrive(&mut self) -> Option<u32> {
        let next = self.reached as usize + 1;
        if next < self.len() && self.may_enter(next) {
            self.reached = next as u32;
            self.stage = Stage::Reached;
            Some(self.reached)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(robot: RobotId, index: u32) -> Reached {
        Reached {
            robot,
            index,
            turned: false,
            left: false,
        }
    }

    #[test]
    fn a_robot_enters_only_after_the_one_before_it_has_left() {
        let mut h = Holding::new(1, vec![vec![], vec![r(0, 2)], vec![]], vec![]);
        assert_eq!(h.holds_to(), 0);
        assert_eq!(h.arrive(), None);
        assert!(!h.hear(0, 1, Stage::Reached) || h.holds_to() == 0);
        assert_eq!(h.holds_to(), 0);
        assert!(h.hear(0, 2, Stage::Reached));
        assert_eq!(h.holds_to(), 2);
        assert_eq!(h.arrive(), Some(1));
        assert_eq!(h.arrive(), Some(2));
        assert!(h.done());
        assert_eq!(h.arrive(), None);
    }

    #[test]
    fn old_or_repeated_news_changes_nothing() {
        let mut h = Holding::new(1, vec![vec![], vec![r(0, 3)]], vec![vec![r(0, 1)]]);
        assert!(!h.may_turn(0));
        assert!(h.hear(0, 3, Stage::Reached));
        assert!(h.may_turn(0));
        assert!(!h.hear(0, 3, Stage::Reached));
        assert!(!h.hear(0, 1, Stage::Reached));
        assert!(h.may_enter(1));
        // News of robots it never waits for is not kept.
        assert!(!h.hear(7, 9, Stage::Reached));
        // Turned there is further along than only reached, and left
        // further still.
        assert!(h.hear(0, 3, Stage::Turned));
        assert!(!h.hear(0, 3, Stage::Reached));
        assert!(h.hear(0, 3, Stage::Left));
        assert!(!h.hear(0, 3, Stage::Turned));
        assert!(h.hear(0, 4, Stage::Reached));
    }

    #[test]
    fn the_robot_behind_on_the_line_may_enter_once_the_one_ahead_has_left() {
        let follow = Reached {
            left: true,
            ..r(0, 1)
        };
        let mut h = Holding::new(1, vec![vec![], vec![follow]], vec![]);
        assert!(!h.may_enter(1));
        h.hear(0, 1, Stage::Turned);
        assert!(!h.may_enter(1));
        h.hear(0, 1, Stage::Left);
        assert!(h.may_enter(1));
        // A robot leaves only into a cell it holds.
        let mut ahead = Holding::new(0, vec![vec![], vec![r(2, 1)]], vec![]);
        assert!(!ahead.leave());
        assert_eq!(ahead.stage(), Stage::Reached);
        ahead.hear(2, 1, Stage::Reached);
        assert!(ahead.leave());
        assert!(!ahead.leave());
        assert_eq!(ahead.arrive(), Some(1));
        assert_eq!(ahead.stage(), Stage::Reached);
    }
}
