//! Stage 6: exact footprint contacts and the closest approach.

use crate::collision::rectangles_touch;
use crate::event::Event;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::spatial::CellHash;
use crate::state::State;
use crate::tally::Tally;
use rayon::prelude::*;
use swarmform_core::{Footprint, Vec2};

/// Centre distance within which pairs are examined, m. Footprints cannot
/// touch beyond their diagonal (0.225 m for the Burger); the closest
/// approach is tracked among pairs within this reach.
pub const REACH: f64 = 0.5;

/// Cells of the first pass of the scan, m: it finds every contact and
/// every pair this close, so whenever some pair is, the closest approach
/// too, with about a third of the candidates that cells of [`REACH`]
/// give in a formation on 0.25 m cells. Only when no pair is this close
/// does a second pass look out to [`REACH`] for the closest approach.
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
    let (closest_sq, pairs) =
        closest_and_touching(pos, &heading, s.robot.footprint, &mut scratch.cells);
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

/// What the scan needs to find touching pairs: each robot's heading (a
/// unit vector, computed when asked), the footprint, and the squared
/// centre distance within which two footprints may touch.
type ContactTest<'a> = (&'a (dyn Fn(usize) -> Vec2 + Sync), Footprint, f64);

/// The smallest squared centre distance among the pairs of `pos` within
/// [`REACH`] (infinite if none), and the pairs whose footprints touch, in
/// no particular order.
fn closest_and_touching(
    pos: &[Vec2],
    heading: &(dyn Fn(usize) -> Vec2 + Sync),
    f: Footprint,
    cells: &mut CellHash,
) -> (f64, Vec<(u32, u32)>) {
    // Footprints farther apart than their circumscribed circles cannot
    // touch: the exact test runs only inside that.
    let touch = f.length.hypot(f.width);
    let near = NEAR.max(touch);
    let reach = REACH.max(near);
    cells.build(pos, near);
    let touch_sq = touch.powi(2);
    let (mut closest_sq, pairs) = scan(pos, cells, near, Some((heading, f, touch_sq)));
    if closest_sq == f64::INFINITY && reach > near {
        // Nobody within `near`, so nobody touches: the closest approach
        // may still lie out to `reach`.
        cells.build(pos, reach);
        closest_sq = scan(pos, cells, reach, None).0;
    }
    (closest_sq, pairs)
}

/// The smallest squared centre distance among the pairs of `pos` within
/// `within` (the cells' side), and, given the robots' headings (unit
/// vectors), footprint and squared contact distance, the pairs whose
/// footprints touch, each once. Large swarms are scanned in chunks by the
/// threads of the current rayon pool; neither result depends on how.
fn scan(
    pos: &[Vec2],
    cells: &CellHash,
    within: f64,
    contacts: Option<ContactTest<'_>>,
) -> (f64, Vec<(u32, u32)>) {
    let within_sq = within * within;
    // The robots in `range` with the robots of their own cell of higher
    // index and of the cells after theirs: every near pair once.
    let part = |range: std::ops::Range<usize>| {
        let mut closest_sq = f64::INFINITY;
        let mut touch = Vec::new();
        for i in range {
            let p = pos[i];
            cells.forward(i, |j, q| {
                let j = j as usize;
                let d_sq = (q - p).norm_sq();
                if d_sq > within_sq {
                    return;
                }
                closest_sq = closest_sq.min(d_sq);
                if let Some((heads, f, touch_sq)) = contacts {
                    if d_sq <= touch_sq && rectangles_touch(p, heads(i), q, heads(j), f) {
                        touch.push((i.min(j) as u32, i.max(j) as u32));
                    }
                }
            });
        }
        (closest_sq, touch)
    };
    let n = pos.len();
    if n < 2 * PARALLEL_CHUNK {
        return part(0..n);
    }
    let parts: Vec<(f64, Vec<(u32, u32)>)> = (0..n.div_ceil(PARALLEL_CHUNK))
        .into_par_iter()
        .map(|c| part(c * PARALLEL_CHUNK..((c + 1) * PARALLEL_CHUNK).min(n)))
        .collect();
    let mut closest_sq = f64::INFINITY;
    let mut touch = Vec::new();
    for (c, t) in parts {
        closest_sq = closest_sq.min(c);
        touch.extend(t);
    }
    (closest_sq, touch)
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
        let f = Footprint {
            length: 0.138,
            width: 0.178,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut cells = CellHash::default();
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
            let pos: Vec<Vec2> = poses.iter().map(|p| p.p).collect();
            let heading = |i: usize| Vec2::from_angle(poses[i].theta);
            let (closest_sq, mut pairs) = closest_and_touching(&pos, &heading, f, &mut cells);
            pairs.sort_unstable();
            let (mut want_sq, mut want) = (f64::INFINITY, Vec::new());
            for i in 0..n {
                for j in i + 1..n {
                    let d_sq = (pos[j] - pos[i]).norm_sq();
                    if d_sq <= REACH * REACH {
                        want_sq = want_sq.min(d_sq);
                    }
                    if footprints_touch(poses[i], poses[j], f) {
                        want.push((i as u32, j as u32));
                    }
                }
            }
            assert_eq!(closest_sq, want_sq, "{n} robots");
            assert_eq!(pairs, want, "{n} robots");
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
}
