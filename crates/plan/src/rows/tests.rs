//! Unit tests of the row planner on the paper's scenario and on
//! layouts that need staging or cannot be planned.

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
        assert_eq!(r.roster.iter().filter(|m| m.stages).count(), 36);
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
