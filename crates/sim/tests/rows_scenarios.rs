//! The paper's row protocol on every shipped rows scenario, over 20 seeds
//! with the EKF: completed, no contact, every target filled, and the
//! protocol's order visible in the message log.

mod common;

use serde_json::Value;
use std::collections::BTreeMap;
use swarmform_sim::run::run_to_dir;

const SEEDS: u64 = 20;

fn check(name: &str) {
    let dir = common::temp_dir(&format!("rows-{name}"));
    for seed in 1..=SEEDS {
        let seed_s = format!("seed={seed}");
        let s = common::load(
            name,
            &[
                "sensors.estimator=ekf",
                "output.trajectory_dt=10000",
                &seed_s,
            ],
        );
        let n = s.start.len();
        let rows_of: Vec<u32> = swarmform_sim::Plan::of(&s)
            .unwrap()
            .rows()
            .cloned()
            .unwrap()
            .robots
            .iter()
            .map(|r| r.row)
            .collect();
        let m = run_to_dir(s, name, &dir, &mut |_| {}).unwrap();
        assert!(m.completed, "{name} seed {seed}: not completed: {m:?}");
        assert_eq!(
            m.collisions, 0,
            "{name} seed {seed}: {} collisions",
            m.collisions
        );
        assert_eq!(m.targets_filled, n, "{name} seed {seed}");
        assert!(
            m.final_error_m.max < 0.125,
            "{name} seed {seed}: {:?}",
            m.final_error_m
        );

        // Protocol order: no robot of row n + 2 leaves before ROW_MOVING(n)
        // was sent, and each ROW_MOVING(n) comes after all of row n's
        // ROW_ROBOT_DONE.
        let events: Vec<Value> = std::fs::read_to_string(dir.join("events.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let mut row_moving: BTreeMap<u64, f64> = BTreeMap::new();
        let mut done: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for e in &events {
            if e["kind"] == "sent" {
                let msg = &e["msg"];
                let t = e["t"].as_f64().unwrap();
                match msg["type"].as_str().unwrap() {
                    "ROW_MOVING" => {
                        row_moving.entry(msg["row"].as_u64().unwrap()).or_insert(t);
                    }
                    "ROW_ROBOT_DONE" => done
                        .entry(msg["row"].as_u64().unwrap())
                        .or_default()
                        .push(t),
                    _ => {}
                }
            }
        }
        for (row, t) in &row_moving {
            let d = &done[row];
            assert!(
                d.iter().all(|&td| td <= *t),
                "{name} seed {seed}: ROW_MOVING({row}) before its robots were done"
            );
        }
        for e in events
            .iter()
            .filter(|e| e["kind"] == "phase" && e["from"] == "waiting" && e["to"] == "to_start")
        {
            let robot = e["robot"].as_u64().unwrap() as usize;
            let row = rows_of[robot] as u64;
            if row > 2 {
                let t = e["t"].as_f64().unwrap();
                let unlock = row_moving.get(&(row - 2)).copied().unwrap_or(f64::INFINITY);
                assert!(t > unlock, "{name} seed {seed}: robot {robot} of row {row} moved at {t} s before ROW_MOVING({}) at {unlock} s", row - 2);
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn paper_rectangle_to_arrowhead() {
    check("paper");
}

#[test]
fn thirty_three_robots_last_row_of_three() {
    check("paper-33");
}

#[test]
fn l_shape() {
    check("paper-l");
}

#[test]
fn t_shape() {
    check("paper-t");
}

#[test]
fn ring_with_a_hole() {
    check("paper-ring");
}

#[test]
fn in_place_with_phase0() {
    check("paper-inplace");
}

#[test]
fn start_left_of_the_target() {
    check("paper-left");
}

#[test]
fn start_right_of_the_target() {
    check("paper-right");
}

#[test]
fn in_place_parks_robots_already_on_targets_at_once() {
    let s = common::load("paper-inplace", &["sensors.estimator=ekf"]);
    let plan = swarmform_sim::Plan::of(&s)
        .unwrap()
        .rows()
        .cloned()
        .unwrap();
    let on_target = plan.phase0.iter().filter(|&&b| b).count();
    assert_eq!(
        on_target, 23,
        "the in-place layout puts 23 robots on target cells"
    );
    let (m, world) = swarmform_sim::run::run_in_memory(s).unwrap();
    assert!(m.completed && m.collisions == 0, "{m:?}");
    // Phase 0 robots never moved.
    for (i, b) in world.state.bodies.iter().enumerate() {
        if plan.phase0[i] {
            assert!(
                b.pose.p.dist(world.scenario.start[i].p) < 1e-9,
                "robot {i} moved"
            );
        }
    }
}

/// Issue 17: the paper's own scenario as the paper states it, with its
/// complementary filter (alpha = 0.7, sigma = 0.05 m): over 20 seeds every
/// run completes with no contact, now that robots settle on their
/// estimates; acting on every fix as it comes (`paper-literal`) is kept as
/// a switch and is worse on the same seeds.
#[test]
fn issue_17_paper_with_the_complementary_filter_completes_without_contact() {
    use swarmform_sim::run::run_in_memory;
    let (mut settled, mut literal) = (0u64, 0u64);
    for seed in 1..=SEEDS {
        let seed_s = format!("seed={seed}");
        let s = common::load("paper", &["sensors.estimator=complementary", &seed_s]);
        let (m, _) = run_in_memory(s).unwrap();
        assert!(m.completed, "seed {seed}: {m:?}");
        assert_eq!(m.collisions, 0, "seed {seed}: {} contacts", m.collisions);
        // Within the paper's epsilon: 3.8 cm at worst over 100 seeds
        // (docs/results.md); 5.8 cm before settling rule 7 (trimming on
        // the target), 8.6 cm before rule 6.
        assert!(
            m.final_error_m.max < 0.05,
            "seed {seed}: {:?}",
            m.final_error_m
        );
        settled += m.collisions;
        let s = common::load(
            "paper",
            &[
                "sensors.estimator=complementary",
                "planner.settle=paper-literal",
                &seed_s,
            ],
        );
        literal += run_in_memory(s).unwrap().0.collisions;
    }
    assert!(
        literal > settled,
        "paper-literal {literal} contacts, settled {settled}"
    );
}

/// Issue 17 on the hardest layout, the rectangle 2 m to the left, whose
/// staging turns its robots side by side: every run completes with no
/// contact over 20 seeds with the paper's filter, every robot within
/// epsilon of its target. Before settling rule 6 (averaging over distance)
/// seed 11 had a contact, two robots turning on the spot 0.22 m apart
/// while staging. Before rules 8 and 9 (backing off when held beside a
/// parked robot; the heading learnt from the track) seed 3 did not
/// complete: robot 1, its dead-reckoned heading 0.09 rad off, drove its
/// last lane 4.3 cm off its line toward robot 3 parked 0.189 m beside it,
/// and its proximity guard held it (and robot 0 behind it) until it gave
/// up.
#[test]
fn issue_17_paper_left_with_the_complementary_filter_has_no_contact() {
    use swarmform_sim::run::run_in_memory;
    for seed in 1..=SEEDS {
        let seed_s = format!("seed={seed}");
        let s = common::load("paper-left", &["sensors.estimator=complementary", &seed_s]);
        let (m, _) = run_in_memory(s).unwrap();
        assert_eq!(m.collisions, 0, "seed {seed}: {} contacts", m.collisions);
        assert!(m.completed, "seed {seed}: {m:?}");
        assert!(
            m.final_error_m.max < 0.05,
            "seed {seed}: {:?}",
            m.final_error_m
        );
    }
}

/// Issue 17, settling rule 8: `paper-t.toml` seed 3 with the paper's
/// filter completes with no contact, every robot within epsilon. It is the
/// one run of 800 that rules 7, 9 and 10 alone leave incomplete
/// (docs/results.md): a robot's proximity guard holds it on its final
/// approach beside a parked robot until it gives up, and the robots
/// behind it in turn; backing off, it approaches again and passes.
#[test]
fn issue_17_a_robot_held_beside_a_parked_one_backs_off_and_passes() {
    use swarmform_sim::run::run_in_memory;
    let s = common::load("paper-t", &["sensors.estimator=complementary", "seed=3"]);
    let (m, _) = run_in_memory(s).unwrap();
    assert!(m.completed, "{m:?}");
    assert_eq!(m.collisions, 0);
    assert!(m.final_error_m.max < 0.05, "{:?}", m.final_error_m);
}
