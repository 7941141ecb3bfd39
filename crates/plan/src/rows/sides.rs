//! The two sides (the paper's rule: odd rows fill from the RIGHT, even
//! ones from the LEFT): the split of the free targets between them (ours),
//! centre-out order (the paper), queue places at the starting lines, the
//! lanes, departure and lane order (ours), and each moving robot's route.

use super::{bbox, side_index, Phase0, RowsError, LANE_MARGIN_CELLS};
use swarmform_core::paper::START_LINE_OFFSET;
use swarmform_core::{RowAssignment, Side, Vec2};

/// One moving robot's assignment, staging aside.
pub(crate) struct Planned {
    /// The robot.
    pub robot: usize,
    /// Its assignment, with empty staging and roster.
    pub assignment: RowAssignment,
}

/// Both sides planned.
pub(crate) struct Sides {
    /// The paper's starting lines `x_start(RIGHT)`, `x_start(LEFT)`, m.
    pub start_lines: [f64; 2],
    /// The lanes, m.
    pub lanes: [f64; 2],
    /// Every moving robot's assignment.
    pub moving: Vec<Planned>,
}

impl Sides {
    /// Plans both sides for the `moving` robots standing at `starts` (where
    /// staging left them); `row_of` numbers the rows.
    pub fn plan(
        starts: &[Vec2],
        targets: &[Vec2],
        p0: &Phase0,
        moving: &[usize],
        c: f64,
        row_of: &dyn Fn(usize) -> u32,
    ) -> Result<Sides, RowsError> {
        let n = starts.len();
        let (tx0, tx1, _, _) = bbox(targets);
        let (sx0, sx1, _, _) = bbox(starts);
        let centroid = targets.iter().fold(Vec2::ZERO, |a, &p| a + p) * (1.0 / n as f64);

        // Split the free targets between the sides (ours): RIGHT takes the
        // rightmost ones, as many as its rows have moving robots, so that on
        // every line of the shape each side holds one contiguous outer run.
        let right_count = moving
            .iter()
            .filter(|&&i| Side::of_row(row_of(i)) == Side::Right)
            .count();
        let mut free: Vec<usize> = (0..n).filter(|&j| !p0.taken[j]).collect();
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
        let mut planned = Vec::new();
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
                                    (targets[u].y - tp.y).abs() < 1e-9
                                        && queue_place(ts, u) == q - 1
                                })
                                .map(|u| u as u32)
                                .next()
                        })
                        .flatten();
                    planned.push(Planned {
                        robot: i,
                        assignment: RowAssignment {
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
                            // Staging and the roster are filled in by the caller.
                            staging: Vec::new(),
                            staging_delays: Vec::new(),
                            roster: Vec::new().into(),
                        },
                    });
                }
            }
        }
        Ok(Sides {
            start_lines,
            lanes,
            moving: planned,
        })
    }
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
