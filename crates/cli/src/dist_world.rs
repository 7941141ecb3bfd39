//! The world's process of a distributed run: the simulator with a
//! [`RemoteFleet`] of robot processes standing for its controllers.

use std::path::Path;
use std::time::Instant;
use swarmform_net::remote::{stop_run, FleetOptions, LinkStats, NetError, RemoteFleet, Timing};
use swarmform_net::seal::Link;
use swarmform_net::zenoh::Session;
use swarmform_sim::run::{run_fleet_to_dir, RunError};
use swarmform_sim::{Metrics, Plan, Scenario};

/// What the distributed part of a run measured, for `distributed.json`.
#[derive(Debug, Clone, serde::Serialize)]
pub(crate) struct Distributed {
    /// Robot processes.
    pub robots: usize,
    /// Lockstep or real time.
    pub timing: Timing,
    /// Seconds until every robot had said hello and been assigned.
    pub startup_s: f64,
    /// Median and 95th percentile of the wall time of one exchange (all
    /// robots handed their step to the last answer in), ms.
    pub exchange_ms_median: f64,
    /// See `exchange_ms_median`.
    pub exchange_ms_p95: f64,
    /// Wall time per simulated step, all stages, ms.
    pub step_ms_mean: f64,
    /// The link's counters.
    pub link: LinkStats,
}

/// Why a distributed world could not finish.
#[derive(Debug, thiserror::Error)]
pub(crate) enum WorldError {
    /// Planning, simulating or writing the outputs failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The robot processes could not be reached.
    #[error(transparent)]
    Net(#[from] NetError),
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// What the world reports while it runs.
pub(crate) struct Progress<'a> {
    /// `k` of `n` robot processes have said hello.
    pub up: &'a mut dyn FnMut(usize, usize),
    /// Simulated time now, s.
    pub sim: &'a mut dyn FnMut(&swarmform_sim::world::Progress),
}

/// Plans `scenario` once, hands every robot process of run `run` its
/// share, and runs the world with them, writing the outputs of
/// `swarmform run` and `distributed.json` into `out`.
pub(crate) fn run_world(
    scenario: Scenario,
    (file, out): (&str, &Path),
    (link, session): (Link, &Session),
    opts: FleetOptions,
    progress: Progress<'_>,
) -> Result<(Metrics, Distributed), WorldError> {
    let Progress { up, sim } = progress;
    let plan = Plan::of(&scenario).map_err(|err| RunError::Plan {
        file: file.to_string(),
        err,
    })?;
    let t0 = Instant::now();
    // A second link for the stop below, should the fleet not come up: it
    // is the first frame on the control key either way.
    let mut spare = link.clone();
    let (specs, replan) = (plan.specs(&scenario), plan.replan_setup(&scenario));
    let mut fleet = match RemoteFleet::connect(session, link, (&specs, replan.as_ref()), opts, up) {
        Ok(f) => f,
        Err(e) => {
            // The robots that did come up are not left waiting.
            stop_run(session, &mut spare, "the world could not start");
            return Err(e.into());
        }
    };
    let startup_s = t0.elapsed().as_secs_f64();
    let robots = scenario.start.len();
    let result = run_fleet_to_dir(scenario, &plan, &mut fleet, out, sim);
    fleet.stop_all("run over");
    let m = result?;
    let mut ex = fleet.stats.exchange_s.clone();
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
        link: fleet.stats.clone(),
    };
    let path = out.join("distributed.json");
    let json = serde_json::to_string_pretty(&d).unwrap_or_default();
    std::fs::write(&path, json + "\n").map_err(|err| RunError::Io { path, err })?;
    Ok((m, d))
}
