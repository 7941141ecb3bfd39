//! What the bad-input tests share: a good scenario to spoil, and running
//! `swarmform run` on a file and checking it was refused as it should be.
// Each test file uses its own part of this.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub const GOOD: &str = r#"name = "ok"
seed = 1
dt = 0.02
[start]
grid = """
##
##
"""
[target]
shape = "rectangle"
width = 2
height = 2
origin = [3.0, 0.0]
[planner]
kind = "direct"
[sensors]
gps_sigma = 0.05
alpha = 0.7
"#;

pub fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmform-bad-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `swarmform run` on `text`; returns (status, stderr, out dir).
pub fn run(tag: &str, text: Option<&str>, extra: &[&str]) -> (i32, String, PathBuf) {
    let d = dir(tag);
    let file = d.join("scenario.toml");
    if let Some(t) = text {
        std::fs::write(&file, t).unwrap();
    }
    let out = d.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_swarmform"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
    )
}

/// Removes the folder `run` made for a test (the parent of its out dir).
pub fn clean(out: &Path) {
    if let Some(d) = out.parent() {
        let _ = std::fs::remove_dir_all(d);
    }
}

pub fn no_result(out: &Path) -> bool {
    !out.join("metrics.json").exists()
}

/// Asserts exit 2, one line, mentioning each of `needles`, and no metrics.
pub fn expect_bad(tag: &str, text: Option<&str>, extra: &[&str], needles: &[&str]) {
    let (code, err, out) = run(tag, text, extra);
    assert_eq!(code, 2, "{tag}: exit {code}, stderr {err}");
    assert_eq!(err.trim().lines().count(), 1, "{tag}: not one line: {err}");
    assert!(err.contains("scenario.toml"), "{tag}: no file name: {err}");
    for n in needles {
        assert!(err.contains(n), "{tag}: {n:?} missing from: {err}");
    }
    assert!(no_result(&out), "{tag}: left a metrics.json");
    clean(&out);
}
