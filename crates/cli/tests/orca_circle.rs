//! `swarmform bench orca-circle`, RVO2's circle example, as a user runs it:
//! the differential-drive robots all arrive without a footprint contact,
//! our safe mode keeps every pair apart where RVO2's rule does not, and
//! threads change nothing but the time.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn circle(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_swarmform"))
        .args(["bench", "orca-circle", "--json"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not one JSON object ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

fn int(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} is not a count: {v}"))
}

fn float(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number: {v}"))
}

#[test]
fn every_burger_of_the_circle_arrives_without_contact() {
    for n in [100u64, 1000] {
        let v = circle(&["--agents", &n.to_string()]);
        assert_eq!(v["model"], "diff-drive");
        assert_eq!(int(&v, "arrived"), n, "{v}");
        assert!(v["steps_to_goal"].is_u64(), "{v}");
        assert_eq!(int(&v, "contacts"), 0, "{v}");
        assert_eq!(int(&v, "overlap_steps"), 0, "{v}");
        // The keys are all there.
        for key in ["median_step_ms", "per_agent_us", "min_pair_distance_m"] {
            float(&v, key);
        }
    }
}

#[test]
fn safe_mode_keeps_pairs_apart_where_rvo2_lets_them_overlap() {
    let safe = circle(&["--agents", "100", "--holonomic"]);
    assert!(float(&safe, "min_pair_distance_m") >= 0.21, "{safe}");
    assert_eq!(int(&safe, "overlap_steps"), 0, "{safe}");
    assert_eq!(int(&safe, "arrived"), 100, "{safe}");
    let rvo2 = circle(&["--agents", "100", "--holonomic", "--mode", "rvo2"]);
    assert!(float(&rvo2, "min_pair_distance_m") < 0.21, "{rvo2}");
    assert!(int(&rvo2, "overlap_steps") > 0, "{rvo2}");
}

#[test]
fn two_threads_give_the_same_run_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("swarmform-orca-threads-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for mode in ["safe", "rvo2"] {
        let mut traces: Vec<(PathBuf, Value)> = Vec::new();
        for threads in ["1", "2"] {
            let trace = dir.join(format!("{mode}-{threads}.jsonl"));
            let v = circle(&[
                "--agents",
                "300",
                "--holonomic",
                "--mode",
                mode,
                "--steps",
                "400",
                "--threads",
                threads,
                "--trace",
                trace.to_str().unwrap(),
            ]);
            traces.push((trace, v));
        }
        let (a, b) = (&traces[0], &traces[1]);
        let bytes = |p: &PathBuf| std::fs::read(p).unwrap();
        assert!(!bytes(&a.0).is_empty());
        assert!(bytes(&a.0) == bytes(&b.0), "{mode}: traces differ");
        for key in [
            "min_pair_distance_m",
            "overlap_steps",
            "lp3_agent_steps",
            "arrived",
        ] {
            assert_eq!(a.1[key], b.1[key], "{mode}: {key}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
