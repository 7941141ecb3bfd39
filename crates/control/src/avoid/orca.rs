//! ORCA: each neighbour contributes a half-plane of velocities (taking half
//! the responsibility for avoiding it); the new velocity is the one closest
//! to the preferred velocity inside all half-planes and the speed disk,
//! found by an incremental 2D linear program; when the half-planes leave no
//! room, a 3D linear program finds the velocity that violates them least.
//!
//! Written from the paper; the structure of the linear programs follows it
//! (section 5). Where the paper leaves a constant open we use the values
//! RVO2 uses. Everything is generic over the number type ([`Real`]): we
//! plan in `f64`, and in `f32` the same code performs RVO2's operations in
//! RVO2's order, which is how [`Mode::Rvo2`] reproduces RVO2's velocities
//! bit for bit (checked by `scripts/check_rvo2.py` against the `pyrvo`
//! bindings).

use super::real::{Real, V2};
use super::Agent;
use swarmform_core::Vec2;

/// Gap the safety lines keep beyond touching, m (ours): agents that stop
/// exactly in contact leave each other no room to slide past.
pub const SAFETY_MARGIN: f64 = 0.005;

/// Two directions are parallel below this |det| (RVO2's `RVO_EPSILON`).
const PARALLEL: f64 = 1e-5;

/// A directed line; the permitted half-plane is to its left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line<S = f64> {
    /// A point on the line, m/s.
    pub point: V2<S>,
    /// Unit direction.
    pub dir: V2<S>,
}

/// A disk agent in the number type ORCA computes in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk<S> {
    /// Position, m.
    pub p: V2<S>,
    /// Velocity, m/s.
    pub v: V2<S>,
    /// Radius, m.
    pub r: S,
}

/// Anything ORCA can read as a [`Disk`].
pub trait AsDisk<S> {
    /// This agent as a disk.
    fn disk(&self) -> Disk<S>;
}

impl AsDisk<f64> for Agent {
    fn disk(&self) -> Disk<f64> {
        Disk {
            p: self.p.into(),
            v: self.v.into(),
            r: self.r,
        }
    }
}

impl<S: Copy> AsDisk<S> for Disk<S> {
    fn disk(&self) -> Disk<S> {
        *self
    }
}

/// ORCA parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrcaParams {
    /// Time horizon tau, s.
    pub time_horizon: f64,
    /// Simulation step, s (used when two agents already overlap).
    pub dt: f64,
    /// Speed limit, m/s.
    pub max_speed: f64,
    /// Ours (not in RVO2): when the half-planes leave no room, halve the
    /// time horizon and try again, down to this, s; `None` goes straight
    /// to the 3D program as RVO2 does.
    pub min_time_horizon: Option<f64>,
}

/// Which neighbours count, and how the velocities are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// As RVO2, bit for bit: the `max_neighbors` nearest within the
    /// neighbour distance, in RVO2's k-d tree order, computed in `f32`.
    Rvo2,
    /// Ours, in `f64`: as RVO2, plus every neighbour close enough to touch
    /// within two steps at full speed, however many there are. See
    /// `docs/results.md` ("Why RVO2's circle overlaps").
    Safe,
}

/// The ORCA half-plane that `a` must keep to with respect to `b`, for the
/// inverse time horizon `inv_tau` and inverse step `inv_dt`.
pub fn orca_line<S: Real>(a: &Disk<S>, b: &Disk<S>, inv_tau: S, inv_dt: S) -> Line<S> {
    let rel_p = b.p - a.p;
    let rel_v = a.v - b.v;
    let dist_sq = rel_p.norm_sq();
    let rr = a.r + b.r;
    let rr_sq = rr * rr;
    let (dir, u);
    if dist_sq > rr_sq {
        // Velocity relative to the centre of the truncated cone's cap.
        let w = rel_v - rel_p * inv_tau;
        let w_len_sq = w.norm_sq();
        let dot1 = w.dot(rel_p);
        if dot1 < S::ZERO && dot1 * dot1 > rr_sq * w_len_sq {
            // Closest point is on the cap (cut-off circle).
            let w_len = w_len_sq.sqrt();
            let unit_w = w.over(w_len);
            dir = V2::new(unit_w.y, -unit_w.x);
            u = unit_w * (rr * inv_tau - w_len);
        } else {
            // Closest point is on one of the cone's legs.
            let leg = (dist_sq - rr_sq).sqrt();
            dir = if rel_p.cross(w) > S::ZERO {
                V2::new(rel_p.x * leg - rel_p.y * rr, rel_p.x * rr + rel_p.y * leg).over(dist_sq)
            } else {
                -V2::new(rel_p.x * leg + rel_p.y * rr, -rel_p.x * rr + rel_p.y * leg).over(dist_sq)
            };
            u = dir * rel_v.dot(dir) - rel_v;
        }
    } else {
        // Already overlapping: get apart within one step.
        let w = rel_v - rel_p * inv_dt;
        let w_len = w.norm();
        // RVO2 divides by zero here (NaN); we pick a direction.
        let unit_w = if w_len > S::ZERO {
            w.over(w_len)
        } else {
            V2::new(S::ONE, S::ZERO)
        };
        dir = V2::new(unit_w.y, -unit_w.x);
        u = unit_w * (rr * inv_dt - w_len);
    }
    Line {
        point: a.v + u * S::HALF,
        dir,
    }
}

/// One-dimensional LP on line `k` subject to lines `0..k` and the disk of
/// `radius`. `Some(v)` is the optimum, `None` if infeasible.
fn lp1<S: Real>(
    lines: &[Line<S>],
    k: usize,
    radius: S,
    opt: V2<S>,
    dir_opt: bool,
) -> Option<V2<S>> {
    let l = lines[k];
    let dot = l.point.dot(l.dir);
    let disc = dot * dot + radius * radius - l.point.norm_sq();
    if disc < S::ZERO {
        return None;
    }
    let sq = disc.sqrt();
    let (mut t_left, mut t_right) = (-dot - sq, -dot + sq);
    let parallel = S::of(PARALLEL);
    for m in &lines[..k] {
        let denom = l.dir.cross(m.dir);
        let numer = m.dir.cross(l.point - m.point);
        if denom.abs() <= parallel {
            if numer < S::ZERO {
                return None;
            }
            continue;
        }
        let t = numer / denom;
        if denom >= S::ZERO {
            t_right = t_right.lesser(t);
        } else {
            t_left = t_left.greater(t);
        }
        if t_left > t_right {
            return None;
        }
    }
    let t = if dir_opt {
        if opt.dot(l.dir) > S::ZERO {
            t_right
        } else {
            t_left
        }
    } else {
        let t = l.dir.dot(opt - l.point);
        if t < t_left {
            t_left
        } else if t > t_right {
            t_right
        } else {
            t
        }
    };
    Some(l.point + l.dir * t)
}

/// Two-dimensional LP: the velocity closest to `opt` (or, with `dir_opt`,
/// farthest along the unit direction `opt`) inside every line's half-plane
/// and the disk. Returns the result and the index of the first line that
/// could not be satisfied (`lines.len()` if none).
pub fn lp2<S: Real>(lines: &[Line<S>], radius: S, opt: V2<S>, dir_opt: bool) -> (V2<S>, usize) {
    let mut result = if dir_opt {
        opt * radius
    } else if opt.norm_sq() > radius * radius {
        opt.unit() * radius
    } else {
        opt
    };
    for i in 0..lines.len() {
        if lines[i].dir.cross(lines[i].point - result) > S::ZERO {
            match lp1(lines, i, radius, opt, dir_opt) {
                Some(r) => result = r,
                None => return (result, i),
            }
        }
    }
    (result, lines.len())
}

/// Three-dimensional LP, run when [`lp2`] fails at line `begin`: minimises
/// the largest distance by which any line from `hard` on is violated; the
/// first `hard` lines are never relaxed.
pub fn lp3<S: Real>(
    lines: &[Line<S>],
    hard: usize,
    begin: usize,
    radius: S,
    mut result: V2<S>,
) -> V2<S> {
    let parallel = S::of(PARALLEL);
    let mut distance = S::ZERO;
    let mut proj: Vec<Line<S>> = Vec::with_capacity(lines.len());
    for i in begin.max(hard)..lines.len() {
        let li = lines[i];
        if li.dir.cross(li.point - result) > distance {
            proj.clear();
            proj.extend_from_slice(&lines[..hard]);
            for lj in &lines[hard..i] {
                let det = li.dir.cross(lj.dir);
                let point = if det.abs() <= parallel {
                    if li.dir.dot(lj.dir) > S::ZERO {
                        continue;
                    }
                    (li.point + lj.point) * S::HALF
                } else {
                    li.point + li.dir * (lj.dir.cross(li.point - lj.point) / det)
                };
                proj.push(Line {
                    point,
                    dir: (lj.dir - li.dir).unit(),
                });
            }
            let before = result;
            let (r, fail) = lp2(&proj, radius, V2::new(-li.dir.y, li.dir.x), true);
            result = if fail < proj.len() { before } else { r };
            distance = li.dir.cross(li.point - result);
        }
    }
    result
}

/// Ours: the half-plane `v . n <= (d - 2r) / (2 dt)` toward a neighbour at
/// distance `d` along unit `n`. If both agents of a pair keep to theirs,
/// their distance cannot fall below the sum of radii within the next step,
/// even along the way; `v = 0` always satisfies it (for `d >= 2r`), so a
/// set of them is never infeasible.
pub fn safety_line<S: Real>(a: &Disk<S>, b: &Disk<S>, dt: S, max_speed: S) -> Line<S> {
    let rel = b.p - a.p;
    let d = rel.norm();
    let n = if d > S::ZERO {
        rel.over(d)
    } else {
        V2::new(S::ONE, S::ZERO)
    };
    let c = ((d - a.r - b.r - S::of(SAFETY_MARGIN)) / (S::of(2.0) * dt))
        .greater(-(S::HALF * max_speed));
    Line {
        point: n * c,
        dir: V2::new(-n.y, n.x),
    }
}

/// ORCA's new velocity for `me` with preferred velocity `pref`, given its
/// neighbours in the order they should be considered (nearest first), in
/// the number type `S`. `lines` is scratch space. Returns the velocity and
/// whether the 3D program had to relax the constraints.
///
/// With `min_time_horizon` (our safe mode), every neighbour also adds a hard
/// [`safety_line`], and an infeasible program is retried with half the
/// horizon (a shorter truncation of every cone, so more room) until it is
/// feasible or the horizon reaches the minimum; the 3D program then relaxes
/// only the ORCA lines. RVO2's 3D compromise relaxes everything, which is
/// what lets its agents overlap.
pub fn orca_velocity<S: Real, N: AsDisk<S>>(
    me: &Disk<S>,
    pref: V2<S>,
    neighbours: &[N],
    p: &OrcaParams,
    lines: &mut Vec<Line<S>>,
) -> (V2<S>, bool) {
    let mut tau = S::of(p.time_horizon);
    let dt = S::of(p.dt);
    let max_speed = S::of(p.max_speed);
    let inv_dt = S::ONE / dt;
    // Safety lines are hard (never relaxed) in our mode.
    let hard = if p.min_time_horizon.is_some() {
        neighbours.len()
    } else {
        0
    };
    loop {
        let inv_tau = S::ONE / tau;
        lines.clear();
        if hard > 0 {
            lines.extend(
                neighbours
                    .iter()
                    .map(|b| safety_line(me, &b.disk(), dt, max_speed)),
            );
        }
        lines.extend(
            neighbours
                .iter()
                .map(|b| orca_line(me, &b.disk(), inv_tau, inv_dt)),
        );
        let (v, fail) = lp2(lines, max_speed, pref, false);
        if fail == lines.len() {
            return (v, false);
        }
        if fail < hard {
            // Boxed in by touching neighbours: only standing still keeps
            // every safety line (it satisfies all of them for d >= 2r).
            return (V2::zero(), true);
        }
        match p.min_time_horizon {
            Some(m) if (tau * S::HALF).to_f64() >= m => tau = tau * S::HALF,
            _ => return (lp3(lines, hard, fail, max_speed, v), true),
        }
    }
}

/// The speed `t` nearest `speed` (within `+-max_speed`) at which moving
/// along the unit direction `dir` keeps to every line of `lines`: what a
/// differential-drive robot, which can only move along its heading, may
/// drive at. Zero when no speed keeps to them all (zero keeps to every
/// [`safety_line`] of a pair not yet touching).
pub fn speed_along(lines: &[Line], dir: Vec2, speed: f64, max_speed: f64) -> f64 {
    let dir: V2<f64> = dir.into();
    let (mut lo, mut hi) = (-max_speed, max_speed);
    for l in lines {
        // Inside: cross(l.dir, l.point - t dir) <= 0.
        let k = l.dir.cross(dir);
        let c = l.dir.cross(l.point);
        if k.abs() <= 1e-12 {
            if c > 0.0 {
                return 0.0;
            }
        } else if k > 0.0 {
            lo = lo.max(c / k);
        } else {
            hi = hi.min(c / k);
        }
    }
    if lo > hi {
        0.0
    } else {
        speed.clamp(lo, hi)
    }
}

/// [`orca_velocity`] in `f64`, on [`Agent`]s.
pub fn new_velocity(
    me: &Agent,
    pref: Vec2,
    neighbours: &[Agent],
    p: &OrcaParams,
    lines: &mut Vec<Line>,
) -> (Vec2, bool) {
    let (v, relaxed) = orca_velocity(&me.disk(), pref.into(), neighbours, p, lines);
    (v.into(), relaxed)
}
#[cfg(test)]
mod tests {
    use super::*;

    const P: OrcaParams = OrcaParams {
        time_horizon: 5.0,
        dt: 0.1,
        max_speed: 0.22,
        min_time_horizon: None,
    };

    fn agent(x: f64, y: f64, vx: f64, vy: f64) -> Agent {
        Agent {
            p: Vec2::new(x, y),
            v: Vec2::new(vx, vy),
            r: 0.105,
        }
    }

    #[test]
    fn unobstructed_agent_keeps_its_preference() {
        let me = agent(0.0, 0.0, 0.0, 0.0);
        let far = agent(10.0, 0.0, 0.0, 0.0);
        let (v, relaxed) = new_velocity(&me, Vec2::new(0.2, 0.0), &[far], &P, &mut Vec::new());
        assert!((v - Vec2::new(0.2, 0.0)).norm() < 1e-12 && !relaxed);
        // Faster than allowed: clipped to the speed disk.
        let (v, _) = new_velocity(&me, Vec2::new(1.0, 0.0), &[], &P, &mut Vec::new());
        assert!((v.norm() - 0.22).abs() < 1e-12);
    }

    #[test]
    fn head_on_pair_sidesteps_symmetrically_and_never_touches() {
        let (mut a, mut b) = (agent(-1.0, 0.001, 0.0, 0.0), agent(1.0, -0.001, 0.0, 0.0));
        let mut lines = Vec::new();
        let mut min_d = f64::INFINITY;
        for _ in 0..300 {
            let (va, _) = new_velocity(
                &a,
                (Vec2::new(1.0, 0.0) - a.p).normalized() * 0.22,
                &[b],
                &P,
                &mut lines,
            );
            let (vb, _) = new_velocity(
                &b,
                (Vec2::new(-1.0, 0.0) - b.p).normalized() * 0.22,
                &[a],
                &P,
                &mut lines,
            );
            a.v = va;
            b.v = vb;
            a.p += va * P.dt;
            b.p += vb * P.dt;
            min_d = min_d.min(a.p.dist(b.p));
            // Reciprocity: the two new velocities mirror each other.
            assert!((va + vb).norm() < 1e-9);
        }
        assert!(min_d >= 0.21 - 1e-9, "{min_d}");
        assert!(
            a.p.x > 0.9 && b.p.x < -0.9,
            "did not pass: {:?} {:?}",
            a.p,
            b.p
        );
    }

    #[test]
    fn every_half_plane_holds_when_feasible() {
        // A ring of neighbours moving inward: the LP's answer satisfies all
        // lines (or the program reports relaxation).
        let me = agent(0.0, 0.0, 0.1, 0.0);
        let ns: Vec<Agent> = (0..6)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 6.0;
                agent(
                    0.5 * a.cos(),
                    0.5 * a.sin(),
                    -0.05 * a.cos(),
                    -0.05 * a.sin(),
                )
            })
            .collect();
        let mut lines = Vec::new();
        let (v, relaxed) = new_velocity(&me, Vec2::new(0.2, 0.0), &ns, &P, &mut lines);
        assert!(v.norm() <= 0.22 + 1e-12);
        if !relaxed {
            for l in &lines {
                assert!(l.dir.cross(l.point - v.into()) <= 1e-9);
            }
        }
    }

    #[test]
    fn speed_along_the_heading_keeps_the_safety_line() {
        // A neighbour 0.22 m ahead on +x: closing in is capped, backing
        // away is free, and sideways motion is not limited at all.
        let me = agent(0.0, 0.0, 0.0, 0.0).disk();
        let other = agent(0.22, 0.0, 0.0, 0.0).disk();
        let line = safety_line(&me, &other, 0.1, 0.22);
        let cap = (0.22 - 0.21 - SAFETY_MARGIN) / 0.2;
        let ahead = speed_along(&[line], Vec2::new(1.0, 0.0), 0.2, 0.22);
        assert!((ahead - cap).abs() < 1e-12, "{ahead}");
        assert_eq!(speed_along(&[line], Vec2::new(1.0, 0.0), -0.2, 0.22), -0.2);
        assert_eq!(speed_along(&[line], Vec2::new(0.0, 1.0), 0.2, 0.22), 0.2);
        // Overlapping by 1 cm: only backing away keeps the line, fast
        // enough to be clear (with the margin) within two steps.
        let touching = safety_line(&me, &agent(0.2, 0.0, 0.0, 0.0).disk(), 0.1, 0.22);
        let v = speed_along(&[touching], Vec2::new(1.0, 0.0), 0.2, 0.22);
        assert!((v + 0.075).abs() < 1e-12, "{v}");
    }
}
