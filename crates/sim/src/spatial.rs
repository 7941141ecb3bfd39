//! A spatial hash: the plane cut into square cells, the points sorted into
//! buckets by counting sort, about two buckets per point. Building is O(n)
//! with no allocation once warm, however spread out the points are (a dense
//! grid over a ring of 10,000 robots would need 700,000 cells), and a query
//! visits the 3 x 3 cells around a point.
//!
//! The buckets form [`COLUMNS`]-wide rows: a cell's column is its x index
//! modulo [`COLUMNS`], its row a hash of its y index and of which block of
//! [`COLUMNS`] x indices it falls in (so that a swarm wider than a row
//! does not pile cells [`COLUMNS`] apart into one bucket). Three cells side
//! by side in one block are then three adjacent buckets, one contiguous
//! run of points, so a query reads three runs, as it would in a dense
//! grid.
//!
//! Two cells may share a bucket, so a query also meets points of other
//! cells; callers filter by distance, as they must anyway. Results never
//! depend on the hash: each bucket lists its points in index order, a
//! query visits every bucket once, and every caller sorts what it finds.

use crate::stage::collide::PARALLEL_CHUNK;
use rayon::prelude::*;
use swarmform_core::Vec2;

/// Points bucketed by cell.
#[derive(Debug, Clone, Default)]
pub struct CellHash {
    cell: f64,
    /// Rows minus one (a power of two minus one).
    row_mask: u64,
    /// `start[b]..start[b + 1]` indexes `order` for bucket `b`.
    start: Vec<u32>,
    order: Vec<u32>,
    /// The cell and the position of the point in each slot of `order`
    /// (read in runs, as a query reads `order`).
    cell_at: Vec<(i32, i32)>,
    pos_at: Vec<Vec2>,
    /// The cell of every point, by index.
    cell_of: Vec<(i32, i32)>,
    bucket_of: Vec<u32>,
}

impl CellHash {
    /// Rebuilds over `pos` with cells of side `cell` (> 0).
    pub fn build(&mut self, pos: &[Vec2], cell: f64) {
        self.cell = cell;
        let rows = (2 * pos.len()).div_ceil(COLUMNS).next_power_of_two();
        let buckets = rows * COLUMNS;
        self.row_mask = rows as u64 - 1;
        let c = self.cell;
        let (mut bucket_of, mut cells) = (
            std::mem::take(&mut self.bucket_of),
            std::mem::take(&mut self.cell_of),
        );
        bucket_of.resize(pos.len(), 0);
        cells.resize(pos.len(), (0, 0));
        let this = &*self;
        let fill = |pos: &[Vec2], buckets: &mut [u32], cells: &mut [(i32, i32)]| {
            for ((&p, b), cell) in pos.iter().zip(buckets).zip(cells) {
                let (x, y) = cell_of(p, c);
                *b = this.bucket((x, y));
                *cell = (x as i32, y as i32);
            }
        };
        if pos.len() < 2 * PARALLEL_CHUNK {
            fill(pos, &mut bucket_of, &mut cells);
        } else {
            // Each point's cell alone: chunks on the threads of the
            // current rayon pool, with the same result.
            pos.par_chunks(PARALLEL_CHUNK)
                .zip(bucket_of.par_chunks_mut(PARALLEL_CHUNK))
                .zip(cells.par_chunks_mut(PARALLEL_CHUNK))
                .for_each(|((p, b), cell)| fill(p, b, cell));
        }
        self.bucket_of = bucket_of;
        self.cell_of = cells;
        self.start.clear();
        self.start.resize(buckets + 1, 0);
        for &b in &self.bucket_of {
            self.start[b as usize + 1] += 1;
        }
        for b in 0..buckets {
            self.start[b + 1] += self.start[b];
        }
        // Fill from the back, each bucket's points keep index order.
        self.order.clear();
        self.order.resize(pos.len(), 0);
        for i in (0..pos.len()).rev() {
            let b = self.bucket_of[i] as usize;
            self.start[b + 1] -= 1;
            self.order[self.start[b + 1] as usize] = i as u32;
        }
        // `start[b + 1]` now holds bucket b's first slot; shift back.
        self.start.remove(0);
        self.start.push(pos.len() as u32);
        self.cell_at.clear();
        let cells = &self.cell_of;
        self.cell_at
            .extend(self.order.iter().map(|&i| cells[i as usize]));
        self.pos_at.clear();
        self.pos_at
            .extend(self.order.iter().map(|&i| pos[i as usize]));
    }

    /// Calls `f` with every point `j` (and its position) of point `i`'s own cell with
    /// `j > i`, and every point of the four cells after it (the next cell
    /// in x, and the three cells of the next row), each once: over all `i`,
    /// every pair of points in one cell or in two touching cells is met
    /// exactly once, half the visits of [`CellHash::around`]. Needs the
    /// points [`CellHash::build`] was given.
    pub fn forward(&self, i: usize, mut f: impl FnMut(u32, Vec2)) {
        let (cx, cy) = self.cell_of[i];
        let (cx, cy) = (i64::from(cx), i64::from(cy));
        let mut runs = [(0usize, 0usize); 5];
        let mut n = 0;
        if block(cx) == block(cx + 1) {
            let b = self.bucket((cx, cy)) as usize;
            runs[n] = (b, b + 2);
            n += 1;
        } else {
            for gx in cx..=cx + 1 {
                let b = self.bucket((gx, cy)) as usize;
                runs[n] = (b, b + 1);
                n += 1;
            }
        }
        if block(cx - 1) == block(cx + 1) {
            let b = self.bucket((cx - 1, cy + 1)) as usize;
            runs[n] = (b, b + 3);
            n += 1;
        } else {
            for gx in cx - 1..=cx + 1 {
                let b = self.bucket((gx, cy + 1)) as usize;
                runs[n] = (b, b + 1);
                n += 1;
            }
        }
        let runs = &mut runs[..n];
        if !runs.is_sorted() {
            runs.sort_unstable();
        }
        let (cx, cy) = (cx as i32, cy as i32);
        let mut done = 0usize;
        for &(lo, hi) in runs.iter() {
            let lo = lo.max(done);
            if lo >= hi {
                continue;
            }
            let (a, b) = (self.start[lo] as usize, self.start[hi] as usize);
            let slots = self.order[a..b]
                .iter()
                .zip(&self.cell_at[a..b])
                .zip(&self.pos_at[a..b]);
            for ((&j, &(jx, jy)), &q) in slots {
                // Only the five cells, whatever else shares their buckets.
                let ahead = if jy == cy {
                    jx == cx + 1 || (jx == cx && j as usize > i)
                } else {
                    jy == cy + 1 && (jx - cx).abs() <= 1
                };
                if ahead {
                    f(j, q);
                }
            }
            done = done.max(hi);
        }
    }

    /// Calls `f` with every point in the 3 x 3 cells around `p` (and any
    /// other point that shares their buckets), each once.
    pub fn around(&self, p: Vec2, mut f: impl FnMut(u32)) {
        let (cx, cy) = cell_of(p, self.cell);
        // Runs of buckets [lo, hi): one per row of cells when its three
        // columns lie in one block, else one per cell.
        let mut runs = [(0usize, 0usize); 9];
        let mut n = 0;
        let one_block = block(cx - 1) == block(cx + 1);
        for gy in cy - 1..=cy + 1 {
            if one_block {
                let b = self.row(gy, block(cx)) + col(cx - 1);
                runs[n] = (b, b + 3);
                n += 1;
            } else {
                for gx in cx - 1..=cx + 1 {
                    let b = self.bucket((gx, gy)) as usize;
                    runs[n] = (b, b + 1);
                    n += 1;
                }
            }
        }
        // Two rows of cells may hash to one row of buckets: visit each
        // bucket once.
        let runs = &mut runs[..n];
        if !runs.is_sorted() {
            runs.sort_unstable();
        }
        let mut done = 0usize;
        for &(lo, hi) in runs.iter() {
            let lo = lo.max(done);
            if lo >= hi {
                continue;
            }
            let (a, b) = (self.start[lo], self.start[hi]);
            for &j in &self.order[a as usize..b as usize] {
                f(j);
            }
            done = done.max(hi);
        }
    }

    /// First bucket of the row of cells with y index `cy` in x block `bx`.
    fn row(&self, cy: i64, bx: i64) -> usize {
        let h = (cy as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add((bx as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
        ((h >> 32) & self.row_mask) as usize * COLUMNS
    }

    fn bucket(&self, (cx, cy): (i64, i64)) -> u32 {
        (self.row(cy, block(cx)) + col(cx)) as u32
    }
}

/// The block of [`COLUMNS`] x indices that `cx` falls in.
fn block(cx: i64) -> i64 {
    cx.div_euclid(COLUMNS as i64)
}

/// Buckets per row (a power of two, at least 3).
pub const COLUMNS: usize = 32;

fn col(cx: i64) -> usize {
    (cx as u64 & (COLUMNS as u64 - 1)) as usize
}

fn cell_of(p: Vec2, cell: f64) -> (i64, i64) {
    ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn forward_meets_every_near_pair_exactly_once() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut h = CellHash::default();
        for n in [1usize, 2, 7, 100, 1000, 3000] {
            let pos: Vec<Vec2> = (0..n)
                .map(|i| {
                    if i % 3 == 0 {
                        Vec2::from_angle(i as f64) * 300.0
                    } else {
                        Vec2::new(rng.gen_range(-9.0..9.0), rng.gen_range(-4.0..4.0))
                    }
                })
                .collect();
            h.build(&pos, 1.5);
            let mut met = Vec::new();
            for i in 0..n {
                h.forward(i, |j, q| {
                    assert_eq!(q, pos[j as usize]);
                    met.push((i.min(j as usize), i.max(j as usize)));
                });
            }
            let count = met.len();
            met.sort_unstable();
            met.dedup();
            assert_eq!(met.len(), count, "a pair met twice among {n}");
            for (i, &p) in pos.iter().enumerate() {
                for (j, &q) in pos.iter().enumerate().skip(i + 1) {
                    if p.dist(q) < 1.5 {
                        assert!(met.binary_search(&(i, j)).is_ok(), "{i} and {j} of {n}");
                    }
                }
            }
        }
    }

    #[test]
    fn every_point_within_a_cell_is_visited_once() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut h = CellHash::default();
        for n in [1usize, 2, 7, 100, 1000] {
            // Spread points (a ring) and clustered ones, negative too.
            let pos: Vec<Vec2> = (0..n)
                .map(|i| {
                    if i % 2 == 0 {
                        Vec2::from_angle(i as f64) * 300.0
                    } else {
                        Vec2::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0))
                    }
                })
                .collect();
            h.build(&pos, 1.5);
            for (i, &p) in pos.iter().enumerate() {
                let mut got = Vec::new();
                h.around(p, |j| got.push(j));
                let mut dedup = got.clone();
                dedup.sort_unstable();
                dedup.dedup();
                assert_eq!(dedup.len(), got.len(), "a point visited twice");
                for (j, &q) in pos.iter().enumerate() {
                    if p.dist(q) < 1.5 {
                        assert!(got.contains(&(j as u32)), "{i} misses {j} of {n}");
                    }
                }
            }
        }
    }
}
