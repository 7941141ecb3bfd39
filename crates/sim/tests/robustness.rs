//! The row protocol under faults: lost, bursty, late, reordered and
//! duplicated messages; crashed and stalled robots; GPS outages and bias;
//! slip bursts; local-only radio. Every run must end before `max_time` with
//! an honest outcome, never hang and never collide; every run that can
//! complete must.

mod common;

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use swarmform_sim::metrics::Outcome;
use swarmform_sim::run::{run_in_memory, run_to_dir};
use swarmform_sim::{Metrics, Scenario};

/// The paper's scenario with the EKF (the complementary filter's own
/// contacts are measured separately, in docs/results.md) and `set`.
fn paper(seed: u64, set: &[&str]) -> Scenario {
    let seed = format!("seed={seed}");
    let mut all = vec!["sensors.estimator=ekf", "output.trajectory_dt=10000", &seed];
    all.extend_from_slice(set);
    common::load("paper", &all)
}

fn run(seed: u64, set: &[&str]) -> Metrics {
    run_in_memory(paper(seed, set)).expect("plans").0
}

fn events(dir: &std::path::Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("events.jsonl"))
        .expect("events")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect()
}

/// Ended before max_time, without contact.
fn ended_honestly(m: &Metrics, what: &str) {
    assert_ne!(m.outcome, Outcome::Timeout, "{what}: hung: {:?}", m.reason);
    assert_eq!(m.collisions, 0, "{what}: {} contacts", m.collisions);
}

#[test]
fn lost_messages_cost_time_not_completion() {
    for loss in ["0.1", "0.3", "0.5"] {
        for seed in 1..=3 {
            let set = format!("radio.loss={loss}");
            let m = run(seed, &[&set]);
            let what = format!("loss {loss} seed {seed}");
            ended_honestly(&m, &what);
            assert_eq!(m.outcome, Outcome::Completed, "{what}: {:?}", m.reason);
            assert!(m.messages.dropped > 0, "{what}: nothing was lost");
        }
    }
}

#[test]
fn a_lost_row_robot_done_is_healed_by_heartbeats() {
    // Without heartbeats a single lost ROW_ROBOT_DONE stops row n + 2 for
    // good. Find a run where one was lost to the last robot of its row and
    // check the row still moved.
    let dir = common::temp_dir("lost-done");
    let s = paper(2, &["radio.loss=0.5"]);
    let plan = swarmform_sim::Plan::of(&s)
        .unwrap()
        .rows()
        .cloned()
        .unwrap();
    let last: BTreeMap<u32, u32> = plan
        .robots
        .iter()
        .enumerate()
        .filter(|(_, a)| a.is_last)
        .map(|(i, a)| (a.row, i as u32))
        .collect();
    let m = run_to_dir(s, "paper", &dir, &mut |_| {}).unwrap();
    assert_eq!(m.outcome, Outcome::Completed);
    let ev = events(&dir);
    let mut done_ids: BTreeMap<u64, u32> = BTreeMap::new();
    for e in &ev {
        if e["kind"] == "sent" && e["msg"]["type"] == "ROW_ROBOT_DONE" {
            done_ids.insert(
                e["id"].as_u64().unwrap(),
                e["msg"]["row"].as_u64().unwrap() as u32,
            );
        }
    }
    let lost_to_last = ev.iter().any(|e| {
        e["kind"] == "dropped"
            && done_ids.get(&e["id"].as_u64().unwrap()).is_some_and(|row| {
                e["to"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|r| r.as_u64() == last.get(row).map(|&l| l as u64))
            })
    });
    assert!(lost_to_last, "no ROW_ROBOT_DONE was lost to a last robot");
    let moving: BTreeSet<u64> = ev
        .iter()
        .filter(|e| e["kind"] == "sent" && e["msg"]["type"] == "ROW_MOVING")
        .map(|e| e["msg"]["row"].as_u64().unwrap())
        .collect();
    assert_eq!(moving, (1..=6).collect(), "every row announced");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bursty_late_reordered_duplicated_radio() {
    for seed in 1..=3 {
        let m = run(
            seed,
            &[
                "radio.loss=0.1",
                "radio.latency=0.05",
                "radio.jitter=0.2",
                "radio.reorder=0.1",
                "radio.duplicate=0.2",
                "radio.burst={enter_rate=0.2,exit_rate=1.0,loss_bad=0.9}",
            ],
        );
        let what = format!("harsh radio seed {seed}");
        ended_honestly(&m, &what);
        assert_eq!(m.outcome, Outcome::Completed, "{what}: {:?}", m.reason);
        assert!(m.messages.duplicated > 0);
    }
}

#[test]
fn a_robot_that_dies_before_moving_leaves_one_hole_and_rows_go_on() {
    // Robot 0 is row 1's last robot (it sends ROW_MOVING(1)) and the last
    // to leave, so its death blocks nobody: row 3 must still move without
    // its ROW_MOVING, and the 35 others fill 35 targets.
    let dir = common::temp_dir("dead-last");
    let s = paper(1, &["faults=[{kind=\"crash\",robot=0,at=1.0}]"]);
    let plan = swarmform_sim::Plan::of(&s)
        .unwrap()
        .rows()
        .cloned()
        .unwrap();
    assert!(plan.robots[0].is_last && plan.robots[0].row == 1);
    let m = run_to_dir(s, "paper", &dir, &mut |_| {}).unwrap();
    ended_honestly(&m, "robot 0 dead");
    assert_eq!(m.outcome, Outcome::Infeasible);
    assert_eq!(m.targets_filled, 35, "{:?}", m.reason);
    assert_eq!(m.faults.crashed, vec![0]);
    // Recovery moved robots inward along robot 0's line: its target is held,
    // the hole is further out.
    let hole = plan.robots[0].target as usize;
    assert_eq!(m.unfilled_targets.len(), 1);
    assert_ne!(m.unfilled_targets, vec![hole], "nobody moved inward");
    let reason = m.reason.clone().unwrap();
    assert!(
        reason.starts_with("35 live robots for 36 targets") && reason.contains("crashed [0]"),
        "{reason}"
    );
    let ev = events(&dir);
    assert!(ev
        .iter()
        .any(|e| e["kind"] == "fault" && e["fault"] == "crash" && e["robot"] == 0));
    assert!(ev.iter().any(|e| e["kind"] == "declared"));
    assert!(ev.iter().any(|e| e["kind"] == "sent"
        && e["msg"]["type"] == "CLAIM"
        && e["msg"]["target"] == hole as u64
        && e["from"] != 0));
    // No ROW_MOVING(1) was ever sent, yet every robot of row 3 left.
    assert!(!ev
        .iter()
        .any(|e| e["kind"] == "sent" && e["msg"]["type"] == "ROW_MOVING" && e["msg"]["row"] == 1));
    for (i, a) in plan.robots.iter().enumerate() {
        if a.row == 3 {
            assert!(
                ev.iter()
                    .any(|e| e["kind"] == "phase" && e["robot"] == i as u64 && e["to"] == "done"),
                "robot {i} of row 3 never parked"
            );
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_robot_that_dies_parked_costs_nothing() {
    let m = run(1, &["faults=[{kind=\"crash\",robot=5,at=120.0}]"]);
    ended_honestly(&m, "robot 5 dies parked");
    assert_eq!(m.outcome, Outcome::Completed, "{:?}", m.reason);
}

#[test]
fn a_robot_in_the_way_blocks_others_who_give_up_and_say_so() {
    // Robot 3 dies in the front line before leaving: robots 0, 1 and 2 stand
    // behind it on their only way out. They must stop short of it and give
    // up; everyone else carries on.
    let m = run(1, &["faults=[{kind=\"crash\",robot=3,at=5.0}]"]);
    ended_honestly(&m, "robot 3 dead in the way");
    assert_eq!(m.outcome, Outcome::Infeasible);
    assert_eq!(m.faults.blocked, vec![0, 1, 2], "{:?}", m.reason);
    assert_eq!(m.targets_filled, 32);
}

#[test]
fn random_crashes_always_end_honestly() {
    for count in [1, 3, 6] {
        for seed in 1..=4 {
            let set = format!("faults=[{{kind=\"crash\",count={count},between=[0.0,180.0]}}]");
            let m = run(seed, &[&set, "max_time=600"]);
            let what = format!("{count} crashes seed {seed}");
            ended_honestly(&m, &what);
            assert_eq!(m.faults.crashed.len(), count, "{what}");
            if m.outcome == Outcome::Infeasible {
                let r = m.reason.as_deref().unwrap();
                assert!(r.contains("live robots for 36 targets"), "{what}: {r}");
            }
            // Live robots that neither parked nor gave up: none.
            assert!(m.end_time_s < 600.0, "{what}");
        }
    }
}

#[test]
fn stalls_gps_outage_bias_and_slip_are_survived() {
    for (what, set) in [
        (
            "stall",
            "faults=[{kind=\"stall\",robot=4,at=10.0,duration=20.0}]",
        ),
        (
            "gps outage",
            "faults=[{kind=\"gps_outage\",robots=\"all\",at=30.0,duration=10.0}]",
        ),
        (
            "gps bias",
            "faults=[{kind=\"gps_bias\",robot=7,at=0.0,bias=[0.02,0.0]}]",
        ),
        (
            "slip burst",
            "faults=[{kind=\"slip_burst\",robots=[4,10,16],at=5.0,duration=30.0,factor=10.0}]",
        ),
    ] {
        for seed in 1..=2 {
            let m = run(seed, &[set]);
            let what = format!("{what} seed {seed}");
            ended_honestly(&m, &what);
            assert_eq!(m.outcome, Outcome::Completed, "{what}: {:?}", m.reason);
        }
    }
}

#[test]
fn faults_are_deterministic() {
    let set = [
        "radio.loss=0.3",
        "radio.jitter=0.1",
        "faults=[{kind=\"crash\",count=3,between=[0.0,150.0]}]",
    ];
    let a = common::temp_dir("fault-det-a");
    let b = common::temp_dir("fault-det-b");
    run_to_dir(paper(4, &set), "paper", &a, &mut |_| {}).unwrap();
    run_to_dir(paper(4, &set), "paper", &b, &mut |_| {}).unwrap();
    for f in ["events.jsonl", "trajectories.csv"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let strip = |d: &std::path::Path| {
        let mut v: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("metrics.json")).unwrap())
                .unwrap();
        v["wall_s"] = Value::Null;
        v["avoidance"]["wall_s"] = Value::Null;
        v
    };
    assert_eq!(strip(&a), strip(&b));
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

#[test]
fn local_only_radio_relays_and_ends_honestly_when_split() {
    // In reach: the relay carries the protocol and the run completes.
    let m = run(1, &["radio.global=false", "radio.local_range=2.0"]);
    assert_eq!(m.outcome, Outcome::Completed, "{:?}", m.reason);
    assert_eq!(m.collisions, 0);
    assert!(m.messages.relayed > 0);
    // Out of reach: once rows 1 and 2 have left, the start formation cannot
    // hear the target; the run must end as infeasible, saying so.
    let m = run(1, &["radio.global=false", "radio.local_range=0.3"]);
    ended_honestly(&m, "range 0.3");
    assert_eq!(m.outcome, Outcome::Infeasible);
    let r = m.reason.unwrap();
    assert!(r.contains("split into"), "{r}");
}

#[test]
fn the_shipped_fault_scenario_ends_as_its_comment_says() {
    let s = Scenario::load(&common::scenarios().join("paper-faults.toml"), &[]).unwrap();
    let m = run_in_memory(s).unwrap().0;
    ended_honestly(&m, "paper-faults.toml");
    assert_eq!(m.outcome, Outcome::Infeasible);
    assert_eq!(m.targets_filled, 35, "{:?}", m.reason);
    assert!(m.messages.duplicated > 0 && m.messages.dropped > 0);
}

#[test]
fn robots_drive_round_a_robot_dead_in_their_lane() {
    // Over seeds, crashes at random times put dead robots in lanes; the
    // robots behind take the lane two cells further out, never touching.
    let mut detours = 0;
    for seed in 1..=12 {
        let m = run(
            seed,
            &["faults=[{kind=\"crash\",count=3,between=[20.0,120.0]}]"],
        );
        ended_honestly(&m, &format!("seed {seed}"));
        detours += m.detours;
    }
    assert!(detours > 0, "no detour in 12 runs");
}

/// When the first robot declared another failed, s.
fn first_declared(dir: &std::path::Path) -> f64 {
    events(dir)
        .iter()
        .filter(|e| e["kind"] == "declared")
        .filter_map(|e| e["t"].as_f64())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_swarm_agrees_on_the_loss_rate_and_times_out_by_it() {
    // The robots agree on the heartbeat-loss rate with the paper's
    // consensus update and size the failure timeout from it: a crash is
    // declared within 5 s on a clean radio, and only after 15 s at 50 %
    // loss, where a shorter timeout would risk declaring live robots.
    for (loss, lo, hi, declared_after) in [
        ("0.0", 0.0, 0.01, 4.0..=5.5),
        ("0.3", 0.27, 0.33, 9.0..=12.0),
        ("0.5", 0.45, 0.55, 14.0..=18.0),
    ] {
        let dir = common::temp_dir(&format!("agreed-{loss}"));
        let set = format!("radio.loss={loss}");
        let s = paper(1, &[&set, "faults=[{kind=\"crash\",robot=5,at=60.0}]"]);
        let m = run_to_dir(s, "paper", &dir, &mut |_| {}).unwrap();
        let what = format!("loss {loss}");
        ended_honestly(&m, &what);
        assert_eq!(
            m.faults.evicted,
            Vec::<u32>::new(),
            "{what}: a live robot declared"
        );
        let fd = m
            .failure_detector
            .clone()
            .expect("rows has a failure detector");
        assert!(
            fd.agreed_loss_min >= lo && fd.agreed_loss_max <= hi,
            "{what}: agreed {fd:?}"
        );
        let after = first_declared(&dir) - 60.0;
        assert!(
            declared_after.contains(&after),
            "{what}: declared {after} s after the crash"
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}
