//! The contact stage's near pairs, kept from step to step (a Verlet list,
//! as molecular dynamics codes keep theirs): the pairs within a radius plus
//! a skin when it was built, and where every robot stood then. Until some
//! robot has moved half the skin, every pair within the radius now is one
//! of them, so a step reads a few pairs per robot instead of hashing the
//! whole swarm again. It is a cache only: what a step finds through it is
//! exactly what a fresh scan finds.

use crate::spatial::CellHash;
use crate::stage::collide::PARALLEL_CHUNK;
use rayon::prelude::*;
use swarmform_core::Vec2;

/// How far beyond the radius the cached pairs reach, m. A Burger at full
/// speed (0.22 m/s) takes 0.23 s, 11 steps of 20 ms, to use up half of it.
pub const SKIN: f64 = 0.1;

/// Pairs per chunk when the cached pairs are read by several threads.
const PAIR_CHUNK: usize = 4 * PARALLEL_CHUNK;

/// The pairs within `radius + SKIN` of each other when last built.
#[derive(Debug, Default)]
pub struct PairCache {
    /// `(i, j)` as the cells' forward scan met them: `i` the robot whose
    /// cells were scanned, in robot order.
    pairs: Vec<(u32, u32)>,
    /// Every robot's position at the build.
    at: Vec<Vec2>,
    /// The radius it was built for (without the skin); 0 when never built.
    radius: f64,
    /// How many times it was built.
    builds: u64,
}

impl PairCache {
    /// The cached pairs, rebuilt first unless they still hold every pair of
    /// `pos` within `radius`: the same radius, the same robots, and none of
    /// them farther than 0.49 of the skin from where it stood at the build
    /// (two robots that close in from beyond `radius + SKIN` must together
    /// cover more than the skin; the 0.01 spare is far above any rounding).
    /// `cells` is scratch space.
    pub fn pairs(&mut self, pos: &[Vec2], radius: f64, cells: &mut CellHash) -> &[(u32, u32)] {
        if !self.holds(pos, radius) {
            self.rebuild(pos, radius, cells);
        }
        &self.pairs
    }

    /// How many times the pairs were gathered afresh.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    fn holds(&self, pos: &[Vec2], radius: f64) -> bool {
        // A little under half, so that no rounding can matter.
        let slack_sq = (0.49 * SKIN) * (0.49 * SKIN);
        let still = |(p, a): (&Vec2, &Vec2)| (*p - *a).norm_sq() <= slack_sq;
        self.radius == radius
            && self.at.len() == pos.len()
            && if pos.len() < 2 * PARALLEL_CHUNK {
                pos.iter().zip(&self.at).all(still)
            } else {
                pos.par_iter().zip(&self.at).all(still)
            }
    }

    fn rebuild(&mut self, pos: &[Vec2], radius: f64, cells: &mut CellHash) {
        let within = radius + SKIN;
        cells.build(pos, within);
        let within_sq = within * within;
        let cells = &*cells;
        let part = |range: std::ops::Range<usize>, out: &mut Vec<(u32, u32)>| {
            for i in range {
                let p = pos[i];
                cells.forward(i, |j, q| {
                    if (q - p).norm_sq() <= within_sq {
                        out.push((i as u32, j));
                    }
                });
            }
        };
        self.pairs.clear();
        let n = pos.len();
        if n < 2 * PARALLEL_CHUNK {
            part(0..n, &mut self.pairs);
        } else {
            let parts: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(PARALLEL_CHUNK))
                .into_par_iter()
                .map(|c| {
                    let mut out = Vec::new();
                    part(
                        c * PARALLEL_CHUNK..((c + 1) * PARALLEL_CHUNK).min(n),
                        &mut out,
                    );
                    out
                })
                .collect();
            for p in parts {
                self.pairs.extend(p);
            }
        }
        self.at.clear();
        self.at.extend_from_slice(pos);
        self.radius = radius;
        self.builds += 1;
    }
}

/// Folds `f` over `pairs`, in chunks on the threads of the current rayon
/// pool when there are many, and merges the chunks' results in order.
pub fn fold_pairs<T: Send>(
    pairs: &[(u32, u32)],
    f: impl Fn(&[(u32, u32)]) -> T + Sync,
    merge: impl Fn(T, T) -> T,
) -> T {
    if pairs.len() < 2 * PAIR_CHUNK {
        return f(pairs);
    }
    let parts: Vec<T> = pairs.par_chunks(PAIR_CHUNK).map(&f).collect();
    let mut parts = parts.into_iter();
    let first = parts.next().unwrap_or_else(|| f(&[]));
    parts.fold(first, merge)
}
