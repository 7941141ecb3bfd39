//! Settling (ours, `docs/protocol.md`, "Acting on a noisy estimate"): the
//! robot acts on the mean of its estimator's recent corrections rather
//! than on the newest one alone, and a robot standing still makes a small
//! correction only once it has stood long enough to know it needs one.
//!
//! The paper's complementary filter moves the estimate by `alpha (z - x)`
//! at every GPS fix: at alpha = 0.7 and sigma = 0.05 m that is 3.7 cm RMS
//! per axis, half the 7 cm between two parked Burgers on a 0.25 m
//! lattice. A robot that reacts to every fix chases the noise: it turns
//! back and forth and creeps toward its neighbours while it should stand.
//! The filter is left as the paper states it; what changes is what the
//! robot does with its output. Odometry is accurate over seconds, so the
//! robot keeps the filter's correction of dead reckoning (estimate minus
//! odometry) at each recent fix and acts on odometry plus their mean:
//! motion without lag, GPS noise averaged over the last `k` fixes while it
//! moves, and over every fix since it stopped while it stands.
//!
//! Odometry is accurate over distance too, as long as its heading is: the
//! window also keeps every fix taken since the robot drove less than a
//! span, the distance over which the heading's uncertainty can carry it
//! [`SETTLE_CROSS_DRIFT_M`] across its way unseen. Dead reckoning's heading
//! uncertainty grows only with turning (`k2` per radian), so a robot that
//! has turned little (after deployment, on short staging moves, creeping
//! through a correction) averages over many more fixes than `k`.

use super::track::HeadingFromTrack;
use super::OdometryStep;
use std::collections::VecDeque;
use swarmform_core::{wrap_angle, Pose, Vec2};

/// At most this many fixes are averaged, however long the robot stands
/// (ours): 10 s at 10 Hz, where odometry has not moved at all.
pub const SETTLE_MAX_FIXES: usize = 100;

/// An odometry step that moves the robot's centre less than this is a turn
/// on the spot, m (ours): four encoder ticks of difference between the
/// wheels' opposite turns, where a step of the slowest drive moves it 0.3
/// mm.
pub const TURN_ON_THE_SPOT_DS_M: f64 = 1e-4;

/// The window keeps the fixes taken since the robot drove a distance over
/// which its heading's uncertainty moves it at most this far across its
/// way, m (ours). Over 800 runs of the rows scenarios (docs/results.md),
/// 7.5 mm gave 0 contacts and 5 mm 2; 3.5 mm gave 2 in 300 of them.
pub const SETTLE_CROSS_DRIFT_M: f64 = 0.0075;

/// Standard deviation of the heading a robot is deployed with, rad (ours):
/// set down by hand along a marked line, to about half a degree.
pub const DEPLOYED_HEADING_SIGMA: f64 = 0.01;

/// The mean of the recent corrections of dead reckoning.
#[derive(Debug, Clone)]
pub struct Settle {
    k: usize,
    /// Odometry alone from the deployment pose.
    dead_reckoning: Pose,
    /// The estimator's position minus dead reckoning at each recent fix,
    /// with the odometer's reading then, m.
    offsets: VecDeque<(Vec2, f64)>,
    /// Distance driven since deployment, by odometry, m.
    odometer: f64,
    /// Heading variance per radian turned, rad^2/rad (the paper's `k2`).
    k2: f64,
    /// Radians turned since deployment, by odometry.
    turned: f64,
    /// Fixes since the robot last moved.
    still: usize,
    /// The last odometry step moved the robot's centre (a turn on the
    /// spot does not).
    moving: bool,
    /// With the complementary filter, its heading's error learnt from the
    /// track (rule 9); the heading acted on is corrected by it.
    track: Option<HeadingFromTrack>,
}

impl Settle {
    /// Averages over at least the last `k` fixes (`k >= 1`) while moving,
    /// from the deployment pose, for odometry whose heading drifts by
    /// variance `k2` per radian turned. The robot knows where it was
    /// deployed: until `k` fixes have come, the missing ones count as
    /// corrections of zero, and it counts as having stood for them.
    pub fn new(initial: Pose, k: usize, k2: f64) -> Settle {
        let k = k.clamp(1, SETTLE_MAX_FIXES);
        Settle {
            k,
            dead_reckoning: initial,
            offsets: std::iter::repeat_n((Vec2::ZERO, 0.0), k).collect(),
            odometer: 0.0,
            k2: k2.max(0.0),
            turned: 0.0,
            still: k,
            moving: false,
            track: None,
        }
    }

    /// Corrects the heading acted on by what `track` learns of it.
    pub fn with_track(mut self, track: HeadingFromTrack) -> Settle {
        self.track = Some(track);
        self
    }

    /// Folds in one odometry increment.
    pub fn predict(&mut self, s: OdometryStep) {
        let before = self.dead_reckoning.p;
        self.dead_reckoning = s.apply(self.dead_reckoning);
        if let Some(t) = &mut self.track {
            t.predict(self.dead_reckoning.p - before, s);
        }
        self.odometer += s.ds.abs();
        self.turned += s.dtheta.abs();
        // A turn on the spot leaves the robot where it stood: the fixes
        // before it still tell where that is.
        self.moving = s.ds.abs() > TURN_ON_THE_SPOT_DS_M;
        if self.moving {
            self.still = 0;
        }
    }

    /// The estimator has fused a fix and now says `estimate`.
    pub fn fix(&mut self, estimate: Vec2) {
        let correction = estimate - self.dead_reckoning.p;
        if let Some(t) = &mut self.track {
            t.correct(correction);
        }
        self.offsets.push_back((correction, self.odometer));
        if !self.moving {
            self.still += 1;
        }
        let span = self.span();
        let within = self
            .offsets
            .iter()
            .rev()
            .take_while(|&&(_, at)| self.odometer - at <= span)
            .count();
        let window = within.max(self.still).clamp(self.k, SETTLE_MAX_FIXES);
        while self.offsets.len() > window {
            self.offsets.pop_front();
        }
    }

    /// How far back, in distance driven, fixes still tell where the robot
    /// is: [`SETTLE_CROSS_DRIFT_M`] over the heading's standard deviation
    /// now, m.
    pub fn span(&self) -> f64 {
        let var = DEPLOYED_HEADING_SIGMA * DEPLOYED_HEADING_SIGMA + self.k2 * self.turned;
        SETTLE_CROSS_DRIFT_M / var.sqrt()
    }

    /// Whether the robot stands still (turning on the spot counts) and has
    /// for at least `k` fixes: its position is then known from them all.
    pub fn steady(&self) -> bool {
        !self.moving && self.still >= self.k
    }

    /// Fixes taken since the robot last moved (a turn on the spot is
    /// standing); 0 while it moves.
    pub fn stood(&self) -> usize {
        if self.moving {
            0
        } else {
            self.still
        }
    }

    /// The pose to act on: dead reckoning plus the mean correction, with
    /// the estimator's heading (less its error learnt from the track).
    pub fn pose(&self, estimate: Pose) -> Pose {
        let theta = match &self.track {
            Some(t) => wrap_angle(estimate.theta - t.bias()),
            None => estimate.theta,
        };
        if self.offsets.is_empty() {
            return Pose { theta, ..estimate };
        }
        // Summed oldest first, so that the result does not depend on how
        // the buffer wraps.
        let sum = self.offsets.iter().fold(Vec2::ZERO, |a, &(o, _)| a + o);
        let mean = sum * (1.0 / self.offsets.len() as f64);
        Pose::new(
            self.dead_reckoning.p.x + mean.x,
            self.dead_reckoning.p.y + mean.y,
            theta,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// The scenarios' heading drift, rad^2/rad.
    const K2: f64 = 1e-4;

    /// Drives `fixes` steps of `ds` m, a fix after each, odometry exact.
    fn drive(s: &mut Settle, fixes: usize, ds: f64) {
        for _ in 0..fixes {
            s.predict(OdometryStep { ds, dtheta: 0.0 });
            s.fix(s.dead_reckoning.p);
        }
    }

    #[test]
    fn fixes_count_over_a_span_that_shrinks_as_the_robot_turns() {
        // Deployed, its heading is known to DEPLOYED_HEADING_SIGMA: fixes
        // count back over 0.75 m. Driving 0.66 m at full speed (0.022 m a
        // fix) it keeps all 30 fixes and the 10 of the deployment pose.
        let mut s = Settle::new(Pose::default(), 10, K2);
        assert!((s.span() - 0.75).abs() < 1e-9, "{}", s.span());
        drive(&mut s, 30, 0.022);
        assert_eq!(s.offsets.len(), 40);
        // Driving on, the oldest fall out of the span: 0.75 m is 34 fixes.
        drive(&mut s, 30, 0.022);
        assert_eq!(s.offsets.len(), 35);
        // After 20 rad of turning its heading is known to 0.046 rad, the
        // span is 0.16 m, and moving it keeps the last k fixes.
        for _ in 0..500 {
            s.predict(OdometryStep {
                ds: 0.0,
                dtheta: 0.04,
            });
        }
        assert!((s.span() - 0.0075 / 21e-4_f64.sqrt()).abs() < 1e-9);
        drive(&mut s, 30, 0.022);
        assert_eq!(s.offsets.len(), 10);
        // Creeping at a tenth of the speed it keeps 8 cm worth again.
        drive(&mut s, 100, 0.0022);
        assert_eq!(s.offsets.len(), 75);
    }

    #[test]
    fn standing_still_the_mean_beats_the_newest_fix_and_keeps_improving() {
        // A filter's output around a robot standing at the origin: the
        // newest fix alone is off by sigma; the settled pose by far less,
        // and by less the longer it stands.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let noise = Normal::new(0.0, 0.04).unwrap();
        let (mut newest, mut at_1s, mut at_10s) = (0.0, 0.0, 0.0);
        let runs = 200;
        for _ in 0..runs {
            let mut s = Settle::new(Pose::default(), 10, K2);
            // It drives 1 m first, farther than its span, so that the
            // deployment pose no longer counts, then stands at (1, 0).
            s.predict(OdometryStep {
                ds: 1.0,
                dtheta: 0.0,
            });
            let truth = Vec2::new(1.0, 0.0);
            for k in 1..=100 {
                s.predict(OdometryStep::default());
                let z = truth + Vec2::new(noise.sample(&mut rng), noise.sample(&mut rng));
                s.fix(z);
                let e = s.pose(Pose::new(z.x, z.y, 0.0)).p.dist(truth);
                if k == 10 {
                    at_1s += e * e;
                }
                if k == 100 {
                    at_10s += e * e;
                    newest += (z - truth).norm_sq();
                }
            }
        }
        let rms = |v: f64| (v / runs as f64).sqrt();
        assert!(
            rms(at_1s) < 0.4 * rms(newest),
            "{} {}",
            rms(at_1s),
            rms(newest)
        );
        assert!(
            rms(at_10s) < 0.5 * rms(at_1s),
            "{} {}",
            rms(at_10s),
            rms(at_1s)
        );
    }

    #[test]
    fn motion_comes_from_odometry_at_once() {
        let mut s = Settle::new(Pose::default(), 10, K2);
        assert!(s.steady(), "deployed: it knows where it stands");
        s.predict(OdometryStep {
            ds: 0.1,
            dtheta: 0.0,
        });
        assert!(!s.steady());
        let p = s.pose(Pose::new(0.1, 0.0, 0.0)).p;
        assert!((p.x - 0.1).abs() < 1e-12 && p.y.abs() < 1e-12, "{p:?}");
        // Standing again: steady after k fixes.
        for k in 0..10 {
            assert!(!s.steady(), "after {k} fixes");
            s.predict(OdometryStep::default());
            s.fix(Vec2::new(0.1, 0.0));
        }
        assert!(s.steady());
    }

    #[test]
    fn a_turn_on_the_spot_keeps_the_robot_standing() {
        // Deployed (steady), it turns a quarter turn on the spot in steps
        // whose wheel ticks differ by a tick or two: still steady, and the
        // fixes it had still count. Then it drives one step of 1 mm: not.
        let mut s = Settle::new(Pose::default(), 10, K2);
        for _ in 0..40 {
            s.predict(OdometryStep {
                ds: 2.5e-5,
                dtheta: 0.04,
            });
            assert!(s.steady());
        }
        for _ in 0..20 {
            s.fix(Vec2::new(0.01, 0.0));
        }
        let before = s.pose(Pose::default()).p;
        s.predict(OdometryStep {
            ds: 0.0,
            dtheta: 0.04,
        });
        s.fix(Vec2::new(0.01, 0.0));
        assert!(s.steady());
        assert!(
            s.offsets.len() > 10,
            "the window shrank: {}",
            s.offsets.len()
        );
        assert!(s.pose(Pose::default()).p.dist(before) < 1e-3);
        s.predict(OdometryStep {
            ds: 0.001,
            dtheta: 0.0,
        });
        assert!(!s.steady());
    }
}
