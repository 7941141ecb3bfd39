//! The paper's velocity obstacles:
//! `VO_i|j = { v | exists t > 0 : p_i + t v in B(p_j + t v_j, r_i + r_j) }`,
//! and `v* = argmin ||v - v_pref||` over velocities outside every VO within
//! the speed limit.
//!
//! The feasible set is not convex, so the minimum is searched over a
//! candidate set that contains it whenever it lies on a cone's leg or the
//! speed circle: the preferred velocity, its projections onto every leg,
//! the legs' crossings with the speed circle and with each other, and 64
//! points on the circle. When nothing is free (a robot boxed in), the
//! candidate with the latest first contact wins.

use super::Agent;
use swarmform_core::Vec2;

/// Whether velocity `v` of `a` leads to contact with `b` at some t > 0
/// (with `b` keeping its velocity); returns the time of first contact.
pub fn time_to_contact(a: &Agent, v: Vec2, b: &Agent) -> Option<f64> {
    let rel_p = b.p - a.p;
    let w = v - b.v;
    let rr = a.r + b.r;
    let c = rel_p.norm_sq() - rr * rr;
    if c <= 0.0 {
        return Some(0.0);
    }
    let aa = w.norm_sq();
    let bb = w.dot(rel_p);
    if aa == 0.0 || bb <= 0.0 {
        return None;
    }
    let disc = bb * bb - aa * c;
    (disc >= 0.0).then(|| (bb - disc.sqrt()) / aa)
}

/// Whether velocity `v` of `a` brings it closer to `b` than the combined
/// radii less `slack` (m) at some t > 0: inside the VO, not on its boundary.
pub fn penetrates(a: &Agent, v: Vec2, b: &Agent, slack: f64) -> bool {
    let rel_p = b.p - a.p;
    let w = v - b.v;
    let rr = a.r + b.r - slack;
    if rel_p.norm_sq() <= rr * rr {
        return true;
    }
    let aa = w.norm_sq();
    let bb = w.dot(rel_p);
    if aa == 0.0 || bb <= 0.0 {
        return false;
    }
    rel_p.norm_sq() - bb * bb / aa < rr * rr
}

/// The two legs of `VO_a|b` as (apex, unit direction), apex at `b.v`.
fn legs(a: &Agent, b: &Agent) -> Option<[(Vec2, Vec2); 2]> {
    let rel_p = b.p - a.p;
    let d = rel_p.norm();
    let rr = a.r + b.r;
    if d <= rr {
        return None;
    }
    let half = (rr / d).asin();
    let base = rel_p.angle();
    Some([
        (b.v, Vec2::from_angle(base + half)),
        (b.v, Vec2::from_angle(base - half)),
    ])
}

/// The paper's choice of velocity: closest to `pref` outside every VO and
/// within `max_speed`.
pub fn vo_velocity(me: &Agent, pref: Vec2, neighbours: &[Agent], max_speed: f64) -> Vec2 {
    let clamp = |v: Vec2| {
        if v.norm() > max_speed {
            v.normalized() * max_speed
        } else {
            v
        }
    };
    let mut cands = vec![clamp(pref), Vec2::ZERO];
    let all_legs: Vec<(Vec2, Vec2)> = neighbours
        .iter()
        .filter_map(|b| legs(me, b))
        .flatten()
        .collect();
    for &(apex, dir) in &all_legs {
        let t = (pref - apex).dot(dir).max(0.0);
        cands.push(clamp(apex + dir * t));
        // Crossings of the leg with the speed circle.
        let (bq, cq) = (apex.dot(dir), apex.norm_sq() - max_speed * max_speed);
        let disc = bq * bq - cq;
        if disc >= 0.0 {
            for t in [-bq - disc.sqrt(), -bq + disc.sqrt()] {
                if t >= 0.0 {
                    cands.push(apex + dir * t);
                }
            }
        }
    }
    for (i, &(a1, d1)) in all_legs.iter().enumerate() {
        for &(a2, d2) in &all_legs[i + 1..] {
            let den = d1.cross(d2);
            if den.abs() > 1e-12 {
                let t = (a2 - a1).cross(d2) / den;
                if t >= 0.0 {
                    cands.push(clamp(a1 + d1 * t));
                }
            }
        }
    }
    for k in 0..64 {
        cands.push(Vec2::from_angle(k as f64 * std::f64::consts::TAU / 64.0) * max_speed);
    }
    // Candidates on a leg sit on the VO's boundary (the optimum is an
    // infimum there): boundary points count as free.
    let free = |v: Vec2| neighbours.iter().all(|b| !penetrates(me, v, b, 1e-9));
    let best_free = cands
        .iter()
        .copied()
        .filter(|&v| free(v))
        .min_by(|x, y| x.dist(pref).total_cmp(&y.dist(pref)));
    best_free.unwrap_or_else(|| {
        let ttc = |v: Vec2| {
            neighbours
                .iter()
                .filter_map(|b| time_to_contact(me, v, b))
                .fold(f64::INFINITY, f64::min)
        };
        cands
            .into_iter()
            .max_by(|x, y| ttc(*x).total_cmp(&ttc(*y)))
            .unwrap_or(Vec2::ZERO)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agent(x: f64, y: f64, vx: f64, vy: f64) -> Agent {
        Agent {
            p: Vec2::new(x, y),
            v: Vec2::new(vx, vy),
            r: 0.105,
        }
    }

    #[test]
    fn contact_time_matches_closed_form() {
        let a = agent(0.0, 0.0, 0.0, 0.0);
        let b = agent(1.0, 0.0, 0.0, 0.0);
        // Closing at 0.5 m/s from 1 m, contact at 1 - 0.21 = 0.79 m.
        let t = time_to_contact(&a, Vec2::new(0.5, 0.0), &b).unwrap();
        assert!((t - 0.79 / 0.5).abs() < 1e-12);
        assert!(time_to_contact(&a, Vec2::new(-0.5, 0.0), &b).is_none());
        assert!(time_to_contact(&a, Vec2::new(0.5, 0.5), &b).is_none());
    }

    #[test]
    fn chosen_velocity_is_outside_every_cone_and_near_the_preference() {
        let me = agent(0.0, 0.0, 0.0, 0.0);
        let ahead = agent(0.6, 0.0, 0.0, 0.0);
        let pref = Vec2::new(0.2, 0.0);
        let v = vo_velocity(&me, pref, &[ahead], 0.22);
        assert!(!penetrates(&me, v, &ahead, 1e-9), "{v:?}");
        assert!(penetrates(&me, pref, &ahead, 1e-9));
        // The optimum lies on a leg: half-angle asin(0.21 / 0.6).
        let half = (0.21f64 / 0.6).asin();
        let on_leg = Vec2::from_angle(half) * (0.2 * half.cos());
        assert!(
            (v.dist(pref) - on_leg.dist(pref)).abs() < 1e-9,
            "{v:?} vs {on_leg:?}"
        );
        assert!(v.norm() <= 0.22 + 1e-12);
    }
}
