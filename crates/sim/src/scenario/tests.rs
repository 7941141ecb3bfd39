//! Scenario loading: defaults, errors with file, key and line, `--set`,
//! and shapes from images.

use super::*;

#[test]
fn shapes_from_images() {
    let dir = std::env::temp_dir().join(format!("swarmform-img-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A 3 x 2 image: dark top-left and bottom-right, one grey pixel.
    let mut img = image::RgbaImage::from_pixel(3, 2, image::Rgba([255, 255, 255, 255]));
    img.put_pixel(0, 0, image::Rgba([0, 0, 0, 255]));
    img.put_pixel(2, 1, image::Rgba([10, 10, 10, 255]));
    img.put_pixel(1, 0, image::Rgba([140, 140, 140, 255]));
    img.save(dir.join("s.png")).unwrap();
    let text = "[start]\ngrid = \"##\"\n[target]\nimage = \"s.png\"\norigin = [2.0, 0.0]\n";
    let file = dir.join("s.toml");
    std::fs::write(&file, text).unwrap();
    let s = Scenario::load(&file, &[]).unwrap();
    assert_eq!(s.target.cells, vec![(2, 0), (0, 1)]);
    // A higher threshold takes the grey pixel too.
    let s = Scenario::load(&file, &["target.threshold=0.6".into()]);
    assert!(s.is_err(), "3 cells for 2 robots");
    let e = Scenario::load(&file, &["target.threshold=0".into()]).unwrap_err();
    assert!(e.message.contains("no pixel darker"), "{e}");
    // Pure white is never a cell, even at the highest threshold: 5 cells
    // would be 3 too many for 2 robots; 3 (the grey one too) is one.
    let e = Scenario::load(&file, &["target.threshold=1.0".into()]).unwrap_err();
    assert!(e.to_string().contains("but 3 cells"), "{e}");
    let e = Scenario::load(&file, &["target.image=missing.png".into()]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("target.image"));
    let _ = std::fs::remove_dir_all(dir);
}

const OK: &str = r#"
seed = 3
[start]
grid = """
##
##
"""
[target]
shape = "rectangle"
width = 4
height = 1
"#;

#[test]
fn defaults_fill_in() {
    let s = Scenario::from_toml("t.toml", OK, &[]).unwrap();
    assert_eq!(s.seed, 3);
    assert_eq!(s.dt, 0.02);
    assert_eq!(s.start.len(), 4);
    assert_eq!(s.sensors.alpha, 0.7);
    // Reading order: top-left robot first.
    assert_eq!(s.start[0].p, Vec2::new(0.0, 0.25));
}

#[test]
fn errors_name_file_key_and_line() {
    let bad = OK.replace("seed = 3", "seed = 3\ndt = -1.0");
    let e = Scenario::from_toml("t.toml", &bad, &[]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("dt"));
    assert_eq!(e.line, Some(3));
    assert!(e.to_string().starts_with("t.toml:3: key `dt`"), "{e}");

    let unknown = OK.replace("[target]", "[target]\ncolour = 1");
    let e = Scenario::from_toml("t.toml", &unknown, &[]).unwrap_err();
    assert!(e.message.contains("unknown field `colour`"), "{e}");
    assert_eq!(e.line, Some(9));
}

#[test]
fn set_overrides_and_reports_set() {
    let s = Scenario::from_toml(
        "t.toml",
        OK,
        &["sensors.estimator=ekf".into(), "radio.loss=0.5".into()],
    )
    .unwrap();
    assert_eq!(s.sensors.estimator, EstimatorKind::Ekf);
    assert_eq!(s.radio.loss, 0.5);
    let e = Scenario::from_toml("t.toml", OK, &["sensors.alpha=2".into()]).unwrap_err();
    assert!(e.to_string().contains("--set"), "{e}");
}

#[test]
fn a_set_value_that_is_broken_toml_is_a_syntax_error_not_a_string() {
    for bad in [
        "radio.loss=[0.1",
        "radio.loss=0.1.2",
        "radio.loss=\"0.1",
        "faults=[{kind=",
        "dt=-.5x",
    ] {
        let e = Scenario::from_toml("t.toml", OK, &[bad.into()]).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains(&format!("--set {bad}: not a TOML value")),
            "{bad}: {m}"
        );
    }
    // A bare word is still a string.
    let s = Scenario::from_toml("t.toml", OK, &["sensors.estimator=ekf".into()]).unwrap();
    assert_eq!(s.sensors.estimator, EstimatorKind::Ekf);
}

#[test]
fn a_radio_delay_past_a_minute_is_refused_with_its_key() {
    for key in ["radio.latency", "radio.jitter", "radio.reorder_delay"] {
        let e = Scenario::from_toml("t.toml", OK, &[format!("{key}=1e18")]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some(key), "{e}");
        assert!(e.to_string().contains("in [0, 60] s"), "{e}");
    }
    let s = Scenario::from_toml("t.toml", OK, &["radio.latency=60".into()]).unwrap();
    assert_eq!(s.radio.latency, 60.0);
}

#[test]
fn rows_default_to_a_full_rectangle_starts_width() {
    let sc = |start: &str, target: &str| {
        Scenario::from_toml(
            "t.toml",
            &format!("[start]\n{start}\n[target]\n{target}\n"),
            &[],
        )
        .unwrap()
        .planner
        .row_size
    };
    let rect = |w: u32, h: u32| format!("shape = \"rectangle\"\nwidth = {w}\nheight = {h}");
    assert_eq!(sc(&rect(12, 12), &rect(12, 12)), 12);
    assert_eq!(sc(&rect(4, 9), &rect(6, 6)), 4);
    // Not a full rectangle: the paper's 6.
    assert_eq!(sc("grid = \"\"\"\n###\n#.#\n\"\"\"", "grid = \"#####\""), 6);
    // Given, it stays.
    let given = Scenario::from_toml(
        "t.toml",
        &format!(
            "[start]\n{}\n[target]\n{}\n[planner]\nrow_size = 3\n",
            rect(12, 12),
            rect(12, 12)
        ),
        &[],
    )
    .unwrap();
    assert_eq!(given.planner.row_size, 3);
    let paper = Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml"),
        &[],
    )
    .unwrap();
    assert_eq!(paper.planner.row_size, 6);
}

#[test]
fn output_hz_is_the_trajectory_rate() {
    let base = "[start]\ngrid = \"##\"\n[target]\ngrid = \"##\"\n";
    let dt = |set: &[&str]| {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Scenario::from_toml("t.toml", base, &set).map(|s| s.output.trajectory_dt)
    };
    assert_eq!(dt(&[]).unwrap(), 0.1);
    assert_eq!(dt(&["output.hz=2"]).unwrap(), 0.5);
    assert_eq!(dt(&["output.trajectory_dt=0.25"]).unwrap(), 0.25);
    let both = dt(&["output.hz=2", "output.trajectory_dt=0.5"]).unwrap_err();
    assert_eq!(both.key.as_deref(), Some("output.hz"));
    for bad in ["0", "-1", "nan", "1e9"] {
        let e = dt(&[&format!("output.hz={bad}")]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("output.hz"), "{bad}: {e}");
    }
}

/// paper.toml's output settings under the overrides `set`.
fn output_of(set: &[&str]) -> crate::scenario::OutputConfig {
    let base = include_str!("../../../../scenarios/paper.toml");
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scenario::from_toml("t.toml", base, &set).unwrap().output
}

/// Overrides that make paper.toml a 260-robot swarm.
const SWARM_260: [&str; 5] = [
    "start.width=20",
    "start.height=13",
    "target.shape=\"rectangle\"",
    "target.width=20",
    "target.height=13",
];

#[test]
fn trajectories_are_compressed_past_256_robots_unless_told() {
    let of = |set: &[&str]| output_of(set).compress;
    assert!(!of(&[]));
    assert!(of(&["output.compress=true"]));
    assert!(of(&SWARM_260));
    assert!(!of(&[&SWARM_260[..], &["output.compress=false"]].concat()));
}

#[test]
fn deliveries_are_listed_up_to_256_robots_unless_told() {
    let of = |set: &[&str]| output_of(set).deliveries;
    assert!(of(&[]));
    assert!(!of(&["output.deliveries=false"]));
    assert!(!of(&SWARM_260));
    assert!(of(&[&SWARM_260[..], &["output.deliveries=true"]].concat()));
}
