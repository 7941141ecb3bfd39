//! The `swarmform` command.

mod bench;
mod dist_world;
mod distributed;
mod orca_bench;
mod plan_cmd;
mod render;
mod staging;
mod sweep;

use anyhow::Context;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use swarmform_core::shape::BUILTINS;
use swarmform_core::{Shape, Vec2};
use swarmform_sim::run::{run_to_dir, RunError};
use swarmform_sim::Scenario;

/// Plan and simulate shape reconfiguration of differential-drive swarms.
#[derive(Parser)]
#[command(name = "swarmform", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario; writes metrics.json, trajectories.csv and events.jsonl
    /// (and run.mcap with --mcap).
    Run {
        /// Scenario TOML file.
        file: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override any scenario key, e.g. --set sensors.estimator=ekf.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Skip replay.html and the plots.
        #[arg(long)]
        no_viz: bool,
        /// Also write run.mcap, a ROS 2 bag (as `output.mcap = true`).
        #[arg(long)]
        mcap: bool,
    },
    /// List the built-in shapes, or print one.
    Shapes {
        /// Print this shape as ASCII with its cell count.
        #[arg(long)]
        show: Option<String>,
        /// Width in cells, for sized shapes.
        #[arg(long)]
        width: Option<u32>,
        /// Height in cells, for sized shapes.
        #[arg(long)]
        height: Option<u32>,
    },
    /// Benchmarks: the simulator's step time, RVO2's circle under our ORCA.
    #[command(subcommand)]
    Bench(bench::BenchCmd),
    /// Draw a finished run: an animated GIF and/or a PNG snapshot.
    Render(render::RenderArgs),
    /// Plan a scenario without running it: makespan, lower bounds, time.
    Plan(plan_cmd::PlanArgs),
    /// Run a scenario over many seeds and a grid of overrides, in parallel.
    Sweep(sweep::SweepArgs),
    /// Run a scenario distributed: a Zenoh router, the world and one process
    /// per robot on loopback; writes what `run` writes.
    Launch(distributed::LaunchArgs),
    /// The simulator as a process, its robots' controllers in `robot`
    /// processes over Zenoh.
    World(distributed::WorldArgs),
    /// One robot's controller as a process, over Zenoh.
    Robot(distributed::RobotArgs),
    /// A Zenoh router (what `launch` starts).
    Router(distributed::RouterArgs),
    /// Write a fresh run secret (owner-only) for `world` and `robot`
    /// processes started by hand.
    Secret(distributed::SecretArgs),
    /// Read crowd states as JSON lines on stdin, print ORCA's new velocities
    /// (RVO2's neighbour rule) as JSON lines: for checking against RVO2.
    #[command(hide = true)]
    OrcaVelocities,
}

/// Bad input (a scenario, a flag): exit status 2.
#[derive(Debug)]
pub(crate) struct BadInput(pub(crate) String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<BadInput>().is_some() {
                ExitCode::from(2)
            } else if let Some(Interrupted(code)) = e.downcast_ref::<Interrupted>() {
                ExitCode::from(*code)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.cmd {
        Cmd::Run {
            file,
            out,
            seed,
            set,
            no_viz,
            mcap,
        } => run(file, out, seed, set, no_viz, mcap),
        Cmd::Shapes {
            show,
            width,
            height,
        } => shapes(show, width, height),
        Cmd::Bench(args) => bench::bench(args),
        Cmd::Render(args) => render::render(args),
        Cmd::Plan(args) => plan_cmd::plan(args),
        Cmd::Sweep(args) => sweep::sweep(args),
        Cmd::OrcaVelocities => orca_bench::velocities_from_stdin(),
        Cmd::Launch(args) => distributed::launch(args),
        Cmd::World(args) => distributed::world(args),
        Cmd::Robot(args) => distributed::robot(args),
        Cmd::Router(args) => distributed::router(args),
        Cmd::Secret(args) => distributed::secret(args),
    }
}

fn run(
    file: PathBuf,
    out: PathBuf,
    seed: Option<u64>,
    set: Vec<String>,
    no_viz: bool,
    mcap: bool,
) -> anyhow::Result<()> {
    // The folder holds one run: the one there goes first, so that nothing
    // of it is left beside this run's files, or taken for them if this
    // run fails.
    staging::prepare(&out)?;
    staging::clear(&out)
        .with_context(|| format!("cannot clear the old run in {}", out.display()))?;
    let mut scenario = Scenario::load(&file, &set).map_err(|e| BadInput(e.to_string()))?;
    if let Some(s) = seed {
        scenario.seed = s;
    }
    scenario.output.mcap |= mcap;
    let name = file.display().to_string();
    stop_on_signals()?;
    let stage = staging::Staging::new(&out)?;
    let bar = progress_bar(scenario.max_time, true);
    let mut progress = |p: &swarmform_sim::world::Progress| bar.show(p);
    let m = run_to_dir(scenario, &name, stage.path(), &mut progress).map_err(run_error)?;
    bar.done();
    let interrupted = m.outcome == swarmform_sim::metrics::Outcome::Interrupted;
    if !no_viz && !interrupted {
        write_viz(stage.path())?;
    }
    stage.commit()?;
    finish(&m, &out, true)?;
    if interrupted {
        let signal = swarmform_sim::world::stop_signal().load(std::sync::atomic::Ordering::Relaxed);
        return Err(Interrupted(128 + signal as u8).into());
    }
    Ok(())
}

/// A run stopped by a signal: exit 128 + its number (130 for SIGINT, 143
/// for SIGTERM), as a shell reports it.
#[derive(Debug)]
pub(crate) struct Interrupted(pub u8);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted (signal {}); the run so far is in place, marked interrupted",
            self.0 - 128
        )
    }
}

impl std::error::Error for Interrupted {}

/// SIGINT and SIGTERM ask every running world to stop at its next step
/// boundary (it then flushes its files and marks the run interrupted); a
/// second one ends the process at once.
fn stop_on_signals() -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = swarmform_sim::world::stop_signal();
    let asked = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, asked.clone())
            .context("cannot handle signals")?;
        signal_hook::flag::register(sig, asked.clone()).context("cannot handle signals")?;
        signal_hook::flag::register_usize(sig, stop.clone(), sig as usize)
            .context("cannot handle signals")?;
    }
    Ok(())
}

/// Setup errors are bad input (exit 2), the rest are not.
pub(crate) fn run_error(e: RunError) -> anyhow::Error {
    match e {
        RunError::Plan { .. } => anyhow::Error::new(BadInput(e.to_string())),
        other => anyhow::Error::new(other),
    }
}

/// A run's progress on a terminal: simulated time against `max_time`,
/// targets filled and robots done.
pub(crate) struct SimProgress {
    bar: Option<ProgressBar>,
}

impl SimProgress {
    pub(crate) fn show(&self, p: &swarmform_sim::world::Progress) {
        if let Some(b) = &self.bar {
            b.set_position((p.t * 10.0) as u64);
            b.set_message(format!(
                "simulated {:.1} s of at most {:.0} s, {}/{} targets filled, {}/{} robots done",
                p.t, p.max_time, p.targets_filled, p.targets, p.robots_done, p.robots
            ));
        }
    }

    pub(crate) fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for SimProgress {
    /// A run that ends in an error leaves no bar above its message.
    fn drop(&mut self) {
        self.done();
    }
}

/// With `planning`, the bar says so and ticks until the first step.
pub(crate) fn progress_bar(max_time: f64, planning: bool) -> SimProgress {
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new((max_time * 10.0).round() as u64);
        b.set_style(
            ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {elapsed_precise}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        // Planning comes first and takes minutes for thousands of robots
        // (the direct planner's assignment is cubic): the ticking spinner
        // and clock say the process is alive until the first step.
        if planning {
            b.set_message("planning");
            b.enable_steady_tick(std::time::Duration::from_millis(200));
        }
        Some(b)
    } else {
        None
    };
    SimProgress { bar }
}

/// The viewer and the plots of the run in `out`.
pub(crate) fn write_viz(out: &std::path::Path) -> anyhow::Result<()> {
    let data = swarmform_viz::RunData::load(out)?;
    swarmform_viz::replay::write(&data, &out.join("replay.html"))?;
    swarmform_viz::plots::write_run_plots(&data, out)?;
    Ok(())
}

/// The viewer, the plots and the one-line summary of a finished run.
pub(crate) fn finish(
    m: &swarmform_sim::Metrics,
    out: &std::path::Path,
    no_viz: bool,
) -> anyhow::Result<()> {
    if !no_viz {
        write_viz(out)?;
    }
    let makespan = m
        .makespan_s
        .map_or("not completed".to_string(), |t| format!("{t:.2} s"));
    let closest = m
        .min_separation_m
        .map_or("none within 0.5 m".to_string(), |d| format!("{d:.3} m"));
    println!(
        "{}: {} robots, {} ({}), makespan {makespan} (lower bound {:.2} s), {} collisions, min separation {closest}, final error mean {:.3} m max {:.3} m, {} messages; wrote {}",
        m.name,
        m.robots,
        match &m.reason {
            None => "completed".to_string(),
            Some(why) => format!(
                "{} after {:.2} s: {why}",
                match m.outcome {
                    swarmform_sim::metrics::Outcome::Timeout => "TIMEOUT",
                    swarmform_sim::metrics::Outcome::Interrupted => "INTERRUPTED",
                    _ => "INFEASIBLE",
                },
                m.end_time_s
            ),
        },
        m.planner,
        m.lower_bound_s,
        m.collisions,
        m.final_error_m.mean,
        m.final_error_m.max,
        m.messages.sent,
        out.join("metrics.json").display()
    );
    Ok(())
}

fn shapes(show: Option<String>, width: Option<u32>, height: Option<u32>) -> anyhow::Result<()> {
    match show {
        None => {
            for b in BUILTINS {
                println!("{:<10} {}", b.name, b.about);
            }
        }
        Some(name) => {
            let size = match (width, height) {
                (Some(w), Some(h)) => Some((w, h)),
                (None, None) => None,
                _ => return Err(BadInput("give both --width and --height".into()).into()),
            };
            let s = Shape::builtin(&name, size, 0.25, Vec2::ZERO)
                .map_err(|e| BadInput(e.to_string()))
                .with_context(|| format!("shape {name:?}"))?;
            print!("{}", s.to_ascii());
            println!(
                "{} cells{}",
                s.len(),
                if s.has_hole() { ", with a hole" } else { "" }
            );
        }
    }
    Ok(())
}
