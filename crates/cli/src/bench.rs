//! `swarmform bench step`: time per robot-step of the simulator.

use clap::{Args, ValueEnum};
use std::time::Instant;
use swarmform_sim::bench_support::step_world;

/// What to measure.
#[derive(Clone, Copy, ValueEnum)]
pub enum Which {
    /// One simulation step of N robots driving to a rectangle (planner direct).
    Step,
    /// RVO2's circle example under our ORCA.
    OrcaCircle,
}

/// Neighbour rule of `orca-circle`.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum OrcaMode {
    /// RVO2's, bit for bit: the 10 nearest within the neighbour
    /// distance, in single precision.
    Rvo2,
    /// Ours: also everyone who could touch within two steps.
    Safe,
}

/// Arguments of `swarmform bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// What to measure.
    pub which: Which,
    /// Number of robots (rounded down to a square).
    #[arg(long, default_value_t = 1000)]
    pub robots: usize,
    /// Steps to time (step: default 200; orca-circle: stop after this many
    /// steps, for timing alone, instead of running until every agent arrives).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// orca-circle: number of agents.
    #[arg(long, default_value_t = 100)]
    pub agents: usize,
    /// orca-circle: worker threads, at most one per core (results do not
    /// depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// orca-circle: neighbour rule.
    #[arg(long, value_enum, default_value_t = OrcaMode::Safe)]
    pub mode: OrcaMode,
    /// orca-circle: point agents (RVO2's model) instead of differential-drive robots.
    #[arg(long)]
    pub holonomic: bool,
    /// orca-circle: write every agent's position after every step to this
    /// file, one JSON array of `[x, y]` per step.
    #[arg(long)]
    pub trace: Option<std::path::PathBuf>,
}

/// Runs the benchmark.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    match a.which {
        Which::Step => {
            let (mut w, mut fleet) = step_world(a.robots)?;
            let n = w.bodies.len();
            // Warm up: the first steps turn robots toward their legs.
            for _ in 0..10 {
                w.step(&mut fleet);
            }
            w.timers = Default::default();
            let mut samples = Vec::with_capacity(a.steps.unwrap_or(200));
            for _ in 0..a.steps.unwrap_or(200) {
                let t0 = Instant::now();
                w.step(&mut fleet);
                samples.push(t0.elapsed().as_secs_f64());
            }
            samples.sort_by(f64::total_cmp);
            let median = samples[samples.len() / 2];
            let per_robot_us = median / n as f64 * 1e6;
            let t = w.timers;
            let total = a.steps.unwrap_or(200) as f64;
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
        Which::OrcaCircle => crate::orca_bench::circle(&a)?,
    }
    Ok(())
}
