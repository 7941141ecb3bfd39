//! Same scenario and seed give byte-identical outputs.

mod common;

use swarmform_sim::run::run_to_dir;

fn run_twice(name: &str, set: &[&str]) {
    let mut outs = Vec::new();
    for k in 0..2 {
        let dir = common::temp_dir(&format!("det-{name}-{k}"));
        run_to_dir(common::load(name, set), name, &dir, &mut |_| {}).expect("run");
        outs.push(dir);
    }
    for f in ["trajectories.csv", "events.jsonl"] {
        let a = std::fs::read(outs[0].join(f)).unwrap();
        let b = std::fs::read(outs[1].join(f)).unwrap();
        assert!(!a.is_empty());
        assert!(a == b, "{name}: {f} differs between identical runs");
    }
    // metrics.json is identical but for the wall time.
    let strip = |p: &std::path::Path| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p.join("metrics.json")).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("wall_s");
        v["avoidance"]["wall_s"] = serde_json::Value::Null;
        v.to_string()
    };
    assert_eq!(strip(&outs[0]), strip(&outs[1]));
    for d in outs {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn direct_every_step_is_bit_identical() {
    run_twice("direct", &["output.trajectory_dt=0"]);
}

#[test]
fn rows_with_noise_and_loss_is_bit_identical() {
    run_twice(
        "paper",
        &["sensors.estimator=ekf", "radio.loss=0.2", "seed=7"],
    );
}

#[test]
fn different_seeds_differ() {
    use swarmform_sim::run::run_in_memory;
    let (a, _) = run_in_memory(common::load("direct", &["seed=1"])).unwrap();
    let (b, _) = run_in_memory(common::load("direct", &["seed=2"])).unwrap();
    assert_ne!(
        a.final_error_m.mean.to_bits(),
        b.final_error_m.mean.to_bits()
    );
}
