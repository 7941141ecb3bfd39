//! The paper row partition (filled in by the rows planner).
