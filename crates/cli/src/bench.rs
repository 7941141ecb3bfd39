//! `swarmform bench step | orca-circle`: the simulator's time per
//! robot-step, and RVO2's circle example under our ORCA
//! ([`crate::orca_bench`]). Each has its own flags; `--json` prints one
//! object written with serde.

use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;
use std::time::Instant;
use swarmform_sim::bench_support::step_world;

/// Which benchmark.
#[derive(Subcommand)]
pub enum BenchCmd {
    /// One simulation step of N robots driving to a rectangle (planner
    /// direct).
    Step(StepArgs),
    /// RVO2's circle example under our ORCA.
    OrcaCircle(CircleArgs),
}

/// Arguments of `swarmform bench step`.
#[derive(Args)]
pub struct StepArgs {
    /// Number of robots (rounded down to a square).
    #[arg(long, default_value_t = 1000)]
    pub robots: usize,
    /// Steps to time.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Threads the contact scan of a large swarm is split among (default:
    /// one per core; results do not depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Neighbour rule of `orca-circle`.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OrcaMode {
    /// RVO2's, bit for bit: the 10 nearest within the neighbour
    /// distance, in single precision.
    Rvo2,
    /// Ours: also everyone who could touch within two steps.
    Safe,
}

/// Arguments of `swarmform bench orca-circle`.
#[derive(Args)]
pub struct CircleArgs {
    /// Number of agents.
    #[arg(long, default_value_t = 100)]
    pub agents: usize,
    /// Stop after this many steps, for timing alone, instead of running
    /// until every agent arrives.
    #[arg(long)]
    pub steps: Option<usize>,
    /// Worker threads, at most one per core (results do not depend on it).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Neighbour rule.
    #[arg(long, value_enum, default_value_t = OrcaMode::Safe)]
    pub mode: OrcaMode,
    /// Point agents (RVO2's model) instead of differential-drive robots.
    #[arg(long)]
    pub holonomic: bool,
    /// Write every agent's position after every step to this file, one
    /// JSON array of `[x, y]` per step.
    #[arg(long)]
    pub trace: Option<std::path::PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Mean wall time of each stage per step, ms.
#[derive(Serialize)]
struct StagesMs {
    sense: f64,
    deliver: f64,
    control: f64,
    transmit: f64,
    integrate: f64,
    collide: f64,
    record: f64,
}

/// What `bench step --json` prints.
#[derive(Serialize)]
struct StepReport {
    robots: usize,
    threads: usize,
    median_step_ms: f64,
    per_robot_us: f64,
    stages_ms: StagesMs,
}

/// Runs the benchmark.
pub fn bench(cmd: BenchCmd) -> anyhow::Result<()> {
    match cmd {
        BenchCmd::Step(a) => step(&a),
        BenchCmd::OrcaCircle(a) => crate::orca_bench::circle(&a),
    }
}

fn step(a: &StepArgs) -> anyhow::Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = a.threads.unwrap_or(cores).clamp(1, cores);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {threads} threads: {e}"))?;
    pool.install(|| step_in(a, threads))
}

fn step_in(a: &StepArgs, threads: usize) -> anyhow::Result<()> {
    let (mut w, mut fleet) = step_world(a.robots)?;
    let n = w.state.bodies.len();
    let steps = a.steps.max(1);
    // Warm up: the first steps turn robots toward their legs.
    for _ in 0..10 {
        w.step(&mut fleet);
    }
    w.timers = Default::default();
    let mut samples = Vec::with_capacity(steps);
    for _ in 0..steps {
        let t0 = Instant::now();
        w.step(&mut fleet);
        samples.push(t0.elapsed().as_secs_f64());
    }
    samples.sort_by(f64::total_cmp);
    let median = samples[samples.len() / 2];
    let t = w.timers;
    let ms = |d: std::time::Duration| d.as_secs_f64() / steps as f64 * 1e3;
    let report = StepReport {
        robots: n,
        threads,
        median_step_ms: median * 1e3,
        per_robot_us: median / n as f64 * 1e6,
        stages_ms: StagesMs {
            sense: ms(t.sense),
            deliver: ms(t.deliver),
            control: ms(t.control),
            transmit: ms(t.transmit),
            integrate: ms(t.integrate),
            collide: ms(t.collide),
            record: ms(t.record),
        },
    };
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let s = &report.stages_ms;
        println!(
            "{n} robots, {threads} thread(s): median step {:.3} ms, {:.3} us per robot-step",
            report.median_step_ms, report.per_robot_us
        );
        println!(
            "  stages (mean ms/step): sense {:.3}, deliver {:.3}, control {:.3}, transmit {:.3}, integrate {:.3}, collide {:.3}, record {:.3}",
            s.sense, s.deliver, s.control, s.transmit, s.integrate, s.collide, s.record
        );
    }
    Ok(())
}
