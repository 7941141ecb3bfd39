//! `swarmform bench step`: time per robot-step of the simulator.

use clap::{Args, ValueEnum};
use std::time::Instant;
use swarmform_sim::bench_support::step_world;

/// What to measure.
#[derive(Clone, Copy, ValueEnum)]
pub enum Which {
    /// One simulation step of N robots driving to a rectangle (planner direct).
    Step,
}

/// Arguments of `swarmform bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// What to measure.
    which: Which,
    /// Number of robots (rounded down to a square).
    #[arg(long, default_value_t = 1000)]
    robots: usize,
    /// Steps to time.
    #[arg(long, default_value_t = 200)]
    steps: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs the benchmark.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    match a.which {
        Which::Step => {
            let mut w = step_world(a.robots)?;
            let n = w.bodies.len();
            // Warm up: the first steps turn robots toward their legs.
            for _ in 0..10 {
                w.step();
            }
            w.timers = Default::default();
            let mut samples = Vec::with_capacity(a.steps);
            for _ in 0..a.steps {
                let t0 = Instant::now();
                w.step();
                samples.push(t0.elapsed().as_secs_f64());
            }
            samples.sort_by(f64::total_cmp);
            let median = samples[samples.len() / 2];
            let per_robot_us = median / n as f64 * 1e6;
            let t = w.timers;
            let total = a.steps as f64;
            let ms = |d: std::time::Duration| d.as_secs_f64() / total * 1e3;
            if a.json {
                println!(
                    "{{\"robots\":{n},\"median_step_ms\":{:.4},\"per_robot_us\":{:.4},\"stages_ms\":{{\"sense\":{:.4},\"deliver\":{:.4},\"control\":{:.4},\"transmit\":{:.4},\"integrate\":{:.4},\"collide\":{:.4},\"record\":{:.4}}}}}",
                    median * 1e3, per_robot_us, ms(t.sense), ms(t.deliver), ms(t.control), ms(t.transmit), ms(t.integrate), ms(t.collide), ms(t.record)
                );
            } else {
                println!(
                    "{n} robots: median step {:.3} ms, {per_robot_us:.3} us per robot-step",
                    median * 1e3
                );
                println!(
                    "  stages (mean ms/step): sense {:.3}, deliver {:.3}, control {:.3}, transmit {:.3}, integrate {:.3}, collide {:.3}, record {:.3}",
                    ms(t.sense), ms(t.deliver), ms(t.control), ms(t.transmit), ms(t.integrate), ms(t.collide), ms(t.record)
                );
            }
        }
    }
    Ok(())
}
