//! One run per output folder (issue 15): a run replaces the one in its
//! folder whole, a failed run leaves none, SIGINT or SIGTERM stop a run at
//! a step boundary with its files whole and marked interrupted, and
//! `--out` follows no symbolic link.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_swarmform");

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmform-out-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).arg("run").args(args).output().unwrap()
}

fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_rerun_replaces_the_run_whole_and_a_failed_one_leaves_none() {
    let d = dir("rerun");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let first = run(&[scenario("lattice.toml").to_str().unwrap(), "--out", o]);
    assert!(first.status.success());
    assert!(out.join("replay.html").exists() && out.join("targets_filled.svg").exists());
    // Another scenario, without the viewer: nothing of the first stays.
    let second = run(&[
        scenario("direct.toml").to_str().unwrap(),
        "--out",
        o,
        "--no-viz",
    ]);
    assert!(second.status.success());
    assert_eq!(
        names(&out),
        [
            ".swarmform-run",
            "events.jsonl",
            "metrics.json",
            "scene.json",
            "trajectories.csv"
        ]
    );
    let manifest = std::fs::read_to_string(out.join(".swarmform-run")).unwrap();
    assert_eq!(
        manifest,
        "events.jsonl\nmetrics.json\nscene.json\ntrajectories.csv\n"
    );
    // A run that cannot be planned leaves no run there, old or new.
    let walled = d.join("walled.toml");
    std::fs::write(
        &walled,
        "name = \"walled\"\n[start]\ngrid = \"###\"\n[target]\ngrid = \"\"\"\n..#\n#.#\n\"\"\"\n[planner]\nkind = \"rows\"\n",
    )
    .unwrap();
    let failed = run(&[walled.to_str().unwrap(), "--out", o]);
    assert_eq!(failed.status.code(), Some(2));
    assert!(names(&out).is_empty(), "left behind: {:?}", names(&out));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_manifest_names_only_files_of_its_own_folder() {
    let d = dir("manifest");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(d.join("victim.txt"), "keep me").unwrap();
    std::fs::write(
        out.join(".swarmform-run"),
        "../victim.txt\n/etc/hostname\nnotes.txt\n",
    )
    .unwrap();
    std::fs::write(out.join("notes.txt"), "a file the manifest names").unwrap();
    let o = run(&[
        scenario("lattice.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-viz",
    ]);
    assert!(o.status.success());
    assert!(
        d.join("victim.txt").exists(),
        "a manifest reached out of its folder"
    );
    assert!(!out.join("notes.txt").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn out_may_not_be_a_symbolic_link() {
    let d = dir("symlink");
    let real = d.join("elsewhere");
    std::fs::create_dir_all(&real).unwrap();
    std::fs::write(real.join("metrics.json"), "{}").unwrap();
    let link = d.join("out");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let o = run(&[
        scenario("lattice.toml").to_str().unwrap(),
        "--out",
        link.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("symbolic link"));
    assert_eq!(
        names(&real),
        ["metrics.json"],
        "the link's target was touched"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Starts a run long enough to be stopped (the row protocol at a 1 ms step:
/// about five seconds), waits until it has written rows, and sends `sig`.
fn interrupted(tag: &str, sig: i32) -> (Option<i32>, PathBuf) {
    let d = dir(tag);
    let out = d.join("out");
    let mut child = Command::new(BIN)
        .arg("run")
        .arg(scenario("paper.toml"))
        .args([
            "--set",
            "dt=0.001",
            "--set",
            "sensors.estimator=ekf",
            "--out",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let staged = out
        .join(format!(".partial-{}", child.id()))
        .join("trajectories.csv");
    let t0 = Instant::now();
    while std::fs::metadata(&staged).map_or(true, |m| m.len() < 100_000) {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the run never started"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was stopped"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // While it runs, the folder shows no result.
    assert!(!out.join("metrics.json").exists() && !out.join("trajectories.csv").exists());
    unsafe { libc::kill(child.id() as i32, sig) };
    let status = child.wait().unwrap();
    (status.code(), out)
}

fn assert_whole_and_interrupted(out: &Path, signal: i32) {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["outcome"], "interrupted");
    assert!(m["reason"]
        .as_str()
        .unwrap()
        .contains(&format!("signal {signal}")));
    let csv = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    assert!(csv.ends_with('\n'));
    assert!(
        csv.lines().all(|l| l.split(',').count() == 11),
        "a row cut short"
    );
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(!events.is_empty());
    for l in events.lines() {
        serde_json::from_str::<serde_json::Value>(l).expect("every event line whole");
    }
    assert!(
        names(out).iter().all(|n| !n.starts_with(".partial")),
        "the staging folder stayed: {:?}",
        names(out)
    );
}

#[test]
fn sigint_stops_the_run_at_a_step_with_its_files_whole() {
    let (code, out) = interrupted("sigint", libc::SIGINT);
    assert_eq!(code, Some(130));
    assert_whole_and_interrupted(&out, libc::SIGINT);
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

#[test]
fn sigterm_stops_the_run_at_a_step_with_its_files_whole() {
    let (code, out) = interrupted("sigterm", libc::SIGTERM);
    assert_eq!(code, Some(143));
    assert_whole_and_interrupted(&out, libc::SIGTERM);
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// A process id that no process has now.
fn dead_pid() -> i32 {
    (1_000_000..4_000_000)
        .rev()
        // SAFETY: signal 0 only checks whether the process exists.
        .find(|&p| unsafe { libc::kill(p, 0) } != 0)
        .unwrap()
}

/// `launch`'s logs belong to its run: the next run into the folder takes
/// them away with the rest, and with them any staging folder a killed
/// process left (never one of a live process).
#[test]
fn a_launch_leaves_its_logs_in_its_run_and_a_killed_one_nothing_behind() {
    let d = dir("launch");
    let out = d.to_str().unwrap();
    let o = Command::new(BIN)
        .arg("launch")
        .arg(scenario("lattice.toml"))
        .args(["--out", out, "--no-viz"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("logs/robot-35.log").is_file());
    let manifest = std::fs::read_to_string(d.join(".swarmform-run")).unwrap();
    assert!(manifest.lines().any(|l| l == "logs/"), "{manifest}");
    let dead = d.join(format!(".partial-{}", dead_pid()));
    let live = d.join(format!(".partial-{}", std::process::id()));
    for p in [&dead, &live] {
        std::fs::create_dir(p).unwrap();
        std::fs::write(p.join("trajectories.csv"), "t,robot\n").unwrap();
    }
    let o = run(&[
        scenario("lattice.toml").to_str().unwrap(),
        "--out",
        out,
        "--no-viz",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let live_name = live.file_name().unwrap().to_string_lossy().into_owned();
    let mut want = vec![
        ".swarmform-run",
        &live_name,
        "events.jsonl",
        "metrics.json",
        "scene.json",
        "trajectories.csv",
    ];
    want.sort();
    assert_eq!(names(&d), want);
    let _ = std::fs::remove_dir_all(&d);
}
