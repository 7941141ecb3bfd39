//! Running a scenario to an output directory.

use crate::recorder::Recorder;
use crate::scenario::{PlannerKind, Scenario};
use crate::setup::{controllers, lower_bound_s, SetupError};
use crate::world::World;
use crate::Metrics;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;
use swarmform_control::Controller;
use swarmform_core::scene::{Scene, SceneRobot};

/// Why a run did not produce outputs.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario cannot be planned.
    #[error("{file}: key `{}`: {}", .err.key, .err.message)]
    Setup {
        /// Scenario file.
        file: String,
        /// The planning error.
        err: SetupError,
    },
    /// The controllers could not be handed to their robot processes.
    #[error("{0}")]
    Remote(String),
    /// An output could not be written.
    #[error("cannot write {path}: {err}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        err: std::io::Error,
    },
}

/// Plans and simulates `scenario`, writing `trajectories.csv`,
/// `events.jsonl` and, last, `metrics.json` into `out` (created if needed).
/// `file` names the scenario in errors.
pub fn run_to_dir(
    scenario: Scenario,
    file: &str,
    out: &Path,
    progress: &mut dyn FnMut(f64),
) -> Result<Metrics, RunError> {
    run_to_dir_with(scenario, file, out, progress, None)
}

/// Swaps planned controllers for proxies of controllers that run in other
/// processes (the distributed world), or says why it cannot.
pub type Remote<'a> =
    &'a mut dyn FnMut(Vec<Box<dyn Controller>>) -> Result<Vec<Box<dyn Controller>>, String>;

/// [`run_to_dir`], with the planned controllers handed to `remote` first
/// when it is given; the world then posts inputs to every controller before
/// stepping any ([`Controller::post`]).
pub fn run_to_dir_with(
    scenario: Scenario,
    file: &str,
    out: &Path,
    progress: &mut dyn FnMut(f64),
    remote: Option<Remote<'_>>,
) -> Result<Metrics, RunError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |err| RunError::Io { path, err }
    };
    let metrics_path = out.join("metrics.json");
    remove_stale_metrics(out).map_err(io(&metrics_path))?;
    let ctrls = controllers(&scenario).map_err(|err| RunError::Setup {
        file: file.to_string(),
        err,
    })?;
    let is_remote = remote.is_some();
    let ctrls = match remote {
        None => ctrls,
        Some(swap) => swap(ctrls).map_err(RunError::Remote)?,
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let scene_path = out.join("scene.json");
    let scene = serde_json::to_string(&scene_of(&scenario)).unwrap_or_default();
    std::fs::write(&scene_path, scene).map_err(io(&scene_path))?;
    let traj_path = out.join("trajectories.csv");
    let events_path = out.join("events.jsonl");
    let traj = File::create(&traj_path).map_err(io(&traj_path))?;
    let events = File::create(&events_path).map_err(io(&events_path))?;
    let every = (scenario.output.trajectory_dt / scenario.dt)
        .round()
        .max(1.0) as u64;
    let lower = lower_bound_s(&scenario);
    let mut world = World::new(scenario, ctrls);
    world.remote = is_remote;
    world.recorder = Some(Recorder::new(
        Box::new(BufWriter::new(traj)),
        Box::new(BufWriter::new(events)),
        every,
    ));
    let t0 = Instant::now();
    world.run(progress);
    let wall = t0.elapsed().as_secs_f64();
    if let Some(rec) = world.recorder.take() {
        rec.finish().map_err(io(out))?;
    }
    let metrics = world.metrics(lower, wall);
    let json = serde_json::to_string_pretty(&metrics).unwrap_or_default();
    std::fs::write(&metrics_path, json + "\n").map_err(io(&metrics_path))?;
    Ok(metrics)
}

/// The static facts of a scenario a viewer needs (`scene.json`).
pub fn scene_of(s: &Scenario) -> Scene {
    let (_, targets) = crate::setup::positions(s);
    let plan = match s.planner.kind {
        PlannerKind::Rows => crate::rows_setup::plan(s).ok(),
        PlannerKind::Direct => None,
    };
    let direct = match s.planner.kind {
        PlannerKind::Direct => Some(crate::setup::direct_goals(s)),
        PlannerKind::Rows => None,
    };
    let robots = (0..s.start.len())
        .map(|i| match (&plan, &direct) {
            (Some(p), _) => SceneRobot {
                row: Some(p.robots[i].row),
                side: Some(p.robots[i].side),
                target: Some(p.robots[i].target_pos),
            },
            (None, Some(g)) => SceneRobot {
                row: None,
                side: None,
                target: Some(g[i]),
            },
            _ => SceneRobot {
                row: None,
                side: None,
                target: None,
            },
        })
        .collect();
    Scene {
        name: s.name.clone(),
        planner: s.planner.kind.name().to_string(),
        dt: s.dt,
        cell: s.target.cell,
        footprint: s.robot.footprint,
        targets,
        robots,
        start_lines: plan.map(|p| p.start_lines),
    }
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
pub fn run_in_memory(scenario: Scenario) -> Result<(Metrics, World), SetupError> {
    let ctrls = controllers(&scenario)?;
    let lower = lower_bound_s(&scenario);
    let mut world = World::new(scenario, ctrls);
    let t0 = Instant::now();
    world.run(&mut |_| {});
    let m = world.metrics(lower, t0.elapsed().as_secs_f64());
    Ok((m, world))
}
