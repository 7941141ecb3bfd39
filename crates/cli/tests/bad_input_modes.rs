//! Bad input to the other modes and planners: distributed flags refused
//! before the network is touched, what the lattice planner cannot plan,
//! and work without a bound (issue 15). One line, exit status 2, no
//! result that looks finished.

mod common;

use common::*;
use std::process::Command;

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
