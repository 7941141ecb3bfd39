//! One simulation step of N robots (planner direct, no avoidance), with
//! divan: `cargo bench -p swarmform-sim --bench step`.

use swarmform_sim::bench_support::step_world;

fn main() {
    divan::main();
}

#[divan::bench(args = [100, 1_000, 10_000], sample_count = 30)]
fn step(bencher: divan::Bencher, n: usize) {
    let (mut w, mut fleet) = step_world(n).expect("bench world");
    let robots = w.state.bodies.len();
    for _ in 0..10 {
        w.step(&mut fleet);
    }
    bencher
        .counter(divan::counter::ItemsCount::new(robots))
        .bench_local(|| w.step(&mut fleet));
}
