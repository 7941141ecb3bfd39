//! The move onto the lattice, ordered by the space each step sweeps.
//!
//! A start formation on a grid of the target's spacing, offset from the
//! target's lattice by `(dx, dy)` (each under half a cell), moves onto it
//! in two legs per robot: first along x by `dx`, then along y by `dy`
//! (either may be empty). Robots stand closer than a cell apart during
//! this, so the per-cell order of the lattice does not apply; instead
//! every leg and every standing pose is given the region it may cover
//! ([`super::region`]) and the legs are put in one order: every x leg
//! before every y leg, and among legs of one kind, the robot further
//! ahead in the direction of travel first. A leg waits for each other
//! robot to have left every state it conflicts with that comes earlier in
//! that order; every lattice move waits in the same way for the states
//! of the move onto the lattice. Waits only point backward in the order,
//! so they cannot deadlock.

use super::region::{apart, Body, Region};
use swarmform_core::{Reached, Vec2};

/// Path index of the point after the x leg.
pub const AFTER_X: u32 = 1;
/// Path index of the robot's first lattice cell.
pub const ON_LATTICE: u32 = 2;

/// One state of a robot before it is on the lattice: standing or driving,
/// its place in the order, and the path index at which it is over.
#[derive(Debug, Clone)]
struct State {
    region: Region,
    /// (kind, minus the distance ahead, robot): the order of legs; a
    /// standing state starts with the leg that led to it.
    key: (u8, i64, u32),
    /// Path index reached once the robot has left this state.
    exit: u32,
    /// Driving a leg, not standing.
    leg: bool,
}

/// Every robot's states before the lattice, and its first two path
/// points after its deployed position.
pub struct Onto {
    states: Vec<Vec<State>>,
    /// Per robot, the point after the x leg and its first lattice cell.
    pub points: Vec<[Vec2; 2]>,
    body: Body,
    margin: f64,
}

/// Key of the legs of one kind: ahead first.
fn key(kind: u8, p: Vec2, dir: Vec2, robot: u32) -> (u8, i64, u32) {
    (kind, -(p.dot(dir) * 1e6).round() as i64, robot)
}

impl Onto {
    /// The move onto the lattice of robots deployed at `starts` facing
    /// `headings`, shifted by `shift`.
    pub fn new(starts: &[Vec2], headings: &[f64], shift: Vec2, body: Body, margin: f64) -> Onto {
        let (ux, uy) = (
            Vec2::new(shift.x.signum(), 0.0),
            Vec2::new(0.0, shift.y.signum()),
        );
        let mut states = Vec::with_capacity(starts.len());
        let mut points = Vec::with_capacity(starts.len());
        for (i, (&p, &th)) in starts.iter().zip(headings).enumerate() {
            let id = i as u32;
            let x = p + Vec2::new(shift.x, 0.0);
            let s = x + Vec2::new(0.0, shift.y);
            let moves_x = shift.x != 0.0;
            let moves_y = shift.y != 0.0;
            let mut st = Vec::new();
            // Deployed, until the first leg that moves is done.
            let first_exit = if moves_x { AFTER_X } else { ON_LATTICE };
            st.push(State {
                region: body.standing(p, Vec2::from_angle(th)),
                key: (0, i64::MIN, id),
                exit: first_exit,
                leg: false,
            });
            if moves_x {
                st.push(State {
                    region: body.leg(p, x),
                    key: key(1, p, ux, id),
                    exit: AFTER_X,
                    leg: true,
                });
                if moves_y {
                    st.push(State {
                        region: body.standing(x, ux),
                        key: key(1, p, ux, id),
                        exit: ON_LATTICE,
                        leg: false,
                    });
                }
            }
            if moves_y {
                st.push(State {
                    region: body.leg(x, s),
                    key: key(2, p, uy, id),
                    exit: ON_LATTICE,
                    leg: true,
                });
            }
            states.push(st);
            points.push([x, s]);
        }
        Onto {
            states,
            points,
            body,
            margin,
        }
    }

    /// The waits of robot `i`'s leg onto the lattice ending at path index
    /// `index` (1: the x leg, 2: the y leg), among robots `near`.
    pub fn leg_waits(&self, i: usize, index: u32, near: &[usize]) -> Vec<Reached> {
        let mine = &self.states[i];
        let Some(leg) = mine.iter().find(|s| s.leg && s.exit == index) else {
            return Vec::new();
        };
        self.waits(&leg.region, leg.key, i, near)
    }

    /// The waits of a lattice move of robot `i` from `from` to `to`.
    pub fn lattice_waits(&self, i: usize, from: Vec2, to: Vec2, near: &[usize]) -> Vec<Reached> {
        self.waits(&self.body.leg(from, to), (3, 0, 0), i, near)
    }

    fn waits(&self, region: &Region, key: (u8, i64, u32), i: usize, near: &[usize]) -> Vec<Reached> {
        let mut out = Vec::new();
        for &k in near {
            if k == i {
                continue;
            }
            let exit = self.states[k]
                .iter()
                .filter(|s| s.key < key && !apart(region, &s.region, self.margin))
                .map(|s| s.exit)
                .max();
            if let Some(index) = exit {
                out.push(Reached {
                    robot: k as u32,
                    index,
                });
            }
        }
        out
    }
}
