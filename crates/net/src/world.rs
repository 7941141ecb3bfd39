//! The simulator as a process: true state, devices, physics, collisions and
//! the radio medium, with every robot's controller in its own process.

use crate::keys;
use crate::remote::{Link, LinkStats, RemoteRobot, Timing};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use swarmform_control::Controller;
use swarmform_sim::run::{run_to_dir_with, RunError};
use swarmform_sim::{Metrics, Scenario};
use zenoh::{Session, Wait};

/// How the world waits for its robots.
#[derive(Debug, Clone, Copy)]
pub struct WorldOptions {
    /// How long every robot process has to say hello.
    pub startup: Duration,
    /// How long a robot may take to answer one step before it is taken
    /// for crashed.
    pub answer: Duration,
    /// Lockstep or real time.
    pub timing: Timing,
}

impl Default for WorldOptions {
    fn default() -> Self {
        WorldOptions {
            startup: Duration::from_secs(120),
            answer: Duration::from_secs(10),
            timing: Timing::Lockstep,
        }
    }
}

/// What the distributed part of a run measured, for `distributed.json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Distributed {
    /// Robot processes.
    pub robots: usize,
    /// Lockstep or real time.
    pub timing: Timing,
    /// Seconds until every robot had said hello.
    pub startup_s: f64,
    /// Median and 95th percentile of the wall time of one lockstep
    /// exchange (first step posted to last answer in), ms.
    pub exchange_ms_median: f64,
    /// See `exchange_ms_median`.
    pub exchange_ms_p95: f64,
    /// Wall time per simulated step, all stages, ms.
    pub step_ms_mean: f64,
    /// The link's counters.
    pub link: LinkStats,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Waits until every one of `n` robots has said hello.
fn await_robots(
    session: &Session,
    run: &str,
    n: usize,
    within: Duration,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(), String> {
    let hellos = session
        .declare_subscriber(keys::hello_all(run))
        .wait()
        .map_err(|e| format!("zenoh: subscribe hello: {e}"))?;
    let deadline = Instant::now() + within;
    let mut up = BTreeSet::new();
    while up.len() < n {
        let left = deadline.saturating_duration_since(Instant::now());
        match hellos.recv_timeout(left) {
            Ok(Some(s)) => {
                let frame = crate::frame::Frame::decode(&s.payload().to_bytes(), run);
                let key = keys::robot_of(s.key_expr().as_str());
                if let (Ok(crate::frame::Frame::Hello { robot }), Some(k)) = (frame, key) {
                    if robot == k && (robot as usize) < n && up.insert(robot) {
                        progress(up.len(), n);
                    }
                }
            }
            _ => {
                let missing: Vec<usize> = (0..n).filter(|i| !up.contains(&(*i as u32))).collect();
                return Err(format!(
                    "{} of {n} robot processes up after {} s; missing {missing:?}",
                    up.len(),
                    within.as_secs()
                ));
            }
        }
    }
    Ok(())
}

/// What the world reports while it runs.
pub struct Progress<'a> {
    /// `k` of `n` robot processes have said hello.
    pub up: &'a mut dyn FnMut(usize, usize),
    /// Simulated time now, s.
    pub sim: &'a mut dyn FnMut(f64),
}

/// Runs `scenario` with every controller in a robot process of run `run`,
/// writing the outputs of `swarmform run` and `distributed.json` into `out`.
pub fn run_world(
    scenario: Scenario,
    (file, out): (&str, &Path),
    (run, session): (&str, &Session),
    opts: WorldOptions,
    progress: Progress<'_>,
) -> Result<(Metrics, Distributed), RunError> {
    let Progress { up, sim } = progress;
    let link =
        Link::new(session.clone(), run, opts.answer, opts.timing).map_err(RunError::Remote)?;
    let link = Arc::new(Mutex::new(link));
    let t0 = Instant::now();
    let mut robots = 0;
    let mut startup_s = 0.0;
    let mut swap = |ctrls: Vec<Box<dyn Controller>>| {
        let n = ctrls.len();
        robots = n;
        await_robots(session, run, n, opts.startup, up)?;
        startup_s = t0.elapsed().as_secs_f64();
        ctrls
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                RemoteRobot::new(&link, session, run, i as u32, c.status(), i + 1 == n)
                    .map(|r| Box::new(r) as Box<dyn Controller>)
            })
            .collect()
    };
    let result = run_to_dir_with(scenario, file, out, sim, Some(&mut swap));
    let mut guard = link.lock().unwrap_or_else(|p| p.into_inner());
    guard.stop_all("run over");
    let m = result?;
    let mut ex = guard.stats.exchange_s.clone();
    ex.sort_by(f64::total_cmp);
    let d = Distributed {
        robots,
        timing: opts.timing,
        startup_s,
        exchange_ms_median: 1e3 * percentile(&ex, 0.5),
        exchange_ms_p95: 1e3 * percentile(&ex, 0.95),
        step_ms_mean: if m.sim_steps > 0 {
            1e3 * m.wall_s / m.sim_steps as f64
        } else {
            0.0
        },
        link: guard.stats.clone(),
    };
    let path = out.join("distributed.json");
    let json = serde_json::to_string_pretty(&d).unwrap_or_default();
    std::fs::write(&path, json + "\n").map_err(|err| RunError::Io { path, err })?;
    Ok((m, d))
}
