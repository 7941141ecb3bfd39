//! Same scenario and seed give byte-identical outputs.

mod common;

use rand::seq::SliceRandom;
use rand::SeedableRng;
use swarmform_control::fleet::{crashed, Batch, Fleet};
use swarmform_control::{Controller, Outputs, Status};
use swarmform_sim::run::{run_fleet_to_dir, run_to_dir};
use swarmform_sim::Plan;

fn run_twice(name: &str, set: &[&str]) {
    let mut outs = Vec::new();
    for k in 0..2 {
        let dir = common::temp_dir(&format!("det-{name}-{}-{k}", set.len()));
        run_to_dir(common::load(name, set), name, &dir, &mut |_| {}).expect("run");
        outs.push(dir);
    }
    same_outputs(name, &outs);
}

/// The outputs in both folders are the same, but for wall times.
fn same_outputs(name: &str, outs: &[std::path::PathBuf]) {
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
fn lattice_with_noise_and_loss_is_bit_identical() {
    run_twice("lattice", &["radio.loss=0.2", "seed=3"]);
}

#[test]
fn lattice_on_a_local_radio_with_its_news_and_sightings_is_bit_identical() {
    run_twice(
        "lattice",
        &[
            "radio.global=false",
            "radio.local_range=0.4",
            "radio.loss=0.1",
            "seed=3",
        ],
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

/// A fleet that steps its robots in a new random order every step.
struct Shuffled {
    controllers: Vec<Option<Box<dyn Controller>>>,
    statuses: Vec<Status>,
    order: Vec<usize>,
    rng: rand_chacha::ChaCha8Rng,
}

impl Fleet for Shuffled {
    fn len(&self) -> usize {
        self.controllers.len()
    }

    fn step_all(&mut self, batch: &Batch<'_>, outputs: &mut [Outputs]) {
        self.order.shuffle(&mut self.rng);
        for &i in &self.order {
            outputs[i] = match &mut self.controllers[i] {
                Some(c) => {
                    let out = c.step(&batch.inputs(i));
                    self.statuses[i] = c.status();
                    out
                }
                None => Outputs::default(),
            };
        }
    }

    fn statuses(&self) -> &[Status] {
        &self.statuses
    }

    fn crash(&mut self, id: usize) {
        self.controllers[id] = None;
        self.statuses[id] = crashed(self.statuses[id]);
    }
}

/// The docs' claim: every command is computed from the same old state, so
/// the order robots are visited in changes nothing.
#[test]
fn the_order_robots_are_stepped_in_changes_nothing() {
    let set = [
        "sensors.estimator=ekf",
        "radio.loss=0.2",
        "faults=[{kind=\"crash\",count=2,between=[0.0,60.0]}]",
        "max_time=120",
    ];
    let plain = common::temp_dir("order-plain");
    run_to_dir(common::load("paper", &set), "paper", &plain, &mut |_| {}).expect("run");
    let s = common::load("paper", &set);
    let plan = Plan::of(&s).expect("plans");
    let controllers = plan.controllers(&s);
    let mut fleet = Shuffled {
        statuses: controllers.iter().map(|c| c.status()).collect(),
        order: (0..controllers.len()).collect(),
        controllers: controllers.into_iter().map(Some).collect(),
        rng: rand_chacha::ChaCha8Rng::seed_from_u64(99),
    };
    let shuffled = common::temp_dir("order-shuffled");
    run_fleet_to_dir(s, &plan, &mut fleet, &shuffled, &mut |_| {}).expect("run");
    same_outputs("paper in a shuffled order", &[plain, shuffled]);
}

#[test]
fn a_large_swarm_steps_alike_on_one_thread_and_on_two() {
    // 6,400 robots: the contact scan is split among threads from 4,096.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (mut w, mut fleet) = swarmform_sim::bench_support::step_world(6400).unwrap();
            for _ in 0..60 {
                w.step(&mut fleet);
            }
            let poses: Vec<(u64, u64, u64)> = w
                .state
                .bodies
                .iter()
                .map(|b| {
                    (
                        b.pose.p.x.to_bits(),
                        b.pose.p.y.to_bits(),
                        b.pose.theta.to_bits(),
                    )
                })
                .collect();
            (
                poses,
                w.tally.collisions,
                w.tally.min_separation.to_bits(),
                w.tally.touching.clone(),
            )
        })
    };
    let one = run(1);
    assert!(one.2 != f64::INFINITY.to_bits());
    assert_eq!(one, run(2));
}

#[test]
fn compressed_trajectories_hold_the_same_rows_and_replace_the_plain_file() {
    let plain = common::temp_dir("det-zst-plain");
    let packed = common::temp_dir("det-zst-packed");
    let name = "paper";
    let quick = ["max_time=20"];
    run_to_dir(common::load(name, &quick), name, &plain, &mut |_| {}).expect("run");
    // A plain run first, then a compressed one into the same folder: only
    // the compressed file is left, and it unpacks to the same rows.
    run_to_dir(common::load(name, &quick), name, &packed, &mut |_| {}).expect("run");
    let set = ["max_time=20", "output.compress=true"];
    run_to_dir(common::load(name, &set), name, &packed, &mut |_| {}).expect("run");
    assert!(
        !packed.join("trajectories.csv").exists(),
        "the plain file of the run before is left"
    );
    let zst = std::fs::read(packed.join("trajectories.csv.zst")).expect("trajectories.csv.zst");
    let rows = zstd::stream::decode_all(&zst[..]).expect("one whole zstd frame");
    let want = std::fs::read(plain.join("trajectories.csv")).unwrap();
    assert!(
        zst.len() * 2 < want.len(),
        "{} bytes packed of {}",
        zst.len(),
        want.len()
    );
    assert!(
        rows == want,
        "the compressed rows differ from the plain ones"
    );
    for d in [plain, packed] {
        let _ = std::fs::remove_dir_all(d);
    }
}
