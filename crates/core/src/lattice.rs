//! What the lattice planner hands each robot: the cells it passes through,
//! in order, and for each cell which other robots must have moved on
//! before it may enter (the plan's order, kept without a shared clock).

use crate::geom::Vec2;
use crate::message::RobotId;
use serde::{Deserialize, Serialize};

/// "Robot `robot` has reached cell `index` of its own path" (with
/// `turned`, "has turned there toward its next leg, or gone on"; with
/// `left`, "has left it, driving straight on toward the next"): the only
/// facts the holding protocol ever waits for. Reaching cell `index` means
/// it has left every cell before it. Of one robot's facts, reaching an
/// index comes before turning there, turning before leaving, and leaving
/// before reaching the next index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reached {
    /// The robot waited for.
    pub robot: RobotId,
    /// Index into that robot's own path.
    pub index: u32,
    /// Also turned on the spot there (it will not turn there again).
    #[serde(default)]
    pub turned: bool,
    /// Also left it, driving straight on (only ever waited for by a robot
    /// that enters the cell behind it along the same line).
    #[serde(default)]
    pub left: bool,
}

impl Reached {
    /// How far along its path this fact puts the robot: reaching an index,
    /// then turning there, then leaving it.
    pub fn progress(&self) -> (u32, Stage) {
        (self.index, Stage::of(self.turned, self.left))
    }
}

/// How far a robot has got at the index it has reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Reached it.
    Reached = 0,
    /// Turned on the spot there toward its next leg (or needed no turn).
    Turned = 1,
    /// Left it, driving straight on toward the next index.
    Left = 2,
}

impl Stage {
    /// The stage that the flags of a [`Reached`] name.
    pub fn of(turned: bool, left: bool) -> Stage {
        if left {
            Stage::Left
        } else if turned {
            Stage::Turned
        } else {
            Stage::Reached
        }
    }
}

/// One robot's part of a lattice plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeAssignment {
    /// Where it goes, in order: `path[0]` is where it was deployed, every
    /// later point the centre of a lattice cell, each a neighbour of the
    /// one before it (the first step, onto the lattice, excepted), m.
    pub path: Vec<Vec2>,
    /// `after[k]`: what must be true before the robot enters `path[k]`
    /// (empty for `k = 0`). Each entry names a robot that occupies the
    /// cell before this one does and the index at which it has left it.
    pub after: Vec<Vec<Reached>>,
    /// `turn_after[k]`: what must be true before the robot turns on the
    /// spot at `path[k]` to face along the leg to `path[k + 1]` (empty
    /// wherever its neighbours stand a cell or more away).
    pub turn_after: Vec<Vec<Reached>>,
    /// Lattice spacing, m.
    pub cell: f64,
    /// Robots in the plan (0, as in a plan written before this field:
    /// taken as a swarm small enough not to stretch the repeats). A robot
    /// repeats its news less often in a larger swarm, so that the swarm's
    /// repeats stay at the paper's load.
    #[serde(default)]
    pub swarm: u32,
    /// Waits it may also find met by looking (rule S, ours; planned only
    /// for a local radio, where the robot waited for may have driven out
    /// of radio range before this one came near enough to hear it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seen: Vec<Sighting>,
}

impl LatticeAssignment {
    /// Where the robot ends: its target, m.
    pub fn target(&self) -> Vec2 {
        self.path.last().copied().unwrap_or(Vec2::ZERO)
    }
}

/// A wait the robot may find met with its range sensor (rule S, ours):
/// standing where it waits, it knows how far the robot waited for has got
/// at least (by news, or by its own entries: `implied`), so if its range
/// sensor sees no robot along that robot's way from there to the end of
/// `route`, that robot has got as far as the wait asks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sighting {
    /// The index of the cell whose entry waits for `wait` (with `turn`,
    /// the index of the cell where turning on the spot waits for it).
    pub at: u32,
    /// A wait of `turn_after`, not of `after`.
    #[serde(default)]
    pub turn: bool,
    /// The wait it meets: a robot reaching an index, or turning there or
    /// leaving it.
    pub wait: Reached,
    /// The index the robot's own entries imply the one waited for has
    /// reached (0 where they imply nothing: every robot has reached the
    /// start of its path).
    pub implied: u32,
    /// The index, on the path of the robot waited for, of `route[0]`.
    pub from: u32,
    /// The way of the robot waited for, within the range sensor's reach of
    /// where this robot waits: its path from `from` on, ending where
    /// looking stops (a few centimetres short of the cell it is waited for
    /// to reach, or past the one it is waited for to leave), m.
    pub route: Vec<Vec2>,
}

/// A lattice cell, by column and row.
pub type LatticeCell = (i32, i32);

/// What a halted swarm re-plans from (ours, re-planning around crashed
/// robots): every robot that takes part, by id, on the cell it stands on
/// or where it stopped on its way onto the lattice, and where robots were
/// seen that take no part. Every robot that takes part builds the same
/// request from the same messages, so all of them get the same plan.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ReplanRequest {
    /// The robots to plan for, sorted by id.
    pub robots: Vec<ReplanRobot>,
    /// Where robots that will not move again were seen, mm, sorted: the
    /// planner keeps every robot clear of them.
    pub others: Vec<(i32, i32)>,
    /// Legs along an axis that robots that will not move again were last
    /// heard to face along, each from the point of its path it turned at
    /// or left to the next, mm, sorted: a robot seen on one, short of its
    /// end, faces along it, for it turns only at the points of its path.
    pub driving: Vec<((i32, i32), (i32, i32))>,
}

/// One robot a re-plan is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ReplanRobot {
    /// The robot.
    pub robot: RobotId,
    /// The cell it stands on (off the lattice: the nearest).
    pub cell: LatticeCell,
    /// Off the lattice, still on its way onto it: where it stands, mm,
    /// and its heading, mrad (HALTED's `pose`).
    pub pose: Option<[i32; 3]>,
    /// On its cell: its heading, mrad (HALTED's `facing`), where known.
    pub facing: Option<i32>,
}

impl ReplanRobot {
    /// Where it stands, m: its pose, or its cell's centre.
    pub fn at(&self, centre: impl Fn(LatticeCell) -> Vec2) -> Vec2 {
        match self.pose {
            Some([x, y, _]) => metres((x, y)),
            None => centre(self.cell),
        }
    }
}

/// A position to the millimetre, as HALTED and a [`ReplanRequest`] carry it.
pub fn millimetres(p: Vec2) -> (i32, i32) {
    ((p.x * 1e3).round() as i32, (p.y * 1e3).round() as i32)
}

/// A position HALTED or a [`ReplanRequest`] carries, m.
pub fn metres((x, y): (i32, i32)) -> Vec2 {
    Vec2::new(f64::from(x), f64::from(y)) * 1e-3
}

/// The planner a lattice robot calls to re-plan (ours). It lives outside
/// the robot's controller crate, which knows no planner: whoever builds
/// the robot hands one in. A pure function of the request: every robot
/// that asks the same gets the same.
pub trait Replan: Send + Sync + std::fmt::Debug {
    /// The lattice cell whose centre is nearest `p`, m.
    fn cell_of(&self, p: Vec2) -> LatticeCell;
    /// The centre of a cell, m.
    fn centre(&self, c: LatticeCell) -> Vec2;
    /// A plan for the request's robots onto the targets not blocked, in
    /// the request's order, or why there is none.
    fn replan(
        &self,
        request: &ReplanRequest,
    ) -> Result<std::sync::Arc<Vec<LatticeAssignment>>, String>;
    /// `robot`'s path in the first plan, m (empty where there is none): a
    /// robot's own share of the plan holds only its own.
    fn first_path(&self, robot: RobotId) -> Vec<Vec2>;
}
