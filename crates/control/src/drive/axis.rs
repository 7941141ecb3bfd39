//! The paper's axis-aligned go-to-point controller.

use crate::Twist;
use swarmform_core::{wrap_angle, Pose, RobotParams, Vec2};

/// Which axis a leg of the route runs along.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leg {
    /// Along y.
    Y,
    /// Along x.
    X,
}

/// Which axis to drive first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisOrder {
    /// The paper's order: Y first, then X.
    YThenX,
    /// X first, then Y.
    XThenY,
}

/// Turn to the axis, drive along it; Y first, then X (the paper's
/// "axis-aligned controller"). Arrives when the estimate is within
/// `epsilon` of the goal.
///
/// Choices of ours where the paper is silent: a leg ends when its own axis
/// error is under half of epsilon, and the robot arrives when both are, so
/// it stops within `epsilon / sqrt(2)` of the goal's centre; the robot faces whichever of the two headings
/// along the axis is closer and drives forward or backward, so a small
/// correction never costs a half turn; speed follows
/// `min(v_max, k_v d, sqrt(2 a d))` to stop without overshoot, and the turn
/// rate follows the same profile in angle; a heading error over
/// `turn_in_place` stops the robot to turn on the spot.
#[derive(Debug, Clone)]
pub struct AxisAligned {
    leg: Leg,
    forward: Option<bool>,
    line: Option<f64>,
    order: AxisOrder,
    /// Squaring up on arrival, until aligned (see `square_up`).
    squaring: bool,
    /// Goal tolerance, m.
    pub epsilon: f64,
    /// Max linear speed, m/s.
    pub v_max: f64,
    /// Max angular speed, rad/s.
    pub w_max: f64,
    /// Deceleration used for the stopping profile, m/s^2.
    pub a_stop: f64,
    /// Angular deceleration used for the turning profile, rad/s^2.
    pub alpha_stop: f64,
    /// Proportional gain on distance, 1/s.
    pub k_v: f64,
    /// Proportional gain on heading error, 1/s.
    pub k_w: f64,
    /// Heading error above which the robot turns in place, rad.
    pub turn_in_place: f64,
    /// Arrive only facing along an axis (ours, with settling): a robot
    /// that stops mid-turn stands diagonally, corners out toward its
    /// neighbours on the lattice. Arriving more than this far off the
    /// nearest axis (rad), it first turns onto it, to within 0.05 rad;
    /// `None` never does.
    pub square_up: Option<f64>,
    /// Steer back onto the line as if aiming this far ahead, m (ours, for
    /// lattice moves between close neighbours); `None` aims at the goal's
    /// distance along the leg (at least 0.1 m), as the paper's robots do.
    pub lookahead: Option<f64>,
    /// With `lookahead` `None`, aim at most this far ahead, m (ours):
    /// `None` aims at the goal's distance however far it is.
    pub lookahead_cap: Option<f64>,
    /// Largest heading offset used to steer back onto the leg's line, rad.
    pub max_steer: f64,
    /// Never turn on the spot while driving a leg (ours, for lattice
    /// moves): a heading error up to [`NO_PIVOT_WITHIN`] is turned away by
    /// at most nine tenths of `turn_in_place` at a time, so the robot
    /// steers in an arc instead of stopping to pivot.
    pub no_pivot: bool,
}

impl AxisAligned {
    /// A controller within the robot's limits, with tolerance `epsilon` (m).
    pub fn new(params: &RobotParams, epsilon: f64, order: AxisOrder) -> Self {
        AxisAligned {
            leg: first_leg(order),
            forward: None,
            line: None,
            order,
            squaring: false,
            epsilon,
            v_max: params.v_max,
            w_max: params.w_max,
            a_stop: 0.5 * params.a_max,
            alpha_stop: 0.5 * params.alpha_max,
            k_v: 1.5,
            k_w: 4.0,
            turn_in_place: 0.15,
            square_up: None,
            lookahead: None,
            lookahead_cap: None,
            max_steer: MAX_STEER,
            no_pivot: false,
        }
    }

    /// Starts a new route (the next call drives the first leg again).
    pub fn reset(&mut self) {
        self.leg = first_leg(self.order);
        self.forward = None;
        self.line = None;
        self.squaring = false;
    }

    /// The leg being driven.
    pub fn leg(&self) -> Leg {
        self.leg
    }

    /// One control step toward `goal` from the estimate `pose`. Returns the
    /// command and whether the robot has arrived (then the command is zero).
    pub fn command(&mut self, pose: Pose, goal: Vec2) -> (Twist, bool) {
        let err = goal - pose.p;
        let tol = 0.5 * self.epsilon;
        // Aim for the centre: arrival needs both axes within half of epsilon
        // (so within epsilon / sqrt 2 overall), not merely entering the
        // epsilon disk, which would park every robot on the disk's rim.
        if err.x.abs() <= tol && err.y.abs() <= tol {
            if let Some((c, false)) = self.squared(pose) {
                return (c, false);
            }
            self.reset();
            return (Twist::default(), true);
        }
        // At most two leg switches: from a finished leg to the other one, and
        // back when noise has pushed the first axis out of tolerance.
        for _ in 0..2 {
            let along = match self.leg {
                Leg::Y => err.y,
                Leg::X => err.x,
            };
            if along.abs() > tol {
                return (self.drive_leg(pose, err), false);
            }
            self.forward = None;
            self.line = None;
            self.leg = match self.leg {
                Leg::Y => Leg::X,
                Leg::X => Leg::Y,
            };
        }
        if let Some((c, false)) = self.squared(pose) {
            return (c, false);
        }
        (Twist::default(), true)
    }

    /// One control step of a single leg along `leg`'s axis toward `goal`,
    /// steering onto the axis line through `goal` on the way (for moves
    /// between lattice cells, whose cross error is a small fraction of a
    /// cell). Arrives when the error along the axis is within `within`
    /// (m), whatever the error across it; never turns to the other axis.
    pub fn command_along(
        &mut self,
        pose: Pose,
        goal: Vec2,
        leg: Leg,
        within: f64,
    ) -> (Twist, bool) {
        let err = goal - pose.p;
        let (axis, along) = match leg {
            Leg::Y => (Vec2::new(0.0, 1.0), err.y),
            Leg::X => (Vec2::new(1.0, 0.0), err.x),
        };
        if along.abs() <= within {
            self.reset();
            return (Twist::default(), true);
        }
        if self.leg != leg {
            self.leg = leg;
            self.forward = None;
        }
        self.line = Some(axis.perp().dot(goal));
        (self.drive_leg(pose, err), false)
    }

    /// One control step straight along the way the robot faces, forward
    /// or backward, without turning, toward the point of that line nearest
    /// `goal`. Arrives when that point is within `within` (m).
    pub fn straight(&self, pose: Pose, goal: Vec2, within: f64) -> (Twist, bool) {
        let (s, c) = pose.theta.sin_cos();
        let along = Vec2::new(c, s).dot(goal - pose.p);
        let d = along.abs();
        if d <= within {
            return (Twist::default(), true);
        }
        let speed = self
            .v_max
            .min(self.k_v * d)
            .min((2.0 * self.a_stop * d).sqrt());
        (
            Twist {
                v: speed.copysign(along),
                w: 0.0,
            },
            false,
        )
    }

    /// With `square_up`, arriving: the turn onto the nearest axis and
    /// whether it is done, once the heading is off it by more than the
    /// threshold (and until it is within 0.05 rad).
    fn squared(&mut self, pose: Pose) -> Option<(Twist, bool)> {
        let beyond = self.square_up?;
        let leg = self.nearest_leg(pose);
        if !self.squaring && self.align_within(pose, leg, beyond).1 {
            return None;
        }
        let (c, aligned) = self.align(pose, leg);
        self.squaring = !aligned;
        Some((c, aligned))
    }

    /// The axis the robot faces most nearly along.
    fn nearest_leg(&self, pose: Pose) -> Leg {
        let (s, c) = pose.theta.sin_cos();
        if c.abs() >= s.abs() {
            Leg::X
        } else {
            Leg::Y
        }
    }

    /// Turns in place to face along `leg`'s axis (either direction, the
    /// closer one). Returns the command and whether the robot is aligned
    /// within 0.05 rad (then the command is zero).
    pub fn align(&self, pose: Pose, leg: Leg) -> (Twist, bool) {
        self.align_within(pose, leg, 0.05)
    }

    /// [`AxisAligned::align`] with the tolerance `within`, rad.
    pub fn align_within(&self, pose: Pose, leg: Leg, within: f64) -> (Twist, bool) {
        let axis = match leg {
            Leg::Y => std::f64::consts::FRAC_PI_2,
            Leg::X => 0.0,
        };
        let e_fwd = wrap_angle(axis - pose.theta);
        let e_back = wrap_angle(axis + std::f64::consts::PI - pose.theta);
        let err = if e_fwd.abs() <= e_back.abs() {
            e_fwd
        } else {
            e_back
        };
        if err.abs() < within {
            return (Twist::default(), true);
        }
        let e = err.abs();
        let w = err.signum()
            * self
                .w_max
                .min(self.k_w * e)
                .min((2.0 * self.alpha_stop * e).sqrt());
        (Twist { v: 0.0, w }, false)
    }

    fn drive_leg(&mut self, pose: Pose, err: Vec2) -> Twist {
        let (axis, along) = match self.leg {
            Leg::Y => (Vec2::new(0.0, 1.0), err.y),
            Leg::X => (Vec2::new(1.0, 0.0), err.x),
        };
        // Steer back onto the line through the goal while driving along the
        // axis, so the leg ends with little error across it and no 90 degree
        // turn is needed to correct it among parked neighbours.
        // The line is the goal's when the other axis is already done, else
        // the one the leg started on: a first leg stays axis-aligned.
        let tol = 0.5 * self.epsilon;
        let goal = pose.p + err;
        let line = *self.line.get_or_insert_with(|| {
            let cross = axis.perp().dot(err);
            if cross.abs() <= tol {
                axis.perp().dot(goal)
            } else {
                axis.perp().dot(pose.p)
            }
        });
        let straight = axis * along.signum();
        let ahead = self.lookahead.unwrap_or_else(|| {
            let a = along.abs().max(0.1);
            self.lookahead_cap.map_or(a, |c| a.min(c))
        });
        let aim = straight * ahead + axis.perp() * (line - axis.perp().dot(pose.p));
        let steer =
            wrap_angle(aim.angle() - straight.angle()).clamp(-self.max_steer, self.max_steer);
        let motion_angle = straight.angle() + steer;
        // Forward or backward, chosen once per leg so that a heading half way
        // between the two never makes the robot dither.
        let forward = *self.forward.get_or_insert_with(|| {
            wrap_angle(motion_angle - pose.theta).abs() <= std::f64::consts::FRAC_PI_2 + 0.1
        });
        let desired = if forward {
            motion_angle
        } else {
            motion_angle + std::f64::consts::PI
        };
        let mut heading_err = wrap_angle(desired - pose.theta);
        // A heading far off the leg (not one a leg starts with after its
        // turn on the spot) still pivots.
        if self.no_pivot && heading_err.abs() <= NO_PIVOT_WITHIN {
            let most = 0.9 * self.turn_in_place;
            heading_err = heading_err.clamp(-most, most);
        }
        // The same stopping profile for turning: without it the turn rate
        // cannot fall to zero in time under the angular acceleration limit,
        // and the robot swings back and forth across the axis.
        let e = heading_err.abs();
        let w = heading_err.signum()
            * self
                .w_max
                .min(self.k_w * e)
                .min((2.0 * self.alpha_stop * e).sqrt());
        if e > self.turn_in_place {
            return Twist { v: 0.0, w };
        }
        let d = along.abs();
        let speed = self
            .v_max
            .min(self.k_v * d)
            .min((2.0 * self.a_stop * d).sqrt());
        Twist {
            v: if forward { speed } else { -speed },
            w,
        }
    }
}

/// With `no_pivot`, the largest heading error steered out in an arc, rad:
/// more than a leg starts with (its turn on the spot plus the steering
/// toward the line, [`MAX_STEER`]).
pub const NO_PIVOT_WITHIN: f64 = 0.5;

/// Largest heading offset used to steer back onto the leg's line, rad,
/// by default.
pub const MAX_STEER: f64 = 0.35;

fn first_leg(order: AxisOrder) -> Leg {
    match order {
        AxisOrder::YThenX => Leg::Y,
        AxisOrder::XThenY => Leg::X,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drives a perfect unicycle (no noise, no acceleration limit) with the
    /// controller; returns the final pose and the path's points.
    fn drive(start: Pose, goal: Vec2) -> (Pose, Vec<Vec2>) {
        let p = RobotParams::turtlebot3_burger();
        let mut c = AxisAligned::new(&p, 0.05, AxisOrder::YThenX);
        let mut pose = start;
        let mut path = vec![pose.p];
        for _ in 0..20_000 {
            let (t, done) = c.command(pose, goal);
            if done {
                return (pose, path);
            }
            assert!(t.v.abs() <= p.v_max + 1e-12 && t.w.abs() <= p.w_max + 1e-12);
            pose = pose.advanced(t.v * 0.02, t.w * 0.02);
            path.push(pose.p);
        }
        panic!("did not arrive: {pose:?}");
    }

    #[test]
    fn arrives_within_epsilon_y_first() {
        let goal = Vec2::new(1.0, 2.0);
        let (pose, path) = drive(Pose::new(0.0, 0.0, 0.3), goal);
        assert!(pose.p.dist(goal) <= 0.05);
        // Y first: x stays near 0 until y is near 2.
        let turn = path.iter().position(|q| q.x > 0.1).unwrap();
        assert!(path[turn].y > 1.95, "{:?}", path[turn]);
    }

    #[test]
    fn small_correction_drives_backward_without_half_turn() {
        let (pose, path) = drive(Pose::new(0.0, 0.0, 0.0), Vec2::new(-0.3, 0.0));
        assert!(pose.p.dist(Vec2::new(-0.3, 0.0)) <= 0.05);
        assert!(pose.theta.abs() < 0.2, "turned around: {}", pose.theta);
        assert!(path.iter().all(|q| q.y.abs() < 0.01));
    }

    /// The widest a robot strays from its line over a 4 m leg along x when
    /// the heading it believes is 0.05 rad off the true one (dead
    /// reckoning's heading, which the complementary filter never
    /// corrects), seen from its true position.
    fn stray(cap: Option<f64>) -> f64 {
        let p = RobotParams::turtlebot3_burger();
        let mut c = AxisAligned::new(&p, 0.1, AxisOrder::XThenY);
        c.lookahead_cap = cap;
        let bias = 0.05;
        let goal = Vec2::new(4.0, 0.0);
        let mut pose = Pose::new(0.0, 0.0, bias);
        let mut widest: f64 = 0.0;
        for _ in 0..20_000 {
            let seen = Pose::new(pose.p.x, pose.p.y, pose.theta - bias);
            let (t, done) = c.command(seen, goal);
            if done {
                return widest;
            }
            pose = pose.advanced(t.v * 0.02, t.w * 0.02);
            widest = widest.max(pose.p.y.abs());
        }
        panic!("did not arrive: {pose:?}");
    }

    #[test]
    fn a_capped_lookahead_holds_the_line_against_a_heading_bias() {
        let (paper, capped) = (stray(None), stray(Some(0.25)));
        assert!(paper > 0.04, "aiming at the goal: {paper}");
        assert!(capped < 0.02, "aiming a cell ahead: {capped}");
    }

    #[test]
    fn straight_drives_along_the_heading_without_turning() {
        let p = RobotParams::turtlebot3_burger();
        let c = AxisAligned::new(&p, 0.05, AxisOrder::YThenX);
        // Facing 0.1 rad off x, 4 cm short of the goal along x and 1 cm
        // beside it: it drives forward, never turns, and stops where the
        // goal is abreast, within 5 mm.
        let goal = Vec2::new(0.04, 0.01);
        let mut pose = Pose::new(0.0, 0.0, 0.1);
        for _ in 0..1_000 {
            let (t, done) = c.straight(pose, goal, 0.005);
            if done {
                break;
            }
            assert_eq!(t.w, 0.0);
            assert!(t.v > 0.0 && t.v <= p.v_max);
            pose = pose.advanced(t.v * 0.02, 0.0);
        }
        assert!((pose.theta - 0.1).abs() < 1e-12, "{}", pose.theta);
        let along = Vec2::from_angle(0.1).dot(goal - pose.p);
        assert!(along.abs() <= 0.005, "{along}");
        // Past the goal it backs up.
        let (t, _) = c.straight(Pose::new(0.1, 0.0, 0.0), goal, 0.005);
        assert!(t.v < 0.0 && t.w == 0.0);
    }

    #[test]
    fn squares_up_on_arrival_only_when_far_off_an_axis() {
        let p = RobotParams::turtlebot3_burger();
        let mut c = AxisAligned::new(&p, 0.05, AxisOrder::YThenX);
        c.square_up = Some(0.25);
        let goal = Vec2::ZERO;
        // Standing on the goal 0.2 rad off x: it has arrived.
        assert!(c.command(Pose::new(0.0, 0.0, 0.2), goal).1);
        // 0.5 rad off: it turns back onto x, to within 0.05 rad, and
        // only then arrives.
        let mut pose = Pose::new(0.0, 0.0, 0.5);
        let mut steps = 0;
        loop {
            let (t, done) = c.command(pose, goal);
            if done {
                break;
            }
            assert_eq!(t.v, 0.0);
            pose = pose.advanced(0.0, t.w * 0.02);
            steps += 1;
            assert!(steps < 1_000, "{pose:?}");
        }
        assert!(pose.theta.abs() < 0.05 && steps > 0, "{pose:?}");
    }
}
