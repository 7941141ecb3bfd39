//! Stage 6: exact footprint contacts and the closest approach.

use crate::collision::rectangles_touch;
use crate::event::Event;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::spatial::CellHash;
use crate::stage::pair_cache::{fold_pairs, PairCache};
use crate::state::State;
use crate::tally::Tally;
use rayon::prelude::*;
use swarmform_core::{Footprint, Vec2};

/// Centre distance within which pairs are examined, m. Footprints cannot
/// touch beyond their diagonal (0.225 m for the Burger); the closest
/// approach is tracked among pairs within this reach.
pub const REACH: f64 = 0.5;

/// Radius of the first pass, m: it finds every contact and every pair
/// this close, so whenever some pair is, the closest approach too, from
/// the pairs of [`PairCache`], a few per robot in a formation on 0.25 m
/// cells. Only when no pair is this close does a second pass hash the
/// swarm on cells of [`REACH`] for the closest approach.
pub const NEAR: f64 = 0.3;

/// Robots per chunk when the contact scan is split among threads (only
/// from two chunks up).
pub const PARALLEL_CHUNK: usize = 2048;

/// Counts new contacts (a pair that touches now and did not touch in the
/// previous step is one event) and tracks the minimum centre distance.
pub fn collide(s: &Scenario, state: &State, scratch: &mut Scratch, tally: &mut Tally) {
    let t = state.now();
    scratch.positions.clear();
    scratch
        .positions
        .extend(state.bodies.iter().map(|b| b.pose.p));
    let pos = &scratch.positions;
    // Headings are looked at only for the pairs close enough to touch.
    let heading = |i: usize| Vec2::from_angle(state.bodies[i].pose.theta);
    let (closest_sq, pairs) = closest_and_touching(
        pos,
        &heading,
        s.robot.footprint,
        &mut scratch.cells,
        &mut scratch.pair_cache,
    );
    let mut touching = std::mem::take(&mut scratch.touching);
    touching.clear();
    touching.extend(pairs);
    tally.min_separation = tally.min_separation.min(closest_sq.sqrt());
    // In pair order, as the events have always been.
    touching.sort_unstable();
    for &(a, b) in &touching {
        if tally.touching.binary_search(&(a, b)).is_err() {
            tally.collisions += 1;
            scratch.events.push(Event::Collision { t, a, b });
        }
    }
    scratch.touching = std::mem::replace(&mut tally.touching, touching);
}

/// The smallest squared centre distance among the pairs of `pos` within
/// [`REACH`] (infinite if none), and the pairs whose footprints touch, in
/// no particular order. `cells` is scratch space; `cache` keeps the near
/// pairs from one call to the next.
fn closest_and_touching(
    pos: &[Vec2],
    heading: &(dyn Fn(usize) -> Vec2 + Sync),
    f: Footprint,
    cells: &mut CellHash,
    cache: &mut PairCache,
) -> (f64, Vec<(u32, u32)>) {
    // Footprints farther apart than their circumscribed circles cannot
    // touch: the exact test runs only inside that.
    let touch = 2.0 * f.circumradius();
    let near = NEAR.max(touch);
    let reach = REACH.max(near);
    let (near_sq, touch_sq) = (near * near, touch.powi(2));
    let pairs = cache.pairs(pos, near, cells);
    let (mut closest_sq, touching) = fold_pairs(
        pairs,
        |pairs| {
            let mut closest_sq = f64::INFINITY;
            let mut touching = Vec::new();
            for &(i, j) in pairs {
                let (i, j) = (i as usize, j as usize);
                let (p, q) = (pos[i], pos[j]);
                let d_sq = (q - p).norm_sq();
                if d_sq > near_sq {
                    continue;
                }
                closest_sq = closest_sq.min(d_sq);
                if d_sq <= touch_sq && rectangles_touch(p, heading(i), q, heading(j), f) {
                    touching.push((i.min(j) as u32, i.max(j) as u32));
                }
            }
            (closest_sq, touching)
        },
        |(c, mut t), (c2, t2)| {
            t.extend(t2);
            (c.min(c2), t)
        },
    );
    if closest_sq == f64::INFINITY && reach > near {
        // Nobody within `near`, so nobody touches: the closest approach
        // may still lie out to `reach`.
        cells.build(pos, reach);
        closest_sq = closest_within(pos, cells, reach);
    }
    (closest_sq, touching)
}

/// The smallest squared centre distance among the pairs of `pos` within
/// `within` (the cells' side). Large swarms are scanned in chunks by the
/// threads of the current rayon pool; the result does not depend on how.
fn closest_within(pos: &[Vec2], cells: &CellHash, within: f64) -> f64 {
    let within_sq = within * within;
    // The robots in `range` with the robots of their own cell of higher
    // index and of the cells after theirs: every near pair once.
    let part = |range: std::ops::Range<usize>| {
        let mut closest_sq = f64::INFINITY;
        for i in range {
            let p = pos[i];
            cells.forward(i, |_, q| {
                let d_sq = (q - p).norm_sq();
                if d_sq <= within_sq {
                    closest_sq = closest_sq.min(d_sq);
                }
            });
        }
        closest_sq
    };
    let n = pos.len();
    if n < 2 * PARALLEL_CHUNK {
        return part(0..n);
    }
    (0..n.div_ceil(PARALLEL_CHUNK))
        .into_par_iter()
        .map(|c| part(c * PARALLEL_CHUNK..((c + 1) * PARALLEL_CHUNK).min(n)))
        .reduce(|| f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::footprints_touch;
    use rand::{Rng, SeedableRng};
    use swarmform_core::Pose;

    /// Against every pair: dense swarms (contacts and a closest pair within
    /// [`NEAR`]), and sparse ones, where only the second pass finds it.
    #[test]
    fn the_two_passes_find_what_every_pair_gives() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut cells = CellHash::default();
        let mut cache = PairCache::default();
        for (n, side, min_gap) in [
            (400, 4.0, 0.0),
            (5000, 12.0, 0.0),
            (60, 10.0, 0.32),
            (300, 12.0, 0.31),
        ] {
            let mut poses: Vec<Pose> = Vec::new();
            while poses.len() < n {
                let p = Pose::new(
                    rng.gen_range(-side..side),
                    rng.gen_range(-side..side),
                    rng.gen_range(-3.2..3.2),
                );
                if poses.iter().all(|q| q.p.dist(p.p) >= min_gap) {
                    poses.push(p);
                }
            }
            let (want_sq, want) =
                found_as_every_pair(&poses, &mut cells, &mut cache, &format!("{n} robots"));
            if min_gap > NEAR {
                assert!(
                    want_sq.is_finite() && want_sq > NEAR * NEAR,
                    "{n}: {want_sq}"
                );
            } else {
                assert!(!want.is_empty(), "{n} robots: no contact to find");
            }
        }
    }

    /// The Burger's footprint.
    const F: Footprint = Footprint {
        length: 0.138,
        width: 0.178,
    };

    /// Runs the stage's search on `poses`, checks it against every pair,
    /// and returns what every pair gives.
    fn found_as_every_pair(
        poses: &[Pose],
        cells: &mut CellHash,
        cache: &mut PairCache,
        what: &str,
    ) -> (f64, Vec<(u32, u32)>) {
        let pos: Vec<Vec2> = poses.iter().map(|p| p.p).collect();
        let heading = |i: usize| Vec2::from_angle(poses[i].theta);
        let (closest_sq, mut pairs) = closest_and_touching(&pos, &heading, F, cells, cache);
        pairs.sort_unstable();
        let want = every_pair(poses, F);
        assert_eq!((closest_sq, pairs), want, "{what}");
        want
    }

    /// The closest squared distance within [`REACH`] and the touching
    /// pairs, from every pair.
    fn every_pair(poses: &[Pose], f: Footprint) -> (f64, Vec<(u32, u32)>) {
        let (mut want_sq, mut want) = (f64::INFINITY, Vec::new());
        for i in 0..poses.len() {
            for j in i + 1..poses.len() {
                let d_sq = (poses[j].p - poses[i].p).norm_sq();
                if d_sq <= REACH * REACH {
                    want_sq = want_sq.min(d_sq);
                }
                if footprints_touch(poses[i], poses[j], f) {
                    want.push((i as u32, j as u32));
                }
            }
        }
        (want_sq, want)
    }

    /// A swarm that moves and turns step after step, some steps by less
    /// than the cache's slack and some by more: the kept pairs find what
    /// every pair gives at every step, whether they were rebuilt or not.
    #[test]
    fn the_kept_pairs_find_what_every_pair_gives_as_the_swarm_moves() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (mut cells, mut cache) = (CellHash::default(), PairCache::default());
        let mut poses: Vec<Pose> = (0..500)
            .map(|k| {
                let (x, y) = ((k % 25) as f64 * 0.25, (k / 25) as f64 * 0.25);
                Pose::new(x, y, rng.gen_range(-3.2..3.2))
            })
            .collect();
        let mut contacts = 0;
        for step in 0..300 {
            // Mostly a Burger's step (4.4 mm at most), now and then a jump
            // past the slack.
            let jump = if step % 37 == 0 { 0.08 } else { 0.0044 };
            for p in poses.iter_mut() {
                p.p.x += rng.gen_range(-jump..jump);
                p.p.y += rng.gen_range(-jump..jump);
                p.theta += rng.gen_range(-0.05..0.05);
            }
            let (_, want) =
                found_as_every_pair(&poses, &mut cells, &mut cache, &format!("step {step}"));
            contacts += want.len();
        }
        assert!(contacts > 0, "no contact to find");
        // Both ways were taken: kept for most steps, built again for some.
        let builds = cache.builds();
        assert!((9..150).contains(&builds), "{builds} builds in 300 steps");
    }
}
