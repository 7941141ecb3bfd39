//! The paper's centralised part of "Row-Based Formation with Distributed
//! Completion Tracking": rows of k robots, sides by row parity, the split of
//! the targets between the sides, centre-out ordering, and each robot's
//! Phase 1 route. The rules the paper leaves open are ours and are written in
//! `docs/protocol.md`; each is marked "(ours)" below.

mod sides;
mod staging;
#[cfg(test)]
mod tests;

pub use sides::centre_out;

use swarmform_core::{Member, RowAssignment, Side, Vec2};

/// Why a scenario cannot be planned with rows.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RowsError {
    /// As many robots as targets are needed.
    #[error("{robots} robots for {targets} targets")]
    Count {
        /// Robots in the start formation.
        robots: usize,
        /// Cells of the target shape.
        targets: usize,
    },
    /// The start formation is empty.
    #[error("no robots")]
    NoRobots,
    /// A robot has Phase 0 robots on both sides of its line.
    #[error("robot {robot} cannot leave the target area along its line: robots already on targets (Phase 0) stand on both sides of it (docs/protocol.md, rule 8)")]
    NoExit {
        /// The robot.
        robot: usize,
    },
    /// A Phase 0 robot stands between a starting line and a target.
    #[error("robot {blocker}, already on a target (Phase 0), blocks the way from the {side:?} starting line to target {target} on its line")]
    Phase0InTheWay {
        /// The robot in the way.
        blocker: usize,
        /// The side of the starting line.
        side: Side,
        /// The target it keeps out of reach.
        target: u32,
    },
    /// A robot of another row stands on a robot's way out of the start.
    #[error("robot {robot} cannot leave the start formation along its line: robot {blocker} of another row stands in the way (rows are k robots in reading order; make the start grid k wide, or leave the last line short)")]
    StartBlocked {
        /// The robot that cannot leave.
        robot: usize,
        /// The robot in its way.
        blocker: usize,
    },
}

/// Inputs of the row planner.
#[derive(Debug, Clone)]
pub struct RowsInput<'a> {
    /// Start positions, robot id = index (reading order of the start grid).
    pub starts: &'a [Vec2],
    /// Target cell centres.
    pub targets: &'a [Vec2],
    /// Robots per row (the paper's k = 6).
    pub row_size: usize,
    /// Lattice cell, m.
    pub cell: f64,
    /// Tolerance epsilon, m (Phase 0).
    pub epsilon: f64,
}

/// The plan for every robot, plus the geometry for plots and docs.
#[derive(Debug, Clone, PartialEq)]
pub struct RowsPlan {
    /// One assignment per robot, by id.
    pub robots: Vec<RowAssignment>,
    /// Whether each robot was matched in Phase 0 (already on a target).
    pub phase0: Vec<bool>,
    /// The paper's starting lines `x_start(RIGHT)`, `x_start(LEFT)`, m.
    pub start_lines: [f64; 2],
    /// The lanes robots travel along to reach their starting points, m.
    pub lanes: [f64; 2],
    /// How far the moving robots step in y in the second staging step, m;
    /// 0 when the formation already lies below or above the target.
    pub shift: f64,
}

/// Lattice cells between the outermost queue place and the lane (ours):
/// keeps a robot in the lane a full cell clear of robots waiting at
/// their starting points.
pub const LANE_MARGIN_CELLS: f64 = 1.0;

/// Seconds between lines stepping out of the target's lines in staging
/// (ours).
pub const STAGING_STAGGER_S: f64 = 2.0;

/// Factor by which staging widens the spacing of each line's moving robots
/// (ours): 0.25 m becomes 0.3 m.
pub const STAGING_SPREAD: f64 = 1.2;

fn side_index(s: Side) -> usize {
    match s {
        Side::Right => 0,
        Side::Left => 1,
    }
}

/// Plans rows. See the module doc.
pub fn plan_rows(inp: &RowsInput<'_>) -> Result<RowsPlan, RowsError> {
    let (starts, targets, k) = (inp.starts, inp.targets, inp.row_size.max(1));
    let n = starts.len();
    if n != targets.len() {
        return Err(RowsError::Count {
            robots: n,
            targets: targets.len(),
        });
    }
    if n == 0 {
        return Err(RowsError::NoRobots);
    }
    let p0 = Phase0::match_targets(starts, targets, inp.epsilon);
    let moving: Vec<usize> = (0..n).filter(|&i| !p0.on[i]).collect();
    let st = staging::Staging::plan(starts, targets, &p0.on, &moving, inp.cell)?;
    let row_of = |i: usize| (i / k) as u32 + 1;
    let geometry = sides::Sides::plan(&st.staged, targets, &p0, &moving, inp.cell, &row_of)?;
    let mut robots: Vec<Option<RowAssignment>> = vec![None; n];
    for m in geometry.moving {
        let i = m.robot;
        robots[i] = Some(RowAssignment {
            staging: st.waypoints(i),
            staging_delays: st.delays(i),
            ..m.assignment
        });
    }
    phase0_out_of_the_way(&robots, &st.staged, &p0.on, inp.cell)?;
    // Phase 0 robots: done at once; the last robot of an all-Phase-0 row is
    // its highest id.
    for (i, slot) in robots.iter_mut().enumerate() {
        if slot.is_none() {
            let r = row_of(i);
            let members: Vec<usize> = (0..n).filter(|&j| row_of(j) == r).collect();
            let any_moving = members.iter().any(|&j| !p0.on[j]);
            let t = p0.target_of[i];
            *slot = Some(RowAssignment {
                row: r,
                side: Side::of_row(r),
                row_size: members.len(),
                target: t as u32,
                target_pos: targets[t],
                all_targets: targets.to_vec(),
                cell: inp.cell,
                slot: 0,
                is_last: !any_moving && members.last() == Some(&i),
                route: Vec::new(),
                leader_target: None,
                staging: Vec::new(),
                staging_delays: Vec::new(),
                roster: Vec::new().into(),
            });
        }
    }
    let mut robots: Vec<RowAssignment> = robots
        .into_iter()
        .map(|r| r.expect("every robot planned"))
        .collect();
    let roster: std::sync::Arc<[Member]> = robots
        .iter()
        .zip(&st.staged)
        .map(|(a, &start)| Member {
            row: a.row,
            target: a.target,
            stages: !a.staging.is_empty(),
            is_last: a.is_last,
            slot: a.slot,
            start,
        })
        .collect();
    for a in &mut robots {
        a.roster = roster.clone();
    }
    Ok(RowsPlan {
        shift: st.shift,
        robots,
        phase0: p0.on,
        start_lines: geometry.start_lines,
        lanes: geometry.lanes,
    })
}

/// Phase 0, centrally: a robot already within epsilon of a target keeps
/// it.
pub(crate) struct Phase0 {
    /// Whether each robot is on a target.
    pub on: Vec<bool>,
    /// Whether each target is taken by a Phase 0 robot.
    pub taken: Vec<bool>,
    /// Each Phase 0 robot's target (`usize::MAX` for the others).
    pub target_of: Vec<usize>,
}

impl Phase0 {
    fn match_targets(starts: &[Vec2], targets: &[Vec2], epsilon: f64) -> Phase0 {
        let n = starts.len();
        let mut p = Phase0 {
            on: vec![false; n],
            taken: vec![false; n],
            target_of: vec![usize::MAX; n],
        };
        for (i, s) in starts.iter().enumerate() {
            if let Some(j) = (0..n).find(|&j| !p.taken[j] && s.dist(targets[j]) <= epsilon) {
                p.on[i] = true;
                p.taken[j] = true;
                p.target_of[i] = j;
            }
        }
        p
    }
}

/// (ours) A robot parked by Phase 0 must not stand between a moving
/// robot's starting line and its target.
fn phase0_out_of_the_way(
    robots: &[Option<RowAssignment>],
    starts: &[Vec2],
    phase0: &[bool],
    c: f64,
) -> Result<(), RowsError> {
    for r in robots.iter().flatten() {
        let tp = r.target_pos;
        if let Some(j) = (0..starts.len()).find(|&j| {
            phase0[j]
                && (starts[j].y - tp.y).abs() < 0.5 * c
                && r.side.sign() * (starts[j].x - tp.x) > 0.0
        }) {
            return Err(RowsError::Phase0InTheWay {
                blocker: j,
                side: r.side,
                target: r.target,
            });
        }
    }
    Ok(())
}

/// Bounding box `(x0, x1, y0, y1)` of some points, m.
pub(crate) fn bbox(pts: &[Vec2]) -> (f64, f64, f64, f64) {
    pts.iter().fold(
        (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
        |(x0, x1, y0, y1), p| (x0.min(p.x), x1.max(p.x), y0.min(p.y), y1.max(p.y)),
    )
}
