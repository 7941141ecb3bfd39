//! Running a scenario to an output directory.

use crate::bag::Bag;
use crate::plan::{Plan, PlanError};
use crate::recorder::{Recorder, Sink};
use crate::scenario::Scenario;
use crate::world::{Progress, World};
use crate::Metrics;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use swarmform_control::fleet::{Fleet, InProcess};

/// Why a run did not produce outputs.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario cannot be planned.
    #[error("{file}: key `{}`: {}", .err.key, .err.message)]
    Plan {
        /// Scenario file.
        file: String,
        /// The planning error.
        err: PlanError,
    },
    /// An output could not be written.
    #[error("cannot write {path}: {err}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        err: std::io::Error,
    },
}

/// Plans `scenario` and simulates it with every controller in this
/// process, writing `scene.json`, `trajectories.csv`, `events.jsonl`,
/// `run.mcap` with `output.mcap`, and, last, `metrics.json` into `out` (created if needed). `file` names the
/// scenario in errors.
pub fn run_to_dir(
    scenario: Scenario,
    file: &str,
    out: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Metrics, RunError> {
    remove_stale_metrics(out).map_err(io(&out.join("metrics.json")))?;
    let plan = Plan::of(&scenario).map_err(|err| RunError::Plan {
        file: file.to_string(),
        err,
    })?;
    let mut fleet = InProcess::new(plan.controllers(&scenario));
    run_fleet_to_dir(scenario, &plan, &mut fleet, out, progress)
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError {
    let path = path.to_path_buf();
    move |err| RunError::Io { path, err }
}

/// Simulates `scenario`, already planned as `plan`, with `fleet` standing
/// for its robots (in this process, or each in a process of its own), and
/// writes the outputs of [`run_to_dir`] into `out`.
pub fn run_fleet_to_dir(
    scenario: Scenario,
    plan: &Plan,
    fleet: &mut dyn Fleet,
    out: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Metrics, RunError> {
    let metrics_path = out.join("metrics.json");
    remove_stale_metrics(out).map_err(io(&metrics_path))?;
    std::fs::create_dir_all(out).map_err(io(out))?;
    let scene_path = out.join("scene.json");
    let scene = serde_json::to_string(&plan.scene(&scenario)).unwrap_or_default();
    std::fs::write(&scene_path, scene).map_err(io(&scene_path))?;
    let compress = scenario.output.compress;
    let (name, other) = if compress {
        (TRAJECTORIES_ZST, TRAJECTORIES_CSV)
    } else {
        (TRAJECTORIES_CSV, TRAJECTORIES_ZST)
    };
    let traj_path = out.join(name);
    // The other form, left by an earlier run in this folder, is not this
    // run's.
    remove_if_there(&out.join(other))?;
    let events_path = out.join("events.jsonl");
    let traj = File::create(&traj_path).map_err(io(&traj_path))?;
    let traj: Box<dyn Write + Send> = Box::new(BufWriter::new(traj));
    let traj = Sink::new(traj, compress).map_err(io(&traj_path))?;
    let events = File::create(&events_path).map_err(io(&events_path))?;
    let bag_path = out.join("run.mcap");
    let bag = if scenario.output.mcap {
        let file = File::create(&bag_path).map_err(io(&bag_path))?;
        Some(Bag::create(file, &scenario).map_err(io(&bag_path))?)
    } else {
        // A bag left by an earlier run in this folder is not this run's.
        remove_if_there(&bag_path)?;
        None
    };
    let metrics = simulate(
        scenario,
        plan,
        fleet,
        traj,
        Box::new(BufWriter::new(events)),
        bag,
        progress,
    )
    .map_err(io(out))?;
    std::fs::write(&metrics_path, metrics_json(&metrics)).map_err(io(&metrics_path))?;
    Ok(metrics)
}

/// The trajectory file's name.
pub const TRAJECTORIES_CSV: &str = "trajectories.csv";

/// Its name when compressed (`output.compress`): the same text, one zstd
/// frame.
pub const TRAJECTORIES_ZST: &str = "trajectories.csv.zst";

/// Removes `path` if it is there.
fn remove_if_there(path: &Path) -> Result<(), RunError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(path)(e)),
        _ => Ok(()),
    }
}

/// `metrics.json`'s text.
pub fn metrics_json(m: &Metrics) -> String {
    serde_json::to_string_pretty(m).unwrap_or_default() + "\n"
}

/// Steps the world to its end, recording into `traj`, `events` and `bag`.
fn simulate(
    scenario: Scenario,
    plan: &Plan,
    fleet: &mut dyn Fleet,
    traj: Sink,
    events: Box<dyn Write + Send>,
    bag: Option<Bag>,
    progress: &mut dyn FnMut(&Progress),
) -> std::io::Result<Metrics> {
    let every = (scenario.output.trajectory_dt / scenario.dt)
        .round()
        .max(1.0) as u64;
    let mut recorder = Recorder::new(traj, events, every);
    if let Some(bag) = bag {
        recorder = recorder.with_bag(bag);
    }
    let mut world = World::new(scenario, fleet);
    world.recorder = Some(recorder);
    let t0 = Instant::now();
    world.run(fleet, progress);
    let wall = t0.elapsed().as_secs_f64();
    if let Some(rec) = world.recorder.take() {
        rec.finish()?;
    }
    Ok(Metrics::of(
        &world,
        fleet.statuses(),
        plan.lower_bound_s,
        wall,
    ))
}

/// A run's outputs held in memory: the bytes `run_to_dir` writes to
/// `scene.json`, `trajectories.csv` and `events.jsonl`, and the metrics.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The metrics (`metrics.json` is [`metrics_json`] of them).
    pub metrics: Metrics,
    /// `scene.json`.
    pub scene: String,
    /// `trajectories.csv`.
    pub trajectories: Vec<u8>,
    /// `events.jsonl`.
    pub events: Vec<u8>,
}

/// A growable buffer that stays readable after it is handed to the
/// recorder.
#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.0.lock() {
            Ok(mut v) => {
                v.extend_from_slice(buf);
                Ok(buf.len())
            }
            Err(_) => Err(std::io::Error::other("recorder buffer poisoned")),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Shared {
    fn take(&self) -> Vec<u8> {
        self.0
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }
}

/// Plans and simulates `scenario` in this process, as [`run_to_dir`] does,
/// and keeps its outputs in memory (no bag: `output.mcap` needs a file).
pub fn run_recorded(
    scenario: Scenario,
    file: &str,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Recorded, RunError> {
    let plan = Plan::of(&scenario).map_err(|err| RunError::Plan {
        file: file.to_string(),
        err,
    })?;
    let scene = serde_json::to_string(&plan.scene(&scenario)).unwrap_or_default();
    let mut fleet = InProcess::new(plan.controllers(&scenario));
    let (traj, events) = (Shared::default(), Shared::default());
    let metrics = simulate(
        scenario,
        &plan,
        &mut fleet,
        Sink::Plain(Box::new(BufWriter::new(traj.clone()))),
        Box::new(BufWriter::new(events.clone())),
        None,
        progress,
    )
    .map_err(io(Path::new("<memory>")))?;
    Ok(Recorded {
        metrics,
        scene,
        trajectories: traj.take(),
        events: events.take(),
    })
}

/// Removes `out/metrics.json` if a previous run left one, so that a run
/// that fails cannot leave an older result looking like its own.
pub fn remove_stale_metrics(out: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(out.join("metrics.json")) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// Plans and simulates without writing anything; for tests and sweeps.
pub fn run_in_memory(scenario: Scenario) -> Result<(Metrics, World), PlanError> {
    let plan = Plan::of(&scenario)?;
    let mut fleet = InProcess::new(plan.controllers(&scenario));
    let mut world = World::new(scenario, &fleet);
    let t0 = Instant::now();
    world.run(&mut fleet, &mut |_| {});
    let m = Metrics::of(
        &world,
        fleet.statuses(),
        plan.lower_bound_s,
        t0.elapsed().as_secs_f64(),
    );
    Ok((m, world))
}
