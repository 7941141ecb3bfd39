//! Constants stated by the paper ("Dynamic Reconfiguration of Robotic Swarms:
//! Coordination and Control for Precise Shape Formation"), defined once.
//!
//! Every other file refers to these names rather than repeating a number.

/// Robots per row, `k = 6` (section "Side Assignment and Row Partitioning").
pub const ROW_SIZE: usize = 6;

/// Offset of each side's starting line from the target area edge, m
/// (`x_start = max x + 0.25`, `min x - 0.25`, section "Phase 1").
pub const START_LINE_OFFSET: f64 = 0.25;

/// Base of the staggered release delay, s (`t_delay = 1.0 + 3.0 o`, "Phase 2").
pub const DELAY_BASE_S: f64 = 1.0;

/// Per-arrival-order increment of the staggered release delay, s ("Phase 2").
pub const DELAY_STEP_S: f64 = 3.0;

/// Position tolerance epsilon, m ("Experiments": 5 cm).
pub const EPSILON: f64 = 0.05;

/// Grid cell size c, m ("Experiments").
pub const CELL: f64 = 0.25;

/// Complementary filter weight on GPS, alpha ("Experiments": 0.7).
pub const ALPHA: f64 = 0.7;

/// GPS noise standard deviation per axis, m ("Experiments": 0.05 m).
pub const GPS_SIGMA: f64 = 0.05;

/// Range of the local radio channel, m ("Experiments": 0.2 m).
pub const LOCAL_RANGE: f64 = 0.2;

/// Period of the last robot's completion re-check, s ("Periodic Verification").
pub const COMPLETION_CHECK_PERIOD_S: f64 = 1.0;
