//! The metrics of one run, as written to `metrics.json` (DESIGN.md's
//! contract).

use serde::Serialize;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every target held by exactly one robot, every robot stopped.
    Completed,
    /// Every live robot knows it has nothing left to do, yet some target
    /// is empty (robots crashed or blocked).
    Infeasible,
    /// `max_time` passed first.
    Timeout,
}

/// Mean and max of a set of distances, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean, m.
    pub mean: f64,
    /// Max, m.
    pub max: f64,
}

impl ErrorStats {
    /// Of these values (zeros if there are none).
    pub fn of(v: &[f64]) -> Self {
        if v.is_empty() {
            return ErrorStats {
                mean: 0.0,
                max: 0.0,
            };
        }
        ErrorStats {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            max: v.iter().cloned().fold(0.0, f64::max),
        }
    }
}

/// Radio counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Messages {
    /// Messages sent (a broadcast counts once).
    pub sent: u64,
    /// Deliveries (one message to one receiver).
    pub delivered: u64,
    /// Deliveries lost.
    pub dropped: u64,
    /// Extra copies the medium made.
    pub duplicated: u64,
    /// Heartbeats among `sent` (not in the event log).
    pub heartbeats: u64,
    /// Relays handed on among `sent` (local-only radio).
    pub relayed: u64,
}

/// Injected faults and what became of the robots.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FaultMetrics {
    /// Faults injected (one robot each).
    pub injected: usize,
    /// Robots crashed, by id.
    pub crashed: Vec<u32>,
    /// Robots the swarm declared failed that stopped themselves.
    pub evicted: Vec<u32>,
    /// Live robots that gave up because their way was blocked.
    pub blocked: Vec<u32>,
}

/// Everything `metrics.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Scenario name.
    pub name: String,
    /// Seed used.
    pub seed: u64,
    /// Planner kind.
    pub planner: String,
    /// Estimator kind.
    pub estimator: String,
    /// Number of robots.
    pub robots: usize,
    /// Number of target cells.
    pub targets: usize,
    /// Every target held by exactly one robot within half a cell, all robots stopped.
    pub completed: bool,
    /// How the run ended.
    pub outcome: Outcome,
    /// Why it did not complete; null when it did.
    pub reason: Option<String>,
    /// Simulated time to completion, s; null if not completed.
    pub makespan_s: Option<f64>,
    /// Simulated time when the run stopped, s.
    pub end_time_s: f64,
    /// Distinct footprint-contact events.
    pub collisions: u64,
    /// Closest centre distance of any pair at any step, m; null when no
    /// pair ever came within the contact check's reach (0.5 m or more).
    pub min_separation_m: Option<f64>,
    /// True position against the nearest target cell, m.
    pub final_error_m: ErrorStats,
    /// Targets with at least one robot within half a cell at the end.
    pub targets_filled: usize,
    /// Indices of the targets nobody holds at the end.
    pub unfilled_targets: Vec<usize>,
    /// Radio counters.
    pub messages: Messages,
    /// Faults and their consequences.
    pub faults: FaultMetrics,
    /// Robot-steps in which the proximity guard held a robot.
    pub guard_holds: u64,
    /// Detours taken round robots in the way.
    pub detours: u32,
    /// The failure detector at the end of the run; null without one.
    pub failure_detector: Option<DetectorMetrics>,
    /// Avoidance: which, and its counters summed over robots.
    pub avoidance: AvoidanceMetrics,
    /// Bottleneck-assignment distance over v_max, s.
    pub lower_bound_s: f64,
    /// Steps simulated.
    pub sim_steps: u64,
    /// Wall-clock time of the simulation, s (the only field that varies
    /// between identical runs).
    pub wall_s: f64,
}

/// The failure detector's state at the end of a run, over the robots still
/// running it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectorMetrics {
    /// Smallest consensus value of the heartbeat-loss rate.
    pub agreed_loss_min: f64,
    /// Largest consensus value of the heartbeat-loss rate.
    pub agreed_loss_max: f64,
    /// Longest failure timeout, s.
    pub timeout_s_max: f64,
}

/// Avoidance counters of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AvoidanceMetrics {
    /// "none", "vo" or "orca".
    pub kind: String,
    /// Constraints built (one per neighbour per step).
    pub constraints: u64,
    /// Robot-steps in which ORCA's 2D program was infeasible (3D fallback).
    pub lp_fallbacks: u64,
    /// Robot-steps in which avoidance changed the command.
    pub overrides: u64,
    /// Wall-clock time of the control stage (behaviours and their
    /// avoidance layers), as the world measures it around the stage, s; 0
    /// without avoidance (like the top-level `wall_s`, not reproducible).
    pub wall_s: f64,
}
