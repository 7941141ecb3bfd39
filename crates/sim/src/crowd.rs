//! Holonomic disk agents under ORCA, the model of RVO2's examples: used to
//! check our ORCA against RVO2 and to benchmark it (`swarmform bench
//! orca-circle --holonomic`).
//!
//! Each step: a uniform grid finds every agent's neighbours (sorted by
//! distance, then id), every new velocity is computed from the old state
//! (in parallel when given a pool; the result does not depend on it), then
//! every agent moves `v dt`.

use rayon::prelude::*;
use swarmform_control::avoid::orca::{new_velocity, Mode, OrcaParams};
use swarmform_control::avoid::Agent;
use swarmform_core::Vec2;

/// Neighbour selection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourParams {
    /// Only agents closer than this count, m.
    pub neighbor_dist: f64,
    /// At most this many nearest (in [`Mode::Rvo2`]).
    pub max_neighbors: usize,
    /// Which rule.
    pub mode: Mode,
}

/// A crowd of equal disks.
#[derive(Debug, Clone)]
pub struct Crowd {
    /// Positions, m.
    pub pos: Vec<Vec2>,
    /// Velocities, m/s.
    pub vel: Vec<Vec2>,
    /// Preferred velocities for the next step, m/s.
    pub pref: Vec<Vec2>,
    /// Radius of every agent, m.
    pub radius: f64,
    /// ORCA parameters.
    pub orca: OrcaParams,
    /// Neighbour selection.
    pub nb: NeighbourParams,
    /// Steps in which the 3D program relaxed some agent's constraints.
    pub lp3_agent_steps: u64,
    /// Half-planes built so far.
    pub constraints: u64,
    /// Closest centre distance among neighbour pairs in the last step, m.
    pub last_min_dist: f64,
    cells: Vec<((i64, i64), u32)>,
}

impl Crowd {
    /// A crowd at rest at `pos`.
    pub fn new(pos: Vec<Vec2>, radius: f64, orca: OrcaParams, nb: NeighbourParams) -> Crowd {
        let n = pos.len();
        Crowd {
            vel: vec![Vec2::ZERO; n],
            pref: vec![Vec2::ZERO; n],
            pos,
            radius,
            orca,
            nb,
            lp3_agent_steps: 0,
            constraints: 0,
            last_min_dist: f64::INFINITY,
            cells: Vec::new(),
        }
    }

    fn key(&self, p: Vec2) -> (i64, i64) {
        let c = self.nb.neighbor_dist.max(1e-9);
        ((p.x / c).floor() as i64, (p.y / c).floor() as i64)
    }

    /// Neighbours of agent `i`, in the order ORCA considers them.
    pub fn neighbours(&self, i: usize) -> Vec<(f64, u32)> {
        let p = self.pos[i];
        let nd_sq = match self.nb.mode {
            Mode::Rvo2 => ((self.nb.neighbor_dist as f32) * (self.nb.neighbor_dist as f32)) as f64,
            Mode::Safe => self.nb.neighbor_dist * self.nb.neighbor_dist,
        };
        let (cx, cy) = self.key(p);
        let mut found: Vec<(f64, u32)> = Vec::new();
        for gx in cx - 1..=cx + 1 {
            for gy in cy - 1..=cy + 1 {
                let lo = self.cells.partition_point(|&(k, _)| k < (gx, gy));
                for &(k, j) in &self.cells[lo..] {
                    if k != (gx, gy) {
                        break;
                    }
                    if j as usize != i {
                        let d = match self.nb.mode {
                            // RVO2 ranks neighbours by a float32 distance:
                            // near ties must break the way it breaks them.
                            Mode::Rvo2 => {
                                let q = self.pos[j as usize];
                                let (dx, dy) = (p.x as f32 - q.x as f32, p.y as f32 - q.y as f32);
                                (dx * dx + dy * dy) as f64
                            }
                            Mode::Safe => (self.pos[j as usize] - p).norm_sq(),
                        };
                        if d < nd_sq {
                            found.push((d, j));
                        }
                    }
                }
            }
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let keep = match self.nb.mode {
            Mode::Rvo2 => self.nb.max_neighbors,
            Mode::Safe => {
                // Everyone who could touch within two steps stays in.
                let reach = 2.0 * self.radius + 4.0 * self.orca.max_speed * self.orca.dt;
                let close = found.partition_point(|&(d, _)| d < reach * reach);
                self.nb.max_neighbors.max(close)
            }
        };
        found.truncate(keep);
        found
    }

    /// The new velocity of every agent, from the current state.
    pub fn new_velocities(
        &mut self,
        pool: Option<&rayon::ThreadPool>,
    ) -> Vec<(Vec2, bool, usize, f64)> {
        self.cells.clear();
        let cells: Vec<((i64, i64), u32)> = self
            .pos
            .iter()
            .enumerate()
            .map(|(i, &p)| (self.key(p), i as u32))
            .collect();
        self.cells = cells;
        self.cells.sort_unstable();
        let this = &*self;
        let one = |lines: &mut Vec<_>, i: usize| {
            let nbrs = this.neighbours(i);
            let agents: Vec<Agent> = nbrs
                .iter()
                .map(|&(_, j)| Agent {
                    p: this.pos[j as usize],
                    v: this.vel[j as usize],
                    r: this.radius,
                })
                .collect();
            let me = Agent {
                p: this.pos[i],
                v: this.vel[i],
                r: this.radius,
            };
            let (v, relaxed) = new_velocity(&me, this.pref[i], &agents, &this.orca, lines);
            let nearest = nbrs.first().map_or(f64::INFINITY, |n| n.0.sqrt());
            (v, relaxed, agents.len(), nearest)
        };
        match pool {
            Some(pool) => pool.install(|| {
                (0..this.pos.len())
                    .into_par_iter()
                    .map_init(Vec::new, one)
                    .collect()
            }),
            None => {
                let mut lines = Vec::new();
                (0..this.pos.len()).map(|i| one(&mut lines, i)).collect()
            }
        }
    }

    /// One step: new velocities from the old state, then motion.
    pub fn step(&mut self, pool: Option<&rayon::ThreadPool>) {
        let out = self.new_velocities(pool);
        self.last_min_dist = f64::INFINITY;
        for (i, (v, relaxed, n, nearest)) in out.into_iter().enumerate() {
            self.vel[i] = v;
            self.lp3_agent_steps += relaxed as u64;
            self.constraints += n as u64;
            self.last_min_dist = self.last_min_dist.min(nearest);
        }
        let dt = self.orca.dt;
        for (p, v) in self.pos.iter_mut().zip(&self.vel) {
            *p += *v * dt;
        }
    }
}

/// RVO2's circle example: `n` agents evenly on a circle of radius
/// `max(10, 0.4 n / (2 pi))` m, each going to its antipode.
pub fn circle(n: usize) -> (Vec<Vec2>, Vec<Vec2>) {
    let r = (0.4 * n as f64 / std::f64::consts::TAU).max(10.0);
    let pos: Vec<Vec2> = (0..n)
        .map(|i| Vec2::from_angle(i as f64 * std::f64::consts::TAU / n as f64) * r)
        .collect();
    let goals = pos.iter().map(|&p| -p).collect();
    (pos, goals)
}

/// Toward the goal at full speed, slowing so as not to overshoot in one step.
pub fn preferred(p: Vec2, goal: Vec2, v_max: f64, dt: f64) -> Vec2 {
    let d = goal - p;
    let dist = d.norm();
    if dist < 1e-12 {
        return Vec2::ZERO;
    }
    d * (v_max.min(dist / dt) / dist)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crowd(n: usize, mode: Mode) -> (Crowd, Vec<Vec2>) {
        let (pos, goals) = circle(n);
        let c = Crowd::new(
            pos,
            0.105,
            OrcaParams {
                time_horizon: 5.0,
                dt: 0.1,
                max_speed: 0.22,
                min_time_horizon: Some(0.1),
            },
            NeighbourParams {
                neighbor_dist: 1.5,
                max_neighbors: 10,
                mode,
            },
        );
        (c, goals)
    }

    #[test]
    fn threads_do_not_change_results() {
        let (mut a, goals) = crowd(60, Mode::Safe);
        let mut b = a.clone();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for _ in 0..200 {
            for c in [&mut a, &mut b] {
                for (i, g) in goals.iter().enumerate() {
                    c.pref[i] = preferred(c.pos[i], *g, 0.22, 0.1);
                }
            }
            a.step(None);
            b.step(Some(&pool));
        }
        for i in 0..a.pos.len() {
            assert_eq!(a.pos[i].x.to_bits(), b.pos[i].x.to_bits());
            assert_eq!(a.vel[i].y.to_bits(), b.vel[i].y.to_bits());
        }
    }
}

#[cfg(test)]
mod safe_tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn safe_mode_never_lets_a_pair_overlap_in_a_step() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut worst = f64::INFINITY;
        for _ in 0..50 {
            // A dense jam: agents 0.22-0.3 m apart heading to the centre.
            let mut pos = Vec::new();
            for gx in 0..8 {
                for gy in 0..8 {
                    pos.push(Vec2::new(
                        gx as f64 * 0.25 + rng.gen_range(-0.015..0.015),
                        gy as f64 * 0.25 + rng.gen_range(-0.015..0.015),
                    ));
                }
            }
            let mut c = Crowd::new(
                pos,
                0.105,
                OrcaParams {
                    time_horizon: 5.0,
                    dt: 0.1,
                    max_speed: 0.22,
                    min_time_horizon: Some(0.1),
                },
                NeighbourParams {
                    neighbor_dist: 1.5,
                    max_neighbors: 10,
                    mode: Mode::Safe,
                },
            );
            for i in 0..c.pos.len() {
                c.vel[i] = Vec2::new(rng.gen_range(-0.2..0.2), rng.gen_range(-0.2..0.2));
                c.pref[i] = (Vec2::new(0.875, 0.875) - c.pos[i]).normalized() * 0.22;
            }
            for _ in 0..20 {
                c.step(None);
                for i in 0..c.pos.len() {
                    for j in i + 1..c.pos.len() {
                        worst = worst.min(c.pos[i].dist(c.pos[j]));
                    }
                }
            }
        }
        assert!(worst >= 0.21 - 1e-9, "closest pair {worst}");
    }
}

#[cfg(test)]
mod circle_tests {
    use super::*;

    fn run(mode: Mode, steps: usize) -> (f64, u64) {
        let (pos, goals) = circle(100);
        let mut c = Crowd::new(
            pos,
            0.105,
            OrcaParams {
                time_horizon: 5.0,
                dt: 0.1,
                max_speed: 0.22,
                min_time_horizon: (mode == Mode::Safe).then_some(0.1),
            },
            NeighbourParams {
                neighbor_dist: 1.5,
                max_neighbors: 10,
                mode,
            },
        );
        let mut worst = f64::INFINITY;
        for _ in 0..steps {
            for (i, g) in goals.iter().enumerate() {
                c.pref[i] = preferred(c.pos[i], *g, 0.22, 0.1);
            }
            c.step(None);
            worst = worst.min(c.last_min_dist);
        }
        (worst, c.lp3_agent_steps)
    }

    #[test]
    fn rvo2_mode_overlaps_in_the_circle_and_safe_mode_does_not() {
        let (rvo2, _) = run(Mode::Rvo2, 800);
        assert!(
            rvo2 < 0.21,
            "RVO2's rule was expected to let agents overlap here: {rvo2}"
        );
        let (safe, _) = run(Mode::Safe, 800);
        assert!(safe >= 0.21 - 1e-9, "safe mode overlapped: {safe}");
    }
}
