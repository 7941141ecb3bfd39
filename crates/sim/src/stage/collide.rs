//! Stage 6: exact footprint contacts and the closest approach.

use crate::collision::{footprints_touch, near_pairs};
use crate::event::Event;
use crate::scenario::Scenario;
use crate::scratch::Scratch;
use crate::state::State;
use crate::tally::Tally;

/// Centre distance within which pairs are examined, m. Footprints cannot
/// touch beyond their diagonal (0.225 m for the Burger); the closest
/// approach is tracked among pairs within this reach.
pub const REACH: f64 = 0.5;

/// Counts new contacts (a pair that touches now and did not touch in the
/// previous step is one event) and tracks the minimum centre distance.
pub fn collide(s: &Scenario, state: &State, scratch: &mut Scratch, tally: &mut Tally) {
    let t = state.now();
    scratch.positions.clear();
    scratch
        .positions
        .extend(state.bodies.iter().map(|b| b.pose.p));
    let f = s.robot.footprint;
    let reach = REACH.max(f.length.hypot(f.width));
    near_pairs(
        &scratch.positions,
        reach,
        &mut scratch.cells,
        &mut scratch.pairs,
    );
    let mut touching = std::mem::take(&mut scratch.touching);
    touching.clear();
    for &(a, b) in &scratch.pairs {
        let (pa, pb) = (state.bodies[a as usize].pose, state.bodies[b as usize].pose);
        tally.min_separation = tally.min_separation.min(pa.p.dist(pb.p));
        if footprints_touch(pa, pb, f) {
            touching.push((a, b));
            if tally.touching.binary_search(&(a, b)).is_err() {
                tally.collisions += 1;
                scratch.events.push(Event::Collision { t, a, b });
            }
        }
    }
    scratch.touching = std::mem::replace(&mut tally.touching, touching);
}
