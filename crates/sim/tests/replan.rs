//! The lattice planner re-planning around a crashed robot: the swarm
//! stops, agrees on where everyone stands, plans anew without the crashed
//! robot and fills every other target, with no contact; the same run twice
//! gives the same bits. Without re-planning the robots queued behind the
//! crashed one give up (4 targets unfilled in every one of 100 seeds,
//! docs/results.md).

mod common;

use serde_json::Value;
use swarmform_sim::run::{run_in_memory, run_to_dir};

/// scenarios/lattice.toml with robot 14 crashing at 6 s, mid-way up its
/// column, and `more` overrides.
fn crashed(seed: u64, more: &[&str]) -> swarmform_sim::Scenario {
    let seed = format!("seed={seed}");
    let mut set = vec![
        seed.as_str(),
        "output.trajectory_dt=10000",
        "faults=[{kind=\"crash\",robot=14,at=6.0}]",
    ];
    set.extend_from_slice(more);
    common::load("lattice", &set)
}

/// scenarios/lattice.toml with `count` robots drawn at random crashing,
/// each at a time drawn in [0, 20] s (the robustness table's random rows),
/// and `more` overrides.
fn drawn(seed: u64, count: u32, more: &[&str]) -> swarmform_sim::Scenario {
    drawn_on("lattice", seed, count, more)
}

/// The same on the shipped scenario `name`.
fn drawn_on(name: &str, seed: u64, count: u32, more: &[&str]) -> swarmform_sim::Scenario {
    let seed = format!("seed={seed}");
    let faults = format!("faults=[{{kind=\"crash\",count={count},between=[0.0,20.0]}}]");
    let mut set = vec![seed.as_str(), "output.trajectory_dt=10000", faults.as_str()];
    set.extend_from_slice(more);
    common::load(name, &set)
}

/// The lattice planner with the EKF, on a scenario that ships another.
const LATTICE_EKF: [&str; 2] = ["planner.kind=lattice", "sensors.estimator=ekf"];

/// No contact, and every target filled but the crashed robot's.
fn only_the_crashed_target_unfilled(m: &swarmform_sim::metrics::Metrics) {
    assert_eq!(m.collisions, 0, "{:?}", m.reason);
    assert_eq!(m.targets_filled, m.targets - 1, "{:?}", m.reason);
}

/// Every HALTED sent (not repeated) in the run written to `dir`.
fn halted_sent(dir: &std::path::Path) -> Vec<Value> {
    let events = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
    events
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|e| e["kind"] == "sent" && e["msg"]["type"] == "HALTED")
        .collect()
}

/// The robots that backed off a cell to make room (HALTED's `left`), in
/// the order they said so, in the run written to `dir`.
fn made_room(dir: &std::path::Path) -> Vec<u64> {
    halted_sent(dir)
        .iter()
        .filter(|e| e["msg"]["left"].is_array())
        .filter_map(|e| e["msg"]["robot"].as_u64())
        .collect()
}

#[test]
fn one_crash_leaves_one_target_unfilled_and_no_contact() {
    for seed in 1..=6 {
        let (m, _) = run_in_memory(crashed(seed, &[])).unwrap();
        let what = format!("seed {seed}: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}");
        assert_eq!(m.targets_filled, m.targets - 1, "{what}");
        // It ends once every live robot stands on a target, not at
        // max_time.
        assert!(m.end_time_s < 60.0, "{what}: ended at {}", m.end_time_s);
    }
}

#[test]
fn two_crashes_leave_two_targets_unfilled() {
    let two = "faults=[{kind=\"crash\",robot=14,at=6.0},{kind=\"crash\",robot=9,at=8.0}]";
    for seed in 1..=3 {
        let seed_s = format!("seed={seed}");
        let s = common::load("lattice", &[&seed_s, "output.trajectory_dt=10000", two]);
        let (m, _) = run_in_memory(s).unwrap();
        let what = format!("seed {seed}: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}");
        assert_eq!(m.targets_filled, m.targets - 2, "{what}");
    }
}

#[test]
fn a_crash_while_moving_onto_the_lattice_is_replanned() {
    // scenarios/paper-faults.toml: robot 0 dies at 1 s, before it leaves
    // its start; the robots of its column have made their x legs and wait
    // to move up into the cells it overlaps. They say where they stand
    // (HALTED's pose) and the new plan moves them down onto the lattice
    // instead; robot 4 stalls through the stop and stays, on a target.
    for seed in 1..=4 {
        let seed_s = format!("seed={seed}");
        let set = [
            seed_s.as_str(),
            "planner.kind=lattice",
            "output.trajectory_dt=10000",
        ];
        let (m, _) = run_in_memory(common::load("paper-faults", &set)).unwrap();
        let what = format!("seed {seed}: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}");
        assert_eq!(m.targets_filled, m.targets - 1, "{what}");
    }
}

#[test]
fn a_train_locked_behind_a_crashed_robot_makes_room() {
    // Seed 2 at 30 % loss: robots 20 and 26 followed robot 14 up its
    // column, 0.2 m apart, and stop between cells when it dies between
    // two; robot 33 has followed 26 onto the cell 26 must back onto. 33
    // backs off a cell (HALTED's `left`), then 26 and 20 back onto
    // cells, and all of them take part (before, 4 targets unfilled).
    let a = common::temp_dir("replan-room");
    let m = run_to_dir(crashed(2, &["radio.loss=0.3"]), "lattice", &a, &mut |_| {}).unwrap();
    only_the_crashed_target_unfilled(&m);
    assert_eq!(made_room(&a), vec![33]);
    let _ = std::fs::remove_dir_all(a);
}

#[test]
fn a_robot_too_near_the_crashed_one_to_turn_backs_out_along_its_line() {
    // Seed 4 at 30 % loss: robot 20 followed robot 14 up its column and
    // stands on its cell 0.214 m behind it when it dies, too near to turn
    // there, with robots 26 and 33 on the cells behind it. The new plan
    // has it back straight out onto 26's cell once 26 has left (a cell
    // one way out); before, it stayed, off every target (2 unfilled).
    let (m, _) = run_in_memory(crashed(4, &["radio.loss=0.3"])).unwrap();
    only_the_crashed_target_unfilled(&m);
}

#[test]
fn a_robot_asks_the_one_behind_it_for_room_and_the_train_backs_off() {
    // Seed 15 at 30 % loss: robot 20 stopped 5.6 cm short of its cell
    // behind the crashed robot 14, with 26 on the cell behind it and 33
    // behind 26. 20, blocked both ways, asks 26 for room (HALTED's
    // `room`); 26 would make room but 33 stands on the cell behind, so
    // it asks too; 33 backs off, then 26, then 20 onto a cell, and all
    // take part (before, 20 gave up: 2 unfilled).
    let a = common::temp_dir("replan-ask");
    let m = run_to_dir(crashed(15, &["radio.loss=0.3"]), "lattice", &a, &mut |_| {}).unwrap();
    only_the_crashed_target_unfilled(&m);
    let halted = halted_sent(&a);
    let who = |key: &str| -> Vec<u64> {
        let mut out: Vec<u64> = halted
            .iter()
            .filter(|e| e["msg"][key] == true || e["msg"][key].is_array())
            .filter_map(|e| e["msg"]["robot"].as_u64())
            .collect();
        out.dedup();
        out
    };
    assert_eq!(who("room"), vec![20, 26]);
    assert_eq!(who("left"), vec![33, 26]);
    let _ = std::fs::remove_dir_all(a);
}

#[test]
fn a_robot_blocked_both_ways_between_two_cells_asks_for_room() {
    // Seed 48 at 30 % loss: robot 20 stopped 7 cm short of its cell, 0.2 m
    // behind the crashed robot 14; robot 26 stopped 2.8 cm short of the
    // cell behind it, 0.2 m behind 20, near enough its cell for robot 33,
    // on the cell behind 26, to take it for standing there, so 33 never
    // saw a robot ahead to make room for. 26, blocked both ways, asks 33
    // for the cell 33 stands on (HALTED's `room` and `cell`); 33 backs
    // off, 26 and 20 back onto cells, and all take part (before, 20 and
    // 26 stayed between cells: 3 unfilled).
    let a = common::temp_dir("replan-between");
    let m = run_to_dir(crashed(48, &["radio.loss=0.3"]), "lattice", &a, &mut |_| {}).unwrap();
    only_the_crashed_target_unfilled(&m);
    let asked_by_26: Vec<Value> = halted_sent(&a)
        .into_iter()
        .filter(|e| e["msg"]["robot"] == 26 && e["msg"]["room"] == true)
        .map(|e| e["msg"]["cell"].clone())
        .collect();
    assert_eq!(asked_by_26, vec![serde_json::json!([3, -4])]);
    assert_eq!(made_room(&a), vec![33]);
    let _ = std::fs::remove_dir_all(a);
}

#[test]
fn a_bad_spell_of_a_robots_own_link_does_not_make_it_take_a_live_robot_for_crashed() {
    // scenarios/paper-faults.toml, seed 67: every receiver's link goes
    // bad now and then (Gilbert-Elliott, 90 % loss, 2 s on average). One
    // went bad long enough that robot 31, which it waited on, seemed
    // silent for the failure timeout; it took 31 for crashed, and 31
    // stopped for good (2 unfilled). Its silence now counts only while
    // the robot hears the rest of the swarm well (hearing.rs).
    let set = ["seed=67", "planner.kind=lattice"];
    let a = common::temp_dir("replan-deaf");
    let m = run_to_dir(
        common::load("paper-faults", &set),
        "lattice",
        &a,
        &mut |_| {},
    )
    .unwrap();
    only_the_crashed_target_unfilled(&m);
    for e in halted_sent(&a) {
        assert_eq!(e["msg"]["failed"], serde_json::json!([0]), "{e}");
    }
    let _ = std::fs::remove_dir_all(a);
}

#[test]
fn a_robot_beside_a_crash_on_the_x_legs_backs_out_and_takes_part() {
    // Robot 1 dies at 1.1 s on its x leg onto the lattice; robot 0,
    // behind it on the same row, stops 0.207 m from it, too near to turn
    // for its y leg. It backs straight out a cell along x first, then
    // moves onto the lattice (before, it stayed, off every target: 2
    // unfilled in each of these seeds).
    for seed in 1..=3 {
        let seed_s = format!("seed={seed}");
        let set = [
            seed_s.as_str(),
            "output.trajectory_dt=10000",
            "faults=[{kind=\"crash\",robot=1,at=1.1}]",
        ];
        let (m, _) = run_in_memory(common::load("lattice", &set)).unwrap();
        only_the_crashed_target_unfilled(&m);
    }
}

#[test]
fn a_crashed_robot_no_one_sees_on_its_way_onto_the_lattice_is_kept_clear_of() {
    // Three crashes drawn in [0, 20] s. Seed 101: robot 24 dies between
    // two lines on its way onto the lattice; seed 205: robot 10 just past
    // its first cell; seed 236: robot 12 turning toward its y leg. No
    // robot taking part sees them when the swarm re-plans, and no entry
    // condition puts them anywhere, so the new plan sent a robot past each,
    // 0.07 to 0.15 m from it. It kept its follow gap (a re-planned path
    // counts a robot standing within 0.19 m of its line) and gave up held
    // there: 3, 4 and 4 targets unfilled, ending at 68.5, 111.1 and 89.1 s.
    // Every report now says how far it heard each crashed robot get, and
    // the plan keeps clear of the leg of its path the furthest news puts
    // it on.
    for (seed, unfilled) in [(101, 2), (205, 3), (236, 3)] {
        let (m, _) = run_in_memory(drawn(seed, 3, &[])).unwrap();
        let what = format!("seed {seed}: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}");
        assert!(m.targets - m.targets_filled <= unfilled, "{what}");
        assert!(m.end_time_s < 80.0, "{what}: ended at {}", m.end_time_s);
    }
}

#[test]
fn the_swarm_waits_for_robots_stopped_off_a_cell_no_longer_than_it_must() {
    // Robot 14 crashes at 6 s and is taken for crashed at 16 s. A robot
    // that could not stop on a cell gives up trying after 7 s, and one
    // seen standing off a cell counts as settled 3 s after that. With 10 s
    // and 5 s more, each of these runs ended at 40.0 s, give or take 0.1 s
    // (now 34.9 to 35.8 s).
    for seed in 1..=6 {
        let (m, _) = run_in_memory(crashed(seed, &[])).unwrap();
        only_the_crashed_target_unfilled(&m);
        assert!(
            m.end_time_s < 37.0,
            "seed {seed}: ended at {}",
            m.end_time_s
        );
    }
}

#[test]
fn robots_left_one_cell_between_two_crashed_ones_step_aside() {
    // Three crashes drawn in [0, 20] s. Seed 178: robots 7 and 13 stopped
    // half a cell off the lattice in their column, between crashed robots
    // 1 and 19 that leave them one cell; seed 194: robots 14, 20 and 26
    // between crashed 8 and 32, two cells. The robots with no cell left in
    // the column turn and step aside to the column beside it. Before,
    // all of them stayed: 4 and 6 targets unfilled.
    for seed in [178, 194] {
        let (m, _) = run_in_memory(drawn(seed, 3, &[])).unwrap();
        let what = format!("seed {seed}: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}");
        assert!(m.targets - m.targets_filled <= 3, "{what}");
    }
}

#[test]
fn a_robot_boxed_in_on_its_line_by_two_crashed_robots_turns_and_steps_aside() {
    // Three crashes drawn in [0, 20] s. Seed 213: robot 7 stopped 0.21 m
    // below crashed robot 1 and 0.23 m above crashed robot 13, in its
    // column; seeds 215 and 225: robots 29 and 20 held still between two
    // cells of their column, 0.20 to 0.21 m from a crashed robot each
    // side. Too near them to turn if they might face any way, but both
    // were last heard driving along that column (or turned toward it):
    // they face along it, and there is room to turn by their boxes. Each
    // turns and steps aside (the held one taking part from where it
    // stands). Before, each stayed: 4 targets unfilled.
    for seed in [213, 215, 225] {
        let (m, _) = run_in_memory(drawn(seed, 3, &[])).unwrap();
        let what = format!("seed {seed}: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}");
        assert_eq!(m.targets - m.targets_filled, 3, "{what}");
    }
}

#[test]
fn a_robot_whose_way_back_is_taken_backs_out_once_the_rest_have_arrived() {
    // One crash drawn in [0, 20] s, seed 226 (and seed 154 at 30 % loss):
    // a robot ended its x leg 0.2 m behind the robot that crashed ahead of
    // it on its row, too near it to turn, and its way back a cell passes
    // 0.13 m from a robot on the lattice in the column behind it. It
    // stays in the new plan until every robot that moves has arrived, and
    // then backs out onto a free target; before, it stayed for good, off
    // every target (2 unfilled).
    for (seed, loss) in [(226, "radio.loss=0.0"), (154, "radio.loss=0.3")] {
        let (m, _) = run_in_memory(drawn(seed, 1, &[loss])).unwrap();
        only_the_crashed_target_unfilled(&m);
    }
}

#[test]
fn a_robot_settling_on_its_cell_when_it_reports_again_takes_part() {
    // Robots 5 (at 3 s) and 14 (at 6 s) crash, seed 85: the second crash
    // is noticed after the robots had stopped and reported for the first.
    // Robot 23, standing on its cell, had started a correction of a
    // centimetre when it reported again, for both; it took itself for
    // stopped between two cells and stayed for good, off every target (3
    // unfilled). Within 3 cm of its cell it now stands on it.
    let set = [
        "seed=85",
        "output.trajectory_dt=10000",
        "faults=[{kind=\"crash\",robot=14,at=6.0},{kind=\"crash\",robot=5,at=3.0}]",
    ];
    let (m, _) = run_in_memory(common::load("lattice", &set)).unwrap();
    assert_eq!(m.collisions, 0, "{:?}", m.reason);
    assert_eq!(m.targets_filled, m.targets - 2, "{:?}", m.reason);
}

#[test]
fn a_robot_held_where_it_made_room_from_takes_part() {
    // Three crashes drawn in [0, 20] s, seed 259: robot 26 backed off the
    // cell (3, -5) to make room and came to stand on it again, held still
    // between two points of its path. Until the morning of 2026-12-24 the
    // others took what was seen there for the robot that made room and
    // sent robot 32 into it (4 unfilled, 64.5 s); until the evening it
    // stayed for good, said where it stands (HALTED's `pose`; the unit
    // test `a_robot_that_stays_where_another_made_room_from_is_an_obstacle_to_the_new_plan`
    // keeps that), and 3 stayed unfilled. Now it takes part from where it
    // stands (R3), and every target is filled but two (one crashed robot
    // stands on its target).
    let (m, _) = run_in_memory(drawn(259, 3, &[])).unwrap();
    assert_eq!(m.collisions, 0, "{:?}", m.reason);
    assert_eq!(m.targets_filled, m.targets - 2, "{:?}", m.reason);
    assert!(m.end_time_s < 50.0, "ended at {}", m.end_time_s);
}

#[test]
fn a_robot_held_short_of_its_cell_behind_the_crashed_one_takes_part() {
    // One crash drawn in [0, 20] s, seed 130 at 30 % loss: robot 4 dies
    // on its y leg onto the lattice, and robot 10, following it, is held
    // 3.3 cm short of its cell, 0.21 m behind it. Between two points of
    // its path, it stayed for good, off every target (2 unfilled). Held
    // still within 6 cm of its point, it now says where it stands, and,
    // once the robots that move have arrived, backs out along its column.
    let (m, _) = run_in_memory(drawn(130, 1, &["radio.loss=0.3"])).unwrap();
    only_the_crashed_target_unfilled(&m);
}

#[test]
fn a_robot_stopped_off_its_line_beside_the_crashed_one_takes_part() {
    // Seed 9: robot 32, passing beside the crashed robot 14, had shifted
    // its line away from it and stopped 3.4 cm off its cell's centre,
    // more than a robot on its cell may be. It says where it stands
    // (HALTED's `pose`) and the new plan moves it onto the lattice;
    // before, it stayed, off every target (2 unfilled).
    let (m, _) = run_in_memory(crashed(9, &[])).unwrap();
    only_the_crashed_target_unfilled(&m);
}

#[test]
fn a_crashed_robot_no_one_sees_is_kept_clear_of_where_the_news_puts_it() {
    // Seed 82 at 50 % loss: robot 14 crashed on its cell with no robot
    // that takes part within the range sensor's 0.5 m, so no HALTED says
    // it was seen. Robot 20, which was to follow it up the column, reports
    // it where its entry conditions put it (the cell robot 14 was last
    // heard on, and the next); before, the plan sent robot 20 into it,
    // whose guard held it there until max_time (300 s).
    let (m, _) = run_in_memory(crashed(82, &["radio.loss=0.5"])).unwrap();
    only_the_crashed_target_unfilled(&m);
    assert!(m.end_time_s < 60.0, "ended at {}", m.end_time_s);
}

#[test]
fn on_a_local_radio_robots_do_not_replan() {
    // Silence there may be distance: re-planning is off, and the run is
    // the one without it.
    let local = ["radio.global=false", "radio.local_range=0.6", "max_time=40"];
    let (with, _) = run_in_memory(crashed(1, &local)).unwrap();
    let mut off = local.to_vec();
    off.push("planner.replan=false");
    let (without, _) = run_in_memory(crashed(1, &off)).unwrap();
    assert_eq!(with.targets_filled, without.targets_filled);
    assert_eq!(with.messages.sent, without.messages.sent);
}

#[test]
fn without_replanning_the_robots_behind_it_give_up() {
    let (m, _) = run_in_memory(crashed(1, &["planner.replan=false", "max_time=60"])).unwrap();
    assert!(
        m.targets_filled + 1 < m.targets,
        "{} of {} filled",
        m.targets_filled,
        m.targets
    );
}

#[test]
fn replanning_is_deterministic() {
    let a = common::temp_dir("replan-det-a");
    let b = common::temp_dir("replan-det-b");
    run_to_dir(crashed(2, &[]), "lattice", &a, &mut |_| {}).unwrap();
    run_to_dir(crashed(2, &[]), "lattice", &b, &mut |_| {}).unwrap();
    for f in ["events.jsonl", "trajectories.csv"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let events = std::fs::read_to_string(a.join("events.jsonl")).unwrap();
    let stood: std::collections::BTreeSet<u64> = events
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|e| e["kind"] == "sent" && e["msg"]["type"] == "HALTED")
        .filter(|e| e["msg"]["stopped"] == true)
        .filter_map(|e| e["msg"]["robot"].as_u64())
        .collect();
    // Every live robot said where it stood, and the crashed one never.
    assert_eq!(stood.len(), 35, "{stood:?}");
    assert!(!stood.contains(&14));
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

#[test]
fn no_robot_turns_on_a_cell_too_near_a_crashed_robot_once_the_robot_standing_there_has_left() {
    // paper-33.toml with the lattice planner, seed 128 of one random
    // crash: robot 15 crashed at 0.54 s mid-turn, diagonal. A robot stood
    // on a cell 0.229 m from it, where two turning Burgers need 0.235 m;
    // the new plan moved it off, and another robot came onto that cell and
    // turned there, and touched the crashed robot (one contact). Now that
    // cell is one way out for the robot on it (docs/lattice.md, R4).
    let (m, _) = run_in_memory(drawn_on("paper-33", 128, 1, &LATTICE_EKF)).unwrap();
    only_the_crashed_target_unfilled(&m);
}

#[test]
fn a_robot_too_near_a_crashed_robot_to_turn_where_it_stands_leaves_straight_along_its_heading() {
    // paper-left.toml with the lattice planner, two random crashes at
    // 30 % loss, seed 169: robot 35 crashed at 9.8 s at a diagonal heading,
    // and robot 26 stood on its cell 0.217 m from it, facing it. The new
    // plan moved robot 26 up, so it turned where it stood, and touched
    // robot 35 (one contact). Now its HALTED says which way it faces
    // (`facing`, protocol version 15), and it backs away along that line
    // first (docs/lattice.md, R4).
    let (m, _) = run_in_memory(drawn_on(
        "paper-left",
        169,
        2,
        &[LATTICE_EKF[0], LATTICE_EKF[1], "radio.loss=0.3"],
    ))
    .unwrap();
    assert_eq!(m.collisions, 0, "{:?}", m.reason);
    assert_eq!(m.targets_filled, m.targets - 2, "{:?}", m.reason);
}

#[test]
fn a_robot_off_the_lattice_too_near_a_crashed_robot_to_turn_backs_out_once_its_way_back_is_clear() {
    // paper-33.toml with the lattice planner, seed 104 of one random
    // crash: robot 4 crashed at its start, and robot 5, on its column's
    // line after its x leg, stood 0.215 m from it, near enough to stand
    // but not to turn onto its y leg; a robot stood on its way back. It
    // stayed, off every target (two unfilled). Now it backs out a cell
    // once the rest have arrived, and turns there (docs/lattice.md, R4).
    let (m, _) = run_in_memory(drawn_on("paper-33", 104, 1, &LATTICE_EKF)).unwrap();
    only_the_crashed_target_unfilled(&m);
}

#[test]
fn a_robot_off_its_cell_does_not_turn_where_it_stands_beside_a_robot_stopped_mid_turn() {
    // paper-ring.toml with the lattice planner, seed 252 of one random
    // crash: robot 14 took part from 4 cm off its cell, and robot 20
    // stood on the cell beside it, 0.208 m away, stopped mid-turn. The
    // new plan turned robot 14 where it stood onto its x leg, and it
    // touched robot 20 (one contact). Now the robots of the request on
    // their cells are obstacles to that turn, as they said they face
    // (docs/lattice.md, R4).
    let (m, _) = run_in_memory(drawn_on("paper-ring", 252, 1, &LATTICE_EKF)).unwrap();
    only_the_crashed_target_unfilled(&m);
}

#[test]
fn re_planning_ends_where_a_robot_that_backed_out_still_has_no_cell_onto_the_lattice() {
    // paper-33.toml with the lattice planner, seed 178 of three random
    // crashes: a robot that had backed out a cell and still found no cell
    // onto the lattice was kept from staying and from moving alike, and
    // the planner's loop never ended (found on 2026-12-25, once a robot
    // off the lattice no longer turned where it stood beside a robot on
    // its cell, which left such a robot without a cell).
    let (m, _) = run_in_memory(drawn_on("paper-33", 178, 3, &LATTICE_EKF)).unwrap();
    assert_eq!(m.collisions, 0, "{:?}", m.reason);
    assert!(m.targets_filled >= m.targets - 3, "{:?}", m.reason);
}
