//! Re-planning robots stopped on their way onto the lattice.

use super::flow::Moves;
use super::replan::{ReplanSetup, Replanner};
use super::Paths;
use swarmform_core::{Footprint, LatticeCell, Replan, ReplanRequest, ReplanRobot, Vec2};

fn setup(targets: &[LatticeCell], swarm: u32) -> Replanner {
    Replanner::new(ReplanSetup {
        footprint: Footprint {
            length: 0.138,
            width: 0.178,
        },
        clearance: 0.01,
        turn_margin: 0.0,
        targets: targets.to_vec(),
        cell: 0.25,
        origin: Vec2::ZERO,
        margin: 2,
        moves: Moves::Alternating,
        paths: Paths::Flow,
        sight: None,
        swarm,
        first_paths: Vec::new(),
    })
}

/// The plans end on `targets`, one robot on each.
fn assert_each_ends_on_a_target(
    plans: &[swarmform_core::LatticeAssignment],
    targets: &[LatticeCell],
    planner: &Replanner,
) {
    let by_xy = |a: &Vec2, b: &Vec2| (a.x, a.y).partial_cmp(&(b.x, b.y)).unwrap();
    let mut ends: Vec<Vec2> = plans
        .iter()
        .filter_map(|a| a.path.last().copied())
        .collect();
    ends.sort_by(by_xy);
    let mut want: Vec<Vec2> = targets.iter().map(|&c| planner.centre(c)).collect();
    want.sort_by(by_xy);
    assert_eq!(ends, want);
}

/// A robot stopped off the lattice at `(x, y)` mm facing `+y`.
fn off(robot: u32, x: i32, y: i32, planner: &Replanner) -> ReplanRobot {
    ReplanRobot {
        robot,
        cell: planner.cell_of(Vec2::new(f64::from(x), f64::from(y)) * 1e-3),
        pose: Some([x, y, 1571]),
        facing: None,
    }
}

#[test]
fn robots_stopped_off_the_lattice_move_onto_it_away_from_a_crashed_robot() {
    let targets = [(2, 0), (2, 1), (3, 0)];
    let planner = setup(&targets, 4);
    // Robot 3 died half a cell below robot 0, in the cell robot 0 was to
    // move down into (the way with legs as short, tried first); robots 0
    // and 1 wait in its column, half a cell off the lattice; robot 2
    // stands on its cell.
    let request = ReplanRequest {
        robots: vec![
            off(0, 0, 125, &planner),
            off(1, 0, 375, &planner),
            ReplanRobot {
                robot: 2,
                cell: (1, 0),
                pose: None,
                facing: None,
            },
        ],
        others: vec![(0, -125)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    assert_eq!(plans.len(), 3);
    let centre = |c| planner.centre(c);
    // They start where they stand, and go up onto the lattice.
    assert_eq!(plans[0].path[0], Vec2::new(0.0, 0.125));
    assert_eq!(plans[0].path[2], centre((0, 1)));
    assert_eq!(plans[1].path[2], centre((0, 2)));
    assert_eq!(plans[2].path[2], centre((1, 0)));
    // Every one of them ends on a target of its own.
    assert_each_ends_on_a_target(&plans, &targets, &planner);
    // Robot 1 moves up first (it is ahead that way), so robot 0's leg
    // waits for it.
    assert!(
        plans[0].after[2].iter().any(|w| w.robot == 1),
        "{:?}",
        plans[0].after[2]
    );
}

/// Robot 0 off the lattice between two crashed robots 0.22 m above and
/// below it on its column, robot 1 on a cell beside it; the crashed
/// robots heard driving along `driving`.
fn boxed_in(driving: Vec<((i32, i32), (i32, i32))>) -> (Replanner, [LatticeCell; 2], Plans) {
    let targets = [(2, 0), (3, 0)];
    let planner = setup(&targets, 4);
    let request = ReplanRequest {
        robots: vec![
            off(0, 0, -125, &planner),
            ReplanRobot {
                robot: 1,
                cell: (1, 0),
                pose: None,
                facing: None,
            },
        ],
        others: vec![(0, -345), (0, 95)],
        driving,
    };
    let plans = planner.replan(&request).unwrap();
    (planner, targets, plans)
}

#[test]
fn a_robot_boxed_in_by_robots_facing_along_its_line_turns_and_steps_aside() {
    // The robot below was heard driving up from (0, -500), the one above
    // from (0, 0): both face along the column, boxes 0.22 m away, and it
    // can turn where it stands (0.2 m is enough).
    let (planner, targets, plans) = boxed_in(vec![((0, -500), (0, -250)), ((0, 0), (0, 250))]);
    let here = Vec2::new(0.0, -0.125);
    let path = &plans[0].path;
    assert_eq!(path[0], here);
    // Its first leg runs across its column, from where it stands.
    assert_eq!(path[1].y, here.y, "{path:?}");
    assert!((path[1].x - here.x).abs() > 0.2, "{path:?}");
    assert_each_ends_on_a_target(&plans, &targets, &planner);
}

#[test]
fn a_robot_boxed_in_stays_where_a_robot_near_it_may_be_turning() {
    // The robot above was heard driving up to (0, 125): seen 3 cm short of
    // that leg's end, it may be turning there, so its heading is unknown.
    let (_, _, plans) = boxed_in(vec![((0, -500), (0, -250)), ((0, -125), (0, 125))]);
    let here = Vec2::new(0.0, -0.125);
    assert!(
        plans[0].path.iter().all(|&p| p == here),
        "{:?}",
        plans[0].path
    );
}

#[test]
fn a_robot_off_the_lattice_with_no_clear_cell_stays() {
    // Crashed robots 0.22 m above and below it, their headings unknown:
    // both cells it could move onto are too near one of them, and it is
    // too near them to turn toward a column beside it.
    let (planner, targets, plans) = boxed_in(Vec::new());
    let here = Vec2::new(0.0, -0.125);
    assert!(
        plans[0].path.iter().all(|&p| p == here),
        "{:?}",
        plans[0].path
    );
    assert!(targets
        .iter()
        .any(|&c| plans[1].path.last() == Some(&planner.centre(c))));
}

fn on(robot: u32, cell: LatticeCell) -> ReplanRobot {
    ReplanRobot {
        robot,
        cell,
        pose: None,
        facing: None,
    }
}

type Plans = std::sync::Arc<Vec<swarmform_core::LatticeAssignment>>;

/// Robot 0 on cell (0, 0) and robot 1 on the cell below it, targets off
/// to the side, and a robot crashed at `crashed` (mm): the planner, the
/// targets and the plan.
fn train_with_a_crash_at(crashed: (i32, i32)) -> (Replanner, [LatticeCell; 2], Plans) {
    let targets = [(3, -1), (3, -2)];
    let planner = setup(&targets, 3);
    let request = ReplanRequest {
        robots: vec![on(0, (0, 0)), on(1, (0, -1))],
        others: vec![crashed],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    (planner, targets, plans)
}

#[test]
fn a_robot_too_near_a_crashed_one_to_turn_backs_out_along_its_line() {
    // A train up column 0: a robot crashed 0.21 m above robot 0's cell
    // (too near for robot 0 to turn there), robot 1 on the cell below
    // robot 0. The targets are off to the side.
    let (planner, targets, plans) = train_with_a_crash_at((2, 210));
    let centre = |c| planner.centre(c);
    let cells = |k: usize| -> Vec<Vec2> {
        let mut out: Vec<Vec2> = plans[k].path.clone();
        out.dedup();
        out
    };
    // Robot 0 leaves its cell only for the one below it, once robot 1
    // has left that (it drives back, never turning beside the crashed
    // robot), and every robot ends on a target.
    let zero = cells(0);
    assert_eq!(zero[0], centre((0, 0)), "{zero:?}");
    assert_eq!(zero[1], centre((0, -1)), "{zero:?}");
    let k = plans[0]
        .path
        .iter()
        .position(|&p| p == centre((0, -1)))
        .unwrap();
    assert!(
        plans[0].after[k].iter().any(|w| w.robot == 1),
        "{:?}",
        plans[0].after[k]
    );
    assert_each_ends_on_a_target(&plans, &targets, &planner);
    // No robot ever enters robot 0's cell.
    assert!(!cells(1).contains(&centre((0, 0))), "{:?}", cells(1));
}

#[test]
fn a_robot_too_near_a_crashed_one_beside_its_line_stays() {
    // The crashed robot is 0.2 m off to the side and a little ahead: not
    // on robot 0's line, so which way robot 0 faces is not known, and it
    // stays.
    let (_, _, plans) = train_with_a_crash_at((150, 140));
    assert!(
        plans[0].path.iter().all(|&p| p == Vec2::ZERO),
        "{:?}",
        plans[0].path
    );
}

#[test]
fn one_target_for_a_robot_backing_out_and_the_one_behind_it_goes_to_the_one_behind() {
    // One target for two robots: robot 0, which would back out onto robot
    // 1's cell, stays, and robot 1 takes the target. Before 2026-12-24
    // robot 1, farther from it, stayed, on the cell robot 0 would back out
    // onto, so robot 0 stayed too and the target was left unfilled.
    let targets = [(1, 0)];
    let planner = setup(&targets, 3);
    let request = ReplanRequest {
        robots: vec![on(0, (0, 0)), on(1, (0, -1))],
        others: vec![(2, 210)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    assert!(
        plans[0].path.iter().all(|&p| p == Vec2::ZERO),
        "{:?}",
        plans[0].path
    );
    assert_eq!(plans[1].path.last(), Some(&planner.centre((1, 0))));
}

/// Robot 0 stopped half a cell off the lattice at (0.5, 0.125) m facing
/// +x, 0.207 m behind a robot that crashed on its x leg, too near it to
/// turn there; robot 1, taking part, stands at `behind` (mm), off the
/// lattice too, or nowhere near.
fn beside_a_crash_on_the_x_legs(behind: (i32, i32)) -> (Replanner, Result<Plans, String>) {
    let targets = [(2, 3), (3, 3)];
    let planner = setup(&targets, 3);
    let robot = |robot, (x, y): (i32, i32)| ReplanRobot {
        robot,
        cell: planner.cell_of(Vec2::new(f64::from(x), f64::from(y)) * 1e-3),
        pose: Some([x, y, 0]),
        facing: None,
    };
    let request = ReplanRequest {
        robots: vec![robot(0, (500, 125)), robot(1, behind)],
        others: vec![(707, 125)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request);
    (planner, plans)
}

#[test]
fn a_robot_off_the_lattice_too_near_a_crashed_one_on_its_line_backs_out() {
    let (planner, plans) = beside_a_crash_on_the_x_legs((0, 875));
    let plans = plans.unwrap();
    // It starts where it stands, drives straight back a cell along x (no
    // turn where it stands), and only then up onto the lattice.
    let path = &plans[0].path;
    assert_eq!(path[0], Vec2::new(0.5, 0.125));
    assert_eq!(path[1], Vec2::new(0.25, 0.125));
    assert_eq!(path[2].x, 0.25);
    assert_each_ends_on_a_target(&plans, &[(2, 3), (3, 3)], &planner);
}

#[test]
fn a_robot_off_the_lattice_near_enough_a_crashed_one_on_its_line_to_stand_but_not_to_turn_backs_out(
) {
    // The crashed robot 0.22 m ahead of it: it may stand there, but not
    // turn (two Burgers turning need 0.235 m), so its y leg onto the
    // lattice may not start there. It backs straight out a cell first.
    // Before 2026-12-25 it turned where it stood, and where the cells
    // onto the lattice were taken, it stayed, off every target, for only
    // a robot nearer than 0.212 m backed out (paper-33.toml with the
    // lattice planner, seed 104 of one random crash).
    let targets = [(2, 3), (3, 3)];
    let planner = setup(&targets, 3);
    let robot = ReplanRobot {
        robot: 0,
        cell: planner.cell_of(Vec2::new(0.5, 0.125)),
        pose: Some([500, 125, 0]),
        facing: None,
    };
    let request = ReplanRequest {
        robots: vec![robot],
        others: vec![(720, 125)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    let path = &plans[0].path;
    assert_eq!(path[0], Vec2::new(0.5, 0.125));
    assert_eq!(path[1], Vec2::new(0.25, 0.125), "{path:?}");
    assert_eq!(path[2].x, 0.25);
    assert!(path
        .iter()
        .any(|&q| targets.iter().any(|&c| planner.centre(c) == q)));
}

#[test]
fn a_robot_off_the_lattice_turns_where_it_stands_beside_a_robot_that_stays_and_said_its_heading() {
    // Robot 1 stays, 0.206 m from a crashed robot beside it, facing up
    // (across their line: it cannot back out). Robot 0 stands 0.234 m
    // from it, too near to turn by the disk of every heading, but robot 1
    // said which way it faces (HALTED's `pose`): a box across their line
    // whose near side is farther than robot 0's turning radius, so robot
    // 0 turns where it stands onto its y leg. Before 2026-12-25 only
    // crashed robots heard to drive a leg were boxes: robot 0 would back
    // out a cell first, and where its way back was taken, stay, off every
    // target (scenarios/lattice.toml, three random crashes with the
    // complementary filter, seed 142).
    let targets = [(2, 3), (3, 3)];
    let planner = setup(&targets, 3);
    let robot = |robot, x: i32, th: i32| ReplanRobot {
        robot,
        cell: planner.cell_of(Vec2::new(f64::from(x) * 1e-3, 0.125)),
        pose: Some([x, 125, th]),
        facing: None,
    };
    let request = ReplanRequest {
        robots: vec![robot(0, 500, 0), robot(1, 734, 1571)],
        others: vec![(940, 125)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    let path = &plans[0].path;
    assert_eq!(path[0], Vec2::new(0.5, 0.125));
    let next = path.iter().find(|&&q| q != path[0]).expect("it moves");
    assert_eq!(next.x, 0.5, "{path:?}");
    assert!(
        plans[1].path.windows(2).all(|w| w[0] == w[1]),
        "{:?}",
        plans[1].path
    );
}

#[test]
fn a_robot_off_the_lattice_with_a_robot_behind_it_on_its_line_backs_out_once_that_one_has_arrived()
{
    // The way back runs into robot 1: robot 0 stays where it is until
    // robot 1 has reached the end of its path, and then backs out (before
    // 2026-12-24 it stayed for good, off every target).
    let targets = [(2, 3), (3, 3)];
    let (planner, plans) = beside_a_crash_on_the_x_legs((250, 125));
    let plans = plans.unwrap();
    let (first, second) = (&plans[0], &plans[1]);
    assert_eq!(first.path[0], Vec2::new(0.5, 0.125));
    assert_eq!(first.path[1], Vec2::new(0.25, 0.125));
    let end = second.path.len() as u32 - 1;
    assert!(
        first.after[1]
            .iter()
            .any(|w| w.robot == 1 && w.index == end && !w.left),
        "{:?}",
        first.after[1]
    );
    // Robot 1 never waits on robot 0: it moves as if robot 0 stayed.
    let waits = second.after.iter().chain(&second.turn_after).flatten();
    assert!(waits.clone().all(|w| w.robot != 0), "{:?}", second.after);
    assert_each_ends_on_a_target(&plans, &targets, &planner);
}

#[test]
fn columns_stopped_off_the_lattice_may_move_onto_it_opposite_ways() {
    // Robot 0 can round only up (a crashed robot below it), robot 1, on
    // the next column, only down (one above it): no one way suits both,
    // so each column takes its own.
    let targets = [(0, 2), (2, 0)];
    let planner = setup(&targets, 4);
    let request = ReplanRequest {
        robots: vec![off(0, 0, 125, &planner), off(1, 250, 125, &planner)],
        others: vec![(0, -150), (250, 400)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    assert_eq!(plans[0].path[2], planner.centre((0, 1)));
    assert_eq!(plans[1].path[2], planner.centre((1, 0)));
    assert_each_ends_on_a_target(&plans, &targets, &planner);
}

/// Robots 0 and 1 of column 0 stopped half a cell off the lattice, at
/// 0.125 and 0.375 m, and robot 2 two columns on; crashed robots at
/// `crashed` (mm), below and above the two. The targets and the plans.
fn two_in_a_column_between(crashed: [(i32, i32); 2]) -> ([LatticeCell; 3], Replanner, Plans) {
    let targets = [(4, 0), (4, 1), (4, 2)];
    let planner = setup(&targets, 5);
    let request = ReplanRequest {
        robots: vec![
            off(0, 0, 125, &planner),
            off(1, 0, 375, &planner),
            off(2, 500, 125, &planner),
        ],
        others: crashed.to_vec(),
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    (targets, planner, plans)
}

#[test]
fn robots_off_the_lattice_that_do_not_fit_together_stay_and_the_rest_move() {
    // Robots 0 and 1 both can take only cell (0, 1) (crashed robots
    // 0.225 m below and above, too near for either to turn toward a column
    // beside it); robot 2 could take any. The two stay, and robot 2 moves
    // onto the lattice (before 2026-12-24, all three stayed).
    let (targets, planner, plans) = two_in_a_column_between([(0, -100), (0, 600)]);
    assert_eq!(plans[0].path, vec![Vec2::new(0.0, 0.125); 3]);
    assert_eq!(plans[1].path, vec![Vec2::new(0.0, 0.375); 3]);
    assert_ne!(plans[2].path[2], plans[2].path[0]);
    assert!(targets
        .iter()
        .any(|&t| plans[2].path.last() == Some(&planner.centre(t))));
}

#[test]
fn a_robot_off_the_lattice_with_no_cell_left_in_its_column_steps_aside() {
    // Robots 0 and 1 both can take only cell (0, 1) (crashed robots 0.275
    // m below and above them): robot 0 takes it, and robot 1, far enough
    // from everything to turn, steps aside to the column beside it, an x
    // leg of a cell, then up or down half a cell. Every robot reaches a
    // target.
    let (targets, planner, plans) = two_in_a_column_between([(0, -150), (0, 650)]);
    assert_eq!(plans[0].path[2], planner.centre((0, 1)));
    let p = &plans[1].path;
    assert_eq!(p[0], Vec2::new(0.0, 0.375));
    assert_eq!(p[1], Vec2::new(-0.25, 0.375));
    assert_eq!(p[2], planner.centre((-1, 1)));
    assert_each_ends_on_a_target(&plans, &targets, &planner);
}

/// Whether a plan's path passes through `p` (stands there and moves on).
fn passes(plan: &swarmform_core::LatticeAssignment, p: Vec2) -> bool {
    let path = &plan.path;
    (0..path.len()).any(|k| path[k] == p && path[k + 1..].iter().any(|&q| q != p))
}

/// Robots 0 and 1 on cells `on_cells` with a robot crashed 0.228 m below
/// cell (1, 0), where two Burgers turning need 0.235 m: the planner, the
/// plan, and the centre of that cell.
fn beside_a_crash(targets: &[LatticeCell], on_cells: [LatticeCell; 2]) -> (Replanner, Plans, Vec2) {
    let planner = setup(targets, 3);
    let request = ReplanRequest {
        robots: vec![on(0, on_cells[0]), on(1, on_cells[1])],
        others: vec![(250, -228)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    let near = planner.centre((1, 0));
    (planner, plans, near)
}

#[test]
fn no_robot_passes_through_a_cell_near_enough_a_crashed_robot_to_stand_on_but_not_to_turn_on() {
    // Robot 0 stands on that cell and leaves it, and robot 1, behind it on
    // the row, goes round it to the targets beyond rather than through it
    // (paper-33.toml with the lattice planner, seed 128 of one random
    // crash: a robot turned on such a cell, 0.229 m from the crashed
    // robot, as the robot standing there left it, and touched it).
    let targets = [(2, 0), (3, 0)];
    let (planner, plans, near) = beside_a_crash(&targets, [(1, 0), (0, 0)]);
    assert_eq!(plans[0].path[0], near);
    assert!(!plans[1].path.contains(&near), "{:?}", plans[1].path);
    assert_each_ends_on_a_target(&plans, &targets, &planner);
}

#[test]
fn a_target_near_enough_a_crashed_robot_to_stand_on_but_not_to_turn_on_is_a_dead_end() {
    // A robot may end on target (1, 0) but not pass through it on its way
    // to (2, 0).
    let targets = [(1, 0), (2, 0)];
    let (planner, plans, near) = beside_a_crash(&targets, [(0, 0), (-1, 0)]);
    assert!(plans.iter().all(|a| !passes(a, near)), "{plans:?}");
    assert_each_ends_on_a_target(&plans, &targets, &planner);
}

#[test]
fn a_robot_on_a_cell_too_near_a_crashed_robot_to_turn_on_leaves_it_straight_along_its_heading() {
    // Robot 0 stands on (1, 0), 0.228 m above a crashed robot, and faces
    // up (along the line to it) or right (across it): it leaves without
    // turning, backing away up the line, or on along its row. Before
    // protocol version 15 HALTED did not say which way it faced, and it
    // could leave for any free cell beside it, turning first (paper-left
    // with the lattice planner, two random crashes at 30 % loss, seed 169:
    // a robot 0.217 m from a crashed one turned where it stood and touched
    // it).
    let targets = [(2, 0), (3, 0)];
    let planner = setup(&targets, 3);
    for (facing, axis) in [(1571, Vec2::new(0.0, 1.0)), (-3, Vec2::new(1.0, 0.0))] {
        let mut robot = on(0, (1, 0));
        robot.facing = Some(facing);
        let request = ReplanRequest {
            robots: vec![robot, on(1, (0, 0))],
            others: vec![(250, -228)],
            driving: Vec::new(),
        };
        let plans = planner.replan(&request).unwrap();
        let path = &plans[0].path;
        assert_eq!(path[0], planner.centre((1, 0)));
        // Its first move (the points before it: waits where it stands).
        let next = path.iter().find(|&&q| q != path[0]).expect("it moves");
        let first = *next - path[0];
        assert!(first.cross(axis).abs() < 1e-9, "facing {facing}: {path:?}");
        assert_each_ends_on_a_target(&plans, &targets, &planner);
    }
}

#[test]
fn a_robot_off_the_lattice_turns_where_it_stands_only_clear_of_a_robot_on_its_cell_beside_it() {
    // Robot 1 stands on its target, stopped mid-turn (HALTED's `facing`
    // off every axis); robot 0 stands 4 cm off the cell beside it, toward
    // it, facing down, 0.21 m from it. Its x leg onto its cell would turn
    // it where it stands, within robot 1's disk: it may not (paper-ring
    // with the lattice planner, seed 252 of one random crash, and paper-l
    // seed 244 of two at 30 % loss: such a robot turned and touched the
    // robot beside it, which the move onto the lattice knew only as on
    // the lattice).
    let targets = [(1, 0), (2, 3)];
    let planner = setup(&targets, 3);
    let mut beside = on(1, (1, 0));
    beside.facing = Some(1885);
    let robot = ReplanRobot {
        robot: 0,
        cell: (2, 0),
        pose: Some([460, 0, -1571]),
        facing: None,
    };
    let request = ReplanRequest {
        robots: vec![robot, beside],
        others: vec![(250, -2000)],
        driving: Vec::new(),
    };
    let plans = planner.replan(&request).unwrap();
    let path = &plans[0].path;
    if let Some(next) = path.iter().find(|&&q| q != path[0]) {
        assert_eq!(next.x, path[0].x, "it turned where it stands: {path:?}");
    }
}
