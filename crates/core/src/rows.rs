//! What the centralised row planner hands each robot: its share of the
//! plan, and nothing about the others beyond what the protocol needs.

use crate::geom::Vec2;
use crate::message::Side;
use serde::{Deserialize, Serialize};

/// One robot's part of the paper's row plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowAssignment {
    /// 1-based row number.
    pub row: u32,
    /// Side the row fills from.
    pub side: Side,
    /// Number of robots in this row (k, or fewer for the last row).
    pub row_size: usize,
    /// Index of the robot's target in the target list.
    pub target: u32,
    /// World position of the target, m.
    pub target_pos: Vec2,
    /// Every target position (for the Phase 0 checks), m.
    pub all_targets: Vec<Vec2>,
    /// Lattice spacing of the target, m.
    pub cell: f64,
    /// Departure slot within the row: the robot leaves `slot` staggers after
    /// its row may move.
    pub slot: usize,
    /// Whether this robot is its row's "last robot", which re-checks
    /// completion and broadcasts ROW_MOVING.
    pub is_last: bool,
    /// Phase 1 waypoints, ending at the robot's starting point, m. Legs
    /// between consecutive waypoints are axis-aligned.
    pub route: Vec<Vec2>,
    /// Target of the robot ahead in the queue at the same starting point,
    /// whose CLAIM this robot waits for before entering.
    pub leader_target: Option<u32>,
    /// Staging waypoints, visited before the protocol starts (ours: a
    /// formation that is not wholly below or above the target first moves
    /// out of the target's columns, then out of its lines), m.
    pub staging: Vec<Vec2>,
    /// Per staging waypoint, how long to wait after the previous step's
    /// STAGED from everyone before driving to it, s.
    pub staging_delays: Vec<f64>,
    /// Every robot's row, planned target and whether it stages, by robot
    /// id (ours): what the protocol needs to know of the others (who
    /// completes a row, who stages, whose target a failed robot leaves).
    /// Always complete: every robot of the plan, this one included.
    pub roster: std::sync::Arc<[Member]>,
}

/// One robot's place in the plan, as every robot knows it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Member {
    /// 1-based row.
    pub row: u32,
    /// Planned target index.
    pub target: u32,
    /// Whether it takes part in staging.
    pub stages: bool,
    /// Whether it is its row's last robot.
    pub is_last: bool,
    /// Its departure slot within its row.
    pub slot: usize,
    /// Where it starts, m.
    pub start: Vec2,
}
