//! Drive controllers: from a pose estimate and a goal to a velocity command.
//!
//! [`AxisAligned`] is the paper's go-to-point controller (Y first, then X);
//! [`PdGains`] and [`PdGoto`] are the paper's PD formation control law.

mod axis;
pub mod guard;
mod pd;

pub use axis::{AxisAligned, AxisOrder, Leg, MAX_STEER, NO_PIVOT_WITHIN};
pub use pd::{PdGains, PdGainsError, PdGoto};
