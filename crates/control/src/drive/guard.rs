//! The proximity guard (ours): a last line of defence under any behaviour.
//!
//! A robot that would drive into a robot its range sensor sees straight
//! ahead (in the direction it is about to move) is held still until the way
//! is clear. It is what a real robot's bumper or lidar stop does, and it is
//! what keeps a robot from running into a robot that died on its route
//! before the failure detector has declared it dead. Turning in place is
//! never held: the protocol's lattice leaves room for it.

use crate::{Neighbour, Twist};
use swarmform_core::{Pose, Vec2};

/// A robot ahead closer than this along the direction of travel holds the
/// robot, m. Two aligned Burgers touch at 0.138 m; a robot stopping on its
/// target stands 0.25 m from the next one, which must not hold it.
pub const GUARD_AHEAD_M: f64 = 0.19;

/// On route legs a robot never needs to come closer to another than a
/// lattice cell, and the robot ahead may have to turn in place at a corner,
/// or both may turn to step aside onto a detour: two Burgers turning side
/// by side need 0.225 m, and a held robot stops up to 3 cm inside the
/// threshold (braking, heading error), so it is held this far back, m.
pub const GUARD_AHEAD_ROUTE_M: f64 = 0.30;

/// Half-width of the corridor ahead, m: the Burger is 0.178 m wide; robots
/// on the next line stand 0.25 m to the side and do not hold it.
pub const GUARD_HALF_WIDTH_M: f64 = 0.2;

/// Range the guard needs from the range sensor, m.
pub const GUARD_RANGE_M: f64 = 0.5;

/// `cmd` with its forward speed zeroed if a neighbour is in the way, closer
/// than `ahead` along the direction of travel; the flag says whether it was.
pub fn guard(pose: Pose, cmd: Twist, neighbours: &[Neighbour], ahead: f64) -> (Twist, bool) {
    if cmd.v == 0.0 {
        return (cmd, false);
    }
    let dir = Vec2::from_angle(pose.theta) * cmd.v.signum();
    let in_way = neighbours.iter().any(|n| {
        let along = n.rel_pos.dot(dir);
        along > 0.0 && along < ahead && n.rel_pos.cross(dir).abs() < GUARD_HALF_WIDTH_M
    });
    if in_way {
        (Twist { v: 0.0, w: cmd.w }, true)
    } else {
        (cmd, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64) -> Neighbour {
        Neighbour {
            rel_pos: Vec2::new(x, y),
            vel: Vec2::ZERO,
        }
    }

    #[test]
    fn holds_only_for_a_robot_ahead_in_the_corridor() {
        let pose = Pose::new(0.0, 0.0, 0.0);
        let fwd = Twist { v: 0.2, w: 0.1 };
        assert!(guard(pose, fwd, &[at(0.15, 0.0)], GUARD_AHEAD_M).1);
        assert_eq!(
            guard(pose, fwd, &[at(0.15, 0.0)], GUARD_AHEAD_M).0,
            Twist { v: 0.0, w: 0.1 }
        );
        // Behind, beside on the next line, or far enough ahead: no hold.
        assert!(!guard(pose, fwd, &[at(-0.15, 0.0)], GUARD_AHEAD_M).1);
        assert!(!guard(pose, fwd, &[at(0.1, 0.25)], GUARD_AHEAD_M).1);
        assert!(!guard(pose, fwd, &[at(0.25, 0.0)], GUARD_AHEAD_M).1);
        assert!(guard(pose, fwd, &[at(0.25, 0.0)], GUARD_AHEAD_ROUTE_M).1);
        // Backing up toward it holds.
        assert!(
            guard(
                pose,
                Twist { v: -0.1, w: 0.0 },
                &[at(-0.15, 0.02)],
                GUARD_AHEAD_M
            )
            .1
        );
        // Turning in place is never held.
        assert!(
            !guard(
                pose,
                Twist { v: 0.0, w: 1.0 },
                &[at(0.1, 0.0)],
                GUARD_AHEAD_M
            )
            .1
        );
    }
}
