//! Outputs people look at: replay page, plots, GIF, sweep.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmform"))
}

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swarmform-viz-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[1..4], b"PNG", "{} is not a PNG", p.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn run_direct(tag: &str) -> PathBuf {
    run_direct_with(tag, &[])
}

/// Runs direct.toml into a fresh folder, with `key=value` overrides.
fn run_direct_with(tag: &str, set: &[&str]) -> PathBuf {
    let out = temp(tag);
    let mut cmd = bin();
    cmd.arg("run")
        .arg(scenario("direct.toml"))
        .arg("--out")
        .arg(&out);
    for kv in set {
        cmd.args(["--set", kv]);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn run_writes_replay_and_plots() {
    let out = run_direct("plots");
    let html = std::fs::read_to_string(out.join("replay.html")).unwrap();
    assert!(html.contains("<canvas id=\"view\">"));
    assert!(
        !html.contains("/*__SWARMFORM_DATA__*/"),
        "data not embedded"
    );
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page must not reach the network"
    );
    for name in [
        "targets_filled",
        "phases_gantt",
        "final_error_hist",
        "estimation_error",
        "messages_per_second",
    ] {
        assert_eq!(
            png_size(&out.join(format!("{name}.png"))),
            (900, 520),
            "{name}"
        );
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains("width=\"900\""),
            "{name}.svg"
        );
        assert!(svg.contains("<text"), "{name}.svg has no text");
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn render_gif_and_png() {
    let out = run_direct("gif");
    let gif = out.join("run.gif");
    let png = out.join("end.png");
    let o = bin()
        .args(["render"])
        .arg(&out)
        .arg("--gif")
        .arg(&gif)
        .arg("--png")
        .arg(&png)
        .args(["--size", "200", "--fps", "5", "--speed", "4"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&png), (200, 200));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let end = m["end_time_s"].as_f64().unwrap();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(std::fs::File::open(&gif).unwrap()).unwrap();
    assert_eq!((d.width(), d.height()), (200, 200));
    let mut frames = 0;
    while d.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    // 5 frames per second of animation, 4 simulated seconds each.
    let want = ((end - 0.02) / (4.0 / 5.0)).floor() as usize + 1;
    assert!(
        (frames as i64 - want as i64).abs() <= 1,
        "{frames} frames, expected about {want}"
    );
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn render_without_outputs_is_bad_input() {
    let o = bin().args(["render", "/nonexistent"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn render_refuses_a_picture_too_large_before_drawing_it() {
    // 100,000 px square would be 40 GB of pixels: refused at once, exit 2.
    for (kind, size) in [("--png", "100000"), ("--gif", "4096"), ("--png", "3")] {
        let o = bin()
            .args(["render", "/nonexistent", kind, "/tmp/never", "--size", size])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{kind} {size}: {err}");
        assert!(err.contains(&format!("--size {size}")), "{err}");
    }
}

#[test]
fn sweep_is_identical_with_one_and_two_threads() {
    let mut csv = Vec::new();
    for threads in ["1", "2"] {
        let out = temp(&format!("sweep-{threads}"));
        let o = bin()
            .arg("sweep")
            .arg(scenario("direct.toml"))
            .args([
                "--seeds",
                "1..4",
                "--set",
                "sensors.estimator=complementary,ekf",
                "--set",
                "radio.loss=0,0.5",
                "--threads",
                threads,
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
        assert_eq!(
            runs.lines().count(),
            1 + 4 * 4,
            "header + 4 points x 4 seeds"
        );
        let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
        assert_eq!(summary.lines().count(), 1 + 4);
        assert!(summary
            .lines()
            .nth(1)
            .unwrap()
            .starts_with("0,complementary,0,4,"));
        assert_eq!(png_size(&out.join("summary.png")), (900, 520));
        csv.push(runs);
        let _ = std::fs::remove_dir_all(out);
    }
    assert_eq!(csv[0], csv[1], "runs.csv depends on the thread count");
}

/// Issue 16: a sweep run as 3 shards (as a cluster's array job would) and
/// merged gives the unsharded sweep's files, byte for byte; a merge of an
/// incomplete or mixed set of shards is refused.
#[test]
fn issue_16_sharded_in_three_and_merged_equals_unsharded() {
    let sweep = |extra: &[&str], out: &std::path::Path| {
        let o = bin()
            .arg("sweep")
            .arg(scenario("direct.toml"))
            .args([
                "--seeds",
                "1..5",
                "--set",
                "sensors.estimator=complementary,ekf",
                "--set",
                "radio.loss=0,0.5",
                "--out",
            ])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let whole = temp("shard-whole");
    sweep(&[], &whole);
    let parts: Vec<_> = (1..=3).map(|k| temp(&format!("shard-{k}"))).collect();
    for (k, dir) in parts.iter().enumerate() {
        sweep(&["--shard", &format!("{}/3", k + 1)], dir);
    }
    let merged = temp("shard-merged");
    let o = bin()
        .args(["sweep", "merge"])
        .arg(&parts[2])
        .arg(&parts[0])
        .arg(&parts[1])
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["runs.csv", "summary.csv"] {
        let a = std::fs::read(whole.join(f)).unwrap();
        let b = std::fs::read(merged.join(f)).unwrap();
        assert!(a == b, "{f}: merged shards differ from the unsharded sweep");
    }
    // The parts are disjoint and none is the whole.
    let lines = |d: &std::path::Path| {
        std::fs::read_to_string(d.join("runs.csv"))
            .unwrap()
            .lines()
            .count()
            - 1
    };
    assert_eq!(parts.iter().map(|d| lines(d)).sum::<usize>(), 20);
    assert!(parts.iter().all(|d| lines(d) < 20));
    // Two of three shards: refused, exit 2, nothing claimed.
    let bad = temp("shard-bad");
    let o = bin()
        .args(["sweep", "merge"])
        .arg(&parts[0])
        .arg(&parts[1])
        .arg("--out")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs each of [1, 2, 3] once"));
    assert!(!bad.join("summary.csv").exists());
    for d in parts.iter().chain([&whole, &merged, &bad]) {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_compressed_run_is_replayed_and_drawn_as_a_plain_one() {
    let mut pages = Vec::new();
    for compress in ["false", "true"] {
        let set = format!("output.compress={compress}");
        let out = run_direct_with(&format!("zst-{compress}"), &[&set]);
        let png = out.join("end.png");
        let o = bin()
            .arg("render")
            .arg(&out)
            .arg("--png")
            .arg(&png)
            .args(["--size", "120"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        pages.push((
            without_wall_time(&std::fs::read_to_string(out.join("replay.html")).unwrap()),
            std::fs::read(&png).unwrap(),
        ));
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(
        pages[0].0 == pages[1].0,
        "the replay pages differ but for the wall time"
    );
    assert!(pages[0].1 == pages[1].1, "the pictures differ");
}

/// The page with the run's wall times (its numbers that differ between
/// identical runs) left out.
fn without_wall_time(page: &str) -> String {
    let key = "\"wall_s\":";
    let mut out = String::new();
    let mut rest = page;
    while let Some(at) = rest.find(key) {
        out.push_str(&rest[..at]);
        rest = &rest[at + key.len()..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
            .unwrap_or(rest.len());
        rest = &rest[end..];
    }
    out + rest
}
