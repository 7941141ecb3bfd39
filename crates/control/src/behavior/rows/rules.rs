//! The row protocol's coordination rules, as plain functions of what a
//! robot knows of the others ([`Knows`]) and of the plan's roster: when a
//! row may move, when a row is complete, when a robot may leave after the
//! one of the slot before. [`super::RowRobot`] decides with these, and the
//! exhaustive model check (`control/tests/protocol_model.rs`) explores
//! them over every interleaving, so what is checked is what the robots run.

use std::collections::BTreeMap;
use swarmform_core::{Member, RobotId};

/// The plan's roster indexed by row, built once: a rule looks at one row's
/// robots, never walks the whole swarm.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rows {
    /// Each row's robots, by ascending id: (id, departure slot, is last).
    by_row: BTreeMap<u32, Vec<(RobotId, usize, bool)>>,
}

impl Rows {
    /// The index of `roster` (robot `i` is `roster[i]`).
    pub fn new(roster: &[Member]) -> Rows {
        let mut by_row: BTreeMap<u32, Vec<(RobotId, usize, bool)>> = BTreeMap::new();
        for (i, m) in roster.iter().enumerate() {
            by_row
                .entry(m.row)
                .or_default()
                .push((i as RobotId, m.slot, m.is_last));
        }
        Rows { by_row }
    }

    fn row(&self, row: u32) -> &[(RobotId, usize, bool)] {
        self.by_row.get(&row).map_or(&[], Vec::as_slice)
    }
}

/// What a robot knows of the others (and of itself).
pub trait Knows {
    /// Robot `j` is known to have finished row `row` (ROW_ROBOT_DONE, or a
    /// heartbeat saying it is parked).
    fn done(&self, j: RobotId, row: u32) -> bool;
    /// Robot `j` is declared failed, by this robot or by anyone it heard.
    fn failed(&self, j: RobotId) -> bool;
    /// Robot `j` has given up (blocked for good).
    fn blocked(&self, j: RobotId) -> bool;
}

/// Done, failed or blocked: nothing more will come of robot `j` for its
/// row `row`.
pub fn accounted(k: &impl Knows, j: RobotId, row: u32) -> bool {
    k.done(j, row) || k.failed(j) || k.blocked(j)
}

/// The robots of row `row`, by id.
pub fn members(rows: &Rows, row: u32) -> impl Iterator<Item = RobotId> + '_ {
    rows.row(row).iter().map(|&(j, _, _)| j)
}

/// The last robot's check (the paper, with failed and blocked robots
/// counted as finished, ours): every one of the `row_size` robots of row
/// `row` is accounted for.
pub fn row_complete(k: &impl Knows, rows: &Rows, row: u32, row_size: usize) -> bool {
    members(rows, row).filter(|&j| accounted(k, j, row)).count() >= row_size
}

/// (ours) Row `row - 2` finished without its last robot to say so: every
/// robot of it is accounted for and its last robot has failed. Row `row`
/// may then move without ROW_MOVING.
pub fn row_before_finished_silently(k: &impl Knows, rows: &Rows, row: u32) -> bool {
    let Some(r) = row.checked_sub(2).filter(|&r| r >= 1) else {
        return false;
    };
    let row_r = rows.row(r);
    let last_failed = row_r.iter().any(|&(j, _, last)| last && k.failed(j));
    last_failed && row_r.iter().all(|&(j, _, _)| accounted(k, j, r))
}

/// (ours) The robot of slot `slot - 1` in row `row`, which must have left
/// (or never will) before the robot of slot `slot` leaves.
pub fn predecessor(rows: &Rows, row: u32, slot: usize) -> Option<RobotId> {
    let slot = slot.checked_sub(1)?;
    rows.row(row)
        .iter()
        .find(|&&(_, s, _)| s == slot)
        .map(|&(j, _, _)| j)
}

/// (ours) The robot of slot `slot` of row `row` may leave: it has no
/// predecessor, or the predecessor is accounted for, or it `departed`
/// (heard to leave, long enough ago).
pub fn predecessor_clear(
    k: &impl Knows,
    rows: &Rows,
    row: u32,
    slot: usize,
    departed: impl Fn(RobotId) -> bool,
) -> bool {
    match predecessor(rows, row, slot) {
        None => true,
        Some(j) => accounted(k, j, row) || departed(j),
    }
}
