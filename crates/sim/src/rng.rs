//! Seeded random streams: one per (seed, robot, purpose).
//!
//! Each stream is ChaCha8 keyed by the run's seed, on its own stream number,
//! so adding a draw to one device never shifts the numbers another sees.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Wheel slip of one robot.
    Slip = 1,
    /// GPS noise of one robot.
    Gps = 2,
    /// Radio losses of messages sent by one robot.
    Radio = 3,
    /// Burst state of the radio link to one robot.
    Link = 4,
    /// Which robots a fault picks, and when (stream = fault entry).
    Faults = 5,
}

/// The stream for `robot` and `purpose` under `seed`.
pub fn stream(seed: u64, robot: u32, purpose: Purpose) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(((robot as u64) << 8) | purpose as u64);
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(9, 3, Purpose::Gps), |r, _| Some(r.gen()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(9, 3, Purpose::Gps), |r, _| Some(r.gen()))
            .collect();
        let c: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(9, 3, Purpose::Slip), |r, _| Some(r.gen()))
            .collect();
        let d: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(9, 4, Purpose::Gps), |r, _| Some(r.gen()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }
}
