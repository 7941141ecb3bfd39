//! Settling rule 7 (ours, `docs/protocol.md`): trimming on the target.
//!
//! A robot arrives as soon as the estimate it averaged while driving puts
//! it within tolerance, and that estimate is still 1.5 to 2 cm off; once it
//! stands, every fix counts and its estimate converges. So a robot on its
//! target keeps standing until it has stood for [`TRIM_FIXES`] fixes, and
//! if its estimate then puts it more than [`TRIM_TOLERANCE_FACTOR`]
//! epsilons off along the way it faces, it drives straight, forward or
//! back, never turning, to cancel that. The error left is along its line
//! (it arrived driving along it and squared up on it), so no turn is
//! needed, and a straight move of a few centimetres beside parked
//! neighbours brings it no nearer to them. Its row's protocol goes on: it
//! said ROW_ROBOT_DONE on arrival; only its own report (its phase, and
//! that it has nothing left to do) waits for the trim.

use super::{RowRobot, State};
use crate::Twist;

/// Fixes a robot on its target stands for before it judges where it is
/// (ours): 3 s at 10 Hz, where the average of the complementary filter's
/// estimates at alpha = 0.7 and sigma = 0.05 m is about 0.7 cm off per
/// axis (against 1.6 cm over the settling window's 10).
pub const TRIM_FIXES: usize = 30;

/// A robot on its target trims once its estimate puts it this many
/// epsilons off along the way it faces (ours): 1.5 cm at epsilon = 5 cm,
/// about twice that estimate's error.
pub const TRIM_TOLERANCE_FACTOR: f64 = 0.3;

/// A trim stops within this many epsilons of the target along the way
/// the robot faces (ours).
pub const TRIM_WITHIN_FACTOR: f64 = 0.1;

/// Trims a robot makes on one arrival at most (ours): the second one
/// corrects what the first one's stop left, on the estimate of the fixes
/// taken since.
pub const TRIM_MAX: u32 = 2;

/// Where a robot on its target is in trimming.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(super) enum Trim {
    /// Standing until it knows where it is.
    #[default]
    Standing,
    /// Driving a trim.
    Driving,
    /// Done: within tolerance, or out of trims, or settling is off.
    Finished,
}

impl RowRobot {
    /// Whether the robot on its target has finished trimming (at once
    /// with settling off).
    pub(super) fn trimmed(&self) -> bool {
        !self.loc.settling() || self.trim == Trim::Finished
    }

    /// One step of trimming, parked on the target: the command to drive.
    pub(super) fn trim_step(&mut self) -> Twist {
        debug_assert_eq!(self.state, State::Done);
        if !self.loc.settling() {
            self.trim = Trim::Finished;
        }
        let eps = self.cfg.epsilon;
        match self.trim {
            Trim::Finished => Twist::default(),
            Trim::Standing => {
                // After a trim the fixes from before it still count (they
                // lie within settling's span), so k more suffice.
                let needed = if self.trims == 0 {
                    TRIM_FIXES
                } else {
                    self.cfg.settle_fixes
                };
                if self.loc.stood() < needed {
                    return Twist::default();
                }
                let (c, within) =
                    self.axis
                        .straight(self.estimate, self.target_pos, TRIM_TOLERANCE_FACTOR * eps);
                if within || self.trims >= TRIM_MAX {
                    self.trim = Trim::Finished;
                    return Twist::default();
                }
                self.trims += 1;
                self.trim = Trim::Driving;
                c
            }
            Trim::Driving => {
                let (c, done) =
                    self.axis
                        .straight(self.estimate, self.target_pos, TRIM_WITHIN_FACTOR * eps);
                if done {
                    self.trim = Trim::Standing;
                }
                c
            }
        }
    }
}
