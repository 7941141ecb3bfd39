//! The plan of a scenario as one value, computed once: the centralised
//! planning step of whichever planner the scenario names, and everything
//! that follows from it (each robot's share, the scene a viewer draws, the
//! completion-time lower bound).
//!
//! Nothing else in the workspace plans: the in-process run, the
//! distributed world (which sends every robot process its [`RobotSpec`])
//! and the scene all read the same [`Plan`].

use crate::scenario::{Moves, Paths, PlannerKind, Scenario};
use std::sync::Arc;
use swarmform_control::behavior::RobotConfig;
use swarmform_control::estimation::EkfNoise;
use swarmform_control::estimation::EstimatorKind;
use swarmform_control::spec::{Behavior, RobotSpec};
use swarmform_control::Controller;
use swarmform_core::scene::{Scene, SceneRobot};
use swarmform_core::{millimetres, LatticeAssignment, Replan, Vec2};
use swarmform_plan::lattice::replan::{ReplanSetup, Replanner};
use swarmform_plan::lattice::{plan_lattice, LatticeInput, LatticePlan, ARC_BUDGET};
use swarmform_plan::rows::{plan_rows, RowsInput, RowsPlan};
use swarmform_plan::{bottleneck_assignment, min_sum_assignment};

/// The least gap the lattice planner keeps between the spaces two robots
/// may sweep at once while moving onto the lattice, m: a centimetre, what
/// the Burger's footprint leaves when its neighbours stand a cell away.
pub const LATTICE_CLEARANCE_M: f64 = 0.01;

/// The more gap kept between two robots turning on the spot at once while
/// moving onto the lattice, m, for robots acting on `estimator`. Two
/// neighbours a cell apart that turn at once leave each other 2.5 cm,
/// less the errors of their x legs' ends: the paper's complementary
/// filter, settled, ended them up to 4.5 cm nearer (0.205 m apart,
/// lattice.toml seed 17; 7 contacts in 100 runs), so its robots' turns
/// there go in two waves. The EKF's legs end within millimetres.
pub fn lattice_turn_margin(estimator: EstimatorKind) -> f64 {
    match estimator {
        EstimatorKind::Complementary => 0.03,
        EstimatorKind::Ekf | EstimatorKind::Odometry => 0.0,
    }
}

/// Why a scenario cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct PlanError {
    /// Scenario key the problem is about.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

/// What the planner decided, by kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Planned {
    /// `direct`: every robot's min-sum goal, by id, m.
    Direct(Vec<Vec2>),
    /// `rows`: the paper's rows, sides, targets and routes.
    Rows(RowsPlan),
    /// `lattice`: every robot's cells and waits.
    Lattice(LatticePlan),
}

/// The plan of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The planner's decision.
    pub planned: Planned,
    /// The completion-time lower bound: the bottleneck assignment's longest
    /// straight-line trip over v_max, s. No robot can finish sooner than
    /// the trip it must make, and no assignment makes the longest trip
    /// shorter.
    pub lower_bound_s: f64,
}

impl Plan {
    /// Plans `s` with the planner it names.
    pub fn of(s: &Scenario) -> Result<Plan, PlanError> {
        let (starts, targets) = positions(s);
        // The bound is independent of the plan: it is found beside it
        // (at 10,000 robots it takes a third of the lattice plan's time).
        let (planned, lower_bound) = std::thread::scope(|scope| {
            let bound = scope.spawn(|| bottleneck_assignment(&starts, &targets).max);
            let planned = Self::planned(s, &starts, &targets);
            (planned, bound.join())
        });
        let lower_bound_s = match lower_bound {
            Ok(max) => max / s.robot.v_max,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        Ok(Plan {
            planned: planned?,
            lower_bound_s,
        })
    }

    /// The planner's decision alone.
    fn planned(s: &Scenario, starts: &[Vec2], targets: &[Vec2]) -> Result<Planned, PlanError> {
        Ok(match s.planner.kind {
            PlannerKind::Direct => {
                let a = min_sum_assignment(starts, targets);
                Planned::Direct(a.target.into_iter().map(|t| targets[t]).collect())
            }
            PlannerKind::Rows => Planned::Rows(
                plan_rows(&RowsInput {
                    starts,
                    targets,
                    row_size: s.planner.row_size,
                    cell: s.target.cell,
                    epsilon: s.epsilon,
                })
                .map_err(|e| PlanError {
                    key: "planner.kind".into(),
                    message: format!("rows cannot plan this scenario: {e}"),
                })?,
            ),
            PlannerKind::Lattice => {
                Planned::Lattice(lattice_plan(s, s.planner.moves, s.planner.paths)?)
            }
        })
    }

    /// The rows plan, when the planner is `rows`.
    pub fn rows(&self) -> Option<&RowsPlan> {
        match &self.planned {
            Planned::Rows(p) => Some(p),
            _ => None,
        }
    }

    /// The lattice plan, when the planner is `lattice`.
    pub fn lattice(&self) -> Option<&LatticePlan> {
        match &self.planned {
            Planned::Lattice(p) => Some(p),
            _ => None,
        }
    }

    /// Robot `id`'s share of the plan: everything its controller is built
    /// from.
    pub fn spec(&self, s: &Scenario, id: u32) -> RobotSpec {
        let behavior = match &self.planned {
            Planned::Direct(goals) => Behavior::Direct {
                goal: goals[id as usize],
            },
            Planned::Rows(p) => Behavior::Rows(p.robots[id as usize].clone()),
            Planned::Lattice(p) => Behavior::Lattice(p.robots[id as usize].clone()),
        };
        RobotSpec {
            config: robot_config(s, id),
            behavior,
            relay_ttl: (!s.radio.global).then_some(s.radio.relay_ttl),
            avoid: s.avoidance.avoid,
        }
    }

    /// Every robot's share, in id order.
    pub fn specs(&self, s: &Scenario) -> Vec<RobotSpec> {
        (0..s.start.len() as u32).map(|i| self.spec(s, i)).collect()
    }

    /// What the robots re-plan around crashed robots with, if they do:
    /// lattice robots with `planner.replan` on and the global channel.
    pub fn replan_setup(&self, s: &Scenario) -> Option<ReplanSetup> {
        match &self.planned {
            Planned::Lattice(p) if s.planner.replan && s.radio.global => {
                let path = |a: &LatticeAssignment| a.path.iter().map(|&q| millimetres(q)).collect();
                Some(crate::replan::setup(s, p.robots.iter().map(path).collect()))
            }
            _ => None,
        }
    }

    /// One controller per robot, in id order, built from its share.
    pub fn controllers(&self, s: &Scenario) -> Vec<Box<dyn Controller>> {
        // Lattice robots share one planner to re-plan around crashed
        // robots with; it answers every robot that asks the same alike.
        // Re-planning needs every robot to hear every other: on a local
        // radio silence may be distance, not a crash (a swarm split in
        // two would take each half for crashed).
        let replanner: Option<Arc<dyn Replan>> = self
            .replan_setup(s)
            .map(|setup| Arc::new(Replanner::new(setup)) as Arc<dyn Replan>);
        (0..s.start.len() as u32)
            .map(|i| self.spec(s, i).build_with(replanner.clone()))
            .collect()
    }

    /// The static facts a viewer needs (`scene.json`).
    pub fn scene(&self, s: &Scenario) -> Scene {
        let (_, targets) = positions(s);
        let robots = (0..s.start.len())
            .map(|i| match &self.planned {
                Planned::Rows(p) => SceneRobot {
                    row: Some(p.robots[i].row),
                    side: Some(p.robots[i].side),
                    target: Some(p.robots[i].target_pos),
                },
                Planned::Direct(goals) => SceneRobot {
                    row: None,
                    side: None,
                    target: Some(goals[i]),
                },
                Planned::Lattice(p) => SceneRobot {
                    row: None,
                    side: None,
                    target: Some(p.robots[i].target()),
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
            start_lines: self.rows().map(|p| p.start_lines),
        }
    }
}

/// The lattice plan of `s` with steps that allow `moves`, its paths found
/// by `paths` (the scenario's own, or `Following` and `Flow` for the
/// makespan-optimal reference).
pub fn lattice_plan(s: &Scenario, moves: Moves, paths: Paths) -> Result<LatticePlan, PlanError> {
    let (starts, _) = positions(s);
    let headings: Vec<f64> = s.start.iter().map(|p| p.theta).collect();
    plan_lattice(&LatticeInput {
        starts: &starts,
        headings: &headings,
        footprint: s.robot.footprint,
        clearance: LATTICE_CLEARANCE_M,
        turn_margin: lattice_turn_margin(s.sensors.estimator),
        targets: &s.target.cells,
        cell: s.target.cell,
        origin: s.target.origin,
        margin: s.planner.margin,
        obstacles: &[],
        exits: &[],
        ends: &[],
        cells: None,
        arc_budget: ARC_BUDGET,
        moves,
        paths,
        follow: true,
        // On a local radio the robot waited for may be out of range by the
        // time a robot comes to where it waits (before rule S, the back of
        // paper.toml's column fell out of reach at 0.6 m, and with
        // following at 0.5 m no run completed): it may look instead.
        sight: (!s.radio.global).then_some(swarmform_control::drive::guard::GUARD_RANGE_M),
    })
    .map_err(|e| PlanError {
        key: "planner.kind".into(),
        message: format!("lattice cannot plan this scenario: {e}"),
    })
}

/// The configuration every robot's controller starts from.
pub fn robot_config(s: &Scenario, id: u32) -> RobotConfig {
    RobotConfig {
        id,
        params: s.robot,
        initial: s.start[id as usize],
        estimator: s.sensors.estimator,
        alpha: s.sensors.alpha,
        noise: EkfNoise {
            gps_sigma: s.sensors.gps_sigma.max(1e-4),
            k1: s.sensors.k1,
            k2: s.sensors.k2,
            floor: 1e-8,
        },
        initial_sigma: 0.01,
        epsilon: s.epsilon,
        drive: s.planner.drive,
        radio_range: (!s.radio.global).then_some(s.radio.local_range),
        settle_fixes: s.planner.settle_fixes_for(s.sensors.estimator),
    }
}

/// Start positions and target positions of a scenario.
pub fn positions(s: &Scenario) -> (Vec<Vec2>, Vec<Vec2>) {
    let starts = s.start.iter().map(|p| p.p).collect();
    let targets = s
        .target
        .cells
        .iter()
        .map(|&c| s.target.cell_pos(c))
        .collect();
    (starts, targets)
}
