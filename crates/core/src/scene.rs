//! What a run's output folder says about the scene (`scene.json`): the
//! static facts a viewer needs besides trajectories and events.

use crate::geom::Vec2;
use crate::message::Side;
use crate::robot::Footprint;
use serde::{Deserialize, Serialize};

/// One robot's static facts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneRobot {
    /// Row (1-based), for the rows planner.
    pub row: Option<u32>,
    /// Side its row fills from, for the rows planner.
    pub side: Option<Side>,
    /// Its target, m.
    pub target: Option<Vec2>,
}

/// The scene of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Scenario name.
    pub name: String,
    /// Planner kind.
    pub planner: String,
    /// Simulation step, s.
    pub dt: f64,
    /// Lattice cell of the target, m.
    pub cell: f64,
    /// Robot footprint.
    pub footprint: Footprint,
    /// Target cell centres, m.
    pub targets: Vec<Vec2>,
    /// Per robot, by id.
    pub robots: Vec<SceneRobot>,
    /// The paper's starting lines x (RIGHT, LEFT), for the rows planner, m.
    pub start_lines: Option<[f64; 2]>,
}
