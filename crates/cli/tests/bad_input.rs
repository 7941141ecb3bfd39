//! Bad input: a one-line error naming file, key and line; exit status 2; no
//! output that looks like a finished run.

mod common;

use common::*;
use std::process::Command;

#[test]
fn good_file_runs() {
    let (code, err, out) = run("good", Some(GOOD), &[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("metrics.json").exists());
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    for key in [
        "name",
        "seed",
        "planner",
        "robots",
        "targets",
        "completed",
        "makespan_s",
        "collisions",
        "min_separation_m",
        "final_error_m",
        "targets_filled",
        "messages",
        "lower_bound_s",
        "sim_steps",
        "wall_s",
    ] {
        assert!(m.get(key).is_some(), "metrics.json lacks {key}");
    }
    assert!(std::fs::read_to_string(out.join("trajectories.csv"))
        .unwrap()
        .starts_with("t,robot,x,y,theta,est_x,est_y,est_theta,v,w"));
    clean(&out);
}

#[test]
fn missing_file() {
    expect_bad("missing", None, &[], &["cannot read"]);
}

#[test]
fn bad_toml() {
    expect_bad(
        "toml",
        Some(&GOOD.replace("seed = 1", "seed = = 1")),
        &[],
        &[":2"],
    );
}

#[test]
fn unknown_key() {
    expect_bad(
        "unknown",
        Some(&GOOD.replace("[sensors]", "[sensors]\ngps_sgima = 0.1")),
        &[],
        &["gps_sgima", ":17"],
    );
}

#[test]
fn wrong_type() {
    expect_bad(
        "type",
        Some(&GOOD.replace("seed = 1", "seed = \"one\"")),
        &[],
        &[":2"],
    );
}

#[test]
fn a_value_set_of_the_wrong_type_or_variant_names_its_key() {
    expect_bad(
        "set-variant",
        Some(GOOD),
        &["--set", "sensors.estimator=kalman"],
        &[
            "key `sensors.estimator`",
            "unknown variant `kalman`",
            "(value from --set)",
        ],
    );
    expect_bad(
        "set-type",
        Some(GOOD),
        &["--set", "planner.margin=-3"],
        &["key `planner.margin`", "(value from --set)"],
    );
}

#[test]
fn sigma_negative() {
    expect_bad(
        "sigma",
        Some(&GOOD.replace("gps_sigma = 0.05", "gps_sigma = -0.1")),
        &[],
        &["sensors.gps_sigma", ":17"],
    );
}

#[test]
fn dt_not_positive() {
    expect_bad(
        "dt",
        Some(&GOOD.replace("dt = 0.02", "dt = 0.0")),
        &[],
        &["`dt`", ":3"],
    );
}

#[test]
fn alpha_out_of_range() {
    expect_bad(
        "alpha",
        Some(&GOOD.replace("alpha = 0.7", "alpha = 1.5")),
        &[],
        &["sensors.alpha", ":18"],
    );
    expect_bad(
        "alpha-set",
        Some(GOOD),
        &["--set", "sensors.alpha=-1"],
        &["sensors.alpha", "--set"],
    );
}

#[test]
fn empty_grid() {
    expect_bad(
        "empty",
        Some(&GOOD.replace("##\n##\n", "..\n..\n")),
        &[],
        &["start.grid", ":5"],
    );
}

#[test]
fn non_rectangular_grid() {
    expect_bad(
        "ragged",
        Some(&GOOD.replace("##\n##\n", "##\n#\n")),
        &[],
        &["start.grid", "rectangular"],
    );
}

#[test]
fn unknown_builtin() {
    expect_bad(
        "builtin",
        Some(&GOOD.replace("shape = \"rectangle\"", "shape = \"blob\"")),
        &[],
        &["target.shape", "blob", ":10"],
    );
}

#[test]
fn more_robots_than_targets() {
    expect_bad(
        "more",
        Some(&GOOD.replace("width = 2", "width = 1")),
        &[],
        &["4 robots", "2 cells", "`target`"],
    );
}

#[test]
fn fewer_robots_than_targets() {
    expect_bad(
        "fewer",
        Some(&GOOD.replace("width = 2", "width = 3")),
        &[],
        &["4 robots", "6 cells"],
    );
}

/// A rows scenario the planner rejects: the middle robot of the start line
/// has a robot already on a target on each side.
const WALLED: &str = "name = \"walled\"\n[start]\ngrid = \"###\"\n[target]\ngrid = \"\"\"\n..#\n#.#\n\"\"\"\n[planner]\nkind = \"rows\"\n";

#[test]
fn rows_cannot_plan_a_walled_in_robot() {
    expect_bad("rows", Some(WALLED), &[], &["planner.kind", "both sides"]);
}

#[test]
fn stale_metrics_are_removed_on_failure() {
    let (code, _, out) = run("stale", Some(GOOD), &[]);
    assert_eq!(code, 0);
    assert!(out.join("metrics.json").exists());
    // A rows run that cannot be planned must not leave the old result.
    let file = out.parent().unwrap().join("scenario.toml");
    std::fs::write(&file, WALLED).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_swarmform"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        !out.join("metrics.json").exists(),
        "stale metrics.json survived a failed run"
    );
    clean(&out);
}

#[test]
fn bad_faults_name_their_entry_key_and_line() {
    let with = |fault: &str| {
        format!(
            "{GOOD}\n[[faults]]\nkind = \"crash\"\nrobot = 0\nat = 1.0\n\n[[faults]]\n{fault}\n"
        )
    };
    // The second entry's first key: after GOOD, a blank, the first entry
    // (four lines), a blank and its header.
    let kind_line = GOOD.lines().count() + 8;
    expect_bad(
        "fault-kind",
        Some(&with("kind = \"meteor\"\nrobot = 1\nat = 2.0")),
        &[],
        &["faults[1].kind", &format!(":{kind_line}:"), "unknown fault"],
    );
    expect_bad(
        "fault-robot",
        Some(&with("kind = \"crash\"\nrobot = 9\nat = 2.0")),
        &[],
        &["faults[1].robot", "robot 9 does not exist"],
    );
    expect_bad(
        "fault-duration",
        Some(&with("kind = \"stall\"\nrobot = 1\nat = 2.0")),
        &[],
        &["faults[1].duration", "needs a duration"],
    );
    expect_bad(
        "fault-count",
        Some(&with("kind = \"crash\"\ncount = 5\nbetween = [0.0, 1.0]")),
        &[],
        &["faults[1].count", "1..=4"],
    );
    expect_bad(
        "fault-window",
        Some(&with(
            "kind = \"crash\"\nrobots = \"all\"\nbetween = [5.0, 1.0]",
        )),
        &[],
        &["faults[1].between", "before the start"],
    );
    expect_bad(
        "fault-who",
        Some(&with("kind = \"gps_outage\"\nat = 1.0\nduration = 2.0")),
        &[],
        &["faults[1].kind", "whom"],
    );
}

#[test]
fn bad_radio_keys() {
    expect_bad(
        "radio-jitter",
        Some(&format!("{GOOD}[radio]\njitter = -1.0\n")),
        &[],
        &["radio.jitter", "in [0, 60] s"],
    );
    // A latency that once wrapped the step counter.
    expect_bad(
        "radio-latency",
        Some(&format!("{GOOD}[radio]\nlatency = 1e18\n")),
        &[],
        &["radio.latency", "in [0, 60] s"],
    );
    expect_bad(
        "radio-burst",
        Some(&format!(
            "{GOOD}[radio.burst]\nenter_rate = 0.1\nexit_rate = 0.0\n"
        )),
        &[],
        &["radio.burst.exit_rate", "> 0"],
    );
    expect_bad(
        "radio-dup",
        Some(&format!("{GOOD}[radio]\nduplicate = 2.0\n")),
        &[],
        &["radio.duplicate", "in [0, 1]"],
    );
}
