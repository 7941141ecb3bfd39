//! The avoidance layer in the simulator: ORCA removes the contacts the
//! uncoordinated `direct` planner makes.

mod common;

use swarmform_sim::run::run_in_memory;

#[test]
fn orca_removes_direct_planner_contacts() {
    let (none, _) = run_in_memory(common::load("direct", &["sensors.estimator=ekf"])).unwrap();
    assert!(none.collisions > 0, "the baseline was expected to collide");
    let (orca, _) = run_in_memory(common::load(
        "direct",
        &[
            "sensors.estimator=ekf",
            "avoidance.kind=orca",
            "max_time=120",
        ],
    ))
    .unwrap();
    assert_eq!(orca.collisions, 0, "{orca:?}");
    assert!(orca.min_separation_m.is_some_and(|d| d >= 0.2), "{orca:?}");
    assert_eq!(orca.avoidance.kind, "orca");
    assert!(orca.avoidance.constraints > 0 && orca.avoidance.overrides > 0);
    assert!(orca.avoidance.wall_s > 0.0 && none.avoidance.wall_s == 0.0);
}

/// The robots jam in the lattice (direct has no order of arrival), and
/// jammed robots nudge each other for minutes: the hardest test of what
/// ORCA promises the differential-drive robots. Before they planned with
/// their stopping distance and capped their speed along the heading by the
/// safety lines, 8 contacts happened in these 20 seeds.
#[test]
fn orca_keeps_jammed_robots_apart_over_seeds() {
    for seed in 1..=20 {
        let seed = format!("seed={seed}");
        let (m, _) = run_in_memory(common::load(
            "direct",
            &[
                "sensors.estimator=ekf",
                "avoidance.kind=orca",
                "max_time=150",
                &seed,
            ],
        ))
        .unwrap();
        assert_eq!(m.collisions, 0, "{seed}: {m:?}");
    }
}

#[test]
fn bad_avoidance_values_are_rejected() {
    let s = swarmform_sim::Scenario::load(
        &common::scenarios().join("direct.toml"),
        &["avoidance.kind=rvo".into()],
    );
    assert!(s.unwrap_err().message.contains("known: none, vo, orca"));
    let s = swarmform_sim::Scenario::load(
        &common::scenarios().join("direct.toml"),
        &["avoidance.time_horizon=0".into()],
    );
    assert_eq!(
        s.unwrap_err().key.as_deref(),
        Some("avoidance.time_horizon")
    );
}
