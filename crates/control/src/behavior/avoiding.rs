//! The avoidance layer: wraps any behaviour and bends its command around
//! the robots the range sensor sees, with the paper's VO or with ORCA.
//!
//! The inner behaviour's command `(v, w)` becomes a preferred holonomic
//! velocity `v * heading`; the avoider picks a new one; if it differs, the
//! robot tracks it within the allowance `E` (NH-ORCA style,
//! [`crate::avoid::diff_drive::track_within`]) at a forward speed that keeps
//! every hard safety line ([`crate::avoid::orca::speed_along`]); otherwise
//! the inner command passes through unchanged (so turning in place stays
//! turning in place). ORCA plans with the disk of [`planning_radius`]: the
//! body, `E`, and the stopping distance.

use crate::avoid::diff_drive::track_within;
use crate::avoid::orca::{new_velocity, speed_along, Line, OrcaParams};
use crate::avoid::vo::vo_velocity;
use crate::avoid::Agent;
use crate::{AvoidStats, Controller, Inputs, Outputs, Status, Twist};
use swarmform_core::{RobotParams, Vec2};

/// Which avoider.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum AvoidKind {
    /// The paper's velocity obstacles.
    Vo,
    /// ORCA with these parameters.
    Orca(OrcaParams),
}

/// Settings of the avoidance layer.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AvoidConfig {
    /// Which avoider.
    pub kind: AvoidKind,
    /// At most this many nearest neighbours.
    pub max_neighbors: usize,
    /// Tracking allowance E, m: the avoidance disk grows by it.
    pub tracking_error: f64,
}

/// The disk a robot moving at `speed` plans with: its body, the tracking
/// allowance, and the distance it needs to stop, `speed^2 / (2 a_max)`.
/// ORCA assumes a new velocity takes effect at once; a robot under an
/// acceleration limit keeps rolling meanwhile, and at full speed the Burger
/// needs 2.4 cm to stop. At rest the disk is the body's and the allowance's
/// alone, so robots can still park on a 0.25 m lattice.
pub fn planning_radius(params: &RobotParams, tracking_error: f64, speed: f64) -> f64 {
    params.radius + tracking_error + speed * speed / (2.0 * params.a_max)
}

/// A behaviour with avoidance around it.
pub struct Avoiding {
    inner: Box<dyn Controller>,
    cfg: AvoidConfig,
    params: RobotParams,
    last: Twist,
    stats: AvoidStats,
    lines: Vec<Line>,
    agents: Vec<Agent>,
}

impl Avoiding {
    /// Wraps `inner`.
    pub fn new(inner: Box<dyn Controller>, cfg: AvoidConfig, params: RobotParams) -> Self {
        Avoiding {
            inner,
            cfg,
            params,
            last: Twist::default(),
            stats: AvoidStats::default(),
            lines: Vec::new(),
            agents: Vec::new(),
        }
    }
}

impl Controller for Avoiding {
    fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        let mut out = self.inner.step(inputs);
        let est = self.inner.status().estimate;
        let heading = Vec2::from_angle(est.theta);
        let r = |speed: f64| planning_radius(&self.params, self.cfg.tracking_error, speed);
        let me = Agent {
            p: est.p,
            v: heading * self.last.v,
            r: r(self.last.v.abs()),
        };
        self.agents.clear();
        self.agents.extend(
            inputs
                .neighbours
                .iter()
                .take(self.cfg.max_neighbors)
                .map(|n| Agent {
                    p: est.p + n.rel_pos,
                    v: n.vel,
                    r: r(n.vel.norm()),
                }),
        );
        if !self.agents.is_empty() {
            let pref = heading * out.cmd.v;
            let (v_h, relaxed) = match self.cfg.kind {
                AvoidKind::Orca(p) => new_velocity(&me, pref, &self.agents, &p, &mut self.lines),
                AvoidKind::Vo => (
                    vo_velocity(&me, pref, &self.agents, self.params.v_max),
                    false,
                ),
            };
            self.stats.constraints += self.agents.len() as u64;
            self.stats.relaxed += relaxed as u64;
            if (v_h - pref).norm() > 1e-6 {
                self.stats.overrides += 1;
                out.cmd = track_within(
                    v_h,
                    est.theta,
                    self.cfg.tracking_error,
                    0.2,
                    self.params.v_max,
                    self.params.w_max,
                );
                // The robot moves along its heading, not along v_h: drive
                // only as fast as keeps to the hard safety lines (the first
                // one per neighbour, in safe mode).
                if let AvoidKind::Orca(OrcaParams {
                    min_time_horizon: Some(_),
                    ..
                }) = self.cfg.kind
                {
                    let hard = &self.lines[..self.agents.len().min(self.lines.len())];
                    out.cmd.v = speed_along(hard, heading, out.cmd.v, self.params.v_max);
                }
            }
        }
        self.last = out.cmd;
        out
    }

    fn status(&self) -> Status {
        Status {
            avoid: self.stats,
            ..self.inner.status()
        }
    }
}
