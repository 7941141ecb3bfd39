//! Holonomic disk agents under ORCA, the model of RVO2's examples: used to
//! check our ORCA against RVO2 and to benchmark it (`swarmform bench
//! orca-circle --holonomic`).
//!
//! Each step: every agent's neighbours are found, every new velocity is
//! computed from the old state (split among a team of threads with
//! [`in_team`]; the result does not depend on it), then every agent moves
//! `v dt`. Our safe mode works in `f64` with a spatial hash (neighbours
//! sorted by distance, then id); [`Mode::Rvo2`] works in `f32` with RVO2's k-d tree
//! ([`crate::rvo2_tree`]) and reproduces RVO2's steps bit for bit.

use crate::rvo2_tree::Tree;
use crate::team::{share, Team};
use std::ops::Range;
use std::sync::{Mutex, PoisonError, RwLock, RwLockWriteGuard};
use swarmform_control::avoid::orca::{new_velocity, orca_velocity, Disk, Line, Mode, OrcaParams};
use swarmform_control::avoid::real::V2;
use swarmform_control::avoid::Agent;
use swarmform_core::Vec2;
use swarmform_sim::spatial::CellHash;

/// Neighbour selection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeighbourParams {
    /// Only agents closer than this count, m.
    pub neighbor_dist: f64,
    /// At most this many nearest (safe mode keeps more when they are
    /// close enough to touch within two steps).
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
    grid: CellHash,
    tree: Tree,
    /// Positions in `f32`, for [`Mode::Rvo2`].
    pos32: Vec<V2<f32>>,
}

/// Per-thread scratch buffers of one velocity computation.
#[derive(Debug, Default)]
struct Scratch {
    found: Vec<(f64, u32)>,
    agents: Vec<Agent>,
    lines: Vec<Line>,
    found32: Vec<(f32, u32)>,
    disks32: Vec<Disk<f32>>,
    lines32: Vec<Line<f32>>,
}

/// What one agent's velocity computation gives.
#[derive(Debug, Clone, Copy)]
pub struct NewVelocity {
    /// The new velocity, m/s.
    pub v: Vec2,
    /// Whether the 3D program relaxed the constraints.
    pub relaxed: bool,
    /// Neighbours considered.
    pub neighbours: usize,
    /// Distance to the nearest of them, m.
    pub nearest: f64,
}

impl Crowd {
    /// A crowd at rest at `pos` (in [`Mode::Rvo2`], rounded to `f32`, as
    /// RVO2 stores them).
    pub fn new(pos: Vec<Vec2>, radius: f64, orca: OrcaParams, nb: NeighbourParams) -> Crowd {
        let n = pos.len();
        let pos = if nb.mode == Mode::Rvo2 {
            pos.iter().map(|&p| V2::<f32>::of(p).to_vec2()).collect()
        } else {
            pos
        };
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
            grid: CellHash::default(),
            tree: Tree::default(),
            pos32: Vec::new(),
        }
    }

    /// Our neighbours of agent `i` (the hash must be built for the current
    /// positions): every agent within the neighbour distance, nearest
    /// first (ties by id), cut to `max_neighbors` but keeping everyone who
    /// could touch within two steps.
    fn neighbours_into(&self, i: usize, found: &mut Vec<(f64, u32)>) {
        found.clear();
        let p = self.pos[i];
        let nd_sq = self.nb.neighbor_dist * self.nb.neighbor_dist;
        self.grid.around(p, |j| {
            if j as usize == i {
                return;
            }
            let d = (self.pos[j as usize] - p).norm_sq();
            if d < nd_sq {
                found.push((d, j));
            }
        });
        found.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let reach = 2.0 * self.radius + 4.0 * self.orca.max_speed * self.orca.dt;
        let close = found.partition_point(|&(d, _)| d < reach * reach);
        found.truncate(self.nb.max_neighbors.max(close));
    }

    /// Agent `i`'s new velocity in our safe mode (`f64`, hashed neighbours).
    fn safe_velocity(&self, s: &mut Scratch, i: usize) -> NewVelocity {
        self.neighbours_into(i, &mut s.found);
        s.agents.clear();
        s.agents.extend(s.found.iter().map(|&(_, j)| Agent {
            p: self.pos[j as usize],
            v: self.vel[j as usize],
            r: self.radius,
        }));
        let me = Agent {
            p: self.pos[i],
            v: self.vel[i],
            r: self.radius,
        };
        let (v, relaxed) = new_velocity(&me, self.pref[i], &s.agents, &self.orca, &mut s.lines);
        NewVelocity {
            v,
            relaxed,
            neighbours: s.agents.len(),
            nearest: s.found.first().map_or(f64::INFINITY, |n| n.0.sqrt()),
        }
    }

    /// Agent `i`'s new velocity as RVO2 computes it (`f32`, RVO2's tree;
    /// `pos32` and the tree must be built).
    fn rvo2_velocity(&self, s: &mut Scratch, i: usize) -> NewVelocity {
        let nd = self.nb.neighbor_dist as f32;
        self.tree.neighbours(
            &self.pos32,
            i,
            nd * nd,
            self.nb.max_neighbors,
            &mut s.found32,
        );
        let r = self.radius as f32;
        let disk = |j: usize| Disk {
            p: self.pos32[j],
            v: V2::<f32>::of(self.vel[j]),
            r,
        };
        s.disks32.clear();
        s.disks32
            .extend(s.found32.iter().map(|&(_, j)| disk(j as usize)));
        let (v, relaxed) = orca_velocity(
            &disk(i),
            V2::<f32>::of(self.pref[i]),
            &s.disks32,
            &self.orca,
            &mut s.lines32,
        );
        NewVelocity {
            v: v.to_vec2(),
            relaxed,
            neighbours: s.disks32.len(),
            nearest: s
                .found32
                .first()
                .map_or(f64::INFINITY, |n| self.pos[n.1 as usize].dist(self.pos[i])),
        }
    }

    /// Builds the neighbour index for the current positions; required
    /// before [`Crowd::velocities`].
    pub fn prepare(&mut self) {
        if self.nb.mode == Mode::Rvo2 {
            self.pos32.clear();
            self.pos32
                .extend(self.pos.iter().map(|&p| V2::<f32>::of(p)));
            self.tree.build(&self.pos32);
        } else {
            self.grid.build(&self.pos, self.nb.neighbor_dist);
        }
    }

    /// The new velocities of agents `range`, from the current state,
    /// appended to `out` (after [`Crowd::prepare`]). Each depends on the
    /// state alone, so any split of the agents gives the same velocities.
    pub fn velocities(&self, range: Range<usize>, out: &mut Vec<NewVelocity>) {
        let mut s = Scratch::default();
        let rvo2 = self.nb.mode == Mode::Rvo2;
        out.extend(range.map(|i| {
            if rvo2 {
                self.rvo2_velocity(&mut s, i)
            } else {
                self.safe_velocity(&mut s, i)
            }
        }));
    }

    /// The new velocity of every agent, from the current state.
    pub fn new_velocities(&mut self) -> Vec<NewVelocity> {
        self.prepare();
        let mut out = Vec::with_capacity(self.pos.len());
        self.velocities(0..self.pos.len(), &mut out);
        out
    }

    /// Takes the new velocities and moves every agent `v dt` (in
    /// [`Mode::Rvo2`], RVO2's single-precision `p += v dt`).
    pub fn apply(&mut self, out: &[NewVelocity]) {
        self.last_min_dist = f64::INFINITY;
        for (i, nv) in out.iter().enumerate() {
            self.vel[i] = nv.v;
            self.lp3_agent_steps += nv.relaxed as u64;
            self.constraints += nv.neighbours as u64;
            self.last_min_dist = self.last_min_dist.min(nv.nearest);
        }
        let dt = self.orca.dt;
        if self.nb.mode == Mode::Rvo2 {
            let dt32 = dt as f32;
            for (p, v) in self.pos.iter_mut().zip(&self.vel) {
                *p = (V2::<f32>::of(*p) + V2::<f32>::of(*v) * dt32).to_vec2();
            }
        } else {
            for (p, v) in self.pos.iter_mut().zip(&self.vel) {
                *p += *v * dt;
            }
        }
    }

    /// One step: new velocities from the old state, then motion.
    pub fn step(&mut self) {
        let out = self.new_velocities();
        self.apply(&out);
    }
}

/// A crowd whose velocity phases are shared by a [`Team`] of threads: see
/// [`in_team`].
#[derive(Debug)]
pub struct TeamCrowd {
    crowd: RwLock<Crowd>,
    shares: Vec<Mutex<Vec<NewVelocity>>>,
    team: Team,
}

impl TeamCrowd {
    /// The crowd, for reading or changing it between phases.
    pub fn crowd(&self) -> RwLockWriteGuard<'_, Crowd> {
        self.crowd.write().unwrap_or_else(PoisonError::into_inner)
    }

    /// [`Crowd::new_velocities`], the agents split among the team.
    pub fn new_velocities(&self) -> Vec<NewVelocity> {
        self.crowd().prepare();
        self.team.run(|| self.share(0));
        let mut out = Vec::new();
        for s in &self.shares {
            out.append(&mut s.lock().unwrap_or_else(PoisonError::into_inner));
        }
        out
    }

    /// [`Crowd::step`], the velocities computed by the team.
    pub fn step(&self) {
        let out = self.new_velocities();
        self.crowd().apply(&out);
    }

    fn share(&self, member: usize) {
        let c = self.crowd.read().unwrap_or_else(PoisonError::into_inner);
        let mut out = self.shares[member]
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        out.clear();
        c.velocities(share(c.pos.len(), self.team.members(), member), &mut out);
    }
}

/// Runs `body` with `crowd` in a team of `threads` threads (the caller's
/// included), whose helpers spin between phases; returns the crowd and
/// what `body` returned. Results are the same for every thread count.
pub fn in_team<R>(crowd: Crowd, threads: usize, body: impl FnOnce(&TeamCrowd) -> R) -> (Crowd, R) {
    let threads = threads.max(1);
    let tc = TeamCrowd {
        crowd: RwLock::new(crowd),
        shares: (0..threads).map(|_| Mutex::new(Vec::new())).collect(),
        team: Team::new(threads),
    };
    let r = std::thread::scope(|scope| {
        for member in 1..threads {
            let tc = &tc;
            scope.spawn(move || {
                crate::team::pin(member);
                tc.team.serve(member, |m| tc.share(m))
            });
        }
        // Stop the helpers however `body` ends.
        struct Stop<'a>(&'a Team);
        impl Drop for Stop<'_> {
            fn drop(&mut self) {
                self.0.stop();
            }
        }
        let _stop = Stop(&tc.team);
        let pinned = (threads > 1).then(|| crate::team::pin(0)).flatten();
        let r = body(&tc);
        crate::team::unpin(pinned);
        r
    });
    (
        tc.crowd
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner),
        r,
    )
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
        let (b, ()) = in_team(a.clone(), 2, |tc| {
            for _ in 0..200 {
                {
                    let mut c = tc.crowd();
                    for (i, g) in goals.iter().enumerate() {
                        c.pref[i] = preferred(c.pos[i], *g, 0.22, 0.1);
                    }
                }
                tc.step();
            }
        });
        for _ in 0..200 {
            for (i, g) in goals.iter().enumerate() {
                a.pref[i] = preferred(a.pos[i], *g, 0.22, 0.1);
            }
            a.step();
        }
        for i in 0..a.pos.len() {
            assert_eq!(a.pos[i].x.to_bits(), b.pos[i].x.to_bits());
            assert_eq!(a.vel[i].y.to_bits(), b.vel[i].y.to_bits());
        }
        assert_eq!(a.constraints, b.constraints);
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
                c.step();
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
            c.step();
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
