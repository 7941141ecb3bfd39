//! Stage 6: exact footprint contacts and the closest approach.

use crate::collision::rectangles_touch;
use crate::event::Event;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;
use crate::tally::Tally;
use rayon::prelude::*;
use swarmform_core::Vec2;

/// Centre distance within which pairs are examined, m. Footprints cannot
/// touch beyond their diagonal (0.225 m for the Burger); the closest
/// approach is tracked among pairs within this reach.
pub const REACH: f64 = 0.5;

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
    scratch.headings.clear();
    scratch
        .headings
        .extend(state.bodies.iter().map(|b| Vec2::from_angle(b.pose.theta)));
    let f = s.robot.footprint;
    // Footprints farther apart than their circumscribed circles cannot
    // touch: the exact test runs only inside that.
    let touch_sq = f.length.hypot(f.width).powi(2);
    let reach = REACH.max(f.length.hypot(f.width));
    let reach_sq = reach * reach;
    let (pos, heads) = (&scratch.positions, &scratch.headings);
    scratch.cells.build(pos, reach);
    let cells = &scratch.cells;
    // The closest approach and the touching pairs of the robots in `range`
    // with the robots of their own cell of higher index and of the cells
    // after theirs (every near pair once).
    let scan = |range: std::ops::Range<usize>| {
        let mut closest_sq = f64::INFINITY;
        let mut touch = Vec::new();
        for i in range {
            let p = pos[i];
            cells.forward(i, |j, q| {
                let j = j as usize;
                let d_sq = (q - p).norm_sq();
                if d_sq > reach_sq {
                    return;
                }
                closest_sq = closest_sq.min(d_sq);
                if d_sq <= touch_sq && rectangles_touch(p, heads[i], q, heads[j], f) {
                    touch.push((i.min(j) as u32, i.max(j) as u32));
                }
            });
        }
        (closest_sq, touch)
    };
    // Large swarms are scanned in chunks by the threads of the current
    // rayon pool; the minimum and the sorted pairs do not depend on how.
    let n = pos.len();
    let parts: Vec<(f64, Vec<(u32, u32)>)> = if n >= 2 * PARALLEL_CHUNK {
        (0..n.div_ceil(PARALLEL_CHUNK))
            .into_par_iter()
            .map(|c| scan(c * PARALLEL_CHUNK..((c + 1) * PARALLEL_CHUNK).min(n)))
            .collect()
    } else {
        vec![scan(0..n)]
    };
    let mut touching = std::mem::take(&mut scratch.touching);
    touching.clear();
    let mut closest_sq = f64::INFINITY;
    for (c, t) in parts {
        closest_sq = closest_sq.min(c);
        touching.extend(t);
    }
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
