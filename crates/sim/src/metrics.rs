//! The metrics of one run, as written to `metrics.json` (DESIGN.md's
//! contract).

use crate::world::World;
use serde::Serialize;
use swarmform_control::{Phase, Status};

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
    /// A stop request (SIGINT or SIGTERM) ended it first.
    Interrupted,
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

impl Metrics {
    /// The metrics of the run in `world`, from the robots' last
    /// `statuses`; `lower_bound_s` and `wall_s` come from the caller.
    pub fn of(world: &World, statuses: &[Status], lower_bound_s: f64, wall_s: f64) -> Metrics {
        let (s, state, tally) = (&world.scenario, &world.state, &world.tally);
        let t = &s.target;
        let errors: Vec<f64> = state
            .bodies
            .iter()
            .map(|b| {
                t.cells
                    .iter()
                    .map(|&c| b.pose.p.dist(t.cell_pos(c)))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let holding = crate::outcome::holding(s, state);
        let mut held = vec![0u32; t.len()];
        for idx in holding.into_iter().flatten() {
            held[idx] += 1;
        }
        let completed = tally.completed_at.is_some();
        let (outcome, reason) = if completed {
            (Outcome::Completed, None)
        } else if let Some((_, why)) = &tally.ended {
            (Outcome::Infeasible, Some(why.clone()))
        } else if let Some((t, signal)) = tally.interrupted {
            (
                Outcome::Interrupted,
                Some(format!("interrupted by signal {signal} at {t:.2} s")),
            )
        } else {
            (
                Outcome::Timeout,
                Some(crate::outcome::timeout_reason(s, state, statuses)),
            )
        };
        Metrics {
            name: s.name.clone(),
            seed: s.seed,
            planner: s.planner.kind.name().to_string(),
            estimator: format!("{:?}", s.sensors.estimator).to_lowercase(),
            robots: state.bodies.len(),
            targets: t.len(),
            completed,
            outcome,
            reason,
            makespan_s: tally.completed_at,
            end_time_s: state.now(),
            collisions: tally.collisions,
            min_separation_m: tally
                .min_separation
                .is_finite()
                .then_some(tally.min_separation),
            final_error_m: ErrorStats::of(&errors),
            targets_filled: held.iter().filter(|&&h| h >= 1).count(),
            unfilled_targets: (0..held.len()).filter(|&i| held[i] == 0).collect(),
            messages: Messages {
                sent: state.radio.stats.sent,
                delivered: state.radio.stats.delivered,
                dropped: state.radio.stats.dropped,
                duplicated: state.radio.stats.duplicated,
                heartbeats: tally.heartbeats,
                relayed: tally.relayed,
            },
            faults: crate::outcome::fault_metrics(state, statuses),
            guard_holds: statuses.iter().map(|s| s.guard_holds).sum(),
            detours: statuses.iter().map(|s| s.detours).sum(),
            failure_detector: detector_metrics(statuses),
            avoidance: {
                use swarmform_control::behavior::AvoidKind;
                let sum = statuses.iter().map(|s| s.avoid).fold(
                    swarmform_control::AvoidStats::default(),
                    |a, b| swarmform_control::AvoidStats {
                        constraints: a.constraints + b.constraints,
                        relaxed: a.relaxed + b.relaxed,
                        overrides: a.overrides + b.overrides,
                    },
                );
                crate::metrics::AvoidanceMetrics {
                    kind: match s.avoidance.avoid.map(|a| a.kind) {
                        None => "none",
                        Some(AvoidKind::Vo) => "vo",
                        Some(AvoidKind::Orca(_)) => "orca",
                    }
                    .to_string(),
                    constraints: sum.constraints,
                    lp_fallbacks: sum.relaxed,
                    overrides: sum.overrides,
                    // Measured by the world around the control stage: a
                    // controller has no clock.
                    wall_s: match s.avoidance.avoid {
                        Some(_) => world.timers.control.as_secs_f64(),
                        None => 0.0,
                    },
                }
            },
            lower_bound_s,
            sim_steps: state.clock.step,
            wall_s,
        }
    }
}

fn detector_metrics(statuses: &[Status]) -> Option<crate::metrics::DetectorMetrics> {
    let live: Vec<(f64, f64)> = statuses
        .iter()
        .filter(|s| !matches!(s.phase, Phase::Crashed | Phase::Evicted))
        .filter_map(|s| Some((s.agreed_loss?, s.fail_timeout_s?)))
        .collect();
    if live.is_empty() {
        return None;
    }
    let fold = |f: fn(f64, f64) -> f64, init: f64, pick: fn(&(f64, f64)) -> f64| {
        live.iter().map(pick).fold(init, f)
    };
    Some(crate::metrics::DetectorMetrics {
        agreed_loss_min: fold(f64::min, f64::INFINITY, |l| l.0),
        agreed_loss_max: fold(f64::max, f64::NEG_INFINITY, |l| l.0),
        timeout_s_max: fold(f64::max, f64::NEG_INFINITY, |l| l.1),
    })
}
