//! Estimator error statistics over many seeds: the complementary filter's
//! error matches what alpha and sigma predict, and the EKF's is lower.

use swarmform_control::estimation::ComplementaryFilter;
use swarmform_control::fleet::{Fleet, InProcess};
use swarmform_sim::run::run_in_memory;
use swarmform_sim::{Scenario, World};

/// One robot, planner direct, to a target `dx` metres to its right.
fn scenario(estimator: &str, seed: u64, dx: i32) -> Scenario {
    let target = format!("{}#", ".".repeat(dx.max(0) as usize));
    let text = format!(
        "seed = {seed}\nmax_time = 60.0\n[planner]\nkind = \"direct\"\n[sensors]\nestimator = \"{estimator}\"\n[start]\ngrid = \"#\"\n[target]\ngrid = \"{target}\"\n"
    );
    Scenario::from_toml("estimators", &text, &[]).unwrap()
}

/// Per-axis position errors sampled right after each GPS fix, from time
/// `from` on, over `steps` steps.
fn errors((world, fleet): &mut (World, InProcess), from: f64, steps: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for _ in 0..steps {
        world.step(fleet);
        if world.now() >= from
            && (world.state.clock.step - 1).is_multiple_of(world.state.gps_period)
        {
            let est = fleet.statuses()[0].estimate.p;
            let truth = world.state.bodies[0].pose.p;
            out.push(est.x - truth.x);
            out.push(est.y - truth.y);
        }
    }
    out
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
}

fn world(estimator: &str, seed: u64, dx: i32) -> (World, InProcess) {
    let s = scenario(estimator, seed, dx);
    let fleet = InProcess::new(swarmform_sim::Plan::of(&s).unwrap().controllers(&s));
    (World::new(s, &fleet), fleet)
}

#[test]
fn complementary_standing_still_matches_alpha_and_sigma() {
    let mut all = Vec::new();
    for seed in 0..100 {
        let mut w = world("complementary", seed, 0);
        all.extend(errors(&mut w, 1.0, 1500));
    }
    let predicted = ComplementaryFilter::stationary_sigma(0.7, 0.05);
    let measured = rms(&all);
    eprintln!("complementary standing still: measured {measured:.5} m per axis, predicted {predicted:.5} m");
    assert!(
        (measured / predicted - 1.0).abs() < 0.05,
        "measured {measured:.5} m vs predicted {predicted:.5} m"
    );
}

#[test]
fn ekf_is_better_standing_and_driving() {
    for (dx, steps, bound) in [(0, 1500, 0.5), (8, 1500, 0.8)] {
        let (mut c, mut e) = (Vec::new(), Vec::new());
        for seed in 0..60 {
            c.extend(errors(&mut world("complementary", seed, dx), 1.0, steps));
            e.extend(errors(&mut world("ekf", seed, dx), 1.0, steps));
        }
        let (rc, re) = (rms(&c), rms(&e));
        eprintln!(
            "{}: complementary {rc:.5} m, ekf {re:.5} m per axis (rms)",
            if dx == 0 { "standing" } else { "driving 2 m" }
        );
        assert!(
            re < bound * rc,
            "dx {dx}: ekf {re:.5} m vs complementary {rc:.5} m"
        );
    }
}

#[test]
fn a_robot_drives_to_a_target_two_metres_away() {
    for est in ["complementary", "ekf"] {
        let (m, _) = run_in_memory(scenario(est, 4, 8)).unwrap();
        assert!(m.completed, "{est}: {m:?}");
        assert!(m.final_error_m.max < 0.1, "{est}: {m:?}");
    }
}
