//! The paper's centralised part of "Row-Based Formation with Distributed
//! Completion Tracking": rows of k robots, sides by row parity, the split of
//! the targets between the sides, centre-out ordering, and each robot's
//! Phase 1 route. The rules the paper leaves open are ours and are written in
//! `docs/protocol.md`; each is marked "(ours)" below.

use swarmform_core::paper::START_LINE_OFFSET;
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
    let (starts, targets, k, c) = (inp.starts, inp.targets, inp.row_size.max(1), inp.cell);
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
    let bbox = |pts: &[Vec2]| {
        pts.iter().fold(
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
            |(x0, x1, y0, y1), p| (x0.min(p.x), x1.max(p.x), y0.min(p.y), y1.max(p.y)),
        )
    };
    let (tx0, tx1, ty0, ty1) = bbox(targets);

    // Phase 0, centrally: a robot already within epsilon of a target keeps it.
    let mut phase0 = vec![false; n];
    let mut target_taken = vec![false; n];
    let mut target_of = vec![usize::MAX; n];
    for (i, s) in starts.iter().enumerate() {
        if let Some(j) = (0..n).find(|&j| !target_taken[j] && s.dist(targets[j]) <= inp.epsilon) {
            phase0[i] = true;
            target_taken[j] = true;
            target_of[i] = j;
        }
    }
    let moving: Vec<usize> = (0..n).filter(|&i| !phase0[i]).collect();
    // (ours) Phase 1 routes are axis-aligned and the protocol has no
    // avoidance: they need the moving robots wholly below or above the
    // target area, a cell clear of it. Any other layout is first "staged":
    // (1) a robot standing within a cell of the target's columns slides
    // along its own line until it is two cells clear of them, toward the
    // side with no Phase 0 robot in the way; (2) once every robot has done that, all step
    // together straight down (or up, if shorter) out of the target's lines.
    let mut step1 = vec![0.0; n];
    let line_of = |p: Vec2| ((p.y - targets[0].y) / c).round() as i64;
    let (inner_l, inner_r) = (tx0 - 2.0 * c, tx1 + 2.0 * c);
    let mut groups: std::collections::BTreeMap<(i64, i8), Vec<usize>> = Default::default();
    let clear_of_lines = |pts: &[Vec2]| {
        let (_, _, my0, my1) = bbox(pts);
        pts.is_empty() || my1 + c <= ty0 + 1e-9 || my0 - c >= ty1 - 1e-9
    };
    let needs_staging = !clear_of_lines(&moving.iter().map(|&i| starts[i]).collect::<Vec<_>>());
    for &i in moving.iter().filter(|_| needs_staging) {
        let p = starts[i];
        // Already a cell clear of the target's columns: it can step down.
        if p.x <= tx0 - c + 1e-9 || p.x >= tx1 + c - 1e-9 {
            continue;
        }
        let blocked = |dir: f64| {
            (0..n).any(|j| {
                phase0[j] && line_of(starts[j]) == line_of(p) && dir * (starts[j].x - p.x) > 0.0
            })
        };
        let prefer_left = p.x - inner_l <= inner_r - p.x;
        let dir = match (blocked(-1.0), blocked(1.0)) {
            (false, false) => if prefer_left { -1 } else { 1 },
            (false, true) => -1,
            (true, false) => 1,
            (true, true) => {
                return Err(RowsError::NoExit { robot: i })
            }
        };
        groups.entry((line_of(p), dir)).or_default().push(i);
    }
    let exiting: Vec<usize> = groups.values().flatten().copied().collect();
    for ((line, dir), members) in &groups {
        let d = *dir as f64;
        // Slide the group rigidly until its innermost robot is two cells
        // out, pushing the moving robots beyond it along, so that the line
        // keeps its order and spacing.
        let innermost = members
            .iter()
            .map(|&i| starts[i].x)
            .min_by(|a, b| (d * a).total_cmp(&(d * b)))
            .unwrap_or(0.0);
        let dx = if d < 0.0 {
            inner_l - innermost
        } else {
            inner_r - innermost
        };
        for &i in &moving {
            let p = starts[i];
            let beyond = line_of(p) == *line && d * (p.x - innermost) >= -1e-9;
            if beyond && (members.contains(&i) || !exiting.contains(&i)) {
                step1[i] = dx;
            }
        }
    }
    // (ours) While sliding, spread each line's moving robots to
    // STAGING_SPREAD x their spacing, away from the target: staged robots
    // turn in place next to each other, and at 0.25 m two estimates 2 cm
    // off leave less than the 0.2015 m a turning Burger needs beside one
    // facing across.
    if needs_staging {
        let tcx = 0.5 * (tx0 + tx1);
        let mut lines_dirs: std::collections::BTreeMap<(i64, i8), Vec<usize>> = Default::default();
        for &i in &moving {
            let x = starts[i].x + step1[i];
            let d: i8 = if x >= tcx { 1 } else { -1 };
            lines_dirs
                .entry((line_of(starts[i]), d))
                .or_default()
                .push(i);
        }
        for ((_, d), members) in &lines_dirs {
            let d = *d as f64;
            let anchor = members
                .iter()
                .map(|&i| starts[i].x + step1[i])
                .min_by(|a, b| (d * a).total_cmp(&(d * b)))
                .unwrap_or(0.0);
            for &i in members {
                let x = starts[i].x + step1[i];
                step1[i] += (x - anchor) * (STAGING_SPREAD - 1.0);
            }
        }
    }
    let mut shift = 0.0;
    let after1: Vec<Vec2> = moving
        .iter()
        .map(|&i| starts[i] + Vec2::new(step1[i], 0.0))
        .collect();
    if !clear_of_lines(&after1) {
        let (_, _, my0, my1) = bbox(&after1);
        let down = ty0 - c - my1;
        let up = ty1 + c - my0;
        shift = if down.abs() <= up.abs() { down } else { up };
    }
    let staged_any = shift != 0.0 || step1.iter().any(|&d| d != 0.0);
    // The step out of the target's lines spreads the lines too: the line
    // nearest the target steps `shift`, each one farther steps a further
    // (STAGING_SPREAD - 1) cells, so 0.25 m between lines becomes 0.3 m.
    let mut step_lines: Vec<i64> = moving.iter().map(|&i| line_of(starts[i])).collect();
    step_lines.sort_unstable();
    step_lines.dedup();
    let extra = |i: usize| -> f64 {
        let l = line_of(starts[i]);
        let rank = if shift < 0.0 {
            step_lines.iter().rev().position(|&x| x == l)
        } else {
            step_lines.iter().position(|&x| x == l)
        };
        shift.signum() * rank.unwrap_or(0) as f64 * c * (STAGING_SPREAD - 1.0)
    };
    let staging_of = |i: usize| -> Vec<Vec2> {
        if !staged_any || phase0[i] {
            return Vec::new();
        }
        let p = starts[i];
        vec![
            Vec2::new(p.x + step1[i], p.y),
            Vec2::new(
                p.x + step1[i],
                p.y + shift + if shift != 0.0 { extra(i) } else { 0.0 },
            ),
        ]
    };
    let staged: Vec<Vec2> = (0..n)
        .map(|i| staging_of(i).last().copied().unwrap_or(starts[i]))
        .collect();
    // Lines step out of the target's lines front first, STAGING_STAGGER_S
    // apart: robots that slid must turn before they step, and a line that
    // needs no turn would otherwise run into the one ahead of it.
    let mut lines: Vec<i64> = moving.iter().map(|&i| line_of(starts[i])).collect();
    lines.sort_unstable();
    lines.dedup();
    if shift > 0.0 {
        lines.reverse();
    }
    let staging_delays = |i: usize| -> Vec<f64> {
        if !staged_any || phase0[i] {
            return Vec::new();
        }
        let rank = lines
            .iter()
            .position(|&l| l == line_of(starts[i]))
            .unwrap_or(0);
        vec![0.0, rank as f64 * STAGING_STAGGER_S]
    };
    let starts = &staged[..];
    let (sx0, sx1, _, _) = bbox(starts);
    let row_of = |i: usize| (i / k) as u32 + 1;
    let centroid = targets.iter().fold(Vec2::ZERO, |a, &p| a + p) * (1.0 / n as f64);

    // Split the free targets between the sides (ours): RIGHT takes the
    // rightmost ones, as many as its rows have moving robots, so that on
    // every line of the shape each side holds one contiguous outer run.
    let right_count = moving
        .iter()
        .filter(|&&i| Side::of_row(row_of(i)) == Side::Right)
        .count();
    let mut free: Vec<usize> = (0..n).filter(|&j| !target_taken[j]).collect();
    free.sort_by(|&a, &b| {
        let (pa, pb) = (targets[a], targets[b]);
        pb.x.total_cmp(&pa.x)
            .then(
                (pa.y - centroid.y)
                    .abs()
                    .total_cmp(&(pb.y - centroid.y).abs()),
            )
            .then(pa.y.total_cmp(&pb.y))
    });
    let (right_t, left_t) = free.split_at(right_count);

    let start_lines = [tx1 + START_LINE_OFFSET, tx0 - START_LINE_OFFSET];
    let mut robots: Vec<Option<RowAssignment>> = vec![None; n];
    let mut lanes = [0.0; 2];
    for (side, side_targets) in [(Side::Right, right_t), (Side::Left, left_t)] {
        let seq = centre_out(side_targets, targets, centroid, side);
        let rows_of_side: Vec<u32> = {
            let mut r: Vec<u32> = moving
                .iter()
                .map(|&i| row_of(i))
                .filter(|&r| Side::of_row(r) == side)
                .collect();
            r.dedup();
            r
        };
        // Queue places: targets of one row on one line share a starting
        // point; the deeper one takes it, the next waits a cell further out.
        let mut cursor = 0;
        let mut row_targets: Vec<(u32, Vec<usize>)> = Vec::new();
        for &r in &rows_of_side {
            let m = moving.iter().filter(|&&i| row_of(i) == r).count();
            row_targets.push((r, seq[cursor..cursor + m].to_vec()));
            cursor += m;
        }
        let mut max_queue = 0usize;
        let queue_place = |ts: &[usize], t: usize| -> usize {
            ts.iter()
                .filter(|&&u| {
                    (targets[u].y - targets[t].y).abs() < 1e-9
                        && side.sign() * (targets[u].x - targets[t].x) < 0.0
                })
                .count()
        };
        for (_, ts) in &row_targets {
            for &t in ts {
                max_queue = max_queue.max(queue_place(ts, t));
            }
        }
        let si = side_index(side);
        let x_start = start_lines[si];
        let s_edge = if side == Side::Right { sx1 } else { sx0 };
        let lane = if side == Side::Right {
            (x_start + (max_queue as f64 + 1.0 + LANE_MARGIN_CELLS) * c)
                .max(s_edge + (1.0 + LANE_MARGIN_CELLS) * c)
        } else {
            (x_start - (max_queue as f64 + 1.0 + LANE_MARGIN_CELLS) * c)
                .min(s_edge - (1.0 + LANE_MARGIN_CELLS) * c)
        };
        lanes[si] = lane;
        for (r, ts) in &row_targets {
            let members: Vec<usize> = moving
                .iter()
                .copied()
                .filter(|&i| row_of(i) == *r)
                .collect();
            let row_size = (0..n).filter(|&i| row_of(i) == *r).count();
            // Departure order (ours): nearest to the lane first, so nobody
            // overtakes on the way out of the start formation.
            let mut by_exit = members.clone();
            by_exit.sort_by(|&a, &b| {
                (starts[a].x - lane)
                    .abs()
                    .total_cmp(&(starts[b].x - lane).abs())
                    .then(a.cmp(&b))
            });
            check_exit_clear(&by_exit, starts, lane, c, |i| row_of(i) == *r)?;
            // Lane order (ours): the first out travels farthest along the
            // lane; on one line the deeper target goes first.
            let mut by_lane = ts.clone();
            let y_from = starts[members[0]].y;
            by_lane.sort_by(|&a, &b| {
                (targets[b].y - y_from)
                    .abs()
                    .total_cmp(&(targets[a].y - y_from).abs())
                    .then(queue_place(ts, a).cmp(&queue_place(ts, b)))
            });
            for (slot, (&i, &t)) in by_exit.iter().zip(&by_lane).enumerate() {
                let q = queue_place(ts, t);
                let tp = targets[t];
                let start_point = Vec2::new(x_start + side.sign() * q as f64 * c, tp.y);
                let p = starts[i];
                let route = vec![Vec2::new(lane, p.y), Vec2::new(lane, tp.y), start_point];
                let leader_target = (q > 0)
                    .then(|| {
                        ts.iter()
                            .copied()
                            .filter(|&u| {
                                (targets[u].y - tp.y).abs() < 1e-9 && queue_place(ts, u) == q - 1
                            })
                            .map(|u| u as u32)
                            .next()
                    })
                    .flatten();
                target_of[i] = t;
                robots[i] = Some(RowAssignment {
                    row: *r,
                    side,
                    row_size,
                    target: t as u32,
                    target_pos: tp,
                    all_targets: targets.to_vec(),
                    cell: c,
                    slot,
                    is_last: slot + 1 == members.len(),
                    route,
                    leader_target,
                    staging: staging_of(i),
                    staging_delays: staging_delays(i),
                    stagers: if staged_any { moving.len() } else { 0 },
                    roster: Vec::new(),
                });
            }
        }
    }
    // (ours) A robot parked by Phase 0 must not stand between a moving
    // robot's starting line and its target.
    for r in robots.iter().flatten() {
        let tp = r.target_pos;
        if let Some(j) = (0..n).find(|&j| {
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
    // Phase 0 robots: done at once; the last robot of an all-Phase-0 row is
    // its highest id.
    for i in 0..n {
        if robots[i].is_none() {
            let r = row_of(i);
            let members: Vec<usize> = (0..n).filter(|&j| row_of(j) == r).collect();
            let any_moving = members.iter().any(|&j| !phase0[j]);
            let t = target_of[i];
            robots[i] = Some(RowAssignment {
                row: r,
                side: Side::of_row(r),
                row_size: members.len(),
                target: t as u32,
                target_pos: targets[t],
                all_targets: targets.to_vec(),
                cell: c,
                slot: 0,
                is_last: !any_moving && members.last() == Some(&i),
                route: Vec::new(),
                leader_target: None,
                staging: Vec::new(),
                staging_delays: Vec::new(),
                stagers: 0,
                roster: Vec::new(),
            });
        }
    }
    let mut robots: Vec<RowAssignment> = robots
        .into_iter()
        .map(|r| r.expect("every robot planned"))
        .collect();
    let roster: Vec<Member> = robots
        .iter()
        .zip(starts)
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
        shift,
        robots,
        phase0,
        start_lines,
        lanes,
    })
}

/// Centre-out order of one side's targets: by distance from the shape's
/// centroid (the paper), ties broken by angle-free keys (y, then x) for
/// determinism; then, on each line of the shape, the targets are re-dealt so
/// that the inner one (nearest the other side) comes first (ours: a robot
/// enters its line from the outside and must not pass a robot already parked).
pub fn centre_out(ts: &[usize], targets: &[Vec2], centroid: Vec2, side: Side) -> Vec<usize> {
    let mut seq = ts.to_vec();
    seq.sort_by(|&a, &b| {
        targets[a]
            .dist(centroid)
            .total_cmp(&targets[b].dist(centroid))
            .then(targets[a].y.total_cmp(&targets[b].y))
            .then(targets[a].x.total_cmp(&targets[b].x))
    });
    let mut lines: Vec<f64> = seq.iter().map(|&t| targets[t].y).collect();
    lines.sort_by(f64::total_cmp);
    lines.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    for y in lines {
        let slots: Vec<usize> = (0..seq.len())
            .filter(|&s| (targets[seq[s]].y - y).abs() < 1e-9)
            .collect();
        let mut on_line: Vec<usize> = slots.iter().map(|&s| seq[s]).collect();
        on_line.sort_by(|&a, &b| {
            (side.sign() * targets[a].x).total_cmp(&(side.sign() * targets[b].x))
        });
        for (s, t) in slots.into_iter().zip(on_line) {
            seq[s] = t;
        }
    }
    seq
}

/// (ours) A robot leaves the start formation along its own line toward the
/// lane; nobody of another row may stand in the way.
fn check_exit_clear(
    members: &[usize],
    starts: &[Vec2],
    lane: f64,
    c: f64,
    same_row: impl Fn(usize) -> bool,
) -> Result<(), RowsError> {
    for &i in members {
        let p = starts[i];
        let (lo, hi) = if lane > p.x { (p.x, lane) } else { (lane, p.x) };
        if let Some(j) = (0..starts.len()).find(|&j| {
            j != i
                && !same_row(j)
                && (starts[j].y - p.y).abs() < 0.5 * c
                && starts[j].x > lo
                && starts[j].x < hi
        }) {
            return Err(RowsError::StartBlocked {
                robot: i,
                blocker: j,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmform_core::Shape;

    fn paper() -> (Vec<Vec2>, Vec<Vec2>) {
        let target = Shape::builtin("arrowhead", None, 0.25, Vec2::ZERO)
            .unwrap()
            .centred_at(Vec2::ZERO);
        let start = Shape::builtin("rectangle", Some((6, 6)), 0.25, Vec2::ZERO)
            .unwrap()
            .centred_at(Vec2::new(0.0, -2.0));
        (
            start.positions_reading_order(),
            target.cells.iter().map(|&c| target.cell_pos(c)).collect(),
        )
    }

    fn plan() -> RowsPlan {
        let (s, t) = paper();
        plan_rows(&RowsInput {
            starts: &s,
            targets: &t,
            row_size: 6,
            cell: 0.25,
            epsilon: 0.05,
        })
        .unwrap()
    }

    #[test]
    fn rows_sides_and_counts() {
        let p = plan();
        for (i, r) in p.robots.iter().enumerate() {
            assert_eq!(r.row, i as u32 / 6 + 1);
            assert_eq!(
                r.side,
                if r.row % 2 == 1 {
                    Side::Right
                } else {
                    Side::Left
                }
            );
            assert_eq!(r.row_size, 6);
        }
        let mut t: Vec<u32> = p.robots.iter().map(|r| r.target).collect();
        t.sort();
        assert_eq!(
            t,
            (0..36).collect::<Vec<_>>(),
            "targets must be a permutation"
        );
        // Every RIGHT target lies right of (or level with) every LEFT target.
        let min_r = p
            .robots
            .iter()
            .filter(|r| r.side == Side::Right)
            .map(|r| r.target_pos.x)
            .fold(f64::MAX, f64::min);
        let max_l = p
            .robots
            .iter()
            .filter(|r| r.side == Side::Left)
            .map(|r| r.target_pos.x)
            .fold(f64::MIN, f64::max);
        assert!(min_r >= max_l - 1e-9);
    }

    #[test]
    fn rows_fill_centre_out_and_lines_inside_out() {
        let (_, t) = paper();
        let p = plan();
        let c = t.iter().fold(Vec2::ZERO, |a, &q| a + q) * (1.0 / 36.0);
        for side in [Side::Right, Side::Left] {
            let mut rows: Vec<u32> = p
                .robots
                .iter()
                .filter(|r| r.side == side)
                .map(|r| r.row)
                .collect();
            rows.sort();
            rows.dedup();
            // Mean distance from the centroid grows row by row.
            let mean = |row: u32| {
                let d: Vec<f64> = p
                    .robots
                    .iter()
                    .filter(|r| r.row == row)
                    .map(|r| r.target_pos.dist(c))
                    .collect();
                d.iter().sum::<f64>() / d.len() as f64
            };
            for w in rows.windows(2) {
                assert!(
                    mean(w[0]) < mean(w[1]),
                    "row {} not inside row {}",
                    w[0],
                    w[1]
                );
            }
            // On one line, an earlier row's target is never outside a later row's.
            for a in p.robots.iter().filter(|r| r.side == side) {
                for b in p.robots.iter().filter(|r| r.side == side && r.row > a.row) {
                    if (a.target_pos.y - b.target_pos.y).abs() < 1e-9 {
                        assert!(side.sign() * (b.target_pos.x - a.target_pos.x) > 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn routes_end_on_the_starting_line_outside_the_target() {
        let p = plan();
        for r in &p.robots {
            let end = *r.route.last().unwrap();
            let si = side_index(r.side);
            assert!((end.y - r.target_pos.y).abs() < 1e-12);
            assert!(r.side.sign() * (end.x - p.start_lines[si]) >= -1e-12);
            for w in r.route.windows(2) {
                assert!(w[0].x == w[1].x || w[0].y == w[1].y, "leg not axis-aligned");
            }
            assert_eq!(r.route[0].x, p.lanes[si]);
        }
        // Exactly one last robot per row, the one departing last.
        for row in 1..=6 {
            let last: Vec<_> = p
                .robots
                .iter()
                .filter(|r| r.row == row && r.is_last)
                .collect();
            assert_eq!(last.len(), 1);
            assert_eq!(last[0].slot, 5);
        }
    }

    #[test]
    fn phase0_robots_keep_their_cells() {
        let (mut s, t) = paper();
        // Put the first robot exactly on the top line's rightmost target, the
        // inner end of a line LEFT fills: it keeps it, and nobody must pass it.
        let top = t.iter().map(|q| q.y).fold(f64::MIN, f64::max);
        let on_top: Vec<usize> = (0..36).filter(|&j| (t[j].y - top).abs() < 1e-9).collect();
        let inner = *on_top
            .iter()
            .max_by(|&&a, &&b| t[a].x.total_cmp(&t[b].x))
            .unwrap();
        let outer = *on_top
            .iter()
            .min_by(|&&a, &&b| t[a].x.total_cmp(&t[b].x))
            .unwrap();
        s[0] = t[inner];
        let p = plan_rows(&RowsInput {
            starts: &s,
            targets: &t,
            row_size: 6,
            cell: 0.25,
            epsilon: 0.05,
        })
        .unwrap();
        assert!(p.phase0[0] && p.robots[0].target == inner as u32 && p.robots[0].route.is_empty());
        assert_eq!(p.phase0.iter().filter(|&&b| b).count(), 1);
        // On the outer end it would block the LEFT robots' way in: rejected.
        s[0] = t[outer];
        let e = plan_rows(&RowsInput {
            starts: &s,
            targets: &t,
            row_size: 6,
            cell: 0.25,
            epsilon: 0.05,
        })
        .unwrap_err();
        assert!(matches!(e, RowsError::Phase0InTheWay { .. }), "{e}");
        // ...unless every robot is on a target: then all are Phase 0.
        let p = plan_rows(&RowsInput {
            starts: &t,
            targets: &t,
            row_size: 6,
            cell: 0.25,
            epsilon: 0.05,
        })
        .unwrap();
        assert!(p.phase0.iter().all(|&b| b));
        assert!(p
            .robots
            .iter()
            .enumerate()
            .all(|(i, r)| r.target == i as u32));
    }

    #[test]
    fn layout_beside_the_target_is_staged_below_it() {
        let (s, t) = paper();
        let beside: Vec<Vec2> = s.iter().map(|p| Vec2::new(p.x - 2.0, p.y + 2.0)).collect();
        let p = plan_rows(&RowsInput {
            starts: &beside,
            targets: &t,
            row_size: 6,
            cell: 0.25,
            epsilon: 0.05,
        })
        .unwrap();
        let ty0 = t.iter().map(|q| q.y).fold(f64::MAX, f64::min);
        assert!(p.shift < 0.0, "steps down: {}", p.shift);
        // Lines are spread to 0.3 m.
        let xs: Vec<f64> = p.robots[..6].iter().map(|r| r.staging[0].x).collect();
        for w in xs.windows(2) {
            assert!(((w[1] - w[0]).abs() - 0.3).abs() < 1e-9, "{xs:?}");
        }
        // And so are the lines, once staged.
        let ys: Vec<f64> = (0..6).map(|row| p.robots[row * 6].staging[1].y).collect();
        for w in ys.windows(2) {
            assert!(((w[0] - w[1]) - 0.3).abs() < 1e-9, "{ys:?}");
        }
        for (i, r) in p.robots.iter().enumerate() {
            assert_eq!(r.staging.len(), 2);
            assert_eq!(r.stagers, 36);
            // Already clear of the target's columns: it stays on its line
            // (spread out from the robot nearest the target), then goes
            // straight down.
            assert_eq!(r.staging[0].y, beside[i].y);
            assert!(
                r.staging[0].x <= beside[i].x + 1e-12,
                "spreads away from the target"
            );
            assert_eq!(r.staging[1].x, r.staging[0].x);
            assert!(r.staging[1].y + 0.25 <= ty0 + 1e-9);
            // The route starts from the staged position's line.
            assert_eq!(r.route[0].y, r.staging[1].y);
        }
    }

    #[test]
    fn a_robot_walled_in_by_phase0_robots_is_rejected() {
        // Targets: two cells on the bottom line and one above; the middle
        // robot of the start line has a parked robot on each side.
        let t = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.5, 0.0),
            Vec2::new(0.5, 0.25),
        ];
        let s = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(0.25, 0.0),
            Vec2::new(0.5, 0.0),
        ];
        let e = plan_rows(&RowsInput {
            starts: &s,
            targets: &t,
            row_size: 6,
            cell: 0.25,
            epsilon: 0.05,
        })
        .unwrap_err();
        assert!(matches!(e, RowsError::NoExit { .. }), "{e}");
    }
}
