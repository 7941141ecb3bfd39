//! The lattice planner on every shipped scenario, under radio loss and
//! with a local-only radio: completed, no contact, every target filled,
//! and no robot ever entering a cell before the robot before it there has
//! reached its next one (checked on the message log).

mod common;

use serde_json::Value;
use std::collections::HashMap;
use swarmform_core::Stage;
use swarmform_sim::run::run_to_dir;

/// Runs `name` with `set` over `seeds` and checks every run.
fn check(name: &str, set: &[&str], seeds: impl IntoIterator<Item = u64>) {
    // One folder per test: two tests with settings as many run at once.
    let settings: String = set
        .concat()
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .collect();
    let dir = common::temp_dir(&format!("lattice-{name}-{settings}"));
    for seed in seeds {
        let seed_s = format!("seed={seed}");
        let mut all = vec![
            "planner.kind=lattice",
            "output.trajectory_dt=10000",
            &seed_s,
        ];
        all.extend_from_slice(set);
        let s = common::load(name, &all);
        let n = s.start.len();
        let eps = s.epsilon;
        let plan = swarmform_sim::Plan::of(&s).unwrap();
        let lattice = plan.lattice().cloned().unwrap();
        let mut last = None;
        let m = run_to_dir(s, name, &dir, &mut |p| last = Some(*p)).unwrap();
        let what = format!("{name} {set:?} seed {seed}");
        // The progress reported at the end agrees with the metrics.
        let last = last.expect("progress reported");
        assert_eq!(
            (last.targets_filled, last.robots_done, last.robots),
            (m.targets_filled, n, n),
            "{what}"
        );
        assert_eq!(last.t, m.end_time_s, "{what}");
        assert!(m.completed, "{what}: not completed: {:?}", m.reason);
        assert_eq!(m.collisions, 0, "{what}: {} collisions", m.collisions);
        assert_eq!(m.targets_filled, n, "{what}");
        assert!(m.final_error_m.max < eps, "{what}: {:?}", m.final_error_m);

        // The plan's order kept: when a robot announces it reached index
        // k, every wait of index k was already announced (as far along as
        // the wait asks: reached, turned or left).
        let mut reached: HashMap<(u64, (u32, Stage)), f64> = HashMap::new();
        let events = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
        for line in events.lines() {
            let e: Value = serde_json::from_str(line).unwrap();
            if e["kind"] != "sent" || e["msg"]["type"] != "REACHED" {
                continue;
            }
            let (r, k) = (
                e["msg"]["robot"].as_u64().unwrap(),
                e["msg"]["index"].as_u64().unwrap(),
            );
            let flag = |f: &str| e["msg"][f].as_bool().unwrap_or(false);
            let stage = Stage::of(flag("turned"), flag("left"));
            let t = e["t"].as_f64().unwrap();
            reached.entry((r, (k as u32, stage))).or_insert(t);
            if stage != Stage::Reached {
                continue;
            }
            for w in &lattice.robots[r as usize].after[k as usize] {
                // Getting further along implies every earlier stage.
                let before = reached
                    .iter()
                    .filter(|(&(rr, p), _)| rr == w.robot as u64 && p >= w.progress())
                    .map(|(_, &tt)| tt)
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    before <= t,
                    "{what}: robot {r} reached index {k} at {t} s before robot {} got to {:?}",
                    w.robot,
                    w.progress()
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_scenario_forms_its_shape_without_contact() {
    for name in [
        "paper",
        "paper-33",
        "paper-l",
        "paper-t",
        "paper-ring",
        "paper-inplace",
        "paper-left",
        "paper-right",
    ] {
        check(name, &["sensors.estimator=ekf"], 1..=10);
    }
}

#[test]
fn half_the_messages_lost_delay_but_never_break_the_order() {
    check("lattice", &["radio.loss=0.5"], 1..=10);
}

/// At 0.5 m two robots two cells apart on a line are at the edge of
/// radio range, and a robot often comes to where it waits only once the
/// robot it waits for has driven out of range: it sees that robot's way
/// empty instead (rule S). Before rule S, 31 runs of 100 completed, and
/// none with following (H5), which is now on with every radio.
#[test]
fn a_local_only_radio_of_half_a_metre_with_relays_is_enough() {
    check(
        "lattice",
        &["radio.global=false", "radio.local_range=0.5"],
        1..=10,
    );
}

/// At 0.3 m a robot hears only the robots on the cells beside it. The
/// seeds where, until 2026-12-24, a robot gave up on one it waited for,
/// alive but out of earshot (9 runs of 100 did not complete): in seed 5
/// robot 7 followed robot 1 up its column beyond radio range and gave up
/// on it just as it came back within reach, turning onto the cell robot
/// 7 waited for; in seed 20 robot 10 came to where it waited on robot 3
/// (last heard 10 s before, diagonally a cell away at its end) and gave
/// up at once. Silence now counts from when a robot parked where it
/// waits, and not while it sees a robot driving along the way of the one
/// it waits for.
#[test]
fn a_local_only_radio_of_a_third_of_a_metre_is_enough() {
    check(
        "lattice",
        &["radio.global=false", "radio.local_range=0.3"],
        [5, 20, 34, 42, 52, 65, 73, 89, 97],
    );
}

/// With the paper's complementary filter two neighbours a cell apart,
/// turning toward their columns at the ends of their x legs onto the
/// lattice, stood nearer than the plan had them by their estimates'
/// errors (0.205 to 0.22 m apart; two Burgers turning at once need
/// 0.225 m): until 2026-12-24 seven runs of 100 of paper.toml touched
/// there, ten of paper-left. Such turns now go in two waves (the turn
/// margin), and drive off together: on a 0.3 m radio, a robot that
/// drove off a turn behind its neighbour stayed that far behind it, out of
/// its reach, and 80 runs of 100 of lattice.toml did not complete. These
/// are the seeds that touched, and four that did not complete.
#[test]
fn with_the_paper_s_filter_neighbours_turn_onto_the_lattice_in_two_waves() {
    let complementary = ["sensors.estimator=complementary"];
    check("paper", &complementary, [1, 17, 22, 27, 60, 81, 100]);
    check("paper-left", &complementary, [4, 77, 96]);
    let local = [
        "sensors.estimator=complementary",
        "radio.global=false",
        "radio.local_range=0.3",
    ];
    check("lattice", &local, [1, 2, 4, 5]);
}
