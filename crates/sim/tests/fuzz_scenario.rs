//! Property tests of the scenario parser and the planners behind it: any
//! edit of a shipped scenario, and any `--set` of any key to a hostile
//! value, gives a scenario that makes sense or a one-line error naming
//! the file, never a panic; what parses plans or says why not.
//! `PROPTEST_CASES=20000 cargo test --release -p swarmform-sim --test
//! fuzz_scenario` fuzzes longer.

mod common;

use proptest::prelude::*;
use swarmform_sim::{Plan, Scenario};

const SHIPPED: &[&str] = &["paper", "lattice", "direct", "paper-faults", "paper-ring"];

/// Keys a scenario has, and a few it has not.
const KEYS: &[&str] = &[
    "seed",
    "dt",
    "max_time",
    "epsilon",
    "start.width",
    "start.height",
    "start.cell",
    "start.origin",
    "start.centroid",
    "start.grid",
    "start.shape",
    "target.width",
    "target.height",
    "target.cell",
    "target.origin",
    "target.shape",
    "planner.kind",
    "planner.row_size",
    "planner.margin",
    "planner.settle",
    "sensors.estimator",
    "sensors.gps_sigma",
    "sensors.gps_rate",
    "sensors.alpha",
    "radio.loss",
    "radio.latency",
    "radio.jitter",
    "radio.local_range",
    "radio.global",
    "radio.relay_ttl",
    "avoidance.kind",
    "avoidance.neighbor_dist",
    "output.trajectory_dt",
    "output.mcap",
    "faults",
    "robot.v_max",
    "nonsense.key",
];

const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "3",
    "0.5",
    "1e-9",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "4294967295",
    "18446744073709551615",
    "true",
    "\"x\"",
    "lattice",
    "rows",
    "ekf",
    "[1e300, 0.0]",
    "[nan, 1]",
    "[]",
    "{}",
    "\"###\\n#.#\"",
    "[{kind=\"crash\",count=1000000}]",
    "[{kind=\"gps_bias\",robots=[0],at=1.0,bias=[1e300,0]}]",
];

/// What a scenario that parsed must satisfy.
fn sane(s: &Scenario) -> Result<(), TestCaseError> {
    prop_assert_eq!(s.start.len(), s.target.cells.len());
    prop_assert!(s.dt.is_finite() && s.dt > 0.0);
    prop_assert!(s.max_time.is_finite() && s.max_time > 0.0);
    prop_assert!(
        s.max_time / s.dt < 1e9,
        "a run of {} steps",
        s.max_time / s.dt
    );
    for p in &s.start {
        prop_assert!(
            p.p.x.is_finite() && p.p.y.is_finite() && p.p.x.abs() <= 1e6 && p.p.y.abs() <= 1e6
        );
    }
    Ok(())
}

fn text_of(name: &str) -> String {
    std::fs::read_to_string(common::scenarios().join(format!("{name}.toml"))).unwrap_or_default()
}

/// `PROPTEST_CASES` if set, else `default` (what `cargo test` and CI run).
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(512), ..ProptestConfig::default() })]

    #[test]
    fn any_set_of_any_key_is_sane_or_an_error(
        which in 0..SHIPPED.len(),
        sets in proptest::collection::vec((0..KEYS.len(), 0..VALUES.len()), 1..3),
    ) {
        let name = SHIPPED[which];
        let overrides: Vec<String> = sets.iter().map(|&(k, v)| format!("{}={}", KEYS[k], VALUES[v])).collect();
        match Scenario::from_toml(&format!("{name}.toml"), &text_of(name), &overrides) {
            Ok(s) => {
                sane(&s)?;
                // Small swarms are planned too: a plan, or an error naming a key.
                if s.start.len() <= 64 {
                    if let Err(e) = Plan::of(&s) {
                        prop_assert!(!e.key.is_empty(), "{:?}", e);
                    }
                }
            }
            Err(e) => {
                let line = e.to_string();
                prop_assert!(line.starts_with(&format!("{name}.toml")), "{}", line);
                prop_assert!(!line.contains('\n'), "{}", line);
            }
        }
    }

    #[test]
    fn any_edit_of_a_shipped_file_is_sane_or_an_error(
        which in 0..SHIPPED.len(),
        at in any::<prop::sample::Index>(),
        cut in 0usize..40,
        insert in "[ -~\\n]{0,24}",
    ) {
        let name = SHIPPED[which];
        let text = text_of(name);
        let mut i = at.index(text.len().max(1)).min(text.len());
        while !text.is_char_boundary(i) {
            i -= 1;
        }
        let mut j = (i + cut).min(text.len());
        while !text.is_char_boundary(j) {
            j += 1;
        }
        let edited = format!("{}{}{}", &text[..i], insert, &text[j..]);
        match Scenario::from_toml(&format!("{name}.toml"), &edited, &[]) {
            Ok(s) => sane(&s)?,
            Err(e) => prop_assert!(!e.to_string().contains('\n'), "{}", e),
        }
    }
}
