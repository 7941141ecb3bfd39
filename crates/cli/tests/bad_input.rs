//! Bad input: a one-line error naming file, key and line; exit status 2; no
//! output that looks like a finished run.

use std::path::{Path, PathBuf};
use std::process::Command;

const GOOD: &str = r#"name = "ok"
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

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmform-bad-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `swarmform run` on `text`; returns (status, stderr, out dir).
fn run(tag: &str, text: Option<&str>, extra: &[&str]) -> (i32, String, PathBuf) {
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
fn clean(out: &Path) {
    if let Some(d) = out.parent() {
        let _ = std::fs::remove_dir_all(d);
    }
}

fn no_result(out: &Path) -> bool {
    !out.join("metrics.json").exists()
}

/// Asserts exit 2, one line, mentioning each of `needles`, and no metrics.
fn expect_bad(tag: &str, text: Option<&str>, extra: &[&str], needles: &[&str]) {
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

/// `swarmform ARGS` on the paper's scenario: exit code and stderr.
fn distributed(args: &[&str]) -> (Option<i32>, String) {
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper.toml");
    let args: Vec<&str> = args
        .iter()
        .map(|a| if *a == "PAPER" { paper } else { a })
        .collect();
    let o = Command::new(env!("CARGO_BIN_EXE_swarmform"))
        .args(&args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn distributed_mode_refuses_bad_flags_before_touching_the_network() {
    let d = dir("secrets");
    let open = d.join("open");
    let (code, err) = distributed(&["secret", open.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    // Never written over.
    let (code, err) = distributed(&["secret", open.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("exists"), "{err}");
    let good = d.join("good");
    assert_eq!(distributed(&["secret", good.to_str().unwrap()]).0, Some(0));
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o644)).unwrap();
    }
    let (open, good) = (open.to_str().unwrap(), good.to_str().unwrap());
    let robot = |run: &'static str, secret: &str| -> Vec<String> {
        ["robot", "--id", "0", "--run", run, "--secret-file", secret]
            .map(String::from)
            .to_vec()
    };
    let owned = |v: &[&str]| -> Vec<String> { v.iter().map(|a| a.to_string()).collect() };
    for (args, says) in [
        (robot("a/b", good), "--run"),
        (robot("r1", open), "chmod 600"),
        (robot("r1", "/nonexistent/secret"), "/nonexistent/secret"),
        (
            owned(&["robot", "--id", "0", "--run", "r1"]),
            "--secret-file",
        ),
        (
            [
                robot("r1", good),
                owned(&["--connect", "tcp/10.1.2.3:7447"]),
            ]
            .concat(),
            "not on loopback",
        ),
        (
            owned(&["router", "--listen", "tcp/0.0.0.0:7447"]),
            "not on loopback",
        ),
        (
            owned(&[
                "world",
                "PAPER",
                "--out",
                "/tmp/x",
                "--run",
                "r1",
                "--answer-timeout",
                "0",
                "--secret-file",
                good,
            ]),
            "--answer-timeout",
        ),
        (
            owned(&[
                "launch",
                "PAPER",
                "--out",
                "/tmp/x",
                "--set",
                "robot.nonsense=1",
            ]),
            "unknown field `nonsense`",
        ),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, err) = distributed(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// The lattice planner refuses what it cannot plan with the reason, for
/// `run` and for `plan` alike.
#[test]
fn the_lattice_planner_names_what_it_cannot_plan() {
    let lattice = GOOD.replace("kind = \"direct\"", "kind = \"lattice\"");
    // Robots 0.3 m apart are on no grid of the target's 0.25 m.
    expect_bad(
        "off-lattice",
        Some(&lattice),
        &["--set", "start.cell=0.3"],
        &["planner.kind", "does not stand on the grid"],
    );
    expect_bad(
        "moves",
        Some(&lattice),
        &["--set", "planner.moves=diagonal"],
        &["planner.moves", "alternating, following"],
    );
    expect_bad(
        "paths",
        Some(&lattice),
        &["--set", "planner.paths=astar"],
        &["planner.paths", "flow, swap"],
    );
    // Cells too small for two Burgers turning side by side.
    expect_bad(
        "small-cells",
        Some(&lattice),
        &["--set", "start.cell=0.2", "--set", "target.cell=0.2"],
        &["planner.kind", "too small"],
    );
    let d = dir("plan-cmd");
    let file = d.join("scenario.toml");
    std::fs::write(&file, &lattice).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_swarmform"))
        .args(["plan", file.to_str().unwrap(), "--set", "start.cell=0.3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("scenario.toml") && err.contains("does not stand on the grid"),
        "{err}"
    );
    let ok = Command::new(env!("CARGO_BIN_EXE_swarmform"))
        .args(["plan", file.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(ok.status.success());
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    // No plan beats the optimum, and the optimum does not beat the bound.
    let l = &v["lattice"];
    let moves = |k: &str| l[k].as_u64().unwrap_or_else(|| panic!("{k}: {v}"));
    assert!(moves("makespan_moves") >= moves("optimal_moves"), "{v}");
    assert!(
        moves("optimal_moves") >= moves("lattice_lower_bound_moves"),
        "{v}"
    );
    let _ = std::fs::remove_dir_all(d);
}

/// Issue 15, class 2 (work without a bound) and class 3 (values that make
/// nonsense), the examples of the issue that this round bounds: each ends
/// fast with one line and exit 2.
#[test]
fn issue_15_unbounded_work_and_nonsense_values_are_refused() {
    // A step so short or so long the run is nonsense, or a run that would
    // never end.
    expect_bad(
        "dt-tiny",
        Some(&GOOD.replace("dt = 0.02", "dt = 1e-9")),
        &[],
        &["`dt`", ":3", "in [0.0001, 1] s"],
    );
    expect_bad(
        "dt-huge",
        Some(&GOOD.replace("dt = 0.02", "dt = 1e308")),
        &[],
        &["`dt`", ":3"],
    );
    expect_bad(
        "steps",
        Some(&GOOD.replace("dt = 0.02", "dt = 0.0001\nmax_time = 1e6")),
        &[],
        &["`max_time`", "steps"],
    );
    // Coordinates near 1e300 gave infinite distances, "lower bound inf"
    // and exit 0.
    expect_bad(
        "far-origin",
        Some(&GOOD.replace("origin = [3.0, 0.0]", "origin = [1e300, 0.0]")),
        &[],
        &["`target.origin`", ":13", "within 1000000 m"],
    );
    expect_bad(
        "huge-cell",
        Some(&GOOD.replace("origin = [3.0, 0.0]", "origin = [3.0, 0.0]\ncell = 1e300")),
        &[],
        &["`target.cell`", "1e300", "(0, 100] m"],
    );
    expect_bad(
        "far-cells",
        Some(&GOOD.replace(
            "origin = [3.0, 0.0]",
            "origin = [999999.0, 0.0]\ncell = 99.0",
        )),
        &[],
        &["`target.origin`", "every cell must lie within"],
    );
    // A width that wrapped to a negative and gave "0 robots, completed".
    expect_bad(
        "wrap",
        Some(&GOOD.replace("width = 2\nheight = 2", "width = 4294967295\nheight = 2")),
        &[],
        &["target", "at most 4000000 cells"],
    );
    // A GPS bias of NaN and infinity used to end in NaN trajectories and
    // exit 0.
    expect_bad(
        "bias",
        Some(GOOD),
        &[
            "--set",
            "faults=[{kind=\"gps_bias\",robots=[0],at=1.0,bias=[nan,inf]}]",
        ],
        &["faults[0].bias", "finite"],
    );
    let bin = || Command::new(env!("CARGO_BIN_EXE_swarmform"));
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper.toml");
    for (args, says) in [
        (
            vec![
                "sweep",
                paper,
                "--seeds",
                "0..18446744073709551615",
                "--out",
                "/tmp/x",
            ],
            "at most 1000000",
        ),
        (
            vec![
                "sweep",
                paper,
                "--seeds",
                "1..2",
                "--threads",
                "100000",
                "--out",
                "/tmp/x",
            ],
            "--threads",
        ),
        (
            vec!["sweep", paper, "--shard", "4/3", "--out", "/tmp/x"],
            "--shard",
        ),
        (
            vec!["render", "/tmp", "--png", "/tmp/x.png", "--at", "nan"],
            "--at",
        ),
        (
            vec![
                "shapes",
                "--show",
                "rectangle",
                "--width",
                "60000",
                "--height",
                "60000",
            ],
            "at most 4000000 cells",
        ),
    ] {
        let o = bin().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
