//! Stopping for a new plan (docs/lattice.md, rule R2): where a halted
//! lattice robot stops, how it gets there, and when it backs off to make
//! room for the robot ahead of it.

use super::replan::{SAME_PLACE_M, SAME_ROBOT_M, STANDING_SPEED};
use super::{direction, leg_of, LatticeRobot, PARK_TOLERANCE_FACTOR};
use crate::{Neighbour, Twist};
use swarmform_core::{LatticeCell, Reached, Vec2};

/// A robot that coasted past the point it stopped on drives back only if
/// it faces along the way back this nearly (cos 0.3 rad): it never turns
/// off its cells' line to do so.
const ALONG_AXIS_COS: f64 = 0.955;

/// How long a robot close ahead of a halted robot on its line must have
/// stood off every cell's centre before the halted robot backs off to
/// make room for it, s: time for it to drive on or back by itself.
pub const MAKE_ROOM_AFTER_S: f64 = 2.0;

/// Room kept beside the way a halted robot backs off along, and round
/// the cell it backs onto, beyond the footprints, m.
pub const MAKE_ROOM_CLEARANCE_M: f64 = 0.02;

impl LatticeRobot {
    /// The index of the path it can stop on without entering a cell it
    /// does not hold: where it stands, or, driving on through cells it
    /// holds, the first of them far enough ahead to stop on at full speed.
    pub(super) fn stop_index(&self) -> usize {
        let from = self.hold.reached() as usize;
        let path = &self.plan.path;
        let Some(dir) = path.get(from + 1).and_then(|&b| direction(path[from], b)) else {
            return from;
        };
        if self.run != Some(dir) || !self.hold.may_enter(from + 1) {
            return from;
        }
        let v = self.cfg.params.v_max;
        let stop = v * v / (2.0 * self.axis.a_stop);
        let end = self.run_end();
        (from + 1..=end)
            .find(|&k| (path[k] - self.estimate.p).dot(dir) >= stop)
            .unwrap_or(end)
    }

    /// Standing on the cell it reached, not yet reported, having followed
    /// a robot into it (H5) that it does not take for crashed, with a
    /// robot close ahead on its line that has stood off every cell's
    /// centre for [`MAKE_ROOM_AFTER_S`] (the one it followed, which must
    /// back onto the cell this robot stands on), or asked for this cell by
    /// the robot close ahead, it backs off onto the cell of its path
    /// before, behind it on the same line, where every robot it sees
    /// stands and none is near that cell or its way there: then the robot
    /// ahead can back off in turn. Returns the index it now stops on.
    pub(super) fn make_room(&mut self, now: f64, neighbours: &[Neighbour]) -> Option<usize> {
        let planner = self.rp.planner.clone()?;
        let h = self.rp.halt.as_ref()?;
        let at = h.at;
        if !self.parked || self.run.is_some() || self.rp.agree.reported() || at == 0 {
            return None;
        }
        if at != self.hold.reached() as usize {
            return None;
        }
        // It followed a robot into this cell (H5) that has not crashed:
        // that robot may need the cell back. Or a robot that stood here
        // before it asked for room: it would back off onto this cell.
        let before_here = |c: &Reached| !self.rp.failed().contains(&c.robot);
        let waits = self.plan.after.get(at).map_or(&[][..], Vec::as_slice);
        let followed = waits.iter().any(|c| c.left && before_here(c));
        let path = &self.plan.path;
        let here_cell = planner.cell_of(path[at]);
        let asked = waits
            .iter()
            .any(|c| before_here(c) && h.asked.get(&c.robot) == Some(&here_cell));
        let dir = direction(path[at - 1], path[at])?;
        if !(followed || asked)
            || Vec2::from_angle(self.estimate.theta).dot(dir).abs() < ALONG_AXIS_COS
        {
            return None;
        }
        let here = self.estimate.p;
        let cell = self.plan.cell;
        let standing_since = |p: Vec2| {
            h.standing
                .iter()
                .find(|(q, _)| q.dist(p) <= SAME_PLACE_M)
                .map(|&(_, t)| t)
        };
        let blocked_ahead = neighbours.iter().any(|n| {
            let p = here + n.rel_pos;
            let ahead = n.rel_pos.dot(dir);
            let off_cell = planner.centre(planner.cell_of(p)).dist(p) > 0.5 * SAME_ROBOT_M;
            n.rel_pos.dot(dir.perp()).abs() < 0.5 * cell
                && ahead > 0.0
                && ahead < cell - 0.5 * SAME_ROBOT_M
                && off_cell
                && n.vel.norm() < STANDING_SPEED
                && standing_since(p).is_some_and(|t| now - t >= MAKE_ROOM_AFTER_S)
        });
        // The robot that asked, standing on the next cell ahead.
        let asking_ahead = asked
            && neighbours.iter().any(|n| {
                let ahead = n.rel_pos.dot(dir);
                n.rel_pos.dot(dir.perp()).abs() < 0.5 * cell
                    && ahead > 0.0
                    && ahead < cell + 0.5 * SAME_ROBOT_M
                    && n.vel.norm() < STANDING_SPEED
            });
        let behind = path[at - 1];
        let f = self.cfg.params.footprint;
        let reach = f.beside_any_heading() + MAKE_ROOM_CLEARANCE_M;
        let clear = neighbours.iter().all(|n| {
            let p = here + n.rel_pos;
            n.vel.norm() < STANDING_SPEED
                && (n.rel_pos.dot(dir) > 0.0 || p.dist_to_segment(here, behind) >= reach)
        });
        if !(blocked_ahead || asking_ahead) {
            return None;
        }
        if !clear {
            // A robot stands on the cell behind it: that one makes room
            // first, if it followed this one there (passed down a train).
            self.ask_for_room(planner.cell_of(behind));
            return None;
        }
        let from = path[at];
        self.parked = false;
        self.run = Some(dir);
        self.axis.reset();
        if let Some(h) = &mut self.rp.halt {
            h.at = at - 1;
            h.left = Some(from);
        }
        Some(at - 1)
    }

    /// Asks the robot standing on `cell`, behind it, for room, once per
    /// cell: its HALTED, not stopped, with `room` and the cell, repeated
    /// while it lives.
    fn ask_for_room(&mut self, cell: LatticeCell) {
        let Some(h) = &mut self.rp.halt else {
            return;
        };
        if h.asks == Some(cell) {
            return;
        }
        h.asks = Some(cell);
        self.announce_halt(Some(cell));
    }

    /// Drives to `path[at]` and stops there (or, standing, stands). A robot
    /// ahead on its line that it cannot pass (one that crashed between two
    /// cells, or the robot in front of it behind such a one) sends it back
    /// to the cell it reached, keeping [`super::FOLLOW_GAP_M`] from
    /// whoever is behind it, so that the last of a train backs off first.
    pub(super) fn stop_on(&mut self, mut at: usize, neighbours: &[Neighbour]) -> Twist {
        let tol = PARK_TOLERANCE_FACTOR * self.cfg.epsilon;
        if self.parked {
            // Parked as it passed the point it stops on, it may coast on
            // past it: then it drives back along the axis it faces.
            let off = self.estimate.p - self.plan.path[at];
            if off.norm() <= 2.0 * tol {
                return Twist::default();
            }
            let axis = if off.x.abs() >= off.y.abs() {
                Vec2::new(off.x.signum(), 0.0)
            } else {
                Vec2::new(0.0, off.y.signum())
            };
            if Vec2::from_angle(self.estimate.theta).dot(axis).abs() < ALONG_AXIS_COS {
                return Twist::default();
            }
            self.parked = false;
            self.run = Some(axis);
            self.axis.reset();
        }
        let reached = self.hold.reached() as usize;
        if let Some(run) = self.run {
            let ahead = (self.plan.path[at] - self.estimate.p).dot(run);
            let room = self.goal(self.plan.path[at], run, neighbours) - self.estimate.p;
            if at > reached && room.dot(run) < ahead - tol {
                // Blocked ahead: back to the cell it reached once the way
                // back is clear; until then (a robot that followed it in
                // stands there) it waits for either way to clear.
                let back = (self.plan.path[reached] - self.estimate.p).dot(-run);
                let room_back = (self.goal(self.plan.path[reached], -run, neighbours)
                    - self.estimate.p)
                    .dot(-run);
                if room_back < back - tol {
                    // Blocked both ways: the robot on the cell behind
                    // followed it there, and makes room if it can.
                    if let Some(planner) = self.rp.planner.clone() {
                        self.ask_for_room(planner.cell_of(self.plan.path[reached]));
                    }
                    return Twist::default();
                }
                at = reached;
                self.axis.reset();
                if let Some(h) = &mut self.rp.halt {
                    h.at = reached;
                }
            }
        }
        let (cmd, arrived) = match self.run {
            Some(run) => {
                let end = self.plan.path[at];
                let way = if (end - self.estimate.p).dot(run) >= 0.0 {
                    run
                } else {
                    -run
                };
                let goal = self.goal(end, way, neighbours);
                self.axis
                    .command_along(self.estimate, goal, leg_of(run), tol)
            }
            None => self.axis.command(self.estimate, self.plan.path[reached]),
        };
        let there = (self.plan.path[at] - self.estimate.p).norm() <= 2.0 * tol;
        if arrived && !there {
            // Stopped short behind a robot: wait for it to back off.
            return Twist::default();
        }
        // (Backing off for a robot behind it, it stops short of the cell
        // it reached.)
        if arrived && reached >= at {
            self.parked = true;
            self.run = None;
            self.axis.reset();
            return Twist::default();
        }
        cmd
    }
}
