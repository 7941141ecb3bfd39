//! The move onto the lattice, ordered by the space each step sweeps.
//!
//! A start formation on a grid of the target's spacing, offset from the
//! target's lattice by `(dx, dy)` (each under half a cell), moves onto it
//! in two legs per robot: first along x by `dx`, then along y by `dy`
//! (either may be empty), turning on the spot before a leg where its
//! heading is off the leg's axis. Robots stand closer than a cell apart
//! during this, so the per-cell order of the lattice does not apply;
//! instead every turn, leg and standing pose is given the region it may
//! cover ([`super::region`]) and the turns and legs are put in one order:
//! turns toward x, x legs, turns toward y, y legs, then every lattice
//! move; among the legs of one kind, the robot further ahead in the
//! direction of travel first, and among the turns of one kind, the robots
//! on cells of the checkerboard's colour 0 first, then those further
//! ahead. A turn or leg waits for each other robot to have left every
//! state it conflicts with that comes earlier in that order; a turn
//! nearer an earlier turn than the turn margin allows (two robots' estimate
//! errors), though clear of it by the plan, waits for that robot to have
//! turned. Waits only point backward in the order, so they cannot
//! deadlock. Robots on 4-neighbouring cells are of two colours, so turns
//! held apart by the margin go in two waves, not down a row one by one.

use super::region::{apart, Body, Region};
use swarmform_core::{Reached, Vec2};

/// Path index of the point after the x leg.
pub const AFTER_X: u32 = 1;
/// Path index of the robot's first lattice cell.
pub const ON_LATTICE: u32 = 2;

/// Order of all turns and legs: (kind, minus the distance ahead, robot).
type Key = (u8, i64, u32);

/// The kind of every lattice move and turn on the lattice: after all of
/// the move onto it.
const LATTICE: Key = (9, 0, 0);

/// One state of a robot before it is on the lattice.
#[derive(Debug, Clone)]
struct State {
    region: Region,
    /// Its place in the order: a standing state takes the key of the turn
    /// or leg that led to it.
    key: Key,
    /// Path index reached once the robot has left this state.
    exit: u32,
    /// What it is, for finding a robot's own turns and legs.
    what: What,
    /// A leg's ends.
    line: Option<(Vec2, Vec2)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum What {
    Standing,
    /// Turning on the spot at path index `at`.
    Turn {
        at: u32,
    },
    /// Driving the leg that ends at path index `to`.
    Leg {
        to: u32,
    },
}

/// Every robot's states before the lattice, and its first two path
/// points after its deployed position.
pub struct Onto {
    states: Vec<Vec<State>>,
    /// Per robot, the point after the x leg and its first lattice cell.
    pub points: Vec<[Vec2; 2]>,
    body: Body,
    margin: f64,
    /// More gap kept between two turns, m.
    turn_margin: f64,
    /// Whether a leg may follow the leg ahead on its line (rule H5).
    follow: bool,
}

fn key(kind: u8, p: Vec2, dir: Vec2, robot: u32) -> Key {
    (kind, -(p.dot(dir) * 1e6).round() as i64, robot)
}

/// The key of a turn: [`key`], with robots on cells of colour 1 after
/// every robot of colour 0 (a distance ahead is under 2^41 micrometres).
fn turn_key(kind: u8, p: Vec2, dir: Vec2, robot: u32, colour: bool) -> Key {
    let (kind, ahead, robot) = key(kind, p, dir, robot);
    (kind, (i64::from(colour) << 42) + ahead, robot)
}

/// Whether leg `ahead` is on the same line as leg `leg`, driven the same
/// way and ahead of it, by at least a leg's length (the follower ends
/// where the leader started, or short of it).
fn in_line(leg: &State, ahead: &State) -> bool {
    let (Some((a, b)), Some((c, d))) = (leg.line, ahead.line) else {
        return false;
    };
    let (u, v) = (b - a, d - c);
    let len = u.norm();
    len > 1e-9 && u.dist(v) < 1e-9 && (c - a).cross(u).abs() < 1e-9 * len && (c - b).dot(u) >= -1e-9
}

fn parallel(a: Vec2, b: Vec2) -> bool {
    a.dot(b).abs() > (0.05f64).cos()
}

impl Onto {
    /// The move onto the lattice of robots deployed at `starts` facing
    /// `headings`, each shifted by its `shifts` (one rigid shift, or, when
    /// re-planning, each robot's own) onto a cell of the checkerboard's
    /// colour `colours` (true: 1); `margins`: the gap kept between any two
    /// regions and the more kept between two turns; `follow`: a leg may
    /// follow the leg ahead of it on its line (rule H5).
    pub fn new(
        starts: &[Vec2],
        headings: &[f64],
        shifts: &[Vec2],
        colours: &[bool],
        body: Body,
        (margin, turn_margin): (f64, f64),
        follow: bool,
    ) -> Onto {
        let mut states = Vec::with_capacity(starts.len());
        let mut points = Vec::with_capacity(starts.len());
        let robots = starts.iter().zip(headings).zip(shifts).zip(colours);
        for (i, (((&p, &th), &shift), &colour)) in robots.enumerate() {
            let id = i as u32;
            let x = p + Vec2::new(shift.x, 0.0);
            let s = x + Vec2::new(0.0, shift.y);
            let mut heading = Vec2::from_angle(th);
            let mut st = vec![State {
                region: body.standing(p, heading),
                key: (0, i64::MIN, id),
                exit: 0,
                what: What::Standing,
                line: None,
            }];
            let legs = [
                (p, x, AFTER_X, 1u8, Vec2::new(shift.x.signum(), 0.0)),
                (x, s, ON_LATTICE, 3u8, Vec2::new(0.0, shift.y.signum())),
            ];
            for (a, b, to, kind, dir) in legs {
                if a.dist(b) < 1e-12 {
                    continue;
                }
                if !parallel(heading, dir) {
                    let k = turn_key(kind, p, dir, id, colour);
                    st.push(State {
                        region: body.turning(a),
                        key: k,
                        exit: 0,
                        what: What::Turn { at: to - 1 },
                        line: None,
                    });
                    st.push(State {
                        region: body.standing(a, dir),
                        key: k,
                        exit: 0,
                        what: What::Standing,
                        line: None,
                    });
                    heading = dir;
                }
                let k = key(kind + 1, p, dir, id);
                st.push(State {
                    region: body.drive(a, b),
                    key: k,
                    exit: to,
                    what: What::Leg { to },
                    line: Some((a, b)),
                });
                if to < ON_LATTICE {
                    st.push(State {
                        region: body.standing(b, dir),
                        key: k,
                        exit: 0,
                        what: What::Standing,
                        line: None,
                    });
                }
            }
            // A robot leaves a state where it stands or turns when it ends
            // its next leg.
            let mut next_exit = ON_LATTICE;
            for s in st.iter_mut().rev() {
                if let What::Leg { to } = s.what {
                    next_exit = to;
                } else {
                    s.exit = next_exit;
                }
            }
            states.push(st);
            points.push([x, s]);
        }
        Onto {
            states,
            points,
            body,
            margin,
            turn_margin,
            follow,
        }
    }

    /// For every robot, how many y legs onto the lattice must end one
    /// after another before its own can: the step of the plan before which
    /// it cannot leave its first lattice cell. (One step of the plan is a
    /// move of a cell; a y leg is at most half of one.)
    pub fn release(&self) -> Vec<u32> {
        // Robots by their place in the order of y legs, ahead first.
        let mut order: Vec<(Key, usize)> = (0..self.states.len())
            .filter_map(|i| {
                self.states[i]
                    .iter()
                    .find(|s| s.what == What::Leg { to: ON_LATTICE })
                    .map(|s| (s.key, i))
            })
            .collect();
        order.sort_unstable();
        let mut depth = vec![0u32; self.states.len()];
        for &(_, i) in &order {
            let leg = self.states[i]
                .iter()
                .find(|s| s.what == What::Leg { to: ON_LATTICE });
            if let Some(leg) = leg {
                for (k, states) in self.states.iter().enumerate() {
                    let ahead = states.iter().find(|s| {
                        s.key < leg.key
                            && s.exit == ON_LATTICE
                            && s.what == (What::Leg { to: ON_LATTICE })
                            && !apart(&leg.region, &s.region, self.margin)
                    });
                    if let Some(ahead) = ahead.filter(|_| k != i) {
                        // Behind it on its line, it drives off with it.
                        let step = u32::from(!(self.follow && in_line(leg, ahead)));
                        depth[i] = depth[i].max(depth[k] + step);
                    }
                }
            }
        }
        depth
    }

    /// The waits of robot `i`'s leg onto the lattice ending at path index
    /// `to` (1: the x leg, 2: the y leg), among robots `near`.
    pub fn leg_waits(&self, i: usize, to: u32, near: &[usize]) -> Vec<Reached> {
        match self.states[i].iter().find(|s| s.what == What::Leg { to }) {
            Some(leg) => {
                let mut waits = self.waits_of(&leg.region, leg.key, Some(leg), false, i, near);
                // Turned in waves, it drives off with the neighbours it
                // waited for or that waited for it, all turned: one that
                // drove off a turn ahead would stay that far ahead, beyond
                // a 0.3 m radio's reach of them.
                let turn = self.states[i]
                    .iter()
                    .find(|s| s.what == What::Turn { at: to - 1 });
                if let Some(turn) = turn.filter(|_| to > AFTER_X) {
                    waits.extend(self.turns_beside(&turn.region, None, i, near));
                }
                waits
            }
            None => Vec::new(),
        }
    }

    /// The waits of robot `i`'s turn on the spot at path index `at`
    /// (0 or 1), among robots `near`.
    pub fn turn_waits(&self, i: usize, at: u32, near: &[usize]) -> Vec<Reached> {
        match self.states[i].iter().find(|s| s.what == What::Turn { at }) {
            // Where it was deployed a robot stands where it was put: no
            // estimate's error to allow for there.
            Some(turn) => self.waits_of(&turn.region, turn.key, None, at > 0, i, near),
            None => Vec::new(),
        }
    }

    /// The waits of a lattice move of robot `i` from `from` to `to`.
    pub fn lattice_waits(&self, i: usize, from: Vec2, to: Vec2, near: &[usize]) -> Vec<Reached> {
        let region = self.body.drive(from, to);
        self.waits_of(&region, LATTICE, None, false, i, near)
    }

    /// The waits of a turn on the spot on the lattice at `at` (the turn
    /// margin is the move onto the lattice's: on the lattice, turns are
    /// ordered between neighbours, `turns.rs`).
    pub fn lattice_turn_waits(&self, i: usize, at: Vec2, near: &[usize]) -> Vec<Reached> {
        self.waits_of(&self.body.turning(at), LATTICE, None, false, i, near)
    }

    /// The waits of `region` at `key`; `leg`: it is a leg onto the
    /// lattice, which may follow a robot's leg ahead of it on its line;
    /// `turn`: it is a turn on the spot, kept the turn margin from turns.
    fn waits_of(
        &self,
        region: &Region,
        key: Key,
        leg: Option<&State>,
        turn: bool,
        i: usize,
        near: &[usize],
    ) -> Vec<Reached> {
        let mut out = Vec::new();
        for &k in near {
            if k == i {
                continue;
            }
            let conflicts = || {
                self.states[k]
                    .iter()
                    .filter(|s| s.key < key && !apart(region, &s.region, self.margin))
            };
            let last = conflicts().max_by_key(|s| s.exit);
            if let Some(last) = last {
                // Rule H5: where the last of them is the robot's leg ahead
                // on the same line, driven the same way, it may drive in
                // behind once that robot has left the leg's start (every
                // state before that leg is over then).
                let behind = self.follow
                    && leg.is_some_and(|l| {
                        conflicts().any(|s| {
                            s.exit == last.exit
                                && s.what == (What::Leg { to: s.exit })
                                && in_line(l, s)
                        })
                    });
                out.push(Reached {
                    robot: k as u32,
                    index: last.exit - u32::from(behind),
                    turned: false,
                    left: behind,
                });
            }
        }
        if turn {
            // Clear of an earlier turn by the plan, but not by the turn
            // margin: it turns once that robot has turned.
            out.extend(self.turns_beside(region, Some(key), i, near));
        }
        out
    }

    /// The turns after a leg of robots `near` (other than `i`) clear of
    /// the turn `region` by the plan but not by the turn margin, and before
    /// `before` in the order where given: waits for each to have turned.
    fn turns_beside(
        &self,
        region: &Region,
        before: Option<Key>,
        i: usize,
        near: &[usize],
    ) -> Vec<Reached> {
        if self.turn_margin <= 0.0 {
            return Vec::new();
        }
        let wide = self.margin + self.turn_margin;
        let mut out = Vec::new();
        for &k in near.iter().filter(|&&k| k != i) {
            for s in &self.states[k] {
                let What::Turn { at } = s.what else {
                    continue;
                };
                let earlier = before.is_none_or(|key| s.key < key);
                let beside =
                    apart(region, &s.region, self.margin) && !apart(region, &s.region, wide);
                if at > 0 && earlier && beside {
                    out.push(Reached {
                        robot: k as u32,
                        index: at,
                        turned: true,
                        left: false,
                    });
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmform_core::Footprint;

    /// Three robots in a row a cell apart, facing up, shifted onto the
    /// lattice by paper.toml's offset, on cells of colours 0, 1 and 0.
    fn row(turn_margin: f64) -> Onto {
        let starts = [0.0, 0.25, 0.5].map(|x| Vec2::new(x, 0.0));
        let body = Body::of(Footprint {
            length: 0.138,
            width: 0.178,
        });
        let up = [std::f64::consts::FRAC_PI_2; 3];
        let shifts = [Vec2::new(0.056, 0.125); 3];
        let colours = [false, true, false];
        Onto::new(
            &starts,
            &up,
            &shifts,
            &colours,
            body,
            (0.01, turn_margin),
            true,
        )
    }

    #[test]
    fn with_a_turn_margin_neighbours_turn_after_their_x_legs_in_two_waves_and_drive_off_together() {
        let all = [0, 1, 2];
        let turned = |robot| Reached {
            robot,
            index: AFTER_X,
            turned: true,
            left: false,
        };
        // The waits for a robot to have turned, of robot i's turn at `at`.
        let on_turns = |onto: &Onto, i: usize, at: u32| -> Vec<Reached> {
            let waits = onto.turn_waits(i, at, &all);
            waits.into_iter().filter(|w| w.turned).collect()
        };
        let onto = row(0.03);
        assert_eq!(on_turns(&onto, 1, AFTER_X), vec![turned(0), turned(2)]);
        assert!(on_turns(&onto, 0, AFTER_X).is_empty());
        assert!(on_turns(&onto, 2, AFTER_X).is_empty());
        // Where they were deployed they stand where they were put.
        assert!((0..3).all(|i| on_turns(&onto, i, 0).is_empty()));
        // A cell apart, the plan alone leaves two turns 1.5 cm to spare.
        let plain = row(0.0);
        assert!((0..3).all(|i| on_turns(&plain, i, AFTER_X).is_empty()));
        // Each drives off once its neighbours have all turned, side by
        // side again.
        let legs = |onto: &Onto, i: usize| -> Vec<Reached> {
            let waits = onto.leg_waits(i, ON_LATTICE, &all);
            waits.into_iter().filter(|w| w.turned).collect()
        };
        assert_eq!(legs(&onto, 0), vec![turned(1)]);
        assert_eq!(legs(&onto, 1), vec![turned(0), turned(2)]);
        assert_eq!(legs(&onto, 2), vec![turned(1)]);
        assert!((0..3).all(|i| legs(&plain, i).is_empty()));
        // The other waits are the plan's alone.
        for i in 0..3 {
            let rest = |o: &Onto| -> Vec<Reached> {
                let waits = o.turn_waits(i, AFTER_X, &all);
                waits.into_iter().filter(|w| !w.turned).collect()
            };
            assert_eq!(rest(&onto), rest(&plain));
        }
    }
}
