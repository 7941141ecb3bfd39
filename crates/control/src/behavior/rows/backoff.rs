//! Settling rule 8 (ours, `docs/protocol.md`): backing off to try again.
//!
//! On its final approach a robot drives its target's line steering onto
//! it, but its lane can run 2 to 4 cm off the line (with the complementary
//! filter, from dead reckoning's heading, which rule 9 corrects only as
//! far as the track tells) toward a robot parked on the next one, itself
//! off its line. Passing it 0.19 m apart the footprints would touch; the
//! proximity guard holds it there, and once held it can neither drive on
//! nor turn beside that robot. So a robot the guard has held on its final
//! approach for [`BACK_OFF_AFTER_S`], for robots standing beside its way
//! alone, none in its lane (standing, it now knows where it is from every
//! fix since it stopped)
//! backs straight off along its way by [`BACK_OFF_M`], steering onto its
//! target's line as it goes and never turning on the spot, and then
//! approaches again from there, at most [`BACK_OFF_MAX`] times. It backs
//! off only with the way behind it clear, and stops dead, not turning,
//! should the guard hold it on the way back.

use super::{axis_within, Leg, RowRobot};
use crate::behavior::STANDING_SPEED;
use crate::drive::guard::{guard, GUARD_AHEAD_M, GUARD_HALF_WIDTH_M};
use crate::drive::AxisAligned;
use crate::{Neighbour, Twist};
use swarmform_core::{Pose, Vec2};

/// A robot the guard holds this long on its final approach backs off, s
/// (ours): long enough to stand for 30 fixes.
pub const BACK_OFF_AFTER_S: f64 = 3.0;

/// How far it backs off along its way, m (ours): the robot it was held by
/// stands at most 0.19 m ahead (the guard's reach), so it is then out of
/// the way behind, and steering on the way back brings it onto its line
/// (0.15 m at the controller's largest steering angle, 0.35 rad, is 5 cm
/// across).
pub const BACK_OFF_M: f64 = 0.15;

/// Back-offs on one final approach at most (ours); after them the guard's
/// give-up applies as before.
pub const BACK_OFF_MAX: u32 = 2;

/// A back-off under way: the point it backs to, the leg it drives, and a
/// controller that never pivots on the spot.
#[derive(Debug, Clone)]
pub(super) struct Backing {
    to: Vec2,
    leg: Leg,
    axis: AxisAligned,
}

/// A robot in the guard's corridor this far or farther across the way is
/// beside it, on the next line, not in its lane, m (ours): the lines are
/// a cell (0.25 m) apart, the corridor's half-width 0.2 m.
pub const BESIDE_M: f64 = 0.15;

/// Whether what the guard holds the robot for, driving `cmd`, is only
/// robots standing beside its way (on the next line), none in its lane.
pub(super) fn held_beside(pose: Pose, cmd: Twist, neighbours: &[Neighbour]) -> bool {
    if cmd.v == 0.0 {
        return false;
    }
    let dir = Vec2::from_angle(pose.theta) * cmd.v.signum();
    let mut beside = false;
    for n in neighbours {
        let along = n.rel_pos.dot(dir);
        let across = n.rel_pos.cross(dir).abs();
        if along <= 0.0 || along >= GUARD_AHEAD_M || across >= GUARD_HALF_WIDTH_M {
            continue;
        }
        if across < BESIDE_M || n.vel.norm() > STANDING_SPEED {
            return false;
        }
        beside = true;
    }
    beside
}

/// Whether the way straight back is clear of `neighbours` for a back-off
/// and the guard's distance beyond it.
pub(super) fn rear_clear(pose: Pose, neighbours: &[Neighbour]) -> bool {
    let back = Twist { v: -1.0, w: 0.0 };
    !guard(pose, back, neighbours, GUARD_AHEAD_M + BACK_OFF_M).1
}

impl RowRobot {
    /// The command while backing off on the final approach, or `None` to
    /// approach as usual.
    pub(super) fn back_off(&mut self, now: f64) -> Option<Twist> {
        if !self.loc.settling() {
            return None;
        }
        if self.backing.is_none() {
            if self.backoffs >= BACK_OFF_MAX
                || !self.held_beside
                || self.watchdog.held_for(now) < BACK_OFF_AFTER_S
                || !self.rear_clear
            {
                return None;
            }
            let (p, t) = (self.estimate.p, self.target_pos);
            let err = t - p;
            let (leg, to) = if err.x.abs() >= err.y.abs() {
                (Leg::X, Vec2::new(p.x - BACK_OFF_M * err.x.signum(), t.y))
            } else {
                (Leg::Y, Vec2::new(t.x, p.y - BACK_OFF_M * err.y.signum()))
            };
            let mut axis = axis_within(&self.cfg, 1.0, self.plan.cell);
            axis.no_pivot = true;
            self.backing = Some(Backing { to, leg, axis });
            self.backoffs += 1;
        }
        let b = self.backing.as_mut()?;
        let (c, done) = b
            .axis
            .command_along(self.estimate, b.to, b.leg, 0.1 * self.cfg.epsilon);
        if done {
            self.backing = None;
            self.axis.reset();
            return None;
        }
        Some(c)
    }
}
