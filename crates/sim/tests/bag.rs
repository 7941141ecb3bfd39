//! `run.mcap`: written with `output.mcap`, the same bytes for the same
//! seed, one sample per trajectory row, and never left over from an
//! earlier run. (`scripts/check_mcap.py`, in `.ci/run`, reads it with two
//! independent ROS readers.)

mod common;

use std::collections::BTreeMap;
use swarmform_sim::run::run_to_dir;

fn run(dir: &std::path::Path, set: &[&str]) {
    run_to_dir(common::load("lattice", set), "lattice", dir, &mut |_| {}).expect("run");
}

#[test]
fn a_run_writes_the_same_bag_twice_with_a_sample_per_row() {
    let dirs: Vec<_> = (0..2)
        .map(|k| common::temp_dir(&format!("bag-{k}")))
        .collect();
    for d in &dirs {
        run(d, &["output.mcap=true"]);
    }
    let a = std::fs::read(dirs[0].join("run.mcap")).expect("run.mcap written");
    let b = std::fs::read(dirs[1].join("run.mcap")).expect("run.mcap written");
    assert!(a == b, "run.mcap differs between identical runs");

    let mut per_topic: BTreeMap<String, usize> = BTreeMap::new();
    let mut last_log = 0;
    for m in mcap::MessageStream::new(&a).expect("an MCAP file") {
        let m = m.expect("a readable message");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every topic has its definition");
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(m.channel.message_encoding, "cdr");
        assert!(m.log_time >= last_log, "messages in time order");
        last_log = m.log_time;
        if m.channel.topic.ends_with("/ground_truth") {
            let o = swarmform_ros::decode_odometry(&m.data).expect("odometry decodes");
            assert_eq!(o.frame_id, "map");
        }
        *per_topic.entry(m.channel.topic.clone()).or_default() += 1;
    }
    let csv = std::fs::read_to_string(dirs[0].join("trajectories.csv")).expect("csv");
    let rows_of_0 = csv
        .lines()
        .filter(|l| l.split(',').nth(1) == Some("0"))
        .count();
    let robots = common::load("lattice", &[]).start.len();
    assert!(rows_of_0 > 100);
    for i in 0..robots {
        for topic in ["ground_truth", "odom", "cmd_vel"] {
            assert_eq!(
                per_topic.get(&format!("/robot_{i}/{topic}")),
                Some(&rows_of_0),
                "robot {i} {topic}"
            );
        }
    }
    assert_eq!(per_topic.get("/tf"), Some(&rows_of_0));
    let events = std::fs::read_to_string(dirs[0].join("events.jsonl")).expect("events");
    assert_eq!(per_topic.get("/events"), Some(&events.lines().count()));
    // Targets and footprints at the start, targets again as they fill.
    assert!(per_topic.get("/markers").is_some_and(|&n| n >= 2));
    for d in &dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_run_without_mcap_leaves_no_older_bag_in_its_folder() {
    let dir = common::temp_dir("bag-stale");
    run(&dir, &["output.mcap=true", "max_time=2"]);
    assert!(dir.join("run.mcap").exists());
    run(&dir, &["max_time=2"]);
    assert!(
        !dir.join("run.mcap").exists(),
        "the first run's bag is still there"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
